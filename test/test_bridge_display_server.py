# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The bridge display without ROS or a browser: its state and its HTTP server."""
import http.client
import json
import math
import re
import socket
import time

import pytest
from ship_dmd_forecast.display import DisplayServer, DisplayState
from ship_dmd_forecast.display.server import ASSETS


class Clock:
    """A wall clock the test moves by hand [s]."""

    def __init__(self):
        """Start at 1000 s."""
        self.now = 1000.0

    def __call__(self):
        """Return the time."""
        return self.now


def test_values_leave_in_display_units_and_never_as_nan():
    """Angles leave in degrees, metres as metres; a NaN input is counted, never shown."""
    state = DisplayState(['roll', 'heave'])
    state.observe(10.0, {'roll': 0.1, 'heave': 1.5})
    state.observe(10.05, {'roll': math.nan, 'heave': -0.5})
    state.observe(math.inf, {'roll': 0.2, 'heave': 0.2})
    snap = json.loads(json.dumps(state.snapshot(), allow_nan=False))
    roll, heave = snap['variables']
    assert (roll['name'], roll['unit'], heave['unit']) == ('roll', 'deg', 'm')
    assert roll['observed'] == [[10.0, pytest.approx(0.1 * 180 / math.pi, rel=1e-3)]]
    assert heave['observed'] == [[10.0, 1.5], [10.05, -0.5]]
    assert state.rejected == 3
    assert snap['forecast_stale'] is True and snap['forecast_age_s'] is None


def test_forecast_age_counts_the_ship_clock_and_goes_stale_after_two_waves():
    """Age = newest input stamp - forecast origin + wall time since that input; stale > 2 T_e."""
    clock = Clock()
    state = DisplayState(['roll'], waves_shown=3.0, stale_after_waves=2.0, clock=clock)
    state.encounter_period(16.0)
    state.forecast('forecast', 100.0, 0.5, {'roll': [0.0, 0.01], 'pitch': [1.0, 1.0]})
    state.observe(120.0, {'roll': 0.0})
    clock.now += 4.0
    snap = state.snapshot()
    assert snap['forecast_age_s'] == pytest.approx(24.0)
    assert snap['stale_after_s'] == pytest.approx(32.0) and not snap['forecast_stale']
    assert snap['variables'][0]['forecast'] == [[100.5, 0.0],
                                                [101.0, pytest.approx(math.degrees(0.01),
                                                                      rel=1e-3)]]
    clock.now += 8.5        # the inputs stopped: the wall clock takes over
    snap = state.snapshot()
    assert snap['forecast_age_s'] == pytest.approx(32.5) and snap['forecast_stale']


def test_band_is_shown_only_with_the_forecast_it_belongs_to():
    """Lower and upper go out only when both have the forecast's stamp."""
    state = DisplayState(['heave'])
    state.forecast('forecast', 50.0, 1.0, {'heave': [1.0]})
    state.forecast('lower', 50.0, 1.0, {'heave': [0.5]})
    assert 'lower' not in state.snapshot()['variables'][0]
    state.forecast('upper', 50.0, 1.0, {'heave': [1.5]})
    view = state.snapshot()['variables'][0]
    assert (view['lower'], view['upper']) == ([[51.0, 0.5]], [[51.0, 1.5]])
    state.forecast('forecast', 60.0, 1.0, {'heave': [1.0]})
    assert 'lower' not in state.snapshot()['variables'][0]
    with pytest.raises(ValueError, match='band'):
        state.forecast('median', 60.0, 1.0, {'heave': [1.0]})


def test_an_unwrapped_yaw_forecast_is_shown_by_the_wrapped_observation():
    """The forecaster's yaw keeps growing over turns; the page shows it by the data."""
    state = DisplayState(['yaw'])
    state.observe(10.0, {'yaw': 3.0})
    state.forecast('forecast', 10.0, 0.5, {'yaw': [3.0 + 0.01 + 6 * math.pi]})
    (t, shown), = state.snapshot()['variables'][0]['forecast']
    assert t == 10.5 and shown == pytest.approx(math.degrees(3.01), abs=1e-3)


