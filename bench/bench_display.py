#!/usr/bin/env python3
# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of the bridge display: the node's CPU with one page open, and the page's load time.

One run, at 5415M's nominal rates (odometry 20 Hz, rudder 10 Hz): a forecaster
(config/5415m.yaml) and a ``bridge_display`` process; ``bags/5415m_course_keeping`` is replayed
fast for its first ``--warm`` seconds (so the forecaster's history fills and forecasts,
band and ``~/quiescence`` flow), then at rate 1. Then, in turn, over ``--window`` seconds each:

1. **baseline**: the display node with no page open;
2. **one page**: the same node while headless Chromium holds the page open (its event
   stream at the node's ``update_period_s``).

The node's user + system CPU time (``/proc/PID/stat``, ``bench_node.cpu_seconds``) over the
window, divided by the wall time, is its share of one core; Chromium's own CPU is not the
node's. Then the page is loaded ``--loads`` times, each in a fresh tab state (navigate),
against a **baseline** page: a minimal HTML page from a bare ``http.server`` in this process.
Reported per page: the wall time from the navigate command to the load event, and the
page's own time to its first drawn snapshot (``data-first-render-ms``: navigation start to
the first server-sent snapshot drawn). Run after ``make build`` inside scripts/isolated.sh::

    scripts/isolated.sh .venv/bin/python bench/bench_display.py [--window 60] [--loads 10]
"""
import argparse
import http.server
import os
from pathlib import Path
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from bench_node import config, cpu_seconds, executable, stop
from ship_dmd_forecast.display.browser import Chromium

ROOT = Path(__file__).resolve().parents[1]

BAG = ROOT / 'bags' / '5415m_course_keeping'
BLANK = b'<!doctype html><html><head><title>baseline</title></head><body><p>x</p></body></html>'


def serve_blank():
    """Serve the baseline page from a bare http.server; return (server, url)."""
    class Blank(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200)
            self.send_header('Content-Type', 'text/html')
            self.send_header('Content-Length', str(len(BLANK)))
            self.end_headers()
            self.wfile.write(BLANK)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(('127.0.0.1', 0), Blank)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f'http://127.0.0.1:{server.server_address[1]}/'


def display_url(log_path, proc, timeout_s=60.0):
    """Return the address the display logged at start-up."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        found = re.search(r'bridge display at (http://[^ ]+/)', log_path.read_text())
        if found:
            return found.group(1)
        time.sleep(0.2)
    raise RuntimeError(f'the display did not start: {log_path.read_text()[-2000:]}')


def cpu_share(pid, window_s):
    """Return the CPU share [% of a core] of ``pid`` over ``window_s`` of wall time."""
    cpu0, wall0 = cpu_seconds(pid), time.monotonic()
    time.sleep(window_s)
    return 100.0 * (cpu_seconds(pid) - cpu0) / (time.monotonic() - wall0)


def load_times(browser, url, loads, first_render):
    """Return (navigate-to-load [ms] list, first render [ms] list) of ``loads`` loads."""
    wall, render = [], []
    for _ in range(loads):
        wall.append(1e3 * browser.navigate(url))
        if first_render:
            browser.wait_for('document.body.dataset.firstRenderMs')
            render.append(float(browser.evaluate('document.body.dataset.firstRenderMs')))
    return wall, render


def summary(values):
    """Return 'median (max)' of a list of milliseconds."""
    return f'{statistics.median(values):7.1f} ({max(values):7.1f})'


def main(argv=None):
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--window', type=float, default=60.0, help='CPU window [s]')
    parser.add_argument('--warm', type=float, default=500.0,
                        help='bag seconds replayed fast first [s]')
    parser.add_argument('--warm-rate', type=float, default=10.0)
    parser.add_argument('--loads', type=int, default=10)
    args = parser.parse_args(argv)
    logs = Path(tempfile.mkdtemp(prefix='bench_display_'))
    procs = []

    def start(name, command):
        log = open(logs / f'{name}.log', 'w')
        procs.append(subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT))
        return procs[-1]

    try:
        start('forecaster', [executable('forecaster'), '--ros-args', '--params-file',
                             config('5415m.yaml'), '-p', 'input_qos:=reliable',
                             '-p', 'qos_depth:=2000', '-p', 'max_gap_s:=30.0'])
        display = start('bridge_display', [executable('bridge_display'), '--ros-args',
                                           '-p', 'port:=0'])
        url = display_url(logs / 'bridge_display.log', display)
        warm = start('replay_warm', [executable('replay'), str(BAG), '--rate',
                                     str(args.warm_rate), '--duration', str(args.warm),
                                     '--wait-subscribers', '20'])
        warm.wait()
        live = start('replay', [executable('replay'), str(BAG), '--rate', '1', '--start',
                                str(args.warm), '--duration',
                                str(2 * args.window + 60 + 2 * args.loads)])
        time.sleep(5.0)
        rows = [('no page open (baseline)', cpu_share(display.pid, args.window))]
        with Chromium() as browser:
            browser.navigate(url)
            browser.wait_for('document.body.dataset.updates >= 1')
            rows.append(('one page open', cpu_share(display.pid, args.window)))
            updates = int(browser.evaluate('document.body.dataset.updates'))
            blank_server, blank_url = serve_blank()
            blank = load_times(browser, blank_url, args.loads, first_render=False)
            page = load_times(browser, url, args.loads, first_render=True)
            blank_server.shutdown()
        state = ''
        if live.poll() is not None:
            state = ' (the replay ended before the measurements did: shorten --window)'
        print(f'bridge_display at 5415M rates (bag {BAG.name}, rate 1 after {args.warm:.0f} s '
              f'at {args.warm_rate:g}x); load {os.getloadavg()[0]:.2f}{state}')
        print(f'{"node CPU over " + str(int(args.window)) + " s":32s} % of a core')
        for name, share in rows:
            print(f'  {name:30s} {share:6.2f}')
        print(f'  {"difference (the page)":30s} {rows[1][1] - rows[0][1]:6.2f}')
        print(f'  page updates received in the window: {updates} '
              f'({updates / args.window:.2f} per s)')
        print(f'page loads, {args.loads} each             median (max) ms')
        print(f'  {"baseline page: navigate->load":36s} {summary(blank[0])}')
        print(f'  {"display page: navigate->load":36s} {summary(page[0])}')
        print(f'  {"display page: first snapshot drawn":36s} {summary(page[1])}')
        print(f'  ratio display/baseline (navigate->load, medians): '
              f'{statistics.median(page[0]) / statistics.median(blank[0]):.2f}')
        print(f'logs: {logs}')
    finally:
        for proc in reversed(procs):
            stop(proc)
    return 0


if __name__ == '__main__':
    sys.exit(main())
