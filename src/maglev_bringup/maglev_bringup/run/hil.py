"""Hardware in the loop without hardware: a scenario's graph with the plant and sensors behind a serial DAQ.

:func:`run_hil` starts ``device_emulator`` (the scenario's plant and sensor
models on a pseudo-terminal), then the graph with ``serial_driver_node`` in
place of the plant and sensor-model nodes, and the scenario's own measurement,
controller and allocation nodes unchanged (one process each, or all in one
container).  The runner is the lifecycle manager: once the graph is
discovered it configures and activates the driver; after ``duration`` seconds
of wall-clock streaming it asks the driver to deactivate (it lands and switches
the coils off), then stops everything.  A lab with a real device does the
same with ``port`` pointing at it.

Result: the emulator's log (per-sample command latency and lateness, the true
gaps), the driver's diagnostics, exit codes.
"""

import json
import os
import shutil
import time
from dataclasses import dataclass, field
from typing import NamedTuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import State, Transition, TransitionEvent
from lifecycle_msgs.srv import ChangeState
from maglev_msgs.msg import SensorSample
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from maglev_bringup.analysis.accounting import audit, audit_counts, clock_period_samples
from maglev_bringup.analysis.bag import BagWriterProcess, is_bag_writer, needs_recovery, recover
from maglev_bringup.analysis.metrics import write_metrics
from maglev_bringup.analysis.realtime_report import latency_figure
from maglev_bringup.analysis.wall_clock import closed_loop_window, realtime_stability, summary, twin_comparison
from maglev_bringup.compile.plan import SIMULATED_ROLES, NodeLaunch, Role
from maglev_bringup.compile.scenario import compile_scenario, write_scenario_record
from maglev_bringup.nodes.graph_recorder_node import NODE_NAME as RECORDER, recorded_counts
from maglev_bringup.nodes.monitor import NodeStatuses, SampleTopics, sample_topics
from maglev_common.actuation import NEXT_TICK
from maglev_common.node import STALLED
from maglev_common.topics import DEVICE_LOG, DIAGNOSTICS, NAMESPACE, qualified

from .cpu_time import process_tree
from .fault_injection import FaultInjector
from .launcher import executable_path, launch_commands, stage_topic
from .live_view import live_view, message_sink
from .session import FINALS_TIMEOUT_S, RunSession, close_bag

DRIVER = 'serial_driver_node'
DISCOVERY_TIMEOUT_S = 60.0
SETTLE_S = 1.0
SILENT_S = 3.0   # a node without /diagnostics this long (they come every second) has gone silent
#: What other nodes reported from this long before a run's first safe state is named with it (a
#: controller's NaN, refused by the allocation, is what the driver's 30 ms command watchdog answers).
CAUSE_WINDOW_S = 1.0
RIG_SIDE = 'maglev_rig'         # the rig side's runner node of a split wall-clock run
DEVICE_LOG_TOPIC = qualified(DEVICE_LOG)   # the device's log, rig side to control side, once per run
DEVICE_LOG_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
DEVICE_LOG_TIMEOUT_S = 30.0     # the wait for the device log to cross, after the landing
#: The device emulator writes its whole per-sample log when it is stopped: 30 minutes of the vehicle at
#: 250 Hz are ~190 MB of JSON, ~11 s to write on an idle core of the BENCHMARKS.md machine (the former
#: 5 + 5 s before SIGKILL cut a soak's log short).  It is given this long before SIGTERM and SIGKILL.
EMULATOR_GRACE = {'device_emulator': 120.0}
CONTROL_GRACE_S = 30.0          # the rig side's wait past the scenario's duration for the control side


class Report(NamedTuple):
    """A WARN or ERROR status a node of a wall-clock run published, as the runner received it."""

    at_s: float                 # time.monotonic() of its arrival
    node: str
    level: int                  # DiagnosticStatus level (1 WARN, 2 ERROR)
    message: str
    stalled_s: float = 0.0      # a node not scheduled (maglev_common.node.STALLED): for how long before


