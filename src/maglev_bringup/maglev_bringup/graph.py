"""Run a compiled scenario as a ROS 2 node graph, one process per node or composed.

:func:`run_graph` writes one ROS params file per node, starts every node
executable with ``--ros-args --params-file`` in namespace ``/maglev`` with
``use_sim_time`` (composed: builds every node from the same arguments in the
runner's own process, :class:`ComposedGraph`), records the graph's topics in a
monitor node of its own,
waits for the plant to finish and for every sample on every recorded topic,
stops everything with SIGINT (then SIGTERM, then SIGKILL), and audits the
record against what each node says it published.  If the lockstep stalls, the
stage that went silent is named from the nodes' /diagnostics heartbeats and
from which processes died.
"""

import os
import time
import traceback
from dataclasses import dataclass

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from maglev_msgs.msg import CoilCommand, DofEffort, DofState, PlantTruth, RecordProgress, SensorSample
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from maglev_common.executor import make_executor, spin_until
from maglev_common.node import (CLOCK_QOS, DIAGNOSTICS_QOS, SAMPLE_QOS, StopNode, profiling,
                                write_callback_profile)
from maglev_common.validation import ConfigError
from maglev_plant.plant_node import EXIT_COMMAND_TIMEOUT, EXIT_DIVERGED, EXIT_RECORDER_TIMEOUT, EXIT_UNPHYSICAL

from .accounting import TopicLedger, audit, cdr_sample, clock_period_samples, clock_sample, stamp_sample
from .bag import BagWriterProcess, WriterError, offered_qos
from .container import node_factory
from .handover import handed_over
from .launcher import (NAMESPACE, container_command, container_spec, node_command, run_environment, stage_topic,
                       start_process, stop_processes, write_params_file)
from .live_view import live_view, message_sink
from .plan import SIMULATED_ROLES, Role
from .record import RecordBuilder, RunRecord
#: Samples the plant may run ahead of the monitor (below the publishers' history depth of 1000).
RECORD_WINDOW = 250
#: The monitor says how far it is at least every this many samples, and every PROGRESS_REPEAT_S.
PROGRESS_STEP = 16
PROGRESS_REPEAT_S = 0.1
#: Wall time allowed, after the plant finished, for the last samples and for the nodes' final counts.
CONTENT_TIMEOUT_S = 10.0
FINALS_TIMEOUT_S = 5.0
#: Which nodes a run starts on this host: every node, the rig's (plant and sensor models) or the
#: control side's (measurement, controllers, allocation, with the runner and its recorder).
NODE_SETS = ('all', 'rig', 'control')
#: A plant on another host that is not heard on /diagnostics this long (it reports every second)
#: has gone: the control side's run fails instead of waiting.
REMOTE_SILENT_S = 10.0
#: Wall time the rig side's processes have, after the plant's final status, to end by themselves
#: (their shutdown flush waits up to 5 s for readers on the other host) before they are stopped.
RIG_ENDING_S = 10.0


def local_nodes(plan, nodes):
    """The plan's nodes that run on this host for the node set ``nodes`` (:data:`NODE_SETS`)."""
    if nodes == 'all':
        return list(plan.nodes)
    rig = [n for n in plan.nodes if n.role in SIMULATED_ROLES]
    return rig if nodes == 'rig' else [n for n in plan.nodes if n not in rig]


def node_parameters(plan, launch):
    """The parameter values a run gives ``launch``: the plan's, with the design the node would make at
    start-up made here (:mod:`~maglev_bringup.handover`), and for the plant its lockstep with the
    run's recorder (the sensor models and the monitor to wait for, the record window)."""
    parameters = handed_over(launch)
    if launch.role is Role.PLANT:
        parameters['wait_for_subscribers'] = len(plan.sensor_topics) + 1   # sensor models + the monitor
        parameters['record_window'] = RECORD_WINDOW
    return parameters