def test_observations_keep_the_last_waves_and_restart_when_the_clock_goes_back():
    """Observations older than waves_shown T_e go; a jump back in stamps starts anew."""
    state = DisplayState(['pitch'], waves_shown=2.0)
    state.encounter_period(5.0)
    for k in range(301):        # 0 .. 30 s at 10 Hz
        state.observe(k / 10, {'pitch': 0.0})
    observed = state.snapshot()['variables'][0]['observed']
    assert observed[0][0] == pytest.approx(20.0) and observed[-1][0] == pytest.approx(30.0)
    state.observe(30.0, {'pitch': 1.0})     # duplicate stamp: dropped
    assert state.rejected == 1
    state.observe(3.0, {'pitch': 0.0})
    assert state.snapshot()['variables'][0]['observed'] == [[3.0, 0.0]]


def test_quiescence_keys_are_read_by_name_with_none_undefined():
    """The ~/quiescence key-values (docs/quiescence.md) become numbers, lists or None."""
    state = DisplayState(['roll'])
    assert state.snapshot()['quiescence']['state'] == 'absent'
    state.quiescence(12.0, 1, 'amber', {
        'state': 'amber', 't_op_s': '16.4', 'confidence': '0.9', 'dt_s': '0.5',
        'seconds_to_window': '7.5', 'p_next_window': '0.93', 'expected_start_s': 'none',
        'p_within': '0.100,0.950, 1.000', 'p_complete': '0.5,0.91', 'limits': 'roll abs 2.5 deg'})
    q = state.snapshot()['quiescence']
    assert (q['state'], q['seconds_to_window'], q['p_next_window']) == ('amber', 7.5, 0.93)
    assert q['expected_start_s'] is None and q['p_window'] is None
    assert q['p_within'] == [0.1, 0.95, 1.0] and q['p_complete'] == [0.5, 0.91]
    assert q['stale'] and q['age_s'] is None        # no input yet: no age, no light
    state.encounter_period(16.0)
    state.observe(20.0, {'roll': 0.0})
    q = state.snapshot()['quiescence']
    assert q['age_s'] == pytest.approx(8.0, abs=0.05) and not q['stale']
    state.quiescence(13.0, 3, 'unavailable: method paper', {'state': 'unavailable'})
    assert state.snapshot()['quiescence']['p_within'] == []


def test_health_reads_status_te_and_live_skill():
    """Health shows the level word, T_e and the skill per wave in order."""
    state = DisplayState(['roll'])
    state.health(1, 'warming up', {'encounter_period_s': '16.42', 'skill_nrmse_now_2': '0.4',
                                   'skill_nrmse_now_1': '0.2', 'skill_nrmse_now_3': 'nan'})
    h = state.snapshot()['health']
    assert (h['status'], h['message'], h['encounter_period_s']) == ('WARN', 'warming up', 16.42)
    assert h['skill_nrmse'] == [[1, 0.2], [2, 0.4], [3, None]]


def test_bad_arguments_are_value_errors():
    """Unknown variables and out-of-range settings are refused clearly."""
    with pytest.raises(ValueError, match='unknown variable'):
        DisplayState(['roll', 'wobble'])
    with pytest.raises(ValueError, match='waves_shown'):
        DisplayState(['roll'], waves_shown=0)
    state = DisplayState(['roll'])
    with pytest.raises(ValueError, match='port'):
        DisplayServer(state, port=70000)
    with pytest.raises(ValueError, match='update_period_s'):
        DisplayServer(state, port=0, update_period_s=2.0)


@pytest.fixture
def server():
    """Serve a display with one observation on a free port."""
    state = DisplayState(['roll', 'heave'])
    state.observe(5.0, {'roll': 0.05, 'heave': 0.3})
    display = DisplayServer(state, port=0, update_period_s=0.1, max_clients=2)
    display.start()
    yield display
    display.close()


def request(server, method, path):
    """Return (status, headers, body) of one request."""
    connection = http.client.HTTPConnection('127.0.0.1', server.port, timeout=10)
    try:
        connection.request(method, path)
        response = connection.getresponse()
        return response.status, dict(response.getheaders()), response.read()
    finally:
        connection.close()