@dataclass
class HilResult:
    """Outcome of :func:`run_hil`."""

    log: dict                       # the emulator's JSON log
    landing_s: float = None         # time.monotonic() at which the driver was asked to deactivate
    diagnostics: list = field(default_factory=list)   # (level, message, values) of the driver, in order
    exit_codes: dict = field(default_factory=dict)
    failure: str = ''
    reports: list = field(default_factory=list)   # Report of every WARN and ERROR before the landing, once each
    messages: dict = field(default_factory=dict)      # {topic: {published, recorded, ...}} with a bag
    fault_at_s: float = None        # time.monotonic() at which the injected fault acted
    cpu_s: dict = field(default_factory=dict)   # {process: CPU seconds from the first sample to the landing}
    loop_s: float = 0.0             # wall seconds from the first sample to the landing

    @property
    def first_safe_state_s(self):
        """time.monotonic() at which the runner heard the first safe state, or None."""
        return next((report.at_s for report in self.reports if is_safe_state(report.message)), None)

    @property
    def safe_states(self):
        """``'<node>: <message>'`` of every safe state reported before the landing, in order.

        The first comes with what was said around it (``'...; with <node>: <message>; ...'``): a
        driver's command watchdog answers what an allocation refused, a lost input, or a stage that
        was not scheduled, which that stage says only once it runs again.  Around it means within
        :data:`CAUSE_WINDOW_S` of it, or, for a stall, a stall that overlapped that window; for each
        node the worst report (the earliest of equals), its own safe state left out.
        """
        safe = [report for report in self.reports if is_safe_state(report.message)]
        if not safe:
            return []
        first = safe[0]
        chosen = {}
        for report in self.reports:
            if report == first or (report.node == first.node and is_safe_state(report.message)):
                continue
            overlaps = (report.at_s - report.stalled_s <= first.at_s + CAUSE_WINDOW_S
                        and report.at_s >= first.at_s - CAUSE_WINDOW_S)
            if overlaps and (report.node not in chosen or report.level > chosen[report.node].level):
                chosen[report.node] = report
        grouped = {}
        for report in sorted(chosen.values(), key=lambda r: r.at_s):
            grouped.setdefault(report.message, []).append(report.node)
        context = ''.join(f'; with {", ".join(nodes)}: {message}' for message, nodes in grouped.items())
        return [f'{first.node}: {first.message}{context}'] + [f'{r.node}: {r.message}' for r in safe[1:]]


def is_safe_state(message):
    """True for a status message that says its node fell back to its safe state (the driver's latch,
    the measurement's, the allocation's safe command)."""
    return 'safe state' in message or 'safe command sent' in message


def driver_parameters(plan, port, watchdog_s=None, baud_rate=None):
    """serial_driver_node values for the plan's rig: its channels, topics, coils and rate; with
    ``watchdog_s`` its command and device time-outs (s) in place of the driver's defaults, with
    ``baud_rate`` (bit/s) the port's rate (a pseudo-terminal ignores it)."""
    channels, topics = [], []
    for sensor in plan.role(Role.SENSOR):
        channels += list(sensor.parameters['channel_ids'])
        topics += [sensor.topic] * len(sensor.parameters['channel_ids'])
    allocation = plan.allocation().parameters
    coils = len(allocation['safe_volts'])
    values = {'port': port, 'control_rate_hz': plan.control_rate_hz, 'channel_ids': channels,
              'channel_topics': topics, 'coils': coils, 'safe_volts': list(allocation['safe_volts']),
              'landing_volts': [0.0] * coils, 'clock_period_s': clock_period_samples(plan) / plan.control_rate_hz}
    if watchdog_s is not None:
        values.update(command_timeout_s=float(watchdog_s), device_timeout_s=float(watchdog_s))
    if baud_rate is not None:
        values['baud_rate'] = int(baud_rate)
    return values


def recorder_launch(scenario, bag_path):
    """The :mod:`~maglev_bringup.nodes.graph_recorder_node` of a composed graph recording ``scenario`` (path)
    into ``bag_path``, as a :class:`~maglev_bringup.compile.plan.NodeLaunch` for the container."""
    return NodeLaunch(name=RECORDER, role=Role.RECORDER,
                      plugin='maglev_bringup.nodes.graph_recorder_node:GraphRecorderNode',
                      parameters={'scenario': os.path.abspath(scenario), 'output': os.path.abspath(bag_path)},
                      topic='diagnostics', stage='recorder')


def driver_launch(plan, port, watchdog_s=None, baud_rate=None):
    """The serial driver's :class:`~maglev_bringup.compile.plan.NodeLaunch`, in place of the plan's plant and sensor nodes."""
    return NodeLaunch(name=DRIVER, role=Role.DRIVER, plugin='maglev_hardware.serial_driver_node:SerialDriverNode',
                      parameters=driver_parameters(plan, port, watchdog_s, baud_rate), topic=plan.sensor_topics[0],
                      stage='serial driver', package='maglev_hardware', executable=DRIVER)