class RemotePlant:
    """The plant of a ``--nodes control`` run, on the rig's host: it has ended when its final status
    (with its exit status) arrives, or gone when it is not heard for :data:`REMOTE_SILENT_S`."""

    def __init__(self, monitor, name):
        self.monitor, self.name = monitor, name
        self.since = time.monotonic()
        self.silent = False

    def poll(self):
        """The plant's exit status once it has ended, else None."""
        if self.name in self.monitor.finals:
            return int(self.monitor.statuses[self.name].get('exit_status', 0))
        heard = self.monitor.heard.get(self.name, self.since)
        if time.monotonic() - heard > REMOTE_SILENT_S:
            self.silent = True
            return -1
        return None

    wait = poll


class ComposedGraph:
    """The graph's nodes composed into the runner's own process, on the monitor's executor.

    Every message between them, and from them to the monitor and the bag, is delivered in-process
    (:mod:`maglev_common.executor`; the monitor takes the message objects and serialises the bag's
    copy): nothing of a sample crosses a process boundary, which is what bounds a composed graph
    whose monitor is another process (BENCHMARKS.md).  It answers as the container's process would (:meth:`poll`,
    :meth:`wait`): when the plant ends its run (``StopNode``), or a node's callback raises, every node
    publishes its final status (its counts, the plant's exit status) and is taken off the executor,
    as the container does when it exits; the exit status is the plant's, 1 for an exception (its
    traceback in ``log_path``).
    """

    def __init__(self, specs, context, executor, log_path):
        self.returncode = None
        self.error = ''
        self._executor, self._log_path = executor, log_path
        self.nodes = []
        try:
            for spec in specs:
                self.nodes.append(node_factory(spec, NAMESPACE, context)())
                executor.add_node(self.nodes[-1])
        except BaseException:   # a node refused its parameters: the ones built so far go
            self.destroy()
            raise

    def spin_until(self, until):
        """Spin the executor until ``until()`` or the graph's end."""
        try:
            spin_until(self._executor, lambda: self.returncode is not None or until())
        except StopNode:
            self.end(next((n.exit_status for n in self.nodes if getattr(n, 'exit_status', 0)), 0))
        except Exception as error:   # noqa: BLE001 - a node's bug ends the graph as it ends a container
            if isinstance(error.__cause__ or error.__context__, KeyboardInterrupt):
                raise KeyboardInterrupt from None   # Ctrl-C inside a compiled kernel (numba's SystemError)
            with open(self._log_path, 'a', encoding='utf-8') as log:
                traceback.print_exc(file=log)
            self.error = f'{type(error).__name__}: {error}'
            self.end(1)

    def end(self, status):
        """Every node's final status, then off the executor (the monitor takes what they sent)."""
        if self.returncode is not None:
            return
        self.returncode = status
        for node in self.nodes:
            diagnostics = getattr(node, 'diagnostics', None)
            if diagnostics is not None and self._executor.context.ok():   # (not after Ctrl-C)
                diagnostics.publish_final(getattr(node, 'exit_status', 0))
        for node in self.nodes:
            self._executor.remove_node(node)

    def destroy(self):
        """Destroy the nodes (the run is over)."""
        self.end(self.returncode or 0)
        for node in self.nodes:
            node.destroy_node()
        self.nodes = []

    def poll(self):
        return self.returncode

    wait = poll


@dataclass
class GraphResult:
    """Outcome of :func:`run_graph`."""

    record: RunRecord
    completed: bool
    failure: str
    wall_time_s: float
    loop_wall_time_s: float   # from the loop's first closing to the last truth sample's arrival (samples - 2 periods)
    node_exit_codes: dict
    messages: dict = None     # {topic: {published, republished, recorded, repeats_dropped}}
    startup_s: float = None   # from the runner's start to the loop's first closing (sample 0 on every topic)


