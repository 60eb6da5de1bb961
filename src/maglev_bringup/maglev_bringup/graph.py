"""Run a compiled scenario as a ROS 2 node graph, one process per node.

:func:`run_graph` writes one ROS params file per node, starts every node
executable with ``--ros-args --params-file`` in namespace ``/maglev`` with
``use_sim_time``, records the graph's topics in a monitor node of its own,
waits for the plant to finish, and stops everything with SIGINT (then
SIGTERM, then SIGKILL).  If the lockstep stalls, the stage that went silent is
named from the nodes' /diagnostics heartbeats and from which processes died.
"""

import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import rclpy
import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_prefix
from diagnostic_msgs.msg import DiagnosticArray
from maglev_msgs.msg import CoilCommand, DofEffort, DofState, PlantTruth, SensorSample
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock

from maglev_common.executor import make_executor, spin_until
from maglev_common.node import SAMPLE_QOS
from maglev_plant.plant_node import EXIT_COMMAND_TIMEOUT, EXIT_DIVERGED

from .bag import BagWriter
from .record import RecordBuilder, RunRecord
from .scenario import NodeLaunch

NAMESPACE = '/maglev'
STOP_GRACE_S = 5.0
PR_SET_PDEATHSIG = 1


@dataclass
class GraphResult:
    """Outcome of :func:`run_graph`."""

    record: RunRecord
    completed: bool
    failure: str
    wall_time_s: float
    loop_wall_time_s: float   # from the first truth sample's arrival to the last's (samples - 1 periods)
    node_exit_codes: dict


def executable_path(package, executable):
    """Installed console script ``<prefix>/lib/<package>/<executable>`` (where ros2 run looks)."""
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise RuntimeError(f'package {package!r} is not built or not sourced: run ./setup.sh and '
                           f'source ./env.sh') from None
    return os.path.join(prefix, 'lib', package, executable)


def write_params_file(path, node_name, parameters):
    """Write a standard ROS 2 params file for ``/maglev/<node_name>``.

    Empty lists are left out: ROS params files cannot carry an empty sequence,
    and the nodes default those parameters to empty.
    """
    values = {k: v for k, v in parameters.items() if not (isinstance(v, list) and not v)}
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump({f'{NAMESPACE}/{node_name}': {'ros__parameters': values}}, stream,
                       sort_keys=True)


class GraphMonitor:
    """Subscribes raw to the graph's topics, records them to a bag, and fills a :class:`RunRecord`.

    With a ``bag`` every topic of the graph is taken and written to it exactly as
    received, else only the topics of the record and /diagnostics; the ones
    the metrics need are also deserialised into the record by sample
    (:class:`~maglev_bringup.record.RecordBuilder`, which the report also uses on bags).
    """

    def __init__(self, node, plan, bag=None):
        self.builder = RecordBuilder(plan.dofs, plan.gaps, plan.controlled, NAMESPACE)
        self.record = self.builder.record
        self.heartbeats = {}
        self.first_truth_wall = self.last_truth_wall = None   # time.monotonic() of their arrival
        self._bag = bag
        self._clock = node.get_clock()
        types = {f'{NAMESPACE}/truth': PlantTruth, f'{NAMESPACE}/dof_state': DofState,
                 f'{NAMESPACE}/gap_state': DofState, f'{NAMESPACE}/coil_command': CoilCommand,
                 '/diagnostics': DiagnosticArray}
        types.update({f'{NAMESPACE}/{dof}/effort': DofEffort for dof in plan.controlled})
        if bag is not None:
            # Only the bag needs these: a topic nobody outside a container reads is not published
            # on DDS at all (maglev_common.executor), so without a bag they cost nothing.
            types['/clock'] = Clock
            types.update({f'{NAMESPACE}/{topic}': SensorSample for topic in plan.sensor_topics})
        handlers = dict(self.builder.handlers, **{'/diagnostics': self._on_diagnostics,
                                                  f'{NAMESPACE}/truth': self._on_truth})
        for topic, msg_type in types.items():
            if bag is not None:
                bag.add_topic(topic, _type_name(msg_type))
            node.create_subscription(msg_type, topic, self._raw_callback(topic, msg_type, handlers.get(topic)),
                                     SAMPLE_QOS, raw=True)

    @property
    def last_truth(self):
        """Highest truth sample received."""
        return self.builder.last_truth

    def _raw_callback(self, topic, msg_type, handler):
        bag, clock = self._bag, self._clock

        def on_raw(data):
            if bag is not None:
                bag.write(topic, clock.now().nanoseconds, data)
            if handler is not None:
                handler(deserialize_message(data, msg_type))
        return on_raw

    def _on_truth(self, msg):
        self.last_truth_wall = time.monotonic()
        if self.first_truth_wall is None:
            self.first_truth_wall = self.last_truth_wall
        self.builder.on_truth(msg)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            self.heartbeats[status.name.rsplit('/', 1)[-1]] = (status.level, status.message,
                                                               int(values.get('last_sample', -1)))


