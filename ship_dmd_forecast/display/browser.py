# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Headless Chromium driven over the DevTools protocol, for the display's tests, bench and docs.

Chromium is Debian's ``chromium-headless-shell`` or ``chromium`` (``make test`` installs the
first when neither is there). The protocol runs over a pipe (``--remote-debugging-pipe``:
commands on the browser's file descriptor 3, answers and events on 4, each JSON message ended
by a NUL byte), so no port is opened and no websocket client is needed. Use::

    with Chromium(width=390, height=844) as browser:     # a phone-sized window
        browser.navigate('http://127.0.0.1:8087/')
        browser.wait_for('document.body.dataset.updates >= 2')
        browser.evaluate('document.title')
        browser.screenshot('page.png')
        browser.requested_urls       # every URL the page asked for

From a shell (the demo's screenshot), exit code 1 without Chromium or when the page does not
draw a snapshot in time::

    python -m ship_dmd_forecast.display.browser http://127.0.0.1:8087/ page.png
"""
import argparse
import base64
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time

#: Executables tried, in order.
EXECUTABLES = ('chromium-headless-shell', 'chromium')
#: Flags of every run: no sandbox (root in CI), no GPU, nothing fetched in the background.
FLAGS = ('--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync',
         '--disable-extensions', '--disable-default-apps', '--mute-audio', '--hide-scrollbars')


def find_chromium():
    """Return the path of a Chromium executable, or None."""
    for name in EXECUTABLES:
        path = shutil.which(name)
        if path:
            return path
    return None


class BrowserError(RuntimeError):
    """The browser answered with an error, exited, or did not answer in time."""


class Chromium:
    """
    One headless Chromium with one page.

    Parameters
    ----------
    width, height : int
        Window size [CSS px].
    timeout_s : float
        Longest wait for one answer [s].
    executable : str, optional
        Chromium to run (default :func:`find_chromium`).

    Raises
    ------
    BrowserError
        If no Chromium is found or it does not start.

    """

    def __init__(self, width=1280, height=900, timeout_s=30.0, executable=None):
        """Start the browser and open a blank page."""
        executable = executable or find_chromium()
        if executable is None:
            raise BrowserError(f'no Chromium found (tried {EXECUTABLES}); '
                               'apt-get install chromium-headless-shell')
        self.timeout_s = float(timeout_s)
        self.events = []
        self.requested_urls = []
        self._profile = tempfile.TemporaryDirectory(prefix='bridge_display_chromium_',
                                                    ignore_cleanup_errors=True)
        self._next_id = 0
        self._buffer = b''
        commands_read, self._commands = os.pipe()
        self._answers, answers_write = os.pipe()

        def on_fds_3_and_4():
            os.dup2(commands_read, 3)
            os.dup2(answers_write, 4)

        self.process = subprocess.Popen(
            [executable, *FLAGS, f'--user-data-dir={self._profile.name}',
             f'--window-size={width},{height}', '--remote-debugging-pipe', 'about:blank'],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(3, 4), preexec_fn=on_fds_3_and_4)
        os.close(commands_read)
        os.close(answers_write)
        try:
            targets = self.call('Target.getTargets')['targetInfos']
            page = next(t['targetId'] for t in targets if t['type'] == 'page')
            self._session = self.call('Target.attachToTarget', targetId=page,
                                      flatten=True)['sessionId']
            for domain in ('Page', 'Runtime', 'Network'):
                self.call(f'{domain}.enable', session=True)
            self.call('Emulation.setDeviceMetricsOverride', session=True, width=width,
                      height=height, deviceScaleFactor=1, mobile=width < 600)
        except (BrowserError, StopIteration) as error:
            self.close()
            raise BrowserError(f'Chromium did not start a page: {error}') from None

    # -- protocol ------------------------------------------------------------------------
    def call(self, method, session=False, **params):
        """Send one command and return its result; events met meanwhile are kept."""
        self._next_id += 1
        message = {'id': self._next_id, 'method': method, 'params': params}
        if session:
            message['sessionId'] = self._session
        os.write(self._commands, json.dumps(message).encode() + b'\0')
        deadline = time.monotonic() + self.timeout_s
        while True:
            answer = self._read(deadline)
            if answer.get('id') == self._next_id:
                if 'error' in answer:
                    raise BrowserError(f"{method}: {answer['error'].get('message')}")
                return answer.get('result', {})
            self._keep(answer)

    def _keep(self, event):
        if event.get('method') == 'Network.requestWillBeSent':
            self.requested_urls.append(event['params']['request']['url'])
        self.events.append(event)

    def _read(self, deadline):
        while b'\0' not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._answers], [], [], left)[0]:
                raise BrowserError('no answer from Chromium in time')
            chunk = os.read(self._answers, 1 << 20)
            if not chunk:
                raise BrowserError('Chromium closed its pipe (it exited)')
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b'\0', 1)
        return json.loads(message)

    def _pump(self, seconds):
        """Keep the events that arrive within ``seconds``."""
        deadline = time.monotonic() + seconds
        try:
            while True:
                self._keep(self._read(deadline))
        except BrowserError as error:
            if 'in time' not in str(error):
                raise

    # -- page ----------------------------------------------------------------------------
    def navigate(self, url):
        """Load ``url`` and wait for its load event; return the wall time it took [s]."""
        self.events = [e for e in self.events if e.get('method') != 'Page.loadEventFired']
        start = time.monotonic()
        result = self.call('Page.navigate', session=True, url=url)
        if result.get('errorText'):
            raise BrowserError(f"navigation to {url} failed: {result['errorText']}")
        deadline = start + self.timeout_s
        while not any(e.get('method') == 'Page.loadEventFired' for e in self.events):
            if time.monotonic() > deadline:
                raise BrowserError(f'{url} did not load in {self.timeout_s} s')
            self._pump(0.05)
        return time.monotonic() - start

    def evaluate(self, expression):
        """Return the value of a JavaScript expression in the page (JSON-able)."""
        result = self.call('Runtime.evaluate', session=True, expression=expression,
                           returnByValue=True)
        if 'exceptionDetails' in result:
            raise BrowserError(f'{expression}: {result["exceptionDetails"].get("text")}')
        return result['result'].get('value')

    def wait_for(self, expression, timeout_s=None):
        """Wait until ``expression`` is truthy in the page; return the wait [s]."""
        start = time.monotonic()
        deadline = start + (self.timeout_s if timeout_s is None else timeout_s)
        while not self.evaluate(f'!!({expression})'):
            if time.monotonic() > deadline:
                raise BrowserError(f'{expression!r} still false after {deadline - start:.1f} s')
            self._pump(0.1)
        return time.monotonic() - start

    def screenshot(self, path):
        """Save a PNG of the page's window to ``path``; return its bytes."""
        data = base64.b64decode(self.call('Page.captureScreenshot', session=True,
                                          format='png')['data'])
        with open(path, 'wb') as out:
            out.write(data)
        return data

    def close(self):
        """End the browser and remove its profile."""
        for fd in (self._commands, self._answers):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._profile.cleanup()

    def __enter__(self):
        """Enter the block."""
        return self

    def __exit__(self, *exc):
        """Close the browser."""
        self.close()


def main(argv=None):
    """Save a screenshot of a page once it has drawn a snapshot; return 0, or 1."""
    parser = argparse.ArgumentParser(description='screenshot of the bridge display')
    parser.add_argument('url')
    parser.add_argument('png')
    parser.add_argument('--width', type=int, default=1280)
    parser.add_argument('--height', type=int, default=900)
    parser.add_argument('--wait', default='document.body.dataset.updates >= 2',
                        help='JavaScript condition to wait for')
    args = parser.parse_args(argv)
    try:
        with Chromium(args.width, args.height) as browser:
            browser.navigate(args.url)
            browser.wait_for(args.wait)
            browser.screenshot(args.png)
    except BrowserError as error:
        print(f'browser: {error}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