def _emulator_command(scenario, link, log_path, options):
    """The ``device_emulator`` command for ``scenario`` on ``link``, its log to ``log_path``, with
    ``options`` (``{'drop_every': 50, 'watchdog_s': 0.1}``: its command-line options)."""
    args = [executable_path('maglev_bringup', 'device_emulator'), '--scenario', scenario, '--link', link,
            '--out', log_path]
    for key, value in (options or {}).items():
        args += [f'--{key.replace("_", "-")}', str(value)]
    return args


def _watch_loop(node, plan, result, streaming):
    """Subscribe ``node`` to what a wall-clock run judges by: the driver's diagnostics into
    ``result.diagnostics``, every warning and error reported before the landing into ``result.reports``
    (once each: :class:`Report`), and the time of the first sample into ``streaming`` (the subscription then goes: a
    reader outside the graph's container costs it a DDS publish)."""
    seen = set()

    def on_diagnostics(msg):
        for status in msg.status:
            name = status.name.rsplit('/', 1)[-1]
            if name == DRIVER:
                result.diagnostics.append((status.level, status.message, {kv.key: kv.value for kv in status.values}))
            if (result.landing_s is None and status.level >= DiagnosticStatus.WARN
                    and (name, status.message) not in seen):
                seen.add((name, status.message))
                stalled_s = 0.0
                if status.message.startswith(STALLED):
                    stalled_s = next((float(kv.value) for kv in status.values if kv.key == 'last_stall_ms'), 0.0) / 1e3
                result.reports.append(Report(time.monotonic(), name, ord(status.level), status.message, stalled_s))
    node.create_subscription(DiagnosticArray, DIAGNOSTICS, on_diagnostics, 100)

    def on_first_sample(msg):
        streaming.append(time.monotonic())
        node.destroy_subscription(first_sample)
    first_sample = node.create_subscription(SensorSample, plan.sensor_topics[0], on_first_sample, 10)