STAGE_TOPICS = {'gap_sensor_node': 'gap_sensors/volts', 'accelerometer_node': 'accelerometers/volts',
                'barrier_sensor_node': 'position_sensors/volts', 'hall_sensor_node': 'position_sensors/volts',
                'position_measurement_node': 'gap_state',
                'measurement_node': 'gap_state', 'allocation_node': 'coil_command'}
DISCOVERY_TIMEOUT_S = 60.0
MATCH_SETTLE_S = 0.5
COMPOSED_SETTLE_S = 1.0  # composed: let the monitor match every topic before sample 0


def _stage_topic(launch):
    if launch.name in STAGE_TOPICS:
        return f'{NAMESPACE}/{STAGE_TOPICS[launch.name]}'
    return f"{NAMESPACE}/{launch.parameters['dof']}/effort"


def _wait_for_stages(plan, node, executor, processes, exit_codes):
    """Wait until every stage publishes its output topic; '' or the reason it did not."""
    deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
    waiting = list(plan.nodes[1:])
    outcome = []

    def discovered():
        for launch in list(waiting):
            code = processes[launch.name].poll()
            if code is not None:
                exit_codes[launch.name] = code
                outcome.append(f'{launch.stage} ({launch.name}) exited with status {code}')
                return True
            if node.count_publishers(_stage_topic(launch)) > 0:
                waiting.remove(launch)
        if waiting and time.monotonic() > deadline:
            names = ', '.join(f'{n.stage} ({n.name})' for n in waiting)
            outcome.append(f'not up after {DISCOVERY_TIMEOUT_S:g} s: {names}')
        return bool(outcome) or not waiting

    spin_until(executor, discovered)
    if not outcome:
        _spin_for(executor, MATCH_SETTLE_S)
    return outcome[0] if outcome else ''


def _spin_for(executor, seconds):
    end = time.monotonic() + seconds
    spin_until(executor, lambda: time.monotonic() >= end)


