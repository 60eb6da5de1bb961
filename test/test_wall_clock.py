"""The wall-clock runner (maglev_bringup.run.hil): its verdicts and how it names failures, and runs of
the graph through the lifecycle serial driver and the emulated device on the wall clock."""

import json
import os
import re
import subprocess
import time

import numpy as np
import pauses
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Float64

from maglev_bringup.analysis.bag import read_messages
from maglev_bringup.analysis.wall_clock import closed_loop_window, realtime_stability, settled_offset, summary
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.run import hil as hil_runner
from maglev_bringup.run.fault_injection import Fault
from maglev_bringup.run.hil import _unmatched, run_hil
from maglev_bringup.run.launcher import udp_only
from maglev_common.node import StageDiagnostics
from maglev_hardware.config import DRIVER_PARAMETERS

BALL = 'config/scenarios/mota_ball_redesign.yaml'
DRIVER_NAME = 'serial_driver_node'
VEHICLE = 'config/scenarios/costa_realtime.yaml'


def test_a_node_says_which_inputs_are_unmatched_and_the_runner_names_them():
    """Every heartbeat lists the node's subscriptions with no publisher matched yet: the runner activates
    the driver only once no node lists any, and names the ones it waited for in vain."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        stage = rclpy.create_node('stage', namespace='/maglev', context=context)
        stage.create_subscription(Float64, 'input', lambda msg: None, 10)
        diagnostics = StageDiagnostics(stage)
        diagnostics.heartbeat()
        assert diagnostics.values['unmatched_inputs'] == '/maglev/input'
        source = rclpy.create_node('source', namespace='/maglev', context=context)
        source.create_publisher(Float64, 'input', 10)
        deadline = time.monotonic() + 5.0
        while diagnostics.values['unmatched_inputs'] and time.monotonic() < deadline:
            time.sleep(0.05)
            diagnostics.heartbeat()
        assert diagnostics.values['unmatched_inputs'] == ''
    finally:
        rclpy.shutdown(context=context)

    class Monitor:
        statuses = {'measurement_node': {'unmatched_inputs': ''},
                    'allocation_node': {'unmatched_inputs': '/maglev/heave/effort,/clock'}}
    assert _unmatched(Monitor, ['measurement_node']) == ''
    assert _unmatched(Monitor, ['measurement_node', 'allocation_node', DRIVER_NAME]) == (
        'allocation_node has no publisher for /maglev/heave/effort, /clock; '
        'serial_driver_node never reported on /diagnostics')


@pytest.fixture
def hil(tmp_path):
    def run(scenario=BALL, duration=3.5, **faults):
        return run_hil(scenario, str(tmp_path / 'hil'), duration=duration, composed=True, faults=faults or None)
    return run


def _levitating(hil, tmp_path, scenario=BALL, duration=3.5):
    """A run of ``scenario`` that held the rig over its whole closed-loop window (the verdict of
    maglev run --realtime), else the test fails with the run's reason.  A machine pause (a hypervisor
    stopping every process) trips the 30 ms watchdogs, as it should on a rig: a run lost while the
    pause probe saw the machine pause is tried again, up to three runs (test/pauses.py); a run lost
    with no machine pause fails the test at once."""
    plan = compile_scenario(scenario)

    def judge(result):
        stable, reason = realtime_stability(plan, result.log, result.landing_s, result.safe_states)
        return stable, reason, pauses.device_window(result.log)
    # Retried only after a run during whose loop the pause probe saw the machine pause (the failure
    # was the machine's); the failure message names each such pause, or says that there was none.
    return pauses.until_held(lambda n: hil(scenario, duration=duration), judge, tmp_path,
                             f'{plan.scenario} levitating on the wall clock')


def _messages(result):
    return [message for _, message, _ in result.diagnostics]


@pytest.mark.realtime
def test_the_ball_levitates_through_the_emulated_device(hil, tmp_path):
    result = _levitating(hil, tmp_path, BALL, duration=7.0)      # the whole scenario: judged settled at its end
    assert not result.failure, result.failure
    assert all(code in (0, None) for code in result.exit_codes.values()), result.exit_codes
    first, last = closed_loop_window(result.log, result.landing_s)
    gaps = np.array(result.log['true_gaps'])[first:last]
    assert last - first > 600                                              # 7 s at 100 Hz, loop closed
    assert np.all((gaps > 10.0e-3) & (gaps < 14.0e-3))                     # levitating through 12 -> 13 -> 11 mm
    assert gaps[-1, 0] == pytest.approx(11e-3, abs=0.5e-3)
    stats = summary(result.log, result.landing_s)       # figures: BENCHMARKS.md, not asserted here
    assert stats['samples'] == last - first + 1
    assert stats['late_commands'] == int(np.sum(np.asarray(result.log['late'], dtype=bool)[first - 1:last]))
    assert stats['late_rate'] == pytest.approx(stats['late_commands'] / stats['samples'])
    assert 'landed, coils off' in _messages(result)


@pytest.mark.realtime
def test_a_composed_wall_clock_graph_records_in_its_container_and_loses_nothing(tmp_path):
    """Composed, the recorder is a node of the container: the bag holds every message each node
    says it published (the runner audits the recorder's counts), and the final status of every node,
    the recorder's last."""
    bag = tmp_path / 'bag'
    result = run_hil(BALL, str(tmp_path / 'hil'), duration=2.0, composed=True, bag_path=str(bag))
    assert not result.failure or 'not levitating' in result.failure, result.failure
    assert {'/maglev/position_sensors/volts', '/clock', '/maglev/gap_state', '/maglev/heave/effort',
            '/maglev/coil_command'} <= set(result.messages), result.messages
    assert all(m['recorded'] == m['published'] for m in result.messages.values()), result.messages
    assert result.messages['/maglev/coil_command']['recorded'] > 150        # 2 s at 100 Hz
    in_bag, finals = {}, []
    for topic, _, _, msg in read_messages(str(bag)):
        in_bag[topic] = in_bag.get(topic, 0) + 1
        if topic == '/diagnostics':
            finals += [s.name for s in msg.status if any(kv.key == 'final' for kv in s.values)]
    assert all(in_bag[topic] == m['recorded'] for topic, m in result.messages.items()), in_bag
    names = [DRIVER_NAME, 'position_measurement_node', 'heave_state_feedback', 'allocation_node', 'graph_recorder']
    assert sorted(finals) == sorted(f'/maglev/{name}' for name in names) and finals[-1] == '/maglev/graph_recorder'


@pytest.mark.realtime
def test_a_composed_run_whose_container_is_killed_keeps_a_bag_that_opens(tmp_path, monkeypatch):
    """SIGKILL of the container takes its recorder with it: the run names the exit, and the recorder's bag
    writer, a process of its own, closes the bag with what it was handed (metadata.yaml, nothing to rebuild)."""
    for name, value in udp_only().items():     # (as in test_faults: no half-made SHM port left)
        monkeypatch.setenv(name, value)
    bag = tmp_path / 'bag'
    result = run_hil(BALL, str(tmp_path / 'hil'), duration=2.0, composed=True, bag_path=str(bag),
                     inject=Fault('kill', 'container', 1.0), after_landing_s=0.5)
    assert 'container exited with status -9' in result.failure, result.failure
    assert (bag / 'metadata.yaml').exists() and not (tmp_path / 'bag.damaged').exists()
    samples = [msg.sample for topic, _, _, msg in read_messages(str(bag)) if topic == '/maglev/gap_state']
    assert len(samples) > 50 and samples == list(range(samples[0], samples[0] + len(samples)))


@pytest.mark.realtime
def test_the_vehicle_levitates_through_the_emulated_device(hil, tmp_path):
    """Seed 001's vehicle at 500 Hz (next_tick) on the wall clock, composed: driver + emulated DAQ +
    measurement + the four RLQ loops + allocation hold it through a heave step 5 -> 5.5 mm, then land it."""
    result = _levitating(hil, tmp_path, VEHICLE, duration=4.0)
    assert not result.failure, result.failure
    assert all(code in (0, None) for code in result.exit_codes.values()), result.exit_codes
    first, last = closed_loop_window(result.log, result.landing_s)
    gaps = np.array(result.log['true_gaps'])[first:last]
    assert last - first > 800                                              # 4 s at 500 Hz, loop closed
    assert np.all((gaps > 4.0e-3) & (gaps < 6.5e-3))                       # off the pads (7.5 mm) and the rail
    time_s = np.array(result.log['time_s'])[first:last]
    final = gaps[time_s >= time_s[-1] - 0.5]                                # the last 0.5 s, not one sample:
    assert np.allclose(final.mean(axis=0), 5.5e-3, atol=0.4e-3)              # a wall-clock stall moves a sample
    assert 'landed, coils off' in _messages(result)
    assert np.array(result.log['true_gaps'])[-1] == pytest.approx([7.5e-3] * 4, abs=0.2e-3)   # on its pads


@pytest.mark.realtime
def test_a_wall_clock_run_records_its_lockstep_twin_until_its_first_missed_deadline(tmp_path):
    """next_tick: the vehicle through the emulated device on the wall clock, bag recorded, and the same loop
    stepped in lockstep (maglev_bringup.analysis.device_twin) record the same sensor volts, measured coordinates,
    efforts and commands, bit for bit, from sample 0 (the start handshake) until a missed deadline: one
    at tick m changes the plant from t_m+2 on, so the records part no earlier than sample m + 2.  No
    deadline missed: equal throughout (the usual case on an idle machine; BENCHMARKS.md)."""
    metrics = hil_runner.run_realtime(VEHICLE, str(tmp_path / 'rt'), composed=True)
    twin = metrics['twin']
    assert twin is not None and twin['actuation'] == 'next_tick' and twin['samples'] > 1500, metrics
    missed = twin['first_missed_deadline']
    if missed is None:
        assert twin['equal'], twin['summary']
    else:
        assert twin['equal'] or twin['parted_at'] >= missed + 2, twin['summary']
    assert metrics['timing']['missed_deadlines'] == metrics['timing']['late_commands']
    # Against a plain lockstep run (no DAQ between its stages): overlaid and diffed by maglev report; the
    # converters' quantisation parts the records from sample 0, by tens of micrometres of measured heave.
    # A missed deadline holds a command a period longer and moves the loop by more than that (on a busy
    # machine, 134 missed of 2010 gave 0.14 mm): the report must still hold every sample of both runs,
    # and the quantisation's bound is asserted of a run that missed none.
    lockstep = tmp_path / 'lockstep'
    done = subprocess.run(['maglev', 'run', VEHICLE, '--out', str(lockstep), '--composed'], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    done = subprocess.run(['maglev', 'report', str(tmp_path / 'rt'), '--compare', str(lockstep), '--out',
                           str(tmp_path / 'report')], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    report = (tmp_path / 'report' / 'report.md').read_text()
    assert '## Against lockstep' in report and (tmp_path / 'report' / 'compare.png').stat().st_size > 10000
    row = re.search(r'\| measured_position \| (\d+) \| (\d+) \| ([0-9.e+-]+) \|', report)
    assert row and int(row.group(1)) > 1500 and int(row.group(2)) == 0, report
    if missed is None:
        assert float(row.group(3)) < 1e-4, report


@pytest.mark.parametrize('faults, reported', [
    ({'corrupt_every': 7}, 'crc_errors'),
    ({'drop_every': 9}, 'lost_frames'),
], ids=['corrupted bytes', 'dropped frames'])
@pytest.mark.realtime
def test_link_damage_is_counted_on_diagnostics(hil, faults, reported):
    result = hil(**faults)
    assert not result.failure, result.failure
    counts = [int(values[reported]) for _, _, values in result.diagnostics if reported in values]
    assert counts and max(counts) > 5
    assert 'link errors (corrupted or lost frames)' in _messages(result)
    assert all(code in (0, None) for code in result.exit_codes.values()), result.exit_codes


@pytest.mark.parametrize('faults, reason', [
    ({'silent_after': 1.0}, 'safe state: device stopped answering'),
    ({'disconnect_after': 1.0}, 'safe state: device disconnected'),
], ids=['device stops answering', 'device disconnects'])
@pytest.mark.realtime
def test_a_lost_device_ends_in_the_safe_state_without_a_crash(hil, faults, reason):
    result = hil(**faults)
    errors = [(level, message) for level, message, _ in result.diagnostics if message.startswith(reason)]
    assert errors and errors[0][0] == b'\x02'                               # ERROR
    assert all(code in (0, None) for code in result.exit_codes.values()), result.exit_codes


class _Subscriber:
    """A stand-in for the runner's node: keeps the callbacks of its subscriptions by topic."""

    def __init__(self):
        self.callbacks = {}

    def create_subscription(self, msg_type, topic, callback, qos):
        self.callbacks[topic] = callback


@pytest.mark.unit
def test_a_safe_state_is_named_with_what_the_other_nodes_reported_around_it(monkeypatch):
    """The driver's command watchdog answers what another stage said: the allocation refusing a NaN
    (just before), or a stage that says it was not scheduled once it runs again (after, for as long as
    it was stopped).  The run names the first safe state with each other node's worst report around
    it; reports long before or after, repeats and the safe node's own safe state are left out."""
    now = [100.0]
    monkeypatch.setattr(hil_runner.time, 'monotonic', lambda: now[0])
    result = hil_runner.HilResult(log={})
    runner = _Subscriber()
    hil_runner._watch_loop(runner, compile_scenario(BALL), result, [])

    def status(node, level, message, after_s=0.0, **values):
        now[0] += after_s
        runner.callbacks['/diagnostics'](DiagnosticArray(status=[DiagnosticStatus(
            level=level, name=f'/maglev/{node}', message=message,
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])]))
    window = hil_runner.CAUSE_WINDOW_S
    status('heave_state_feedback', DiagnosticStatus.WARN, 'an old warning')
    status('allocation_node', DiagnosticStatus.WARN, 'not scheduled for 120 ms (its process stopped or starved)',
           after_s=window + 0.5, last_stall_ms=120)
    status('allocation_node', DiagnosticStatus.ERROR, 'heave is not finite: [nan]', after_s=0.01)
    status('allocation_node', DiagnosticStatus.ERROR, 'heave is not finite: [nan]', after_s=0.01)
    status(DRIVER_NAME, DiagnosticStatus.ERROR, 'safe state: no coil command for 30 ms', after_s=0.02)
    status(DRIVER_NAME, DiagnosticStatus.ERROR, 'safe state: no coil command for 30 ms', after_s=0.5)
    status('measurement_node', DiagnosticStatus.WARN, 'not scheduled for 200 ms (its process stopped or starved)',
           after_s=0.1, last_stall_ms=200)
    status('heave_state_feedback', DiagnosticStatus.WARN,
           'not scheduled for 200 ms (its process stopped or starved)', last_stall_ms=200)
    status('position_measurement_node', DiagnosticStatus.WARN,
           'not scheduled for 2500 ms (its process stopped or starved)', after_s=2.0, last_stall_ms=2500)
    status('recorder', DiagnosticStatus.WARN, 'a warning long after')
    assert result.safe_states == [
        f'{DRIVER_NAME}: safe state: no coil command for 30 ms; with allocation_node: heave is not finite: [nan]; '
        'with measurement_node, heave_state_feedback: not scheduled for 200 ms (its process stopped or starved); '
        'with position_measurement_node: not scheduled for 2500 ms (its process stopped or starved)']
    result.landing_s = now[0]
    status('measurement_node', DiagnosticStatus.ERROR, 'safe state: after the landing')
    assert len(result.safe_states) == 1


@pytest.mark.realtime
def test_maglev_run_realtime_writes_the_loop_timing(tmp_path):
    out = tmp_path / 'rt'
    done = subprocess.run(['maglev', 'run', BALL, '--out', str(out), '--realtime', '--composed', '--no-bag'],
                          capture_output=True, text=True, timeout=300)
    metrics = json.loads((out / 'metrics.json').read_text())
    # The exit status follows the whole-run verdict (levitation itself: the test above; a stall of a
    # busy two-core machine can lose the ball, and the run must then say so and fail).
    assert done.returncode == (0 if metrics['stable'] else 1), done.stdout + done.stderr
    assert metrics['failure'] == ('' if metrics['stable'] else f"not levitating: {metrics['stability']}")
    timing = metrics['timing']
    assert timing['samples'] > 600
    assert timing['late_rate'] == pytest.approx(timing['late_commands'] / timing['samples'])
    latency = np.asarray(json.loads((out / 'device.json').read_text())['latency_s'])
    assert timing['latency_p99_s'] == pytest.approx(np.percentile(latency, 99))
    assert (out / 'latency.png').exists() and (out / 'device.json').exists()
    first, last = metrics['closed_loop_window']
    assert last - first + 1 == timing['samples']
    report = subprocess.run(['maglev', 'report', str(out)], capture_output=True, text=True, timeout=120)
    assert report.returncode == 0, report.stdout + report.stderr
    text = (out / 'report' / 'report.md').read_text()
    assert '![latency.png](latency.png)' in text and f"| {timing['samples']} | {timing['late_commands']} |" in text
    assert (out / 'report' / 'latency.png').stat().st_size > 0 and (out / 'report' / 'true_gaps.png').exists()
    bad = subprocess.run(['maglev', 'run', BALL, '--out', str(out), '--realtime', '--no-ros'],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and '--realtime: runs the graph on the wall clock' in bad.stderr


def _levitating_log(plan, seconds=3.0, heave_at=None):
    """A device log of the vehicle where its references hold it (heave 5 -> 5.5 mm at 1.5 s, the truth
    apart from them by the sensors' static error), or with the heave gap ``heave_at(t)`` instead."""
    rate = plan.control_rate_hz
    ticks = round(seconds * rate)
    time_s = np.arange(ticks) / rate
    position = np.zeros((ticks, 4)) + settled_offset(plan)
    position[:, 0] += np.where(time_s >= 1.5, 5.5e-3, 5.0e-3)
    if heave_at is not None:
        position[:, 0] = [heave_at(t) for t in time_s]
    gaps = position @ np.array(plan.sensor_geometry).T
    return {'time_s': list(time_s), 'wall_s': list(100.0 + time_s), 'late': [False] * (ticks - 1),
            'latency_s': [1e-3] * (ticks - 1), 'true_gaps': gaps.tolist(), 'true_position': position.tolist(),
            'magnet_gaps': gaps.tolist(), 'at_stop': (gaps >= 7.5e-3).tolist()}


def test_the_wall_clock_verdict_comes_from_the_truth_over_the_whole_window():
    """Stable only if, after lift-off, no magnet touched a stop, the gaps stayed in range, the DOFs settled
    on their references and no safe state was entered; a moment on the rail anywhere is enough to fail."""
    plan = compile_scenario(VEHICLE)
    log = _levitating_log(plan)
    assert realtime_stability(plan, log) == (True, realtime_stability(plan, log)[1])
    held_heave = np.array(log['true_position'])[:, 0]
    resting = _levitating_log(plan, heave_at=lambda t: 7.5e-3 if t < 0.2 else held_heave[round(t * plan.control_rate_hz)])
    assert realtime_stability(plan, resting)[0]          # on its pads until lift-off: still stable
    assert realtime_stability(plan, resting)[0]
    touched = _levitating_log(plan)
    touched['at_stop'][round(1.2 * plan.control_rate_hz)][2] = True
    assert realtime_stability(plan, touched) == (False, 'magnet 3 touched a stop at t = 1.200 s, after lift-off')
    lost = _levitating_log(plan, heave_at=lambda t: 5.0e-3 if t < 2.0 else 7.7e-3)   # onto its pads
    assert realtime_stability(plan, lost) == (False, 'magnet 1, 2, 3, 4 touched a stop at t = 2.000 s, after lift-off')
    drifted = _levitating_log(plan, heave_at=lambda t: held_heave[round(t * plan.control_rate_hz)] - (0.5e-3 if t >= 1.5 else 0.0))
    stable, reason = realtime_stability(plan, drifted)
    assert not stable and reason.startswith('true heave settled 0.0005 away from where its reference holds it')
    assert realtime_stability(plan, log, safe_states=['serial_driver_node: safe state: no coil command for 80 ms']) \
        == (False, 'a safe state while the loop ran (serial_driver_node: safe state: no coil command for 80 ms)')
    unphysical = dict(log, unphysical={'at_s': 2.5, 'reason': 'magnet 1 gap -0.100 mm is outside the physical range'})
    assert realtime_stability(plan, unphysical)[1].startswith('the plant left the physical range at t = 2.500 s')


def test_a_run_s_watchdogs_are_widened_together_in_the_driver_and_the_device():
    """``run_hil(watchdog_s=...)`` (the soak's ``--watchdog-ms``) sets the driver's command and device
    time-outs and the device's own watchdog alike, within the driver's allowed range."""
    plan = compile_scenario(VEHICLE)
    assert 'command_timeout_s' not in hil_runner.driver_parameters(plan, '/tmp/daq')    # the driver's 30 ms
    wide = hil_runner.driver_parameters(plan, '/tmp/daq', 0.1)
    assert wide['command_timeout_s'] == wide['device_timeout_s'] == 0.1
    for spec in DRIVER_PARAMETERS:
        if spec.name in wide:
            spec.check(wide[spec.name])
    args = hil_runner._emulator_command(VEHICLE, '/tmp/daq', '/tmp/device.json', {'watchdog_s': 0.1})
    assert args[args.index('--watchdog-s') + 1] == '0.1'


@pytest.mark.realtime
def test_a_node_killed_during_a_wall_clock_run_fails_the_run_naming_it(tmp_path):
    """One process per node: SIGKILL of the ball's controller while the loop runs: exit 1, not stable,
    the failure names the node (and the driver still lands)."""
    out = tmp_path / 'rt'
    # UDP only: a process killed while it creates a Fast DDS shared-memory port leaves the port's
    # semaphore taken, and later participants on the machine that open the port wait for ever.
    run = subprocess.Popen(['maglev', 'run', BALL, '--out', str(out), '--realtime', '--no-bag'],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           env=dict(os.environ, **udp_only()))
    driver_log = out / 'logs' / 'serial_driver_node.log'
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and not (driver_log.exists() and 'streaming from' in driver_log.read_text()):
        assert run.poll() is None, run.stdout.read()
        time.sleep(0.1)
    assert 'streaming from' in driver_log.read_text()
    # This run's controller only (its params file is in this run's directory): not another run's on the machine.
    killed = subprocess.run(['pkill', '-KILL', '-f', str(out / 'params' / 'heave_state_feedback.yaml')])
    assert killed.returncode == 0
    output, _ = run.communicate(timeout=120)
    assert run.returncode == 1, output
    metrics = json.loads((out / 'metrics.json').read_text())
    assert not metrics['stable']
    assert metrics['failure'].startswith('heave_state_feedback exited with status -9 while the loop ran'), metrics
    assert metrics['node_exit_codes']['heave_state_feedback'] == -9
