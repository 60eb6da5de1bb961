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

from diagnostic_msgs.msg import DiagnosticArray

from maglev_bringup.analysis.accounting import audit
from maglev_bringup.analysis.bag import BagWriterProcess
from maglev_bringup.compile.plan import Role
from maglev_bringup.nodes.container import node_factory
from maglev_bringup.nodes.monitor import LockstepRecord, NodeStatuses
from maglev_bringup.simulate.record import RunRecord
from maglev_common.executor import spin_until
from maglev_common.node import StopNode, profiling
from maglev_common.topics import DIAGNOSTICS, NAMESPACE
from maglev_common.validation import ConfigError
from maglev_plant.plant_node import EXIT_COMMAND_TIMEOUT, EXIT_DIVERGED, EXIT_RECORDER_TIMEOUT, EXIT_UNPHYSICAL

from .launcher import container_spec, launch_commands, local_nodes, stage_topic, write_node_params
from .live_view import live_view, message_sink
from .session import FINALS_TIMEOUT_S, RunSession, close_bag

#: Wall time allowed, after the plant finished, for the last samples.
CONTENT_TIMEOUT_S = 10.0
#: A plant on another host that is not heard on /diagnostics this long (it reports every second)
#: has gone: the control side's run fails instead of waiting.
REMOTE_SILENT_S = 10.0
#: Wall time the rig side's processes have, after the plant's final status, to end by themselves
#: (their shutdown flush waits up to 5 s for readers on the other host) before they are stopped.
RIG_ENDING_S = 10.0


class RemotePlant:
    """The plant of a ``--nodes control`` run, on the rig's host: it has ended when its final status
    (with its exit status) arrives, or gone when it is not heard for :data:`REMOTE_SILENT_S`."""

    def __init__(self, statuses, name):
        self.statuses, self.name = statuses, name
        self.since = time.monotonic()
        self.silent = False

    def poll(self):
        """The plant's exit status once it has ended, else None."""
        if self.name in self.statuses.finals:
            return int(self.statuses.statuses[self.name].get('exit_status', 0))
        heard = self.statuses.heard.get(self.name, self.since)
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


DISCOVERY_TIMEOUT_S = 60.0


def _wait_for_stages(plan, session, exit_codes):
    """Wait until every stage publishes its output topic; '' or the reason it did not."""
    deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
    waiting = [n for n in plan.nodes if n.role is not Role.PLANT]
    outcome = []

    def discovered():
        for launch in list(waiting):
            process = session.processes.get(launch.name)   # None: on the other host
            code = process.poll() if process is not None else None
            if code is not None:
                exit_codes[launch.name] = code
                outcome.append(f'{launch.stage} ({launch.name}) exited with status {code}')
                return True
            if session.node.count_publishers(stage_topic(launch)) > 0:
                waiting.remove(launch)
        if waiting and time.monotonic() > deadline:
            names = ', '.join(f'{n.stage} ({n.name})' for n in waiting)
            outcome.append(f'not up after {DISCOVERY_TIMEOUT_S:g} s: {names}')
        return bool(outcome) or not waiting

    session.spin_until(discovered)
    return outcome[0] if outcome else ''


def _silent_stage(plan, statuses, exit_codes, stalled_sample):
    """Name the first stage in data-flow order that did not deliver ``stalled_sample``."""
    for launch in plan.nodes:
        if launch.role is Role.PLANT:
            continue
        code = exit_codes.get(launch.name)
        if code is not None:
            return f'{launch.stage} ({launch.name}) exited with status {code}'
        beat = statuses.heartbeats.get(launch.name)
        if beat is None:
            return f'{launch.stage} ({launch.name}) never reported on /diagnostics'
        level, message, last = beat
        if last < stalled_sample:
            return f'{launch.stage} ({launch.name}) went silent after sample {last}: {message}'
    return 'every stage reported the sample; the coil command did not reach the plant'