def _type_name(msg_type):
    """``pkg/msg/Name`` of a generated message class."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


def _silent_stage(plan, monitor, exit_codes, stalled_sample):
    """Name the first stage in data-flow order that did not deliver ``stalled_sample``."""
    for launch in plan.nodes[1:]:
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


def run_graph(plan, out_dir, progress=None, domain_id=None, composed=False, bag_path=None):
    """Run ``plan`` as a node graph; returns a :class:`GraphResult`.

    One process per node, or with ``composed`` every node in one ``container``
    process on one lean executor (still one rclpy Node each).  With ``bag_path``
    every topic of the graph is recorded there as a rosbag2 MCAP bag.

    ``domain_id`` (default: ``ROS_DOMAIN_ID`` of the environment, else 0) is the
    DDS domain of the whole graph: two runs at once need different domains, or
    their nodes would hear each other.
    """
    params_dir = os.path.join(out_dir, 'params')
    logs_dir = os.path.join(out_dir, 'logs')
    os.makedirs(params_dir, exist_ok=True)
    os.makedirs(logs_dir, exist_ok=True)
    commands = {}
    container_args = [executable_path('maglev_bringup', 'container'), '--namespace', NAMESPACE]
    for launch in plan.nodes:
        params_file = os.path.join(params_dir, f'{launch.name}.yaml')
        parameters = dict(launch.parameters)
        if launch.name == 'plant_node':
            parameters['wait_for_subscribers'] = len(plan.sensor_topics) + 1   # sensor models + the monitor
            parameters['start_settle_s'] = COMPOSED_SETTLE_S if composed else 0.0
        write_params_file(params_file, launch.name, parameters)
        commands[launch.name] = [executable_path(launch.package, launch.executable), '--ros-args',
                                 '-r', f'__node:={launch.name}', '-r', f'__ns:={NAMESPACE}',
                                 '--params-file', params_file, '-p', 'use_sim_time:=true']
        container_args += ['--node', f'{launch.package}/{launch.executable}:{launch.name}:{params_file}']

    env = dict(os.environ)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env.get('ROS_DOMAIN_ID', '0') or 0))
    node = executor = bag = None
    processes, logs = {}, []
    exit_codes = {}
    failure = ''
    start = time.monotonic()
    try:
        node = rclpy.create_node('maglev_run', namespace=NAMESPACE, context=context)
        executor = make_executor(context, logger=node.get_logger())
        executor.add_node(node)
        bag = BagWriter(bag_path) if bag_path else None
        monitor = GraphMonitor(node, plan, bag)

        def launch_node(launch):
            log = open(os.path.join(logs_dir, f'{launch.name}.log'), 'w', encoding='utf-8')
            logs.append(log)
            processes[launch.name] = subprocess.Popen(commands[launch.name], stdout=log, env=env,
                                                      stderr=subprocess.STDOUT, start_new_session=True,
                                                      preexec_fn=_die_with_parent)

        if composed:
            # One process for all nodes; the plant starts sample 0 once its truth
            # readers are matched and the rest has had COMPOSED_SETTLE_S to match.
            commands['container'] = container_args
            launch_node(NodeLaunch('container', 'maglev_bringup', 'container', 'container', {}))
            plant = processes['container']
        else:
            # Stages first; the plant, which starts the clock and the lockstep, once
            # every stage's output topic is discovered, so the monitor misses nothing.
            for launch in plan.nodes[1:]:
                launch_node(launch)
            failure = _wait_for_stages(plan, node, executor, processes, exit_codes)
            if not failure:
                launch_node(plan.nodes[0])
            plant = processes.get('plant_node')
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
            spin_until(executor, finished)
        if exit_codes and not failure:
            name, code = next(iter(exit_codes.items()))
            failure = f'{plan.node(name).stage} ({name}) exited with status {code}'
        plant_code = plant.wait() if plant is not None and not failure else None
        # Collect what is still in flight and the last heartbeats.
        _spin_for(executor, 1.5 if plant_code else 0.5)
        if plant_code == EXIT_COMMAND_TIMEOUT:
            failure = 'lockstep stalled at sample %d: %s' % (
                monitor.last_truth, _silent_stage(plan, monitor, exit_codes, monitor.last_truth))
        elif plant_code == EXIT_DIVERGED:
            pass  # a result: the record ends early and the metrics say unstable
        elif plant_code not in (0, None):
            who = 'container (all nodes)' if composed else 'plant (plant_node)'
            failure = f'{who} exited with status {plant_code}'
    finally:
        _stop(processes)
        wall = time.monotonic() - start
        if bag is not None:
            bag.close()
        for name, process in processes.items():
            exit_codes.setdefault(name, process.returncode)
        for log in logs:
            log.close()
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.shutdown(context=context)
    loop_wall = (monitor.last_truth_wall - monitor.first_truth_wall) if monitor.first_truth_wall else 0.0
    return GraphResult(record=monitor.record, completed=not failure, failure=failure,
                       wall_time_s=wall, loop_wall_time_s=loop_wall, node_exit_codes=exit_codes)


def _die_with_parent():
    """In the child: get SIGTERM when the runner dies, however it dies (Linux prctl)."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def _stop(processes):
    """SIGINT every running node, then SIGTERM, then SIGKILL after the grace time."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        running = [p for p in processes.values() if p.poll() is None]
        if not running:
            return
        for process in running:
            try:
                os.killpg(process.pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + STOP_GRACE_S
        for process in running:
            try:
                process.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    if any(p.poll() is None for p in processes.values()):
        print('warning: some node processes did not stop', file=sys.stderr)