def run_hil(scenario, out_dir, duration=None, composed=False, faults=None, domain_id=None, bag_path=None,
            nodes='all', inject=None, after_landing_s=0.5, live_port=None, watchdog_s=None, device=None,
            baud_rate=None):
    """Run ``scenario`` (path) through the emulated device for ``duration`` s of wall clock (default: its own).

    With ``bag_path`` every topic of the graph is recorded there (rosbag2, MCAP), as ``maglev run`` does,
    and accounted for: what each node says it published must all be in the bag.  ``composed``, the
    recorder is a node of the graph's container (:mod:`~maglev_bringup.nodes.graph_recorder_node`: no
    sample crosses to the runner's process), else the runner records.  With ``live_port``
    every topic is also served live to Foxglove (:mod:`~maglev_bringup.run.live_view`) from the runner.

    A node that exits or goes silent (no /diagnostics for :data:`SILENT_S`) while the loop runs is a
    failure naming it; the driver is then still asked to land.

    ``faults``: emulator options, e.g. ``{'drop_every': 50}`` (see :mod:`maglev_bringup.device.emulator`).
    ``inject``: a :class:`~maglev_bringup.run.fault_injection.Fault` for a process of the graph; the
    run then goes on for its whole ``duration`` whatever happens (the first trouble is its
    failure) so that the device's log holds the landing, and ``result.fault_at_s`` is when it was
    injected (time.monotonic()).  ``after_landing_s``: how long the device runs on after the
    driver has landed (or failed to).  ``watchdog_s``: the driver's command and device time-outs and
    the device's own watchdog, s, in place of their 30 ms.

    ``nodes='control'``: the control side of a run split across two hosts; the driver and the
    device are on the other host (:func:`run_device_side`), which sends the device's log after the
    landing (``result.log``).

    ``device``: the serial port of a real device (a board running the firmware, docs/firmware.md) in
    place of the emulator, at ``baud_rate`` bit/s; there is then no device log (``result.log`` is
    empty: no truth), and the driver's own counts are in ``result.diagnostics``.
    """
    plan = compile_scenario(scenario)
    duration = plan.duration_s if duration is None else duration
    link, log_path = device or os.path.join(out_dir, 'daq'), os.path.join(out_dir, 'device.json')
    control = [n for n in plan.nodes if n.role not in SIMULATED_ROLES]
    contained = composed and bag_path is not None     # the recorder runs in the graph's container
    recorder = [recorder_launch(scenario, bag_path)] if contained else []
    node_names = [DRIVER] + [launch.name for launch in control + recorder]
    drivers = [] if nodes == 'control' else [driver_launch(plan, link, watchdog_s, baud_rate)]
    commands, logs_dir = launch_commands(plan, drivers + control + recorder, out_dir, composed)
    result = HilResult(log={})
    live = live_view(live_port)   # refused (port in use, no foxglove-sdk) before anything starts
    writers = set()     # pids of the container's bag writer (it outlives a killed container)
    with RunSession('maglev_hil', domain_id, stop_grace_s=EMULATOR_GRACE) as session:
        node, processes = session.node, session.processes
        bag = message_sink(BagWriterProcess(bag_path) if bag_path and not contained else None, live)
        if bag is not None:
            session.on_close(lambda: close_bag(bag))
        recorder = SampleTopics(node, plan, sample_topics(plan, bag, lockstep=False), bag)
        statuses = NodeStatuses(node, bag)
        streaming, device_log = [], []
        _watch_loop(node, plan, result, streaming)
        if nodes == 'control':
            node.create_subscription(String, DEVICE_LOG_TOPIC, lambda msg: device_log.append(json.loads(msg.data)),
                                     DEVICE_LOG_QOS)

        def trouble():
            """'' while every node runs and reports, else what went wrong (naming the node)."""
            for name, code in session.exited().items():
                if name != 'device_emulator':
                    return f'{name} exited with status {code} while the loop ran'
            now = time.monotonic()
            silent = [name for name in node_names if now - statuses.heard.get(name, streaming[0]) > SILENT_S]
            if silent:
                return f'{", ".join(silent)} went silent: no /diagnostics for {SILENT_S:g} s while the loop ran'
            return ''

        def exited():   # a process of the graph has ended (the emulator ends only when stopped)
            return any(name != 'device_emulator' for name in session.exited())

        if nodes != 'control' and device is None:
            options = dict(faults or {}, **({} if watchdog_s is None else {'watchdog_s': watchdog_s}))
            _start_emulator(session, _emulator_command(scenario, link, log_path, options), out_dir)
        session.start(commands, logs_dir)
        # As a lifecycle manager would: once the graph is up, configure and activate the driver.
        deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
        session.spin_until(lambda: _graph_up(node, plan) or exited(), deadline - time.monotonic())
        # The nodes' own view: every input matched to its publisher (their heartbeats say so once a second).
        session.spin_until(lambda: not _unmatched(statuses, node_names) or exited(), deadline - time.monotonic())
        unmatched = _unmatched(statuses, node_names)
        if unmatched and not exited():
            result.failure = f'the graph was not matched within {DISCOVERY_TIMEOUT_S:g} s: {unmatched}'
        session.spin_until(lambda: False, SETTLE_S)
        for transition in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
            if result.failure:
                break
            if not _transition(session, transition):
                result.failure = f'the driver refused transition {transition} (see logs/{DRIVER}.log)'
        if not result.failure:
            session.spin_until(lambda: bool(streaming) or exited(), 10.0)
            if not streaming:
                result.failure = 'the driver never streamed (see logs/)'
        if not result.failure:
            end = streaming[0] + duration
            cpu_at_start, writers = _process_snapshot(processes)
            injector = FaultInjector(node, plan, processes, inject) if inject is not None else None

            def loop_over():
                if injector is not None:
                    injector.poll(streaming[0])
                    result.failure = result.failure or trouble()
                    return time.monotonic() > end
                return time.monotonic() > end or bool(trouble())
            session.spin_until(loop_over)
            if injector is not None:
                result.fault_at_s = injector.injected_at
                injector.release()
            result.failure = result.failure or trouble()
            result.landing_s = time.monotonic()
            result.loop_s = result.landing_s - streaming[0]
            cpu_now, seen = _process_snapshot(processes)
            writers |= seen
            result.cpu_s = {name: seconds - cpu_at_start.get(name, 0.0) for name, seconds in cpu_now.items()}
            driver = processes.get('container' if composed else DRIVER)    # None: on the rig's host
            if driver is not None and driver.poll() is not None:
                pass    # gone: the device's own watchdog has switched the coils off
            elif not _transition(session, Transition.TRANSITION_DEACTIVATE) and not result.failure:
                result.failure = 'the driver did not deactivate'
        session.spin_until(lambda: False, after_landing_s)
        if bag_path is not None and streaming:
            writers |= _process_snapshot(processes)[1]
            session.stop()
            session.spin_until(lambda: set(node_names) <= statuses.finals, FINALS_TIMEOUT_S)
            if contained:
                result.messages, problems = audit_counts(recorded_counts(statuses.statuses.get(RECORDER, {})),
                                                         statuses.published())
            else:
                result.messages, problems = audit(recorder.ledgers.values(), -1, statuses.published(), continuity=False)
            missing = [name for name in node_names if name not in statuses.finals]
            if missing:
                problems.append(f'no final counts from {", ".join(missing)}')
            if problems and not result.failure:
                result.failure = 'incomplete record: ' + '; '.join(problems)
        if nodes == 'control' and streaming:
            session.spin_until(lambda: bool(device_log), DEVICE_LOG_TIMEOUT_S)
        session.stop()
        result.exit_codes.update(session.exit_codes())
    result.failure = result.failure or session.close_failure
    if contained:
        _wait_for_exit(writers, FINALS_TIMEOUT_S)   # a killed container's writer still closes its bag
    if contained and needs_recovery(bag_path):
        # The container died with the recorder in it: keep every complete message.
        try:
            recover(bag_path)
        except ValueError as error:
            result.failure = result.failure or f'the bag could not be recovered: {error}'
    if nodes == 'control':
        result.log = device_log[0] if device_log else {}
        result.landing_s = result.log.get('landing_wall_s')    # the landing on the rig host's clock
        if device_log:
            with open(log_path, 'w', encoding='utf-8') as stream:   # the run's directory is complete here too
                json.dump(result.log, stream)
        if not device_log and not result.failure:
            result.failure = f'the rig side sent no device log within {DEVICE_LOG_TIMEOUT_S:g} s of the landing'
    elif device is None:
        result.log, problem = read_device_log(log_path)
        result.failure = result.failure or problem
    return result