def run_graph(plan, out_dir, progress=None, domain_id=None, composed=False, bag_path=None, nodes='all',
              live_port=None):
    """Run ``plan`` as a node graph; returns a :class:`GraphResult`.

    One process per node, or with ``composed`` every node in the runner's own process, on the
    monitor's lean executor (still one rclpy Node each, with its own name, parameters and topics:
    :class:`ComposedGraph`; the rig or control side of a split run, in one ``container`` process).
    With ``bag_path``
    every topic of the graph is recorded there as a rosbag2 MCAP bag; with ``live_port`` every
    topic is also served live to Foxglove on that port (:mod:`~maglev_bringup.run.live_view`).

    The run ends on content: once the plant has finished, the runner reads until it
    holds the plant's last sample on every recorded topic (else the run fails naming
    the topics and the missing samples), stops the other nodes (each publishes its
    final counts and flushes), and audits the record against those counts
    (:func:`~maglev_bringup.analysis.accounting.audit`): a shortfall, duplicate or gap is a failure.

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
    failure, messages, exit_codes, ended = '', {}, {}, {}
    start = time.monotonic()
    with RunSession('maglev_run', domain_id, intra_process=in_process,
                    profile=in_process and profiling()) as session:
        executor = session.executor
        live = live_view(live_port)
        bag = message_sink(BagWriterProcess(bag_path) if bag_path else None, live)
        if bag is not None:
            session.on_close(lambda: close_bag(bag))

        def run_ended():   # the run's wall time: to its processes' and nodes' end, the bag's close aside
            ended['wall'] = time.monotonic()
            return ''
        session.on_close(run_ended)
        recorder = LockstepRecord(session.node, plan, bag, in_process=in_process)
        statuses = NodeStatuses(session.node, bag, in_process=in_process)
        graph = plant = None

        # Every process at once (their start-up is most of a short run's wall time): the plant
        # re-sends sample 0 until the monitor holds it on every topic, so a stage that comes up
        # late still gets it; a stage that exits or never comes up fails the run.  Composed, the
        # nodes are built here, and the plant starts sample 0 once its truth readers are matched.
        if in_process:
            try:
                graph = plant = ComposedGraph(specs, session.context, executor,
                                              os.path.join(logs_dir, 'container.log'))
                session.on_close(lambda: graph.destroy() or '')
            except ConfigError as error:
                failure = f'invalid parameter {error}'
        else:
            session.start(commands, logs_dir)
        if nodes != 'all':
            plant = RemotePlant(statuses, plant_name)
        elif not in_process:
            plant = session.processes[plant_name]
        if not in_process:
            failure = _wait_for_stages(plan, session, exit_codes)
        last = round(plan.duration_s * plan.control_rate_hz)

        def finished():
            if plant is None or plant.poll() is not None:
                return True
            for name, code in session.exited().items():
                if session.processes[name] is not plant:
                    exit_codes.setdefault(name, code)
            if progress is not None:
                progress(recorder.last_truth, last)
            return bool(exit_codes)

        if not failure:
            (graph.spin_until if graph is not None else session.spin_until)(finished)
        if exit_codes and not failure:
            name, code = next(iter(exit_codes.items()))
            failure = f'{plan.node(name).stage} ({name}) exited with status {code}'
        plant_code = plant.wait() if plant is not None and not failure else None
        plant_status = 'the composed graph' if in_process else f'plant ({plant_name})'
        if isinstance(plant, RemotePlant) and plant.silent:
            failure = (f'the rig side went silent: plant ({plant_name}) not heard on /diagnostics for '
                       f'{REMOTE_SILENT_S:g} s (last sample {recorder.last_truth})')
        elif plant_code == EXIT_COMMAND_TIMEOUT:
            _wait_for_finals(session, statuses, [plant_name])
            failure = 'lockstep stalled at sample %d: %s' % (
                recorder.last_truth, _silent_stage(plan, statuses, exit_codes, recorder.last_truth))
        elif plant_code in (EXIT_UNPHYSICAL, EXIT_RECORDER_TIMEOUT):
            _wait_for_finals(session, statuses, [plant_name])
            failure = f'{plant_status} exited with status {plant_code}: {statuses.heartbeats.get(plant_name, ("", "?"))[1]}'
        elif graph is not None and graph.error:
            failure = f'a node of the composed graph raised {graph.error} (traceback in logs/container.log)'
        elif plant_code not in (0, EXIT_DIVERGED, None):   # diverged: a result, the record ends early
            failure = f'{plant_status} exited with status {plant_code}'
        if plant_code in (0, EXIT_DIVERGED):
            _wait_for_finals(session, statuses, [plant_name])
            final_sample = statuses.heartbeats.get(plant_name, (0, '', recorder.last_truth))[2]
            failure = _read_to(session, recorder, final_sample)
            if progress is not None:
                progress(recorder.last_truth, last)
            session.stop()
            _wait_for_finals(session, statuses, [n.name for n in plan.nodes])
            messages, problems = audit(recorder.ledgers.values(), final_sample, statuses.published())
            missing_counts = [n.name for n in plan.nodes if n.name not in statuses.finals]
            if missing_counts:
                problems.append(f'no final counts from {", ".join(missing_counts)}')
            if problems and not failure:
                failure = 'incomplete record: ' + '; '.join(problems)
    failure = failure or session.close_failure
    exit_codes = dict(session.exit_codes(), **exit_codes)
    closed = recorder.closed_wall
    loop_wall = (recorder.last_truth_wall - closed) if closed is not None and recorder.last_truth_wall else 0.0
    startup = (closed - start) if closed is not None else None
    return GraphResult(record=recorder.record, completed=not failure, failure=failure,
                       wall_time_s=ended['wall'] - start, loop_wall_time_s=loop_wall, node_exit_codes=exit_codes,
                       messages=messages, startup_s=startup)


def _read_to(session, recorder, last, timeout_s=CONTENT_TIMEOUT_S):
    """Spin until ``recorder`` holds every sample through ``last`` on every recorded topic; '' or the
    failure naming what is still missing after ``timeout_s``."""
    session.spin_until(lambda: not recorder.behind(last), timeout_s)
    behind = recorder.behind(last)
    if not behind:
        return ''
    return 'incomplete record: ' + '; '.join(
        f'{ledger.topic}: samples {", ".join(f"{a}-{b}" for a, b in ledger.missing(last)[:4])} not received '
        f'within {timeout_s:g} s of the end' for ledger in behind)


def _wait_for_finals(session, statuses, names, timeout_s=FINALS_TIMEOUT_S):
    """Spin until the final status of every node in ``names`` has arrived (or ``timeout_s``)."""
    session.spin_until(lambda: set(names) <= statuses.finals, timeout_s)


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
    failure = ''
    start = time.monotonic()
    plant_name = 'container' if composed else plan.plant().name
    # The plant's final status says that it has ended and how; its process (or the rig's container)
    # then has RIG_ENDING_S to exit by itself before it is stopped.
    final, early = {}, []
    with RunSession('maglev_rig', domain_id) as session:
        def on_diagnostics(msg):
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                if status.name.rsplit('/', 1)[-1] == plan.plant().name and values.get('final') == 'true':
                    final.setdefault('exit_status', int(values.get('exit_status', 0)))
                    final.setdefault('at', time.monotonic())
        session.node.create_subscription(DiagnosticArray, DIAGNOSTICS, on_diagnostics, 100)
        session.start(commands, logs_dir)
        plant = session.processes[plant_name]

        def ended():
            if plant.poll() is not None or ('at' in final and time.monotonic() - final['at'] > RIG_ENDING_S):
                return True
            early[:] = [n for n in session.exited() if n != plant_name]
            if early and 'at' not in final:
                return True
            if progress is not None:
                progress(time.monotonic() - start)
            return False
        session.spin_until(ended)
        if early and 'at' not in final:
            name = early[0]
            failure = f'{plan.node(name).stage} ({name}) exited with status {session.processes[name].returncode}'
        session.stop()
        exit_codes = session.exit_codes()
    plant_exit = final.get('exit_status', exit_codes.get(plant_name))
    if not failure and plant_exit not in (0, EXIT_DIVERGED):
        failure = f'plant ({plant_name}) exited with status {plant_exit} (logs/{plant_name}.log)'
    return RigResult(plant_exit=plant_exit, node_exit_codes=exit_codes, failure=failure,
                     wall_time_s=time.monotonic() - start)
