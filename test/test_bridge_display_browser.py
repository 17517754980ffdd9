# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The bridge display in a real browser: headless Chromium over the DevTools pipe.

Chromium is Debian's ``chromium-headless-shell`` (``make test`` installs it before entering
the network namespace, where apt cannot reach anything). The first tests serve a state made
here (no ROS); the last runs replay -> forecaster -> bridge_display as processes, like
``ros2 run``; with ``SHIP_DMD_README_SCREENSHOT=1`` (``make screenshot``) it saves its
screenshot as docs/bridge_display.png for the README, so that a plain test run leaves the
checkout as it was.
"""
import io
import math
import os
from pathlib import Path
import re
import signal
import time
from urllib.parse import urlsplit

import numpy as np
import pytest
from ship_dmd_forecast.display import DisplayServer, DisplayState
from ship_dmd_forecast.display.browser import Chromium, find_chromium

ROOT = Path(__file__).resolve().parents[1]
SCREENSHOT = ROOT / 'docs' / 'bridge_display.png'
PHONE = (390, 844)


@pytest.fixture(scope='module')
def chromium_path():
    """Return the Chromium executable; fail (not skip) when it is missing."""
    path = find_chromium()
    if path is None:
        pytest.fail('no chromium-headless-shell or chromium: `make test` installs it '
                    '(apt-get install -y chromium-headless-shell)')
    return path


class Clock:
    """A wall clock the test moves by hand [s]."""

    now = 500.0

    def __call__(self):
        """Return the time."""
        return self.now


def synthetic_state(clock):
    """Return a state holding 40 s of sinusoidal motions, a forecast, band, answer, health."""
    period, dt, steps = 16.0, 0.5, 128
    state = DisplayState(['roll', 'pitch', 'heave'], clock=clock)
    state.encounter_period(period)
    shapes = {'roll': (0.08, 0.0), 'pitch': (0.02, 1.0), 'heave': (0.9, 2.0)}

    def motion(t):
        return {n: a * math.sin(2 * math.pi * t / period + phase)
                for n, (a, phase) in shapes.items()}

    for k in range(801):
        state.observe(100.0 + k * 0.05, motion(100.0 + k * 0.05))
    origin = 140.0
    leads = [origin + (k + 1) * dt for k in range(steps)]
    forecast = {n: [motion(t)[n] for t in leads] for n in shapes}
    state.forecast('forecast', origin, dt, forecast)
    for side, sign in (('lower', -1), ('upper', 1)):
        state.forecast(side, origin, dt, {n: [x + sign * shapes[n][0] * (0.1 + k / steps)
                                              for k, x in enumerate(values)]
                                          for n, values in forecast.items()})
    within = [0.5 + 0.5 * math.cos(2 * math.pi * (k * dt) / 30) for k in range(steps)]
    state.quiescence(origin, 1, 'amber', {
        'state': 'amber', 't_op_s': '16.0', 'confidence': '0.9', 'dt_s': str(dt),
        'p_window': '0.97', 'seconds_to_window': '12.5', 'p_next_window': '0.92',
        'limits': 'roll abs 2.5 deg;pitch abs 1.5 deg', 'binding_limit': 'roll abs 2.5 deg',
        'p_within': ','.join(f'{p:.3f}' for p in within),
        'p_complete': ','.join(f'{0.95 * p:.3f}' for p in within[:steps - 31])})
    state.health(0, 'forecasting', {'encounter_period_s': '16.00', 'skill_nrmse_now_1': '0.21',
                                    'skill_nrmse_now_2': '0.34', 'method': 'auto',
                                    'choice': 'admd'})
    return state


@pytest.fixture
def served():
    """Serve the synthetic state; yield (server, clock)."""
    clock = Clock()
    server = DisplayServer(synthetic_state(clock), port=0, update_period_s=0.5)
    server.start()
    yield server, clock
    server.close()


def text(browser, selector):
    """Return the text of the element at ``selector`` (None if absent)."""
    return browser.evaluate(f'(e => e && e.textContent)(document.querySelector("{selector}"))')


def assert_not_blank(png):
    """Assert that a PNG has many colours and a spread of brightness."""
    from PIL import Image
    pixels = np.asarray(Image.open(io.BytesIO(png)).convert('RGB'), dtype=float)
    colours = len(np.unique(pixels.reshape(-1, 3), axis=0))
    assert colours > 50, f'{colours} colours: the screenshot is blank or nearly'
    assert pixels.mean(axis=2).std() > 10.0


def assert_local_only(browser, url):
    """Assert every request of the page went to the page's own origin."""
    origin = urlsplit(url).netloc
    assert browser.requested_urls, 'no request seen'
    foreign = [u for u in browser.requested_urls if urlsplit(u).netloc != origin]
    assert not foreign, foreign