def driver_counts(result):
    """The driver's last reported counts (``samples``, ``commands``, ``stale_commands``,
    ``missed_deadlines``, and the link's ``frames``, ``crc_errors``, ``lost_frames``, ``skipped_bytes``),
    as integers; ``{}`` if it reported none."""
    counts = {}
    for _, _, values in result.diagnostics:
        counts.update({key: int(values[key]) for key in DRIVER_COUNTS if key in values})
    return counts


#: What the driver counts and reports (serial_driver_node's /diagnostics values).
DRIVER_COUNTS = ('samples', 'commands', 'stale_commands', 'missed_deadlines', 'frames', 'crc_errors', 'lost_frames',
                 'skipped_bytes')


def _hardware_metrics(plan, result, mode, device, out):
    """metrics.json of a wall-clock run through a real device: the host's view only.  A real device has no
    truth to judge levitation by, so ``stable`` is None (the record is the bag's measured gaps: ``maglev
    report``); the run fails on a failure of the graph or a safe state while the loop ran.  The timing is
    the driver's counts over its whole session, the landing included (the device's own latency is
    measured by the device, which a real one does not report)."""
    counts = driver_counts(result)
    samples = counts.get('samples', 0)
    missed = counts.get('missed_deadlines', 0)
    safe = result.safe_states
    failure = result.failure or (f'a safe state while the loop ran ({safe[0]})' if safe else '') \
        or ('' if samples else 'the driver reported no samples')
    timing = {'samples': samples, 'commands': counts.get('commands', 0),
              'stale_commands': counts.get('stale_commands', 0), 'missed_deadlines': missed,
              'missed_rate': missed / samples if samples else float('nan'),
              'cpu_per_period_ms': cpu_per_period_ms(result, plan.control_rate_hz), 'loop_s': result.loop_s}
    reason = f'no truth: a real device on {device} (judge the rig by its measured gaps: maglev report)'
    metrics = {'rig': plan.rig, 'controller': plan.controller, 'scenario': plan.scenario, 'mode': mode,
               'device': device, 'control_rate_hz': plan.control_rate_hz, 'actuation': plan.actuation,
               'stable': None, 'stability': reason, 'timing': timing, 'failure': failure,
               'node_exit_codes': result.exit_codes, 'messages': result.messages,
               'link': {k: counts[k] for k in ('frames', 'crc_errors', 'lost_frames', 'skipped_bytes') if k in counts},
               'safe_states': safe}
    write_metrics(os.path.join(out, 'metrics.json'), metrics)
    print(f"stable: unknown ({reason}); the driver counted {samples} samples, {timing['commands']} commands and "
          f"{missed} missed deadlines in its session ({result.loop_s:.2f} s from the first sample to the landing)")
    if failure:
        print(f'maglev run: FAILED: {failure} (logs in {os.path.join(out, "logs")})')
    return metrics


