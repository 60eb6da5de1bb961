"""Shared plumbing of the maglev nodes: parameters, QoS, diagnostics, lockstep, main.

Nodes stay thin: they declare their :class:`~maglev_common.parameters.ParameterSpec`
list, build the pure model objects from the validated values, and move
messages.  What every node does the same way lives here.

Lockstep protocol
-----------------
Every message carries the control sample index ``sample``.  The plant publishes
sample ``k`` and waits for the coil command of sample ``k``; while it waits it
re-sends sample ``k`` now and then (start-up, or a message lost by a node that
was not yet matched).  Each stage therefore computes a sample exactly once and,
when it sees a sample again, re-publishes its cached output instead of
stepping its filters twice (:class:`SampleCache`).  Results depend only on the
noise seeds, never on timing.
"""

import json
import os
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .executor import make_executor
from .parameters import resolve
from .validation import ConfigError

#: Sample data between stages and the plant truth.  Reliable: in lockstep a lost
#: sample would stall the loop until the plant re-sends it.  Volatile: a late
#: joiner has no use for old samples.  Depth 1000: the stages never lag in
#: lockstep, but a recorder may fall behind for a moment and must lose nothing.
SAMPLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)

#: /clock from the plant.  Reliable publishers also match the best-effort
#: subscription that rclpy's time source makes.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE)

DIAGNOSTICS_PERIOD_S = 1.0
SWITCH_INTERVAL_S = 0.25e-3

_TYPES = {
    'bool': Parameter.Type.BOOL,
    'int': Parameter.Type.INTEGER,
    'float': Parameter.Type.DOUBLE,
    'str': Parameter.Type.STRING,
    'floats': Parameter.Type.DOUBLE_ARRAY,
    'strs': Parameter.Type.STRING_ARRAY,
}


def declare_parameters(node, specs, on_change=None):
    """Declare ``specs`` on ``node`` with descriptors and return the validated values.

    Parameters
    ----------
    node : rclpy.node.Node
    specs : sequence of ParameterSpec
    on_change : callable, optional
        Called as ``on_change(name, value)`` after a validated run-time change
        of a parameter that is not read-only.

    Raises
    ------
    ConfigError
        A value from the command line or a params file is invalid.
    """
    by_name = {s.name: s for s in specs}
    # Ranges go in additional_constraints, not in rcl's range fields: the checks
    # below then report every violation the same way, naming field and range.
    for spec in specs:
        descriptor = ParameterDescriptor(
            name=spec.name, type=_TYPES[spec.kind].value, read_only=spec.read_only,
            description=f'{spec.description} ({spec.unit})' if spec.unit else spec.description,
            additional_constraints=spec.range_text())
        field = f'{node.get_name()}.{spec.name}'
        try:
            if spec.kind in ('floats', 'strs') and not spec.default:
                # An empty list has no type in rclpy: declare the type, default to [].
                node.declare_parameter(spec.name, _TYPES[spec.kind], descriptor)
            else:
                default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
                node.declare_parameter(spec.name, default, descriptor)
        except InvalidParameterTypeException:
            raise ConfigError(field, f'must be of type {_TYPES[spec.kind].name.lower()}'
                                     f'{" in " + spec.range_text() if spec.range_text() else ""}') from None
    values = {}
    for spec in specs:
        try:
            value = node.get_parameter(spec.name).value
        except ParameterUninitializedException:
            value = None
        values[spec.name] = spec.default if value is None else (
            list(value) if spec.kind in ('floats', 'strs') else value)
    values = resolve(specs, values, node.get_name())

    def validate(parameters):
        for parameter in parameters:
            spec = by_name.get(parameter.name)
            if spec is None:
                continue
            try:
                spec.check(parameter.value, f'{node.get_name()}.{parameter.name}')
            except ConfigError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def apply(parameters):
        for parameter in parameters:
            spec = by_name.get(parameter.name)
            if spec is not None and on_change is not None:
                on_change(parameter.name, spec.check(parameter.value))

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(apply)
    return values