class GraphMonitor:
    """Subscribes raw to the graph's topics, records them to a bag, fills a :class:`RunRecord`, and
    accounts for every sample (:mod:`maglev_bringup.accounting`).

    With a ``bag`` every topic of the graph is taken and written to it exactly as
    received, else only the topics of the record and /diagnostics; the ones
    the metrics need are also deserialised into the record by sample
    (:class:`~maglev_bringup.record.RecordBuilder`, which the report also uses on bags).
    A repeat of a sample already held (the lockstep's re-sends) is counted and dropped,
    so the bag holds each sample of each topic once (besides the allocation's safe-state
    commands, which are no sample's answer: in the bag as sent, never in the record).

    With ``flow_control`` the monitor publishes ``record_progress``
    (maglev_msgs/RecordProgress): how far it holds every sample topic, which the plant's
    ``record_window`` waits for, so that the monitor never falls behind by more than
    the publishers' history holds.  Heartbeats (/diagnostics) are kept per node, with
    the counts each node reports of what it published, and when each was last heard.

    ``hardware``: the graph of a driver (no truth topic, no lockstep to hold back:
    no flow control), whose sample topics are subscribed only to fill the ``bag``.

    ``in_process``: the graph's nodes share the monitor's executor (:class:`ComposedGraph`, or the
    wall-clock graph's container with :mod:`~maglev_bringup.graph_recorder_node`), which hands it
    their message objects: the record takes them as they are, and only the bag's copy is
    serialised (raw subscriptions would cost a serialisation and a deserialisation per message).

    Each message is written to the bag with its receive time on the system clock (as ``ros2 bag
    record`` without ``--use-sim-time``), also inside a container whose nodes run on sim time.

    ``callback_group``: of every subscription (a
    :class:`~maglev_common.executor.BackgroundCallbackGroup` records when the loop is idle).
    """

    def __init__(self, node, plan, bag=None, flow_control=True, hardware=False, in_process=False, callback_group=None):
        self.builder = RecordBuilder(plan.dofs, plan.gaps, plan.controlled, NAMESPACE)
        self.record = self.builder.record
        self.heartbeats = {}    # node name -> (level, message, last sample)
        self.statuses = {}      # node name -> latest key/values
        self.finals = set()     # nodes whose final status arrived
        self.last_truth_wall = None   # time.monotonic() of the last truth sample's arrival
        self.closed_wall = None       # time.monotonic() when sample 0 was first held on every topic
        self._bag = bag
        self._hardware = hardware
        self._clock = node.get_clock()
        rate = plan.control_rate_hz
        self.heard = {}         # node name -> time.monotonic() of its latest status
        types = {} if hardware and bag is None else {
            f'{NAMESPACE}/dof_state': DofState, f'{NAMESPACE}/gap_state': DofState,
            f'{NAMESPACE}/coil_command': CoilCommand,
            **{f'{NAMESPACE}/{dof}/effort': DofEffort for dof in plan.controlled}}
        if not hardware:
            types[f'{NAMESPACE}/truth'] = PlantTruth
        if bag is not None:
            # Only the bag needs these: a topic nobody outside a container reads is not published
            # on DDS at all (maglev_common.executor), so without a bag they cost nothing.
            types['/clock'] = Clock
            types.update({f'{NAMESPACE}/{topic}': SensorSample for topic in plan.sensor_topics})
        clock_every = clock_period_samples(plan)
        self.ledgers = {topic: TopicLedger(topic, clock_every if topic == '/clock' else 1) for topic in types}
        # A driver's run is judged by the device's log, not by a record: its messages are only counted
        # and written to the bag (held in memory, the record would grow with every sample).
        handlers = {} if hardware else dict(self.builder.handlers, **{f'{NAMESPACE}/truth': self._on_truth})
        for topic, msg_type in types.items():
            if bag is not None:
                publishers = CLOCK_QOS if topic == '/clock' else SAMPLE_QOS    # what the stages publish with
                bag.add_topic(topic, _type_name(msg_type), [offered_qos(publishers)])
            if in_process:
                number = (lambda msg: stamp_sample(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec, rate)) \
                    if topic == '/clock' else (lambda msg: msg.sample)
            else:
                number = (lambda data: clock_sample(data, rate)) if topic == '/clock' else cdr_sample
            node.create_subscription(msg_type, topic, self._callback(topic, msg_type, handlers.get(topic), number,
                                                                     raw=not in_process),
                                     SAMPLE_QOS, raw=not in_process, callback_group=callback_group)
        if bag is not None:
            bag.add_topic('/diagnostics', _type_name(DiagnosticArray), [offered_qos(DIAGNOSTICS_QOS)])
        if in_process:
            node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics_message, SAMPLE_QOS,
                                     callback_group=callback_group)
        else:
            node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics_raw, SAMPLE_QOS, raw=True,
                                     callback_group=callback_group)
        self.complete_through = -1
        self._at_floor = len(self.ledgers)
        self._progress = None
        self._published_progress = -2
        self._last = round(plan.duration_s * rate)
        if flow_control and not hardware:
            self._progress = node.create_publisher(RecordProgress, 'record_progress', 10)
            # Re-said now and then: the plant may match after a progress message went out.
            node.create_timer(PROGRESS_REPEAT_S, self._publish_progress,
                              clock=RosClock(clock_type=ClockType.STEADY_TIME))

    @property
    def last_truth(self):
        """Highest truth sample received."""
        return self.builder.last_truth

    def _callback(self, topic, msg_type, handler, number, raw):
        """The subscription callback of ``topic``: given the CDR bytes (``raw``, from DDS) or the message
        object (in-process); ``number(data)`` is the sample it holds."""
        bag, ledger = self._bag, self.ledgers[topic]
        commands = msg_type is CoilCommand
        lockstep = not self._hardware   # a device may skip ticks: nothing is complete through a sample
        decode = (lambda data: deserialize_message(data, msg_type)) if raw else (lambda msg: msg)
        encode = (lambda data: data) if raw else serialize_message

        def on_sample(data):
            msg = decode(data) if handler is not None or commands else None
            if commands and msg.safe_state:
                # The allocation's fallback, not the sample's answer: in the bag as sent, not in the record.
                if bag is not None:
                    bag.write(topic, time.time_ns(), encode(data))
                return
            behind = lockstep and ledger.complete_through == self.complete_through
            if not ledger.add(number(data)):
                return    # a repeat (the plant re-sent a sample): held already
            if bag is not None:
                bag.write(topic, time.time_ns(), encode(data))
            if handler is not None:
                handler(msg)
            if behind and ledger.complete_through > self.complete_through:
                self._at_floor -= 1    # (only a topic the record was waiting for can move it on)
                if not self._at_floor:
                    self._advance()
        return on_sample

    def _advance(self):
        """Every topic has left the floor ``complete_through``: the new floor is the least of them, and
        :attr:`_at_floor` how many topics are at it (the record moves on when the last of those does)."""
        floors = [ledger.complete_through for ledger in self.ledgers.values()]
        self.complete_through = min(floors)
        self._at_floor = floors.count(self.complete_through)
        if self.closed_wall is None and self.complete_through >= 0:
            self.closed_wall = time.monotonic()    # every stage has answered sample 0: the loop is closed
        if self._progress is not None and (self.complete_through >= self._published_progress + PROGRESS_STEP
                                           or self.complete_through >= self._last
                                           or self._published_progress < 0 <= self.complete_through):
            self._publish_progress()

    def _publish_progress(self):
        msg = RecordProgress(complete_through=self.complete_through)
        msg.header.stamp = self._clock.now().to_msg()
        self._progress.publish(msg)
        self._published_progress = self.complete_through

    def _on_truth(self, msg):
        self.last_truth_wall = time.monotonic()
        self.builder.on_truth(msg)

    def _on_diagnostics_raw(self, data):
        if self._bag is not None:
            self._bag.write('/diagnostics', time.time_ns(), data)
        self._on_diagnostics(deserialize_message(data, DiagnosticArray))

    def _on_diagnostics_message(self, msg):
        if self._bag is not None:
            self._bag.write('/diagnostics', time.time_ns(), serialize_message(msg))
        self._on_diagnostics(msg)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            name = status.name.rsplit('/', 1)[-1]
            self.heartbeats[name] = (status.level, status.message, int(values.get('last_sample', -1)))
            self.statuses[name] = values
            self.heard[name] = time.monotonic()
            if values.get('final') == 'true':
                self.finals.add(name)

    def published(self):
        """``{topic: (published, republished)}`` summed over the nodes' latest counts."""
        totals = {}
        for values in self.statuses.values():
            for key, value in values.items():
                kind, _, topic = key.partition(' ')
                if kind in ('published', 'republished') and topic:
                    sent, resent = totals.get(topic, (0, 0))
                    totals[topic] = (sent + int(value), resent) if kind == 'published' else (sent, resent + int(value))
        return totals

    def behind(self, last):
        """The recorded topics that do not yet hold every sample through ``last``."""
        return [ledger for ledger in self.ledgers.values() if ledger.complete_through < last]