def test_page_shows_named_elements_with_units_and_updates(chromium_path, served, tmp_path):
    """The page loads, names every element with its unit, and updates at least once a second."""
    server, _ = served
    with Chromium(executable=chromium_path) as browser:
        browser.navigate(server.url)
        browser.wait_for('document.body.dataset.updates >= 1')
        assert browser.evaluate('document.title').startswith('Bridge display')
        for name, unit in (('roll', 'deg'), ('pitch', 'deg'), ('heave', 'm')):
            assert text(browser, f'#plot-{name} .name') == f'{name} [{unit}]'
            assert re.fullmatch(rf'now -?[0-9.]+\xa0{unit}, forecast at \+64\xa0s -?[0-9.]+'
                                rf'\xa0{unit}', text(browser, f'#plot-{name} .value'))
            assert browser.evaluate(f'document.querySelector("#plot-{name} canvas")'
                                    '.clientWidth') > 200
        assert browser.evaluate('document.getElementById("light").className') == 'light amber'
        assert text(browser, '#light') == 'amber'
        assert text(browser, '#next-window') == '12.5\xa0s'
        assert text(browser, '#next-probability') == '0.92'
        assert text(browser, '#t-op') == '16.0\xa0s'
        assert text(browser, '#health-status') == 'OK: forecasting'
        assert text(browser, '#health-te') == '16.00\xa0s'
        assert text(browser, '#health-skill') == '1 wave 0.21, 2 waves 0.34'
        assert re.fullmatch(r'[0-9.]+\xa0s', text(browser, '#health-age'))
        assert re.fullmatch(r'forecast age [0-9.]+\xa0s \(stale after 32\xa0s\)',
                            text(browser, '#forecast-age'))
        assert not browser.evaluate('document.getElementById("motions").classList'
                                    '.contains("stale")')
        before = int(browser.evaluate('document.body.dataset.updates'))
        time.sleep(3.0)
        after = int(browser.evaluate('document.body.dataset.updates'))
        assert after - before >= 3, f'{after - before} updates in 3 s'
        assert_not_blank(browser.screenshot(tmp_path / 'page.png'))
        assert_local_only(browser, server.url)


def test_a_stale_forecast_greys_out_with_its_age(chromium_path, served):
    """Beyond two encounter periods the plots and the light turn grey with the age; and back."""
    server, clock = served
    clock.now += 5.0        # the calm window counts from now: 12.5 s after the origin
    with Chromium(executable=chromium_path) as browser:
        browser.navigate(server.url)
        browser.wait_for('document.body.dataset.updates >= 1')
        assert text(browser, '#next-window') == '7.5\xa0s'
        clock.now += 35.0       # inputs silent 40 s after the forecast origin: age 40 > 2 T_e
        updates = int(browser.evaluate('document.body.dataset.updates'))
        browser.wait_for(f'document.body.dataset.updates > {updates + 1}')
        assert text(browser, '#light') == 'stale (amber 40\xa0s ago)'
        assert browser.evaluate('document.getElementById("light").className') == \
            'light unknown'
        assert text(browser, '#next-window') == 'now (began 27.5\xa0s ago)'
        assert browser.evaluate('document.getElementById("motions").classList'
                                '.contains("stale")')
        assert re.fullmatch(r'STALE forecast, age 40\.0\xa0s \(stale after 32\xa0s\)',
                            text(browser, '#forecast-age'))
        style = browser.evaluate('getComputedStyle(document.getElementById("plots")).filter')
        assert 'grayscale(1)' in style
        grey_age = browser.evaluate('getComputedStyle(document.getElementById("forecast-age"))'
                                    '.color')
        clock.now -= 40.0       # fresh again: the colours come back
        updates = int(browser.evaluate('document.body.dataset.updates'))
        browser.wait_for(f'document.body.dataset.updates > {updates + 1}')
        assert not browser.evaluate('document.getElementById("motions").classList'
                                    '.contains("stale")')
        assert text(browser, '#light') == 'amber'
        assert browser.evaluate('getComputedStyle(document.getElementById("plots")).filter') \
            == 'none'
        assert browser.evaluate('getComputedStyle(document.getElementById("forecast-age"))'
                                '.color') != grey_age


