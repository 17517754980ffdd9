#!/usr/bin/env bash
# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
#
# Run a command so that no DDS traffic leaves this machine: inside a loopback-only network
# namespace with a private /dev/shm when we can create one (root), and always with
# localhost-only discovery and a per-run domain id in 1..100.
set -euo pipefail
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}
export ROS_LOG_DIR=${ROS_LOG_DIR:-$(mktemp -d /tmp/ship_dmd_forecast_roslog.XXXXXX)}
export AMENT_PREFIX_PATH="$(pwd)/install/ship_dmd_forecast:$(pwd)/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
if [ "${SHIP_DMD_NO_NETNS:-0}" != 1 ] && [ "$(id -u)" = 0 ] && unshare -nm true 2>/dev/null; then
  export SHIP_DMD_NETNS=loopback
  exec unshare -nm bash -c 'mount -t tmpfs tmpfs /dev/shm && ip link set lo up && exec "$@"' bash "$@"
fi
export SHIP_DMD_NETNS=none
echo "isolated.sh: no network namespace available; using LOCALHOST discovery, domain $ROS_DOMAIN_ID" >&2
exec "$@"
