# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The bridge display's HTTP server: the page, its assets, a JSON snapshot and an event stream.

Standard library only (:class:`http.server.ThreadingHTTPServer`, one thread per connection):
the page is for a handful of screens on the bridge, so a framework would add a dependency
and nothing the bridge needs (docs/bridge_display.md). Routes, all ``GET`` (``HEAD`` too):

- ``/`` the page, ``/app.js``, ``/style.css``: package data in ``display/assets/``, read once;
- ``/state``: one :meth:`DisplayState.snapshot` as JSON;
- ``/events``: server-sent events, one snapshot every ``update_period_s`` (the first at
  once), until the client goes; at most ``max_clients`` streams at a time (503 beyond).

Any other path is 404, any other method 405 (with ``Allow``), a malformed request 400 (by
:class:`http.server.BaseHTTPRequestHandler`). Every response forbids loading anything from
another origin (``Content-Security-Policy: default-src 'self'``), so the page works with no
network and cannot leak to one. Use::

    server = DisplayServer(state, bind='127.0.0.1', port=0)   # 0: any free port
    server.start()          # serves from a daemon thread; server.url is the address
    ...
    server.close()
"""
import http.server
from pathlib import Path
import threading
from urllib.parse import urlsplit

ASSETS = Path(__file__).resolve().parent / 'assets'
#: Served files: route -> (file in ASSETS, content type).
STATIC = {'/': ('index.html', 'text/html; charset=utf-8'),
          '/app.js': ('app.js', 'text/javascript; charset=utf-8'),
          '/style.css': ('style.css', 'text/css; charset=utf-8')}
SECURITY_HEADERS = (('Content-Security-Policy', "default-src 'self'"),
                    ('X-Content-Type-Options', 'nosniff'),
                    ('Referrer-Policy', 'no-referrer'))


class _Handler(http.server.BaseHTTPRequestHandler):
    """One connection; ``self.server`` is the :class:`_Server` holding the display."""

    protocol_version = 'HTTP/1.1'
    #: Socket timeout [s]: an idle connection, or a stream client that stops reading, is let go.
    timeout = 10.0
    server_version = 'ship_dmd_forecast-bridge-display'
    sys_version = ''

    def do_GET(self):
        """Serve a route (module documentation)."""
        self._route(body=True)

    def do_HEAD(self):
        """Serve a route's headers only."""
        self._route(body=False)

    def _not_allowed(self):
        self._reply(405, b'method not allowed\n', 'text/plain; charset=utf-8',
                    extra=(('Allow', 'GET, HEAD'),))

    do_POST = do_PUT = do_DELETE = do_PATCH = do_OPTIONS = do_TRACE = do_CONNECT = _not_allowed

    def _route(self, body):
        path = urlsplit(self.path).path
        display = self.server.display
        if path in STATIC:
            name, content_type = STATIC[path]
            self._reply(200, display.assets[name], content_type, body=body)
        elif path == '/state':
            self._reply(200, display.state_json(), 'application/json', body=body,
                        extra=(('Cache-Control', 'no-store'),))
        elif path == '/events' and body:
            self._events(display)
        elif path == '/events':
            self._reply(200, b'', 'text/event-stream', body=False)
        else:
            self._reply(404, b'not found\n', 'text/plain; charset=utf-8', body=body)

    def _reply(self, code, payload, content_type, body=True, extra=()):
        self.send_response(code)
        self.send_header('Content-Type', content_type)
        self.send_header('Content-Length', str(len(payload)))
        for key, value in SECURITY_HEADERS + tuple(extra):
            self.send_header(key, value)
        self.end_headers()
        if body:
            self.wfile.write(payload)

    def _events(self, display):
        if not display.join():
            self._reply(503, b'too many event streams\n', 'text/plain; charset=utf-8')
            return
        try:
            self.send_response(200)
            self.send_header('Content-Type', 'text/event-stream')
            self.send_header('Cache-Control', 'no-store')
            for key, value in SECURITY_HEADERS:
                self.send_header(key, value)
            self.end_headers()
            self.wfile.write(b'retry: 2000\n\n')
            while not display.stopping.is_set():
                self.wfile.write(b'data: ' + display.state_json() + b'\n\n')
                self.wfile.flush()
                display.stopping.wait(display.update_period_s)
        except (BrokenPipeError, ConnectionResetError, TimeoutError):
            pass        # the client went: end this stream, keep serving the others
        finally:
            display.leave()
            self.close_connection = True

    def log_message(self, message_format, *args):
        """Count requests instead of printing one line per request to stderr."""
        self.server.display.count_request()


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True


class DisplayServer:
    """
    Serve a :class:`~ship_dmd_forecast.display.state.DisplayState` over HTTP.

    Parameters
    ----------
    state : DisplayState
        What to show.
    bind : str
        Address to listen on (default ``127.0.0.1``: this machine only).
    port : int
        TCP port, 0..65535 (0: a free port, see :attr:`port`).
    update_period_s : float
        Period of the event stream [s], in (0, 1]: the page updates at least once a second.
    max_clients : int
        Most event streams at a time, >= 1.

    Raises
    ------
    ValueError
        If an argument is out of range.
    OSError
        If the address cannot be bound.

    """

    def __init__(self, state, bind='127.0.0.1', port=8087, update_period_s=0.5, max_clients=16):
        """Bind the socket and read the assets; :meth:`start` serves."""
        if not (isinstance(port, int) and 0 <= port <= 65535):
            raise ValueError(f'port must be an integer in 0..65535, got {port!r}')
        if not 0 < update_period_s <= 1:
            raise ValueError(f'update_period_s must be in (0, 1] s, got {update_period_s!r}')
        if not (isinstance(max_clients, int) and max_clients >= 1):
            raise ValueError(f'max_clients must be an integer >= 1, got {max_clients!r}')
        self.state = state
        self.update_period_s = float(update_period_s)
        self.max_clients = max_clients
        self.assets = {name: (ASSETS / name).read_bytes() for name, _ in STATIC.values()}
        self.stopping = threading.Event()
        self.clients = 0
        self.requests = 0
        self._lock = threading.Lock()
        self._server = _Server((bind, port), _Handler)
        self._server.display = self
        self._thread = None

    @property
    def port(self):
        """Return the TCP port listened on."""
        return self._server.server_address[1]

    @property
    def url(self):
        """Return the page's address."""
        host = self._server.server_address[0]
        host = f'[{host}]' if ':' in host else host
        return f'http://{host}:{self.port}/'

    def state_json(self):
        """Return the current snapshot as compact JSON bytes."""
        return self.state.snapshot_json().encode()

    def join(self):
        """Admit one event stream; return False when there are ``max_clients`` already."""
        with self._lock:
            if self.clients >= self.max_clients:
                return False
            self.clients += 1
            return True

    def leave(self):
        """Forget one event stream."""
        with self._lock:
            self.clients -= 1

    def count_request(self):
        """Count one handled request."""
        with self._lock:
            self.requests += 1

    def start(self):
        """Serve from a daemon thread."""
        self._thread = threading.Thread(target=self._server.serve_forever,
                                        kwargs={'poll_interval': 0.2},
                                        name='bridge-display-http', daemon=True)
        self._thread.start()

    def close(self):
        """End the event streams, stop serving and close the socket."""
        self.stopping.set()
        if self._thread is not None:
            self._server.shutdown()
            self._thread.join()
        self._server.server_close()