DISCOVERY_TIMEOUT_S = 60.0


def _wait_for_stages(plan, node, executor, processes, exit_codes):
    """Wait until every stage publishes its output topic; '' or the reason it did not."""
    deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
    waiting = [n for n in plan.nodes if n.role is not Role.PLANT]
    outcome = []

    def discovered():
        for launch in list(waiting):
            process = processes.get(launch.name)   # None: on the other host
            code = process.poll() if process is not None else None
            if code is not None:
                exit_codes[launch.name] = code
                outcome.append(f'{launch.stage} ({launch.name}) exited with status {code}')
                return True
            if node.count_publishers(stage_topic(launch)) > 0:
                waiting.remove(launch)
        if waiting and time.monotonic() > deadline:
            names = ', '.join(f'{n.stage} ({n.name})' for n in waiting)
            outcome.append(f'not up after {DISCOVERY_TIMEOUT_S:g} s: {names}')
        return bool(outcome) or not waiting

    spin_until(executor, discovered)
    return outcome[0] if outcome else ''


def _type_name(msg_type):
    """``pkg/msg/Name`` of a generated message class."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


def _silent_stage(plan, monitor, exit_codes, stalled_sample):
    """Name the first stage in data-flow order that did not deliver ``stalled_sample``."""
    for launch in plan.nodes:
        if launch.role is Role.PLANT:
            continue
        code = exit_codes.get(launch.name)
        if code is not None:
            return f'{launch.stage} ({launch.name}) exited with status {code}'
        beat = monitor.heartbeats.get(launch.name)
        if beat is None:
            return f'{launch.stage} ({launch.name}) never reported on /diagnostics'
        level, message, last = beat
        if last < stalled_sample:
            return f'{launch.stage} ({launch.name}) went silent after sample {last}: {message}'
    return 'every stage reported the sample; the coil command did not reach the plant'


def write_node_params(plan, launches, out_dir):
    """Write each node's params file to ``out_dir/params/<node>.yaml``; returns
    ``[(launch, params file)]`` and the directory for the logs (``out_dir/logs``, made)."""
    params_dir, logs_dir = os.path.join(out_dir, 'params'), os.path.join(out_dir, 'logs')
    os.makedirs(params_dir, exist_ok=True)
    os.makedirs(logs_dir, exist_ok=True)
    written = []
    for launch in launches:
        params_file = os.path.join(params_dir, f'{launch.name}.yaml')
        write_params_file(params_file, launch.name, node_parameters(plan, launch))
        written.append((launch, params_file))
    return written, logs_dir


def launch_commands(plan, launches, out_dir, composed):
    """The commands that start ``launches`` (by process name) and the directory for their logs
    (:func:`write_node_params`): one command per node, or with ``composed`` one ``container``
    command holding them all."""
    written, logs_dir = write_node_params(plan, launches, out_dir)
    if composed:
        return {'container': container_command([container_spec(*w) for w in written])}, logs_dir
    return {launch.name: node_command(launch, params_file) for launch, params_file in written}, logs_dir


def start_logged(commands, logs_dir, env, processes, logs):
    """Start every command of ``commands`` with its output in ``logs_dir/<name>.log``; the
    processes go into ``processes`` by name and the open log files into ``logs``."""
    for name, command in commands.items():
        log = open(os.path.join(logs_dir, f'{name}.log'), 'w', encoding='utf-8')
        logs.append(log)
        processes[name] = start_process(command, log, env)


def run_graph(plan, out_dir, progress=None, domain_id=None, composed=False, bag_path=None, nodes='all',
              live_port=None):
    """Run ``plan`` as a node graph; returns a :class:`GraphResult`.

    One process per node, or with ``composed`` every node in the runner's own process, on the
    monitor's lean executor (still one rclpy Node each, with its own name, parameters and topics:
    :class:`ComposedGraph`; the rig or control side of a split run, in one ``container`` process).
    With ``bag_path``
    every topic of the graph is recorded there as a rosbag2 MCAP bag; with ``live_port`` every
    topic is also served live to Foxglove on that port (:mod:`~maglev_bringup.live_view`).

    The run ends on content: once the plant has finished, the runner reads until it
    holds the plant's last sample on every recorded topic (else the run fails naming
    the topics and the missing samples), stops the other nodes (each publishes its
    final counts and flushes), and audits the record against those counts
    (:func:`~maglev_bringup.accounting.audit`): a shortfall, duplicate or gap is a failure.

    ``domain_id`` (default: ``ROS_DOMAIN_ID`` of the environment, else 0) is the
    DDS domain of the whole graph: two runs at once need different domains, or
    their nodes would hear each other.

    ``nodes='control'`` starts only the measurement, controller and allocation nodes here
    and runs with the plant and sensor models of :func:`run_rig` on another host (the
    same domain, discovery between the hosts set in the environment): the plant's end
    and exit status come from its final /diagnostics status.
    """
    plant_name = plan.plant().name
    in_process = composed and nodes == 'all'
    if in_process:
        written, logs_dir = write_node_params(plan, local_nodes(plan, nodes), out_dir)
        specs = [container_spec(*w) for w in written]
    else:
        commands, logs_dir = launch_commands(plan, local_nodes(plan, nodes), out_dir, composed)

    env = run_environment(domain_id)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env.get('ROS_DOMAIN_ID', '0') or 0))
    node = executor = bag = monitor = graph = plant = None
    processes, logs = {}, []
    exit_codes = {}
    failure = ''
    messages = {}
    start = time.monotonic()
    try:
        node = rclpy.create_node('maglev_run', namespace=NAMESPACE, context=context)
        executor = make_executor(context, logger=node.get_logger(), intra_process=in_process,
                                 profile=in_process and profiling())
        executor.add_node(node)
        live = live_view(live_port)
        bag = message_sink(BagWriterProcess(bag_path) if bag_path else None, live)
        monitor = GraphMonitor(node, plan, bag, in_process=in_process)

        # Every process at once (their start-up is most of a short run's wall time): the plant
        # re-sends sample 0 until the monitor holds it on every topic, so a stage that comes up
        # late still gets it; a stage that exits or never comes up fails the run.  Composed, the
        # nodes are built here, and the plant starts sample 0 once its truth readers are matched.
        if in_process:
            try:
                graph = plant = ComposedGraph(specs, context, executor,
                                              os.path.join(logs_dir, 'container.log'))
            except ConfigError as error:
                failure = f'invalid parameter {error}'
        else:
            start_logged(commands, logs_dir, env, processes, logs)
        if nodes != 'all':
            plant = RemotePlant(monitor, plant_name)
        elif not in_process:
            plant = processes[plant_name]
        if not in_process:
            failure = _wait_for_stages(plan, node, executor, processes, exit_codes)
        last = round(plan.duration_s * plan.control_rate_hz)

        def finished():
            if plant is None or plant.poll() is not None:
                return True
            for name, process in processes.items():
                if process is not plant and name not in exit_codes and process.poll() is not None:
                    exit_codes[name] = process.returncode
            if progress is not None:
                progress(monitor.last_truth, last)
            return bool(exit_codes)

        if not failure:
            (graph.spin_until if graph is not None else lambda until: spin_until(executor, until))(finished)
        if exit_codes and not failure:
            name, code = next(iter(exit_codes.items()))
            failure = f'{plan.node(name).stage} ({name}) exited with status {code}'
        plant_code = plant.wait() if plant is not None and not failure else None
        plant_status = 'the composed graph' if in_process else f'plant ({plant_name})'
        if isinstance(plant, RemotePlant) and plant.silent:
            failure = (f'the rig side went silent: plant ({plant_name}) not heard on /diagnostics for '
                       f'{REMOTE_SILENT_S:g} s (last sample {monitor.last_truth})')
        elif plant_code == EXIT_COMMAND_TIMEOUT:
            _wait_for_finals(executor, monitor, [plant_name])
            failure = 'lockstep stalled at sample %d: %s' % (
                monitor.last_truth, _silent_stage(plan, monitor, exit_codes, monitor.last_truth))
        elif plant_code in (EXIT_UNPHYSICAL, EXIT_RECORDER_TIMEOUT):
            _wait_for_finals(executor, monitor, [plant_name])
            failure = f'{plant_status} exited with status {plant_code}: {monitor.heartbeats.get(plant_name, ("", "?"))[1]}'
        elif graph is not None and graph.error:
            failure = f'a node of the composed graph raised {graph.error} (traceback in logs/container.log)'
        elif plant_code not in (0, EXIT_DIVERGED, None):   # diverged: a result, the record ends early
            failure = f'{plant_status} exited with status {plant_code}'
        if plant_code in (0, EXIT_DIVERGED):
            _wait_for_finals(executor, monitor, [plant_name])
            final_sample = monitor.heartbeats.get(plant_name, (0, '', monitor.last_truth))[2]
            failure = _read_to(executor, monitor, final_sample)
            if progress is not None:
                progress(monitor.last_truth, last)
            stop_processes(processes, executor)
            _wait_for_finals(executor, monitor, [n.name for n in plan.nodes])
            messages, problems = audit(monitor.ledgers.values(), final_sample, monitor.published())
            missing_counts = [n.name for n in plan.nodes if n.name not in monitor.finals]
            if missing_counts:
                problems.append(f'no final counts from {", ".join(missing_counts)}')
            if problems and not failure:
                failure = 'incomplete record: ' + '; '.join(problems)
    finally:
        stop_processes(processes, executor)
        if graph is not None:
            graph.destroy()
        wall = time.monotonic() - start
        if bag is not None:
            try:
                bag.close()
            except WriterError as error:
                failure = failure or str(error)
        for name, process in processes.items():
            exit_codes.setdefault(name, process.returncode)
        for log in logs:
            log.close()
        if executor is not None:
            executor.shutdown()
            write_callback_profile(executor)
        if node is not None:
            node.destroy_node()
        rclpy.shutdown(context=context)
    closed = monitor.closed_wall if monitor else None
    loop_wall = (monitor.last_truth_wall - closed) if closed is not None and monitor.last_truth_wall else 0.0
    startup = (closed - start) if closed is not None else None
    return GraphResult(record=monitor.record if monitor else None, completed=not failure, failure=failure,
                       wall_time_s=wall, loop_wall_time_s=loop_wall, node_exit_codes=exit_codes,
                       messages=messages, startup_s=startup)


def _read_to(executor, monitor, last, timeout_s=CONTENT_TIMEOUT_S):
    """Spin until the monitor holds every sample through ``last`` on every recorded topic; '' or the
    failure naming what is still missing after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    spin_until(executor, lambda: not monitor.behind(last) or time.monotonic() > deadline)
    behind = monitor.behind(last)
    if not behind:
        return ''
    return 'incomplete record: ' + '; '.join(
        f'{ledger.topic}: samples {", ".join(f"{a}-{b}" for a, b in ledger.missing(last)[:4])} not received '
        f'within {timeout_s:g} s of the end' for ledger in behind)


