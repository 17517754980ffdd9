# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Every axis of every figure says its unit, and angles are shown in degrees."""
import math
import pathlib
import re

import numpy as np
import pytest

from ship_dmd_forecast import evaluation as study
from ship_dmd_forecast.plot_units import axis_label, display_unit

ROOT = pathlib.Path(__file__).resolve().parents[1]
UNIT = re.compile(r'\[[^\]]+\]')


def test_angles_are_shown_in_degrees_and_other_units_unchanged():
    """Radians become degrees, rad/s deg/s; metres, m/s and names outside stay as they are."""
    assert display_unit('roll') == (pytest.approx(180.0 / math.pi), 'deg')
    assert display_unit('p') == (pytest.approx(180.0 / math.pi), 'deg/s')
    assert display_unit('heave') == (1.0, 'm') and display_unit('u') == (1.0, 'm/s')
    assert display_unit('trim', unit='rad')[1] == 'deg' and display_unit('trim') == (1.0, '-')
    assert axis_label('rudder') == 'rudder [deg]' and axis_label('torque') == 'torque [N m]'


def _unlabelled(fig):
    """Return the drawn axes of ``fig`` whose x or y axis has no unit, here or beside it."""
    def has_unit(axes, get, same, before):
        return any(UNIT.search(get(o)) for o in fig.axes
                   if o is axes or (same(o) and before(o)))

    bad = []
    for ax in fig.axes:
        if not ax.axison or not (ax.lines or ax.images or ax.patches or ax.collections):
            continue
        box = ax.get_position()
        column = (lambda o: abs(o.get_position().x0 - box.x0) < 1e-6)
        row = (lambda o: abs(o.get_position().y0 - box.y0) < 1e-6)
        below = (lambda o: o.get_position().y0 < box.y0)
        left = (lambda o: o.get_position().x0 < box.x0)
        colorbar = not ax.get_xticks().size
        x_ok = colorbar or has_unit(ax, lambda o: o.get_xlabel(), column, below)
        y_ok = has_unit(ax, lambda o: o.get_ylabel(), row, left) or UNIT.search(ax.get_title())
        if not (x_ok and y_ok):
            bad.append((ax.get_title(), ax.get_xlabel(), ax.get_ylabel()))
    return bad


@pytest.fixture
def drawn(monkeypatch):
    """Collect every figure saved while the test runs, by file name."""
    pytest.importorskip('matplotlib')
    from matplotlib.figure import Figure
    found = {}
    save = Figure.savefig

    def checked(fig, path, *args, **kwargs):
        found[pathlib.Path(path).name] = fig
        return save(fig, path, *args, **kwargs)

    monkeypatch.setattr(Figure, 'savefig', checked)
    return found


def test_study_figures_carry_units(drawn, tmp_path):
    """The study's seven figure families label both axes of every panel with a unit."""
    from ship_dmd_forecast.evaluation.figures import write_figures
    rng = np.random.default_rng(4)
    t = 0.25 * np.arange(2400)
    values = np.column_stack([np.sin(0.8 * t + k) + 0.05 * rng.standard_normal(t.size)
                              for k in range(3)])
    series = study.Series('synthetic', values, ['heave', 'roll', 'pitch'], 0.25, 8.0)
    design = study.StudyDesign(niw=(1, 2), now=(1, 2), nde=(0, 1), nts=(0, 2), samples=8,
                               seed=1, methods=tuple(m for m in study.ALL_METHODS
                                                     if m != study.AUTO))
    result = study.run_study([series], design, progress=False, modal_waves=2)
    write_figures(result, study.summarize(result), tmp_path)
    assert len(drawn) >= 7
    assert {name: _unlabelled(fig) for name, fig in drawn.items() if _unlabelled(fig)} == {}


def test_bag_overview_figures_carry_units(drawn, tmp_path):
    """The data figures (time histories, spectra, trajectory) label every panel's unit."""
    from ship_dmd_forecast.bagio import overview
    from ship_dmd_forecast.bagio.reader import read_bag
    data = read_bag(ROOT / 'bags' / 'kcs_short')
    for draw in (overview.plot_time_histories, overview.plot_spectra,
                 overview.plot_trajectory):
        draw(data, tmp_path / f'{draw.__name__}.png')
    assert len(drawn) == 3
    assert {name: _unlabelled(fig) for name, fig in drawn.items() if _unlabelled(fig)} == {}


def test_record_plot_draws_the_latest_covered_forecast_in_degrees(drawn, tmp_path):
    """``record --plot`` picks the latest forecast the source covers; roll is in degrees."""
    from builtin_interfaces.msg import Duration, Time
    from rclpy.serialization import serialize_message
    from rosbags.typesys import get_typestore, Stores
    from ship_dmd_forecast.bagio.reader import read_bag
    from ship_dmd_forecast.bagio.recovery import StreamingBagWriter
    from ship_dmd_forecast.ros import record
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    source = ROOT / 'bags' / '5415m_short'
    period = float(read_bag(source).metadata['run']['mean_encounter_period_s'])
    dt, names = period / 32, ['heave', 'roll']
    writer = StreamingBagWriter(tmp_path / 'out')
    channel = writer.add_topic('/forecaster/forecast/trajectory',
                               'trajectory_msgs/msg/JointTrajectory',
                               typestore=get_typestore(Stores.ROS2_JAZZY))
    for issued_s in (100.0, 300.0, 599.0):         # the last one's horizon is past the end
        msg = JointTrajectory(joint_names=names)
        msg.header.stamp = Time(sec=int(issued_s))
        for k in range(32):
            lead_ns = int(round((k + 1) * dt * 1e9))
            msg.points.append(JointTrajectoryPoint(
                positions=[0.5, 0.1], time_from_start=Duration(sec=lead_ns // 10 ** 9,
                                                               nanosec=lead_ns % 10 ** 9)))
        writer.write(channel, int(issued_s * 1e9), serialize_message(msg))
    writer.close()
    args = record.parse_args([str(tmp_path / 'out'), '--plot', str(tmp_path / 'f.png'),
                              '--source', str(source)])
    assert record.plot(args) == 0
    fig = drawn['f.png']
    assert _unlabelled(fig) == []
    assert 't = 300.0 s' in fig._suptitle.get_text()
    heave, roll = fig.axes
    assert heave.get_ylabel() == 'heave [m]' and roll.get_ylabel() == 'roll [deg]'
    forecast_line, = (line for line in roll.lines if line.get_label() == 'forecast')
    np.testing.assert_allclose(forecast_line.get_ydata(), np.degrees(0.1))