def read_device_log(path):
    """``(log, '')`` of the emulator's ``device.json``, or ``({}, what is wrong with it)``."""
    if not os.path.exists(path):
        return {}, 'the emulator wrote no log'
    try:
        with open(path, encoding='utf-8') as stream:
            return json.load(stream), ''
    except ValueError as error:
        return {}, f'the emulator\'s log {path} is not valid JSON ({error})'


def _start_emulator(session, command, out_dir):
    """Start the device emulator (it makes the link its command names) and wait for its link."""
    link = command[command.index('--link') + 1]
    if os.path.lexists(link):
        os.unlink(link)         # a stale link of an earlier run
    session.start({'device_emulator': command}, os.path.join(out_dir, 'logs'))
    deadline = time.monotonic() + 10.0
    while not os.path.lexists(link) and time.monotonic() < deadline:
        time.sleep(0.02)


def run_device_side(scenario, out_dir, faults=None, domain_id=None, progress=None):
    """The rig side of a wall-clock run split across two hosts (``maglev run --realtime --nodes rig``):
    the device (here its emulator) and ``serial_driver_node`` on the computer wired to it.

    The control side (:func:`run_hil` with ``nodes='control'``) is the lifecycle manager: it
    configures and activates the driver and, at the end, deactivates it (the driver lands).  Once
    the driver has landed, or when the control side has not ended the run within
    :data:`CONTROL_GRACE_S` of the scenario's duration (the driver's own watchdog has landed the
    vehicle by then), the processes are stopped, the device's log is written to
    ``out_dir/device.json`` and published for the control side on :data:`DEVICE_LOG_TOPIC`
    (std_msgs/String, JSON; reliable and transient-local, so a reader that comes late still gets
    it) until the control side has acknowledged it.  Returns a :class:`HilResult` with that log; its
    ``landing_s`` is when the driver began to deactivate, on this host's clock.
    """
    plan = compile_scenario(scenario)
    link, log_path = os.path.join(out_dir, 'daq'), os.path.join(out_dir, 'device.json')
    commands, logs_dir = launch_commands(plan, [driver_launch(plan, link)], out_dir, composed=False)
    result = HilResult(log={})
    with RunSession(RIG_SIDE, domain_id, stop_grace_s=EMULATOR_GRACE) as session:
        node = session.node
        streaming, landed = [], []
        _watch_loop(node, plan, result, streaming)

        def on_transition(msg):
            if msg.goal_state.id == State.TRANSITION_STATE_DEACTIVATING and result.landing_s is None:
                result.landing_s = time.monotonic()
            if msg.goal_state.id == State.PRIMARY_STATE_INACTIVE and result.landing_s is not None:
                landed.append(time.monotonic())
        node.create_subscription(TransitionEvent, f'{NAMESPACE}/{DRIVER}/transition_event', on_transition, 10)
        log_publisher = node.create_publisher(String, DEVICE_LOG_TOPIC, DEVICE_LOG_QOS)
        start = time.monotonic()

        def ended():
            if progress is not None:
                progress(time.monotonic() - start)
            if landed or session.exited():
                return True
            waited = time.monotonic() - (streaming[0] if streaming else start)
            return waited > plan.duration_s + CONTROL_GRACE_S + (0 if streaming else DISCOVERY_TIMEOUT_S)
        _start_emulator(session, _emulator_command(scenario, link, log_path, faults), out_dir)
        session.start(commands, logs_dir)
        session.spin_until(ended)
        exited = [f'{name} exited with status {code}' for name, code in session.exited().items()]
        if exited:
            result.failure = exited[0]
        elif not streaming:
            result.failure = 'the control side never started the driver'
        elif not landed:
            result.failure = (f'the control side did not end the run within {CONTROL_GRACE_S:g} s of its '
                              f'{plan.duration_s:g} s (the driver\'s watchdog landed the vehicle)')
        session.stop()    # the driver publishes its final counts as it stops
        result.exit_codes.update(session.exit_codes())
        result.log, problem = read_device_log(log_path)
        result.failure = result.failure or problem
        if result.landing_s is not None and result.log:
            result.log['landing_wall_s'] = result.landing_s    # this host's clock, as the log's wall_s
            with open(log_path, 'w', encoding='utf-8') as stream:
                json.dump(result.log, stream)
        log_publisher.publish(String(data=json.dumps(result.log)))
        if not log_publisher.wait_for_all_acked(Duration(seconds=DEVICE_LOG_TIMEOUT_S)) and not result.failure:
            result.failure = f'the control side did not take the device log within {DEVICE_LOG_TIMEOUT_S:g} s'
    return result