def _wait_for_finals(executor, monitor, names, timeout_s=FINALS_TIMEOUT_S):
    """Spin until the final status of every node in ``names`` has arrived (or ``timeout_s``)."""
    deadline = time.monotonic() + timeout_s
    spin_until(executor, lambda: set(names) <= monitor.finals or time.monotonic() > deadline)


@dataclass
class RigResult:
    """Outcome of :func:`run_rig`."""

    plant_exit: int           # the plant's (or the rig container's) exit status
    node_exit_codes: dict
    failure: str
    wall_time_s: float


def run_rig(plan, out_dir, domain_id=None, composed=False, progress=None):
    """The rig side of a run split across two hosts (``maglev run --nodes rig``): the plan's plant
    and sensor-model nodes, one process each or in one container, in lockstep with the control
    side's :func:`run_graph` (``nodes='control'``) on another host in the same DDS domain.

    Ends when the plant ends (it finishes the scenario, or fails on its own time-outs when the
    control side does not answer): once its final /diagnostics status is out the processes have
    :data:`RIG_ENDING_S` to end by themselves, then they are stopped (the sensor models publish
    their final counts for the control side's audit as they stop); the plant's exit status is
    the one its final status reports.  The record, metrics and bag are the control
    side's.
    """
    commands, logs_dir = launch_commands(plan, local_nodes(plan, 'rig'), out_dir, composed)
    env = run_environment(domain_id)
    processes, logs, exit_codes, failure = {}, [], {}, ''
    start = time.monotonic()
    plant_name = 'container' if composed else plan.plant().name
    # The plant's final status says that it has ended and how; its process (or the rig's container)
    # then has RIG_ENDING_S to exit by itself before it is stopped.
    final, early = {}, []
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env.get('ROS_DOMAIN_ID', '0') or 0))
    node = rclpy.create_node('maglev_rig', namespace=NAMESPACE, context=context)
    executor = make_executor(context, logger=node.get_logger())
    executor.add_node(node)

    def on_diagnostics(msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.rsplit('/', 1)[-1] == plan.plant().name and values.get('final') == 'true':
                final.setdefault('exit_status', int(values.get('exit_status', 0)))
                final.setdefault('at', time.monotonic())
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 100)
    try:
        start_logged(commands, logs_dir, env, processes, logs)
        plant = processes[plant_name]

        def ended():
            if plant.poll() is not None or ('at' in final and time.monotonic() - final['at'] > RIG_ENDING_S):
                return True
            early[:] = [n for n, p in processes.items() if p is not plant and p.poll() is not None]
            if early and 'at' not in final:
                return True
            if progress is not None:
                progress(time.monotonic() - start)
            return False
        spin_until(executor, ended)
        if early and 'at' not in final:
            failure = f'{plan.node(early[0]).stage} ({early[0]}) exited with status {processes[early[0]].returncode}'
    finally:
        stop_processes(processes, executor)
        for name, process in processes.items():
            exit_codes[name] = process.returncode
        for log in logs:
            log.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    plant_exit = final.get('exit_status', exit_codes.get(plant_name))
    if not failure and plant_exit not in (0, EXIT_DIVERGED):
        failure = f'plant ({plant_name}) exited with status {plant_exit} (logs/{plant_name}.log)'
    return RigResult(plant_exit=plant_exit, node_exit_codes=exit_codes, failure=failure,
                     wall_time_s=time.monotonic() - start)
