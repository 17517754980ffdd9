# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Committed basin-like KCS bags: protocol, noise floor and surge at the encounter frequency."""
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import welch
from ship_dmd_forecast.bagio import make_bags
from ship_dmd_forecast.bagio.reader import read_bag
from ship_dmd_forecast.messages import quaternion_to_euler
from ship_dmd_forecast.simulation import kcs

BAGS_DIR = Path(__file__).resolve().parents[1] / 'bags'
BASIN_BAGS = ('kcs_basin', 'kcs_irregular')


@pytest.fixture(scope='module', params=BASIN_BAGS)
def basin(request):
    """Return the committed bag, the clean simulation of its recipe and the recipe."""
    spec = make_bags.BAGS[request.param]
    return read_bag(BAGS_DIR / request.param), make_bags.simulate(spec), spec


def test_basin_protocol(basin):
    """An approach at U0, then two to three circles, 100 to 150 s, basin noise recorded."""
    data, record, spec = basin
    assert 100.0 <= spec.duration_s <= 150.0
    assert data.metadata['noise'] is not None
    assert data.metadata['noise']['std'] == pytest.approx(kcs.BASIN_SENSOR_NOISE['std'])
    odometry = data['odometry']
    quat = np.column_stack([odometry.column(n) for n in ('qx', 'qy', 'qz', 'qw')])
    yaw = np.unwrap(quaternion_to_euler(quat)[:, 2])
    t = odometry.stamps_ns * 1e-9
    t_exec = record.metadata['rudder_execute_s']
    approach = t < t_exec
    assert np.ptp(yaw[approach]) < math.radians(0.5)
    speed = np.hypot(odometry.column('u'), odometry.column('v'))
    # released at U0 (mean over the first encounter period); the head-sea added resistance
    # then slows the model by a few per cent before the rudder execute
    first = t < record.metadata['mean_encounter_period_s']
    assert np.mean(speed[first]) == pytest.approx(kcs.U0, rel=0.03)
    assert 0.9 * kcs.U0 < np.mean(speed[approach]) < kcs.U0
    turns = abs(yaw[-1] - yaw[np.searchsorted(t, t_exec)]) / (2.0 * math.pi)
    assert 2.0 <= turns <= 3.0


def test_noise_floor_visible_in_the_spectrum(basin):
    """Above the encounter harmonics the spectra sit on the documented white-noise floor."""
    data, record, _ = basin
    std = kcs.BASIN_SENSOR_NOISE['std']
    odometry = data['odometry']
    for field, clean in (('u', record.body_velocity[:, 0]), ('z', record.position[:, 2])):
        f, noisy_psd = welch(odometry.column(field), fs=100.0, nperseg=1024)
        _, clean_psd = welch(clean, fs=100.0, nperseg=1024)
        high = f >= 16.0                      # 100 rad/s, far above 2 w_e
        white = 2.0 * std[field] ** 2 / 100.0   # one-sided PSD of white noise [unit^2/Hz]
        print('%s: floor %.3f x the white level, %.2g x the clean spectrum'
              % (field, noisy_psd[high].mean() / white,
                 noisy_psd[high].mean() / clean_psd[high].mean()))
        assert noisy_psd[high].mean() == pytest.approx(white, rel=0.1)
        assert noisy_psd[high].mean() > 100.0 * clean_psd[high].mean()
        assert noisy_psd.max() > 1e3 * white  # the encounter peak stands clear of the floor


def test_surge_encounter_band_in_the_bag(basin):
    """The recorded (noisy) u keeps more than 2 % of its steady-turn variance at w_e."""
    data, record, _ = basin
    md = record.metadata
    i0 = int(np.searchsorted(record.time, md['rudder_execute_s']))
    turn = -(record.euler[:, 2] - record.euler[i0, 2])
    t_from = float(record.time[int(np.argmax(turn >= 2.0 * math.pi))])
    lo, hi = md['encounter_frequency_range_rad_s']
    odometry = data['odometry']
    fraction, _ = kcs.band_fraction(odometry.stamps_ns * 1e-9, odometry.column('u'),
                                    (0.85 * lo, 1.15 * hi), t_from)
    assert fraction >= 0.02
