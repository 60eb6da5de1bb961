"""The vehicle graph's process shape with no physics: what one process per node costs by itself.

Ten processes, one per node of ``costa_sensor_offset`` (plant, two sensor models,
measurement, four controllers, allocation, plus the runner's monitor), exchange the
graph's messages on the graph's topics with the graph's QoS and ``use_sim_time``
(every node takes /clock, as often as the plant publishes it at 1 kHz), in lockstep, but
compute nothing: a stage publishes its output as soon as it holds every input of a sample,
built as the stages build theirs.  Its samples per second bound what the graph can reach
one process per node on this machine with this executor, and ``maglev bench`` prints it
beside the graph's figure.

``python -m maglev_bringup.studies.shape_bench`` prints that rate, and that of the composed shape (the nine
graph nodes and the monitor in one process, as ``maglev run --composed`` runs them), for each executor
(``lean``: :class:`~maglev_common.executor.LeanExecutor`; ``events``:
``rclpy.experimental.EventsExecutor``; ``stock``: ``SingleThreadedExecutor``).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

from maglev_common.coordinates import VEHICLE_DOFS
from maglev_common.topics import CLOCK, NAMESPACE

SAMPLES = 2000
DOFS = VEHICLE_DOFS
#: (node, inputs, outputs) with topics relative to the namespace; the plant closes the loop.
STAGES = (
    ('gap_sensor_node', ('truth',), ('gap_sensors/volts',)),
    ('accelerometer_node', ('truth',), ('accelerometers/volts',)),
    ('measurement_node', ('gap_sensors/volts', 'accelerometers/volts'), ('dof_state', 'gap_state')),
    *((f'{dof}_rlq', ('dof_state',), (f'{dof}/effort',)) for dof in DOFS),
    ('allocation_node', (*(f'{dof}/effort' for dof in DOFS), 'gap_state'), ('coil_command',)),
    ('monitor', ('truth', 'dof_state', 'gap_state', 'coil_command', *(f'{dof}/effort' for dof in DOFS)), ()),
)
EXECUTORS = ('lean', 'events', 'stock')
RUN_TIMEOUT_S = 120.0


def _types():
    from maglev_msgs.msg import CoilCommand, DofEffort, DofState, PlantTruth, SensorSample
    types = {'truth': PlantTruth, 'gap_sensors/volts': SensorSample, 'accelerometers/volts': SensorSample,
             'dof_state': DofState, 'gap_state': DofState, 'coil_command': CoilCommand}
    types.update({f'{dof}/effort': DofEffort for dof in DOFS})
    return types


_VALUES = {'sequence<double>': [0.0] * 4, 'sequence<string>': ['a', 'b', 'c', 'd'],
           'sequence<boolean>': [False] * 4, 'double': 0.0, 'string': 'a', 'boolean': False}
_BUILDERS = {}


def _message(msg_type, sample, header=None):
    """A message of the graph's size (four values per array) for ``sample``, built as the graph's stages
    build theirs (:class:`~maglev_common.messages.MessageBuilder`)."""
    if msg_type not in _BUILDERS:
        from std_msgs.msg import Header

        from maglev_common.messages import MessageBuilder
        values = {field: _VALUES[kind] for field, kind in msg_type.get_fields_and_field_types().items()
                  if field not in ('header', 'sample')}
        _BUILDERS[msg_type] = (MessageBuilder(msg_type), values, Header)
    build, values, header_type = _BUILDERS[msg_type]
    return build(header=header if header is not None else header_type(), sample=sample, **values)


def _clock_every():
    """Samples between two /clock messages of the graph at the shape's 1 kHz (the plant's default
    ``clock_period_s``)."""
    from maglev_plant.config import LOCKSTEP_PARAMETERS
    period = next(spec.default for spec in LOCKSTEP_PARAMETERS if spec.name == 'clock_period_s')
    return max(1, round(period * 1000))


def _node(name, inputs, outputs, plant):
    """The relay (or, with ``plant``, the loop's source) as an rclpy node."""
    from builtin_interfaces.msg import Time
    from rclpy.clock import Clock as SteadyClock, ClockType
    from rclpy.node import Node
    from rclpy.task import Future
    from rosgraph_msgs.msg import Clock

    from maglev_common.node import CLOCK_QOS, SAMPLE_QOS
    types = _types()
    clock_every = _clock_every()

    class Relay(Node):
        def __init__(self):
            super().__init__(name, namespace=NAMESPACE)
            self.outputs = [(self.create_publisher(types[t], t, SAMPLE_QOS), types[t]) for t in outputs]
            self.held = {}
            self.done = Future()
            for topic in inputs:
                self.create_subscription(types[topic], topic, self._input(topic), SAMPLE_QOS)
            if plant:
                self.clock = self.create_publisher(Clock, CLOCK, CLOCK_QOS)
                self.k, self.first = 0, None
                self.create_timer(0.2, self._start, clock=SteadyClock(clock_type=ClockType.STEADY_TIME))

        def _input(self, topic):
            def on_message(msg):
                if plant:
                    self._on_command(msg)
                    return
                got = self.held.setdefault(msg.sample, set())
                got.add(topic)
                if len(got) == len(inputs):
                    del self.held[msg.sample]
                    for publisher, msg_type in self.outputs:
                        publisher.publish(_message(msg_type, msg.sample, msg.header))
            return on_message

        def _publish(self):
            stamp = Time(sec=self.k // 1000, nanosec=(self.k % 1000) * 1_000_000)
            if self.k % clock_every == 0:
                self.clock.publish(Clock(clock=stamp))
            truth = _message(types['truth'], self.k)
            truth.header.stamp = stamp
            self.outputs[0][0].publish(truth)

        def _start(self):
            if self.k == 0 and self.outputs[0][0].get_subscription_count() >= 3:
                self._publish()     # re-sent until sample 0's command arrives

        def _on_command(self, msg):
            if msg.sample != self.k:
                return
            if self.k == 1:
                self.first = time.monotonic()
            if self.k == SAMPLES:
                rate = (SAMPLES - 1) / (time.monotonic() - self.first)
                print(f'{rate:.1f}', flush=True)
                self.done.set_result(rate)
                return
            self.k += 1
            self._publish()
    return Relay()


def _serve(names, executor_kind):
    """Spin the nodes ``names`` (comma-separated; the plant among them ends the process) in this process."""
    import rclpy

    from maglev_common.executor import LeanExecutor, make_executor
    rclpy.init(args=['--ros-args', '-p', 'use_sim_time:=true'])
    nodes = []
    for name in names.split(','):
        if name == 'plant_node':
            nodes.append(_node(name, ('coil_command',), ('truth',), True))
        else:
            _, inputs, outputs = next(stage for stage in STAGES if stage[0] == name)
            nodes.append(_node(name, inputs, outputs, False))
    done = nodes[0].done   # the plant's, when it is here: it comes first
    if executor_kind == 'lean':
        executor = make_executor(intra_process=len(nodes) > 1)
    elif executor_kind == 'events':
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()
    for node in nodes:
        executor.add_node(node)
    if isinstance(executor, LeanExecutor):
        executor.spin(until=done.done)
    elif executor_kind == 'events':
        # Its spin() and spin_until_future_complete() forwarded nothing in this shape (processes of
        # their own, rclpy 7.1.6): BENCHMARKS.md; spin_once does deliver.
        while not done.done():
            executor.spin_once(timeout_sec=0.1)
    else:
        executor.spin_until_future_complete(done)


def measure(executor_kind='lean', composed=False, domain_id=None):
    """Samples per second of the shape with ``executor_kind`` over :data:`SAMPLES` lockstep samples: one
    process per node, or ``composed`` (every node and the monitor in one process)."""
    from maglev_bringup.run.launcher import stop_processes  # not in the relays' processes, which import this module
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id if domain_id is not None else
                               90 + 2 * EXECUTORS.index(executor_kind) + int(composed))
    command = [sys.executable, '-m', 'maglev_bringup.studies.shape_bench', '--serve']
    stages = [name for name, _, _ in STAGES if name != 'monitor']
    # The plant's process (first) prints the rate; composed, it holds every stage and the monitor too.
    plant_group, others = (['plant_node,' + ','.join(stages + ['monitor'])], []) if composed else \
        (['plant_node'], stages + ['monitor'])
    relays = [subprocess.Popen(command + [group, executor_kind], env=env, start_new_session=True,
                               stdout=subprocess.DEVNULL) for group in others]
    plant_group = plant_group[0]
    try:
        with tempfile.TemporaryFile('w+') as out:
            plant = subprocess.Popen(command + [plant_group, executor_kind], env=env, stdout=out,
                                     start_new_session=True)
            try:
                plant.wait(timeout=RUN_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                relays.append(plant)
                raise RuntimeError(f'the {executor_kind} shape bench did not finish within '
                                   f'{RUN_TIMEOUT_S:g} s') from None
            out.seek(0)
            text = out.read().strip()
        if plant.returncode != 0 or not text:
            raise RuntimeError(f'the {executor_kind} shape bench failed (plant exit {plant.returncode})')
        return float(text.splitlines()[-1])
    finally:
        # SIGINT first (stop_processes): a relay killed outright while it opens a Fast DDS
        # shared-memory port leaves the port unusable for every later process (fastdds_shm).
        stop_processes({f'relay {k}': process for k, process in enumerate(relays)})


def main(argv=None):
    """``python -m maglev_bringup.studies.shape_bench [--executor lean|events|stock ...]``."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--serve', nargs=2, metavar=('NODES', 'EXECUTOR'), help=argparse.SUPPRESS)
    parser.add_argument('--executor', action='append', choices=EXECUTORS)
    args = parser.parse_args(argv)
    if args.serve:
        try:
            _serve(*args.serve)
        except KeyboardInterrupt:
            pass    # a relay stopped by the bench (SIGINT) once the plant's process has finished
        return 0
    for kind in args.executor or EXECUTORS:
        for composed, shape in ((False, 'ten processes'), (True, 'the ten nodes in one process')):
            print(f'{kind}: {measure(kind, composed):,.0f} samples/s ({shape}, no physics, {SAMPLES} samples)',
                  flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