def _graph_up(node, plan):
    """True once the driver and every stage of the graph publish their output topics (publishers,
    not subscriptions: inside a container the subscriptions served in-process have no DDS reader)."""
    topics = [qualified(topic) for topic in plan.sensor_topics]
    topics += [stage_topic(n) for n in plan.nodes if n.role not in SIMULATED_ROLES]
    return all(node.count_publishers(topic) >= 1 for topic in topics)


def _unmatched(statuses, names):
    """'' once every node of ``names`` has said on /diagnostics that each of its subscriptions has a
    publisher matched (``unmatched_inputs`` empty), else what is missing, by node.  DDS matches pairs
    of processes in its own time, often more than a second after the runner sees every endpoint,
    and a device's first samples published before are lost (its start-up watchdog then switches
    the coils off)."""
    missing = []
    for name in names:
        inputs = statuses.statuses.get(name, {}).get('unmatched_inputs')
        if inputs is None:
            missing.append(f'{name} never reported on /diagnostics')
        elif inputs:
            missing.append(f'{name} has no publisher for {inputs.replace(",", ", ")}')
    return '; '.join(missing)


def _transition(session, transition, timeout=20.0):
    """Ask the driver for a lifecycle transition; True once it answered success."""
    client = session.node.create_client(ChangeState, f'{NAMESPACE}/{DRIVER}/change_state')
    deadline = time.monotonic() + timeout
    if not session.spin_until(client.service_is_ready, timeout):
        return False
    future = client.call_async(ChangeState.Request(transition=Transition(id=transition)))
    session.spin_until(future.done, deadline - time.monotonic())
    ok = future.done() and future.result() is not None and future.result().success
    session.node.destroy_client(client)
    return ok