def test_routes_serve_the_page_assets_and_state(server):
    """The page and its assets come from the package, with a same-origin-only policy."""
    for path, kind, name in (('/', 'text/html', 'index.html'), ('/app.js', 'text/javascript',
                                                                'app.js'),
                             ('/style.css?v=1', 'text/css', 'style.css')):
        status, headers, body = request(server, 'GET', path)
        assert status == 200 and headers['Content-Type'].startswith(kind)
        assert body == (ASSETS / name).read_bytes()
        assert headers['Content-Security-Policy'] == "default-src 'self'"
    status, headers, body = request(server, 'GET', '/state')
    assert status == 200 and headers['Cache-Control'] == 'no-store'
    assert json.loads(body)['variables'][1]['observed'] == [[5.0, 0.3]]
    status, headers, body = request(server, 'HEAD', '/')
    assert status == 200 and body == b'' and int(headers['Content-Length']) > 0


def test_bad_requests_get_404_405_and_400(server):
    """Unknown paths, other methods and a malformed request are refused; serving goes on."""
    assert request(server, 'GET', '/nothing.html')[0] == 404
    assert request(server, 'GET', '/../setup.py')[0] == 404
    for method in ('POST', 'PUT', 'DELETE'):
        status, headers, _ = request(server, method, '/state')
        assert status == 405 and headers['Allow'] == 'GET, HEAD'
    for garbage in (b'GARBAGE\x00\xff not http\r\n\r\n', b'GET / HTTP/1.1 extra\r\n\r\n',
                    b'GET /' + b'a' * 70000 + b' HTTP/1.1\r\n\r\n'):
        with socket.create_connection(('127.0.0.1', server.port), timeout=10) as raw:
            raw.sendall(garbage)
            answer = b''
            while chunk := raw.recv(65536):     # the server answers and closes
                answer += chunk
        assert re.search(rb'Error code: 4(00|14)', answer), answer[:200]
    assert request(server, 'GET', '/state')[0] == 200


def open_stream(server):
    """Open /events on a raw socket; return the socket and the first event's JSON."""
    raw = socket.create_connection(('127.0.0.1', server.port), timeout=10)
    raw.sendall(b'GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n')
    data = b''
    while data.count(b'data: ') < 1 or not data.endswith(b'\n\n'):
        data += raw.recv(65536)
    assert data.startswith(b'HTTP/1.1 200') and b'text/event-stream' in data
    return raw, json.loads(data.split(b'data: ', 1)[1].split(b'\n\n', 1)[0])


def wait_until(condition, timeout_s=10.0):
    """Return True once ``condition()`` holds, False after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_event_stream_repeats_and_a_disconnected_client_is_dropped(server):
    """Snapshots repeat every period; a client that goes is forgotten and others are served."""
    raw, first = open_stream(server)
    assert first['variables'][0]['unit'] == 'deg'
    assert server.clients == 1
    events, start = 0, time.monotonic()
    while events < 3:
        events += raw.recv(65536).count(b'data: ')
    assert time.monotonic() - start < 5.0     # a bound for a hung stream, not a timing test
    raw.close()
    assert wait_until(lambda: server.clients == 0), 'the closed stream was not dropped'
    assert request(server, 'GET', '/state')[0] == 200
    again, _ = open_stream(server)
    assert server.clients == 1
    again.close()


def test_event_streams_beyond_the_limit_get_503(server):
    """At most max_clients streams; one more is refused, and admitted once one leaves."""
    streams = [open_stream(server)[0] for _ in range(server.max_clients)]
    status, _, _ = request(server, 'GET', '/events')
    assert status == 503
    streams.pop().close()
    assert wait_until(lambda: server.clients == server.max_clients - 1)
    streams.append(open_stream(server)[0])
    for stream in streams:
        stream.close()


def test_assets_reference_no_other_host():
    """No URL with a scheme or a network path in the page, its script or its style."""
    for path in sorted(ASSETS.iterdir()):
        text = path.read_text(encoding='utf-8')
        assert not re.findall(r'[a-zA-Z][a-zA-Z0-9+.-]*://|(?<![:/])//[a-zA-Z0-9-]+\.[a-z]',
                              re.sub(r'^\s*//.*$', '', text, flags=re.M)), path.name
        assert '@import' not in text and 'url(' not in text, path.name
