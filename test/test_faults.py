# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Fault injection: killed recorder, cut MCAP files, missing metadata and wrong topics.

Also a looped replay and a killed forecaster. Every case checks what survived, not only
that nothing crashed.

The process cases start the installed executables like ``ros2 run`` (``make build``) and
must run under scripts/isolated.sh (``make test`` does both). The bags of ``bags/`` are
copied to a temporary directory first and never modified.
"""
import importlib.util
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
import numpy as np
import pytest
import rclpy
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.typesys import get_typestore, Stores
from ship_dmd_forecast.bagio.reader import read_bag, read_bag_mcap
from ship_dmd_forecast.bagio.reindex import main as reindex_main
from ship_dmd_forecast.executable import UnreadableInput

ROOT = Path(__file__).resolve().parents[1]
BAGS = {name: ROOT / 'bags' / name for name in ('kcs_short', '5415m_short')}
NS = 1_000_000_000
FLUSH_S = 1.0

_spec = importlib.util.spec_from_file_location('node_processes',
                                               ROOT / 'test' / 'test_node_processes.py')
_helpers = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_helpers)
ros2_run, share, Processes = _helpers.ros2_run, _helpers.share, _helpers.Processes


def copy_bag(name, tmp_path):
    """Copy bag ``name`` into ``tmp_path``; return (directory, mcap path)."""
    target = tmp_path / name
    shutil.copytree(BAGS[name], target)
    return target, target / f'{name}.mcap'


def intact_chunks(mcap_path):
    """Return the chunk indexes of an intact MCAP file, from its own summary."""
    with open(mcap_path, 'rb') as stream:
        return make_reader(stream).get_summary().chunk_indexes


def intact_log_times(mcap_path):
    """Return {topic: log times [ns]} of an intact MCAP file (mcap reader)."""
    out = {}
    with open(mcap_path, 'rb') as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append(message.log_time)
    return {topic: np.sort(times) for topic, times in out.items()}


# --- cut MCAP files -------------------------------------------------------------------------

@pytest.mark.parametrize('name', sorted(BAGS))
def test_cut_mcap_recovers_every_complete_chunk(name, tmp_path, capsys):
    """Five random cuts per bag: every complete chunk is recovered, nothing else."""
    chunks = intact_chunks(BAGS[name] / f'{name}.mcap')
    times = intact_log_times(BAGS[name] / f'{name}.mcap')
    size = (BAGS[name] / f'{name}.mcap').stat().st_size
    first_end = chunks[0].chunk_start_offset + chunks[0].chunk_length
    rng = np.random.default_rng(20260 + len(name))
    for k, cut in enumerate(sorted(rng.integers(first_end + 1, size - 1, 5))):
        directory, mcap_path = copy_bag(name, tmp_path / str(k))
        with open(mcap_path, 'r+b') as stream:
            stream.truncate(int(cut))
        complete = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= cut]
        last = max(c.message_end_time for c in complete)
        expected = {topic: int(np.sum(t <= last)) for topic, t in times.items()}
        bag = read_bag(directory)
        err = capsys.readouterr().err
        assert f'from {len(complete)} complete chunks' in err, err
        assert 'SHA-256' in err
        got = {data.topic: len(data) for data in bag.topics.values()}
        assert got == expected, (cut, got, expected)
        if k == 0:     # the independent reader agrees (slower: decodes every message)
            other = read_bag_mcap(directory)
            for kind in bag.topics:
                np.testing.assert_array_equal(other[kind].values, bag[kind].values)
        assert reindex_main(['reindex', str(directory)]) == 0
        with Reader(directory) as reader:
            counts = {c.topic: c.msgcount for c in reader.connections}
            assert counts == expected
            assert sum(1 for _ in reader.messages()) == sum(expected.values())
        assert {d.topic: len(d) for d in read_bag(directory).topics.values()} == expected
        capsys.readouterr()


def test_unrecoverable_and_non_mcap_inputs_exit_2(tmp_path, capsys):
    """Nothing recoverable, not MCAP, empty: clear message and exit 2 from every executable."""
    directory, mcap_path = copy_bag('kcs_short', tmp_path)
    first = intact_chunks(mcap_path)[0]
    with open(mcap_path, 'r+b') as stream:
        stream.truncate(first.chunk_start_offset + first.chunk_length - 1)
    with pytest.raises(UnreadableInput, match='nothing recoverable'):
        read_bag(directory)
    assert reindex_main(['reindex', str(directory)]) == 2
    assert 'nothing recoverable' in capsys.readouterr().err
    mcap_path.write_bytes(b'not an mcap file at all')
    assert reindex_main(['reindex', str(directory)]) == 2
    assert 'not an MCAP file' in capsys.readouterr().err
    from ship_dmd_forecast.evaluation import cli
    status = cli.main([str(directory), '--config', str(ROOT / 'config' / 'kcs.yaml'),
                       '--out', str(tmp_path / 'out')])
    assert status == 2
    err = capsys.readouterr().err
    assert 'evaluate: error: ' in err and 'not an MCAP file' in err.strip().splitlines()[-1]


def test_bag_without_metadata_yaml_is_read_from_the_mcap(tmp_path, capsys):
    """No metadata.yaml: the readers use the MCAP alone and reindex writes it again."""
    directory, _ = copy_bag('5415m_short', tmp_path)
    (directory / 'metadata.yaml').unlink()
    intact = read_bag(BAGS['5415m_short'])
    bag = read_bag(directory)
    for kind in intact.topics:
        np.testing.assert_array_equal(bag[kind].values, intact[kind].values)
        np.testing.assert_array_equal(bag[kind].receive_ns, intact[kind].receive_ns)
    assert bag.metadata == intact.metadata        # sidecar still there
    assert reindex_main(['reindex', str(directory)]) == 0
    with Reader(directory) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == \
            {d.topic: len(d) for d in intact.topics.values()}
    assert (directory / '5415m_short.mcap').read_bytes() == \
        (BAGS['5415m_short'] / '5415m_short.mcap').read_bytes()   # finished file untouched


def _rewrite_bag(source, target, retype=None, extra=None):
    """Copy a bag with rosbags, retyping one topic or adding a topic of unknown type."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    float64 = typestore.types['std_msgs/msg/Float64']
    with Reader(source) as reader, Writer(target, version=9,
                                          storage_plugin=StoragePlugin.MCAP) as writer:
        out = {}
        for c in reader.connections:
            msgtype = 'std_msgs/msg/Float64' if c.topic == retype else c.msgtype
            out[c.id] = writer.add_connection(c.topic, msgtype, typestore=typestore)
        unknown = None
        if extra:
            unknown = writer.add_connection(extra, 'std_msgs/msg/String', typestore=typestore)
        for connection, stamp, raw in reader.messages():
            if connection.topic == retype:
                raw = typestore.serialize_cdr(float64(data=1.0), 'std_msgs/msg/Float64')
            writer.write(out[connection.id], stamp, raw)
            if unknown is not None and connection.topic == '/ship/rudder':
                raw = typestore.serialize_cdr(typestore.types['std_msgs/msg/String'](data='x'),
                                              'std_msgs/msg/String')
                writer.write(unknown, stamp, raw)