def _wait_for_exit(pids, timeout_s):
    """Wait until none of ``pids`` (not this process's children) runs, at most ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while any(os.path.exists(f'/proc/{pid}') for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.02)


def _process_snapshot(processes):
    """``({name: CPU seconds so far}, {bag writer pids})`` of the processes started: each with its children
    (``ros2 run``'s node among them), a bag writer (:class:`~maglev_bringup.analysis.bag.BagWriterProcess`) apart as
    ``bag writer``."""
    cpu, writers = {}, set()
    for name, process in processes.items():
        for pid, (argv, seconds) in process_tree(process.pid).items():
            key = name
            if is_bag_writer(argv):
                key = 'bag writer'
                writers.add(pid)
            cpu[key] = cpu.get(key, 0.0) + seconds
    return cpu, writers


def cpu_per_period_ms(result, rate_hz):
    """``{process: ms}``: the CPU each process (with its children) spent per control period while the
    loop ran, from the first sample to the landing (what the machine's cores must give the loop), and
    ``graph``: all of them but the device emulator (the rig's side) and the bag writer."""
    periods = result.loop_s * rate_hz
    if periods <= 0.0:
        return {}
    out = {name: 1e3 * seconds / periods for name, seconds in result.cpu_s.items()}
    out['graph'] = sum(ms for name, ms in out.items() if name not in ('device_emulator', 'bag writer'))
    return out


def run_realtime(scenario, out, composed=False, bag=True, domain_id=None, nodes='all', overrides=(), live_port=None,
                 device=None, baud_rate=None):
    """``maglev run --realtime``: the scenario on the wall clock through the emulated device, or through
    the real one on the serial port ``device`` at ``baud_rate`` bit/s (:func:`_hardware_metrics`).

    ``overrides``: ``[(path, value)]`` set on the scenario (``--set``).
    Writes ``scenario.yaml`` (the scenario as run, with its overrides: what the nodes and the
    emulator are started from), ``metrics.json`` (stability from the emulator's
    truth, the loop timing: late-command count and rate, sensor-to-command latency p50/p99/max, the
    closed-loop window), ``latency.png`` (histogram), ``device.json`` (the emulator's per-sample
    log), ``bag/``; returns the metrics.  ``maglev report <out>`` draws them again
    (:mod:`maglev_bringup.analysis.realtime_report`).

    ``nodes='control'`` runs the control side of a run split across two hosts (the device's log
    comes from the rig side, the latency is the device's, measured on the rig host);
    ``nodes='rig'`` is :func:`run_device_side` (it writes ``device.json`` and the ``scenario.yaml`` it ran).
    """
    plan = compile_scenario(scenario, overrides)
    os.makedirs(out, exist_ok=True)
    scenario = write_scenario_record(scenario, overrides, out)
    if nodes == 'rig':
        print(f'maglev run: {plan.scenario}, rig side of a wall-clock run (device_emulator, {DRIVER}); '
              'waiting for the control side')
        result = run_device_side(scenario, out, domain_id=domain_id)
        print(f'maglev run: rig side ended{": FAILED: " + result.failure if result.failure else ", device log sent"}')
        return {'failure': result.failure}
    mode = 'realtime, composed' if composed else 'realtime'
    if nodes == 'control':
        mode += ', control side'
    through = f'the device on {device}' if device else 'the emulated device'
    print(f'maglev run: {plan.scenario} ({plan.rig}, {plan.controller}), {plan.duration_s:g} s at '
          f'{plan.control_rate_hz:g} Hz on the wall clock through {through} ({mode})')
    bag_path = os.path.join(out, 'bag') if bag else None
    if bag_path and os.path.exists(bag_path):
        shutil.rmtree(bag_path)     # the output directory belongs to this run
    result = run_hil(scenario, out, composed=composed, domain_id=domain_id, bag_path=bag_path, nodes=nodes,
                     live_port=live_port, device=device, baud_rate=baud_rate)
    if device:
        return _hardware_metrics(plan, result, mode, device, out)
    stable, reason = realtime_stability(plan, result.log, result.landing_s, result.safe_states)
    stable = stable and not result.failure
    failure = result.failure or ('' if stable else f'not levitating: {reason}')
    timing = summary(result.log, result.landing_s)
    timing['cpu_per_period_ms'] = cpu_per_period_ms(result, plan.control_rate_hz)
    # With on_arrival what the plant sees depends on each command's arrival: no lockstep twin to hold it to.
    twin = twin_comparison(plan, result.log, result.landing_s, bag_path) \
        if bag_path and not result.failure and plan.actuation == NEXT_TICK else None
    metrics = {'rig': plan.rig, 'controller': plan.controller, 'scenario': plan.scenario, 'mode': mode,
               'control_rate_hz': plan.control_rate_hz, 'actuation': plan.actuation, 'stable': stable, 'stability': reason,
               'timing': timing, 'closed_loop_window': closed_loop_window(result.log, result.landing_s),
               'failure': failure, 'node_exit_codes': result.exit_codes, 'messages': result.messages,
               'link': result.log.get('link', {}), 'nodes': nodes, 'twin': twin}
    write_metrics(os.path.join(out, 'metrics.json'), metrics)
    latency_figure(result.log.get('latency_s', []), plan.control_rate_hz,
                   f'{plan.scenario}, {plan.control_rate_hz:g} Hz, {mode}: late {timing["late_rate"]:.1%}',
                   os.path.join(out, 'latency.png'))
    print(f"stable: {stable} ({reason}); {timing['samples']} closed-loop samples, "
          f"{timing['late_commands']} late ({timing['late_rate']:.1%}); latency p50 "
          f"{timing['latency_p50_s'] * 1e3:.2f} ms, p99 {timing['latency_p99_s'] * 1e3:.2f} ms, "
          f"max {timing['latency_max_s'] * 1e3:.2f} ms")
    if twin is not None:
        print(f"lockstep twin: {twin['summary']}")
    if failure:
        print(f'maglev run: FAILED: {failure} (logs in {os.path.join(out, "logs")})')
    return metrics