class StageDiagnostics:
    """Publishes one DiagnosticStatus for the node on /diagnostics, once per second.

    The timer runs on the steady (wall) clock, so a stalled simulation clock
    still produces diagnostics that say which stage stopped.  Safe to update from
    a thread of the node's own (the serial driver's reader).  :attr:`values` holds
    the key/values as given (numbers, strings); they become strings when published.
    """

    def __init__(self, node, hardware_id='simulation'):
        self._node = node
        self._publisher = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._name = node.get_fully_qualified_name()
        self._hardware_id = hardware_id
        self.level = DiagnosticStatus.OK
        self.message = 'waiting for the first sample'
        self.values = {'last_sample': '-1'}
        self.rejected = 0
        self._lock = threading.RLock()
        self._timer = node.create_timer(DIAGNOSTICS_PERIOD_S, self.publish,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def set(self, level, message, **values):
        """Update the status; ``values`` are added to the key/value list.

        A change to a worse level is published at once, so that a short-lived
        error is seen even if the stage recovers before the next heartbeat.
        """
        with self._lock:
            worse = level > self.level
            self.level, self.message = level, message
            self.values.update(values)    # turned into strings when published, not on every sample
            if worse:
                self.publish()

    def update(self, **values):
        """Add or change key/values without touching the level and message."""
        with self._lock:
            self.values.update(values)

    def reject(self, logger, sample, reason, last_sample):
        """Report an input sample that was refused (logged, counted, ERROR at once)."""
        logger.error(f'sample {sample} rejected: {reason}')
        with self._lock:
            self.rejected += 1
            self.level, self.message = DiagnosticStatus.ERROR, reason
            self.values.update(last_sample=last_sample, rejected_samples=self.rejected)
            self.publish()

    def publish(self):
        """Publish the current status now."""
        with self._lock:
            status = DiagnosticStatus(level=self.level, name=self._name, message=self.message,
                                      hardware_id=self._hardware_id,
                                      values=[KeyValue(key=k, value=str(v)) for k, v in self.values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._publisher.publish(array)


class SampleCache:
    """Remembers the last sample a stage published, to answer repeats (see module docstring)."""

    def __init__(self):
        self.sample = -1
        self.messages = ()

    def repeat(self, sample):
        """True if ``sample`` was already computed (an old or repeated sample)."""
        return sample <= self.sample

    def store(self, sample, *messages):
        """Record the outputs of ``sample`` (publisher, message) pairs."""
        self.sample = sample
        self.messages = messages

    def republish(self, sample):
        """Send the cached outputs again if they are for ``sample``."""
        if sample == self.sample:
            for publisher, message in self.messages:
                publisher.publish(message)


def run_node(node_factory, args=None):
    """Entry point of a node executable: init, build, spin until shutdown, exit code.

    A :class:`ConfigError` while building the node is reported on stderr as
    ``<field>: <message>`` and exits with status 2, before any topic is used.
    """
    return run_nodes([node_factory], args)


def run_nodes(node_factories, args=None, intra_process=False):
    """Build every node from its factory and spin them all in this process.

    ``intra_process``: deliver messages between these nodes in-process (see
    :mod:`maglev_common.executor`; ``MAGLEV_INTRA_PROCESS=0`` turns it off).  The exit status is the first non-zero ``exit_status`` of a node (the
    plant's verdict), 2 for invalid parameters, else 0.
    """
    rclpy.init(args=args)
    nodes = []
    status = 0
    try:
        for factory in node_factories:
            nodes.append(factory())
        spin_nodes(nodes, intra_process=intra_process)
    except ConfigError as error:
        print(f'invalid parameter {error}', file=sys.stderr)
        status = 2
    except (StopNode, KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            status = status or getattr(node, 'exit_status', 0)
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return status


def spin_nodes(nodes, context=None, intra_process=False):
    """Spin ``nodes`` on one lean executor (:mod:`maglev_common.executor`) until shutdown.

    ``MAGLEV_EXECUTOR=stock`` selects rclpy's SingleThreadedExecutor instead;
    ``MAGLEV_PROFILE_DIR=<dir>`` times every subscription callback and writes
    ``<dir>/callbacks-<pid>.json`` (``{"<node> <- <topic>": [calls, seconds]}``)
    at shutdown.

    The interpreter's thread switch interval is set to :data:`SWITCH_INTERVAL_S`: a
    node's own thread (the serial driver's reader) waiting for the GIL while the
    loop computes would otherwise wait up to Python's default 5 ms, a whole
    control period at 200 Hz.
    """
    switch_interval = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    profile_dir = os.environ.get('MAGLEV_PROFILE_DIR')
    if os.environ.get('MAGLEV_EXECUTOR') == 'stock':
        executor = SingleThreadedExecutor(context=context)
    else:
        executor = make_executor(context, logger=nodes[0].get_logger(), profile=bool(profile_dir),
                                 intra_process=intra_process and os.environ.get('MAGLEV_INTRA_PROCESS') != '0')
    for node in nodes:
        executor.add_node(node)
    try:
        executor.spin()
    finally:
        sys.setswitchinterval(switch_interval)
        executor.shutdown()
        if profile_dir and getattr(executor, 'profile', None):
            path = os.path.join(profile_dir, f'callbacks-{os.getpid()}.json')
            with open(path, 'w', encoding='utf-8') as stream:
                json.dump(executor.profile, stream)


def wall_time():
    """Monotonic wall time, s (for timeouts; never for model time)."""
    return time.monotonic()


class StopNode(Exception):
    """Raised from a callback to end :func:`run_node`'s spin with ``node.exit_status``."""


class SampleAssembler:
    """Collects the inputs of one sample from several topics (fan-in).

    ``add(sample, key, value)`` returns the complete ``{key: value}`` dict once
    every required key has arrived for that sample, else ``None``.  Older
    incomplete samples are dropped when a newer one completes, so nothing
    accumulates; :meth:`pending` tells what is still missing and since when.
    """

    def __init__(self, keys):
        self.keys = tuple(keys)
        self._partial = {}
        self._first_seen = {}
        self.completed = -1

    def add(self, sample, key, value):
        if sample <= self.completed:
            return None
        inputs = self._partial.setdefault(sample, {})
        self._first_seen.setdefault(sample, wall_time())
        inputs[key] = value
        if len(inputs) < len(self.keys):
            return None
        self._drop_through(sample)
        return inputs

    def abandon(self, sample):
        """Give up on ``sample``: return what arrived of it; it will never complete."""
        inputs = self._partial.get(sample, {})
        self._drop_through(sample)
        return inputs

    def _drop_through(self, sample):
        self.completed = max(self.completed, sample)
        for old in [s for s in self._partial if s <= sample]:
            del self._partial[old]
            del self._first_seen[old]

    def pending(self):
        """``(sample, missing keys, seconds waiting)`` of the oldest incomplete sample, or None."""
        if not self._partial:
            return None
        sample = min(self._partial)
        missing = [k for k in self.keys if k not in self._partial[sample]]
        return sample, missing, wall_time() - self._first_seen[sample]
