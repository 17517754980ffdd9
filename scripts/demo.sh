#!/usr/bin/env bash
# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
#
# The README's demo: replay 1600 s of the long 5415M bag (about 97 encounter waves, at 35x,
# with /clock) into the forecaster, so that its last live scores (the mean of the last 20
# forecasts) rest on at least the headline's 64 waves of history (history_waves is 256);
# record its outputs to an MCAP bag, print a live summary, the live skill against
# the live window-mean baseline and the roll monitor's view, then draw one forecast against
# the realised motions. Run it through scripts/isolated.sh after `make build` (`make demo`
# does both). Output: results/demo/.
#
#   DEMO_BAG (default bags/5415m_course_keeping), DEMO_RATE (default 35), DEMO_DURATION (bag
#   seconds, default 1600; empty: the whole bag) override the defaults.
#
# A node more is one `start NAME COMMAND...` line below (its log: results/demo/NAME.log).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${ROS_DOMAIN_ID:-}" ] || [ "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" != LOCALHOST ]; then
  echo "demo.sh: run it through scripts/isolated.sh (make demo)" >&2
  exit 2
fi
BAG=${DEMO_BAG:-bags/5415m_course_keeping}
RATE=${DEMO_RATE:-35}
DURATION=${DEMO_DURATION-1600}
OUT=results/demo
PY=.venv/bin/python
START=$(date +%s.%N)

# what `ros2 run ship_dmd_forecast EXE` would execute
PREFIX=$($PY -c 'from ament_index_python.packages import get_package_prefix as p; print(p("ship_dmd_forecast"))')
BIN=$PREFIX/lib/ship_dmd_forecast
PARAMS=$PREFIX/share/ship_dmd_forecast/config/5415m.yaml

rm -rf "$OUT"
mkdir -p "$OUT"
PIDS=()
stop_all() {
  for pid in "${PIDS[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in "${PIDS[@]}"; do wait "$pid" 2>/dev/null || true; done
}
trap stop_all EXIT
# start NAME EXE ARGS...: run an executable of the package in the background, log to OUT
start() {
  local name=$1 exe=$2; shift 2
  "$BIN/$exe" "$@" >"$OUT/$name.log" 2>&1 &
  PIDS+=($!)
}

echo "demo: replaying ${DURATION:-all} s of $BAG at ${RATE}x into the forecaster (params $PARAMS)"
# reliable queues of about 10 s of input at 35x on both ends, so that a stall of a loaded
# host loses no message; the live skill averages 20 forecasts (20 waves), not 10
# (at 35x a re-issue at every grid row is 68 forecasts a second: the node skips those it
# cannot afford, reissue_cpu_share, and counts them in reissues_skipped)
start forecaster forecaster --ros-args --params-file "$PARAMS" -p use_sim_time:=true \
  -p input_qos:=reliable -p qos_depth:=10000 -p skill_window:=20
start roll_monitor roll_monitor --ros-args -p limit:=0.35
# the bridge display (docs/bridge_display.md); a browser outside the network namespace of
# scripts/isolated.sh cannot reach it: SHIP_DMD_NO_NETNS=1 make demo serves it to this machine
DISPLAY_URL=http://127.0.0.1:${DEMO_DISPLAY_PORT:-8087}/
start bridge_display bridge_display --ros-args -p port:="${DEMO_DISPLAY_PORT:-8087}"
echo "demo: bridge display at $DISPLAY_URL$([ "${SHIP_DMD_NETNS:-}" = loopback ] && \
  echo ' (inside the network namespace; SHIP_DMD_NO_NETNS=1 to open it here)')"
# the recorder prints the live summary on the terminal
"$BIN/record" "$OUT/outputs" --summary-period 4 --ros-args -p use_sim_time:=true &
PIDS+=($!)

REPLAY_ARGS=("$BAG" --rate "$RATE" --clock --wait-subscribers 20 --depth 10000 --linger 60)
if [ -n "$DURATION" ]; then REPLAY_ARGS+=(--duration "$DURATION"); fi
"$BIN/replay" "${REPLAY_ARGS[@]}"
$PY -m ship_dmd_forecast.display.browser "$DISPLAY_URL" "$OUT/bridge_display.png" \
  && echo "demo: the bridge display's last view: $OUT/bridge_display.png" \
  || echo "demo: no screenshot of the bridge display (see above)"
# a busy host leaves input queued: wait until the last forecast was issued within 3 waves of
# the end of the replayed stretch (its issue time = t - lead in the roll monitor's line), or
# until no forecast came for 10 s, at most 90 s
issued() {
  grep 'predicted max' "$OUT/roll_monitor.log" | tail -n 1 |
    sed -n 's/.* in \([0-9.]*\) s (t = \([0-9.]*\) s).*/\2 \1/p' | awk '{ print int($1 - $2) }'
}
END_S=$($PY -c "import yaml, sys; m = yaml.safe_load(open(sys.argv[1]))['rosbag2_bagfile_information']
print(m['starting_time']['nanoseconds_since_epoch'] / 1e9 + float(sys.argv[2] or m['duration']['nanoseconds'] / 1e9))" \
  "$BAG/metadata.yaml" "$DURATION")
quiet=0
for _ in $(seq 45); do
  last=$(issued); [ -n "$last" ] && awk "BEGIN { exit !($last >= $END_S - 50) }" && break
  sleep 2
  [ "$(issued)" = "$last" ] && quiet=$((quiet + 1)) || quiet=0
  [ "$quiet" -ge 5 ] && break
done
stop_all
trap - EXIT

echo "demo: roll monitor, last forecasts:"
grep 'predicted max' "$OUT/roll_monitor.log" | tail -n 3 | sed 's/^\[[^]]*\] \[[^]]*\] \[roll_monitor\]: /  /'
if grep -q 'WARN\|ERROR' "$OUT/forecaster.log"; then
  echo "demo: forecaster warnings:"
  grep 'WARN\|ERROR' "$OUT/forecaster.log" | head -n 5 | sed 's/^/  /'
  if grep -q 'grid reset' "$OUT/forecaster.log"; then
    echo "demo: the host was too busy for ${RATE}x (input lost, the history restarted): try DEMO_RATE=$(awk "BEGIN { print $RATE / 2 }") make demo"
  fi
fi
"$BIN/record" "$OUT/outputs" --plot "$OUT/forecast_vs_realised.png" --source "$BAG"
END=$(date +%s.%N)
printf 'demo: done in %.1f s; bag %s, log %s/forecaster.log\n' \
  "$(echo "$END - $START" | bc)" "$OUT/outputs" "$OUT"