@pytest.mark.ros
def test_unknown_and_mistyped_topics(tmp_path, capsys):
    """An extra topic is ignored; a contract topic of the wrong type is refused (exit 2)."""
    extra = tmp_path / 'extra'
    _rewrite_bag(BAGS['5415m_short'], extra, extra='/ship/unknown')
    bag = read_bag(extra)
    assert {d.topic: len(d) for d in bag.topics.values()} == \
        {'/ship/odometry': 12001, '/ship/rudder': 6000}
    mistyped = tmp_path / 'mistyped'
    _rewrite_bag(BAGS['5415m_short'], mistyped, retype='/ship/rudder')
    with pytest.raises(ValueError, match='has type std_msgs/msg/Float64'):
        read_bag(mistyped)
    from ship_dmd_forecast.evaluation import cli
    assert cli.main([str(mistyped), '--config', str(ROOT / 'config' / '5415m.yaml'),
                     '--out', str(tmp_path / 'o')]) == 2
    assert 'has type std_msgs/msg/Float64' in capsys.readouterr().err
    result = subprocess.run(ros2_run('replay', str(mistyped), '--duration', '0.5'),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert 'has type std_msgs/msg/Float64, expected sensor_msgs/msg/JointState' in \
        result.stderr
    result = subprocess.run(ros2_run('replay', str(extra), '--duration', '0.3', '--rate', '3'),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    published = int(result.stdout.split('published ')[1].split()[0])
    assert published >= 6 + 3 + 3        # odometry, rudder and the extra topic, 0.3 s


# --- processes ------------------------------------------------------------------------------

def _start_forecaster(procs, clock=False):
    """Start the forecaster (kcs, paper) with reliable inputs, so that no message is lost."""
    sim = ['-p', 'use_sim_time:=true'] if clock else []
    procs.start('forecaster', ros2_run('forecaster', '--ros-args', '--params-file',
                                       share('config', 'kcs.yaml'), '-p', 'method:=paper',
                                       '-p', 'input_qos:=reliable', '-p', 'qos_depth:=1000',
                                       *sim))


def _start_pipeline(procs, rate, loop=True, clock=False, duration=None):
    """Start forecaster (kcs) and a replay of kcs_short."""
    _start_forecaster(procs, clock)
    args = [str(BAGS['kcs_short']), '--rate', str(rate), '--topics', '/ship/odometry',
            '/ship/propeller', '--wait-subscribers', '15']
    args += ['--loop'] if loop else []
    args += ['--clock'] if clock else []
    args += ['--duration', str(duration)] if duration else []
    return procs.start('replay', ros2_run('replay', *args))


def _bag_count(directory):
    """Return the message count of a bag's metadata.yaml (0 while missing)."""
    import yaml
    try:
        text = (directory / 'metadata.yaml').read_text(encoding='utf-8')
        return int(yaml.safe_load(text)['rosbag2_bagfile_information']['message_count'])
    except (OSError, TypeError, KeyError, ValueError):
        return 0


def _forecasts_flushed(directory, read_forecasts):
    """Return whether a bag being written already holds a forecast."""
    if _bag_count(directory) == 0:
        return False
    try:
        return bool(read_forecasts(directory))
    except (OSError, ValueError):
        return False


class Probe:
    """Test-process subscriber keeping (arrival wall time, header stamp) of every forecast."""

    def __init__(self, clock=False):
        """Create the probe node."""
        import rclpy
        from rclpy.parameter import Parameter
        from trajectory_msgs.msg import JointTrajectory
        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node('probe', parameter_overrides=[
            Parameter('use_sim_time', value=clock)])
        self.seen = []
        self.node.create_subscription(JointTrajectory, '/forecaster/forecast/trajectory',
                                      self._keep, 100)

    def _keep(self, msg):
        self.seen.append((time.monotonic(), msg.header.stamp.sec * NS + msg.header.stamp.nanosec))

    def spin_for(self, seconds, until=None):
        """Spin for ``seconds`` or until ``until()`` is true."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until()):
            self.rclpy.spin_once(self.node, timeout_sec=0.05)

    def close(self):
        """Destroy the node and shut rclpy down."""
        self.node.destroy_node()
        self.rclpy.shutdown()


@pytest.mark.ros
def test_kill9_record_loses_at_most_one_flush_period(tmp_path):
    """Kill -9 of record at five random moments: each bag keeps all but the last flush."""
    from ship_dmd_forecast.ros.record import read_forecasts
    rng = np.random.default_rng(7)
    probe = Probe()
    results = []
    try:
        with Processes(tmp_path) as procs:
            replay = _start_pipeline(procs, rate=10)
            probe.spin_for(60.0, until=lambda: len(probe.seen) >= 3)
            assert probe.seen, procs.log('forecaster') + procs.log('replay')
            for i in range(5):
                out = tmp_path / f'rec{i}'
                rec = procs.start(f'record{i}', ros2_run('record', str(out), '--flush-period',
                                                         str(FLUSH_S)))
                started = time.monotonic()
                # recording forecasts (the looped replay makes the forecaster warm up again
                # at every loop, when the bag may hold diagnostics only)
                probe.spin_for(30.0, until=lambda: _forecasts_flushed(out, read_forecasts))
                probe.spin_for(float(rng.uniform(0.2, 3.0)))
                killed = time.monotonic()
                rec.send_signal(signal.SIGKILL)
                rec.wait(10)
                assert rec.returncode == -signal.SIGKILL
                results.append((out, started, killed))
                assert replay.poll() is None, procs.log('replay')
            probe.spin_for(0.5)
    finally:
        probe.close()
    seen_stamps = [s for _, s in probe.seen]
    for out, started, killed in results:
        assert (out / 'metadata.yaml').is_file()        # valid bag directory at every moment
        recovered = [s for s, *_ in read_forecasts(out)]
        assert recovered, f'{out}: nothing recovered'
        assert set(recovered) <= set(seen_stamps)       # nothing invented
        first = min(t for t, s in probe.seen if t >= started and s == recovered[0])
        # flushed for sure: seen a flush period before the kill, plus slack for the record
        # process's own delivery and 0.1 s tick, which on a loaded 2-core machine lagged
        # the probe by more than 0.3 s (four forecasts of a 0.5 s run missing in one run)
        must = [s for t, s in probe.seen if first <= t <= killed - FLUSH_S - 1.0]
        missing = sorted(set(must) - set(recovered))
        assert not missing, (out, len(must), len(recovered), missing)
        lost = [s for t, s in probe.seen if first <= t <= killed and s not in set(recovered)]
        assert len(lost) <= int(np.ceil(FLUSH_S * 10 / 1.32)) + 2, lost  # about 7.6 forecasts/s
        assert reindex_main(['reindex', str(out)]) == 0
        with Reader(out) as reader:
            counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts['/forecaster/forecast/trajectory'] == len(recovered)


@pytest.mark.ros
def test_sigterm_record_finishes_the_bag(tmp_path):
    """SIGTERM: summary and footer written, rosbags opens the bag without reindex."""
    with Processes(tmp_path) as procs:
        rec = procs.start('record', ros2_run('record', str(tmp_path / 'out')))
        # the bag directory exists once rclpy (and its signal handling) is up; a loaded
        # machine can take longer than a fixed sleep to get there
        deadline = time.monotonic() + 60.0
        while not (tmp_path / 'out').exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)
        assert procs.stop('record', signal.SIGTERM) == 0, procs.log('record')
        assert rec.returncode == 0
    with Reader(tmp_path / 'out') as reader:
        assert '/diagnostics' in {c.topic for c in reader.connections}
    from ship_dmd_forecast.bagio.recovery import mcap_is_complete
    assert mcap_is_complete(tmp_path / 'out' / 'out.mcap')


@pytest.mark.ros
def test_looped_replay_with_clock_resets_and_forecasts_again(tmp_path):
    """A 20 s excerpt looped with --clock: a time_jump reset per loop, forecasts every loop."""
    from diagnostic_msgs.msg import DiagnosticArray
    probe = Probe(clock=True)
    statuses = []
    probe.node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: statuses.extend(s for s in m.status if s.name.endswith('ADMD forecast')), 10)
    try:
        with Processes(tmp_path) as procs:
            _start_pipeline(procs, rate=10, clock=True, duration=20)
            probe.spin_for(60.0, until=lambda: sum(
                1 for a, b in zip(probe.seen, probe.seen[1:]) if b[1] < a[1]) >= 2)
            probe.spin_for(1.5)
            assert procs.stop('replay', signal.SIGTERM) == 0, procs.log('replay')
            assert procs.stop('forecaster', signal.SIGTERM) == 0, procs.log('forecaster')
            log = procs.log('forecaster')
    finally:
        probe.close()
    assert 'Traceback' not in log
    stamps = np.array([s for _, s in probe.seen])
    loops = 1 + int(np.sum(np.diff(stamps) < 0))
    assert loops >= 3, stamps          # forecasts in at least three passes of the excerpt
    # each pass after a jump warms up again from its start: its first forecast is one window
    # (32 * 8 + 5 grid steps = 10.8 s) after the excerpt start. The first pass may start
    # late, when the forecaster joined after the replay began (never early).
    starts = np.concatenate([[0], np.nonzero(np.diff(stamps) < 0)[0] + 1])
    first = stamps[starts] / NS
    assert np.all(np.abs(first[1:] - first[1]) < 0.5), first
    assert first[0] > first[1] - 0.5, first
    last = {kv.key: kv.value for kv in statuses[-1].values}
    assert int(last['reset_time_jump']) >= loops - 1


@pytest.mark.ros
def test_forecaster_killed_and_restarted_while_replay_goes_on(tmp_path):
    """Kill -9 of the forecaster: the replay goes on; a new one warms up and forecasts."""
    probe = Probe()
    try:
        with Processes(tmp_path) as procs:
            replay = _start_pipeline(procs, rate=10)
            probe.spin_for(60.0, until=lambda: len(probe.seen) >= 3)
            before = len(probe.seen)
            assert before >= 3, procs.log('forecaster')
            procs.procs['forecaster'][0].send_signal(signal.SIGKILL)
            procs.procs['forecaster'][0].wait(10)
            killed = time.monotonic()
            probe.spin_for(1.0)
            assert len(probe.seen) == before           # nobody forecasts meanwhile
            assert replay.poll() is None
            procs.procs['forecaster_a'] = procs.procs.pop('forecaster')
            # the same inputs as the killed one: best-effort inputs on a loaded machine can
            # lose enough messages for a gap reset at every loop, and it never warms up
            _start_forecaster(procs)
            probe.spin_for(60.0, until=lambda: len(probe.seen) >= before + 3)
            assert replay.poll() is None, procs.log('replay')
            assert len(probe.seen) >= before + 3, procs.log('forecaster')
            assert procs.stop('replay', signal.SIGTERM) == 0
            assert procs.stop('forecaster', signal.SIGTERM) == 0, procs.log('forecaster')
    finally:
        probe.close()
    after = [(t, s) for t, s in probe.seen if t > killed]
    assert len(after) >= 3
    # the new forecaster warmed up on fresh data: its first forecast is at least one window
    # (10.8 s of bag time) after the last forecast of the killed one
    gap = (after[0][1] - probe.seen[before - 1][1]) / NS
    assert gap >= 10.0 or gap < 0, gap
    assert np.all(np.diff([s for _, s in after]) > 0)


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q']))


class _FailingExecutor:
    """An executor whose ``spin_once`` raises, after shutting the context down if asked."""

    def __init__(self, shut_down_first, message="Unable to convert call argument '0'"):
        self.shut_down_first = shut_down_first
        self.message = message

    def spin_once(self, timeout_sec=None):
        if self.shut_down_first:
            rclpy.shutdown()          # as the SIGINT handler does
        raise RuntimeError(self.message)


def test_spin_stops_on_an_error_raised_after_shutdown_and_raises_it_before():
    """A RuntimeError after the signal's shutdown is a stop; one while the context is up is not."""
    from ship_dmd_forecast.executable import spin
    rclpy.init()
    try:
        assert spin(_FailingExecutor(shut_down_first=True)) is False
    finally:
        rclpy.try_shutdown()
    rclpy.init()
    try:
        with pytest.raises(RuntimeError, match='Unable to convert'):
            spin(_FailingExecutor(shut_down_first=False))
    finally:
        rclpy.try_shutdown()


def test_sigint_in_a_ros_session_shuts_down_without_keyboard_interrupt():
    """SIGINT stops a session by rclpy's shutdown alone; Python's handler comes back after."""
    import os
    from rclpy.signals import uninstall_signal_handlers
    from ship_dmd_forecast.executable import ros_session
    uninstall_signal_handlers()           # the earlier tests' rclpy.init left them installed
    # Python's default, as in an executable started from a terminal (a shell's background
    # job, CI's, inherits SIGINT ignored)
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with ros_session(['test']):
            assert rclpy.ok()
            os.kill(os.getpid(), signal.SIGINT)   # a KeyboardInterrupt would fail the test
            deadline = time.monotonic() + 5.0
            while rclpy.ok() and time.monotonic() < deadline:
                time.sleep(0.01)
            assert not rclpy.ok()
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, inherited)