def test_page_fits_a_phone_window(chromium_path, served, tmp_path):
    """At 390 x 844 px nothing overflows sideways and the sections stack."""
    server, _ = served
    with Chromium(*PHONE, executable=chromium_path) as browser:
        browser.navigate(server.url)
        browser.wait_for('document.body.dataset.updates >= 1')
        assert browser.evaluate('window.innerWidth') == PHONE[0]
        assert browser.evaluate('document.documentElement.scrollWidth') <= PHONE[0]
        boxes = browser.evaluate('["calm", "motions", "health"].map(id => document'
                                 '.getElementById(id).getBoundingClientRect()).map(r => '
                                 '[r.left, r.right, r.top])')
        assert all(left >= 0 and right <= PHONE[0] for left, right, _ in boxes)
        assert boxes[0][2] < boxes[1][2] < boxes[2][2]
        assert_not_blank(browser.screenshot(tmp_path / 'phone.png'))


@pytest.mark.ros
def test_live_replay_changes_the_page_and_gives_the_readme_screenshot(chromium_path, tmp_path):
    """Replay -> forecaster -> bridge_display: two loads 3 s apart differ; screenshot kept."""
    from test_node_processes import Processes, ros2_run, share
    with Processes(tmp_path) as procs:
        procs.start('forecaster', ros2_run(
            'forecaster', '--ros-args', '--params-file', share('config', '5415m.yaml'),
            '-p', 'use_sim_time:=true', '-p', 'input_qos:=reliable', '-p', 'qos_depth:=1000',
            '-p', 'max_gap_s:=30.0'))     # a loaded machine may starve it: no resets here
        display = procs.start('bridge_display', ros2_run(
            'bridge_display', '--ros-args', '-p', 'port:=0',
            '-p', 'variables:=[roll, pitch, heave]'))
        url = None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline and display.poll() is None:
            found = re.search(r'bridge display at (http://127\.0\.0\.1:\d+/)',
                              procs.log('bridge_display'))
            url = found and found.group(1)
            time.sleep(0.2)
        assert url, procs.log('bridge_display')
        replay = procs.start('replay', ros2_run('replay', str(ROOT / 'bags' / '5415m_short'),
                                                '--rate', '10', '--clock',
                                                '--wait-subscribers', '20'))
        with Chromium(1280, 1000, executable=chromium_path) as browser:
            doms, rolls = [], []
            for _ in range(2):
                browser.navigate(url)
                browser.wait_for('document.getElementById("plot-roll") && document'
                                 '.getElementById("plot-roll").textContent.includes("forecast")',
                                 timeout_s=120)
                assert replay.poll() is None, 'the replay ended: nothing new to show'
                doms.append(browser.evaluate('document.querySelector("main").outerHTML'))
                rolls.append(text(browser, '#plot-roll .value'))    # 'now 4.12 deg, ...'
                shown = text(browser, '#ship-time')
                time.sleep(3.0)
            assert doms[0] != doms[1]
            assert rolls[0].split(',')[0] != rolls[1].split(',')[0], rolls    # new observations
            assert re.fullmatch(r'ship time [0-9.]+\xa0s', shown)
            assert text(browser, '#health-status').startswith(('OK', 'WARN'))
            assert re.fullmatch(r'[0-9.]+\xa0s( \(estimate [0-9.]+\xa0s\))?',
                                text(browser, '#health-te'))
            assert_local_only(browser, url)
            shot = (SCREENSHOT if os.environ.get('SHIP_DMD_README_SCREENSHOT') == '1'
                    else tmp_path / 'live.png')
            assert_not_blank(browser.screenshot(shot))
        assert procs.stop('bridge_display', signal.SIGINT) == 0
