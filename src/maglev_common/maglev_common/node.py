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
noise seeds, never on timing.  A recorder can hold the loop back
(``maglev_msgs/RecordProgress``, see ``maglev_plant.plant_node``), so that it
never falls so far behind that a publisher's history overwrites a sample it has
not received.

Message accounting
------------------
Every node counts what it publishes per topic: ``published <topic>`` (first
publications of a sample), ``republished <topic>`` (answers to repeats) and
``fallback <topic>`` (the allocation's safe-state commands) are key/values of its
/diagnostics status.  On shutdown (SIGINT, SIGTERM, or the
plant's end) a node publishes one last status with ``final: true`` and waits
until every reader has acknowledged what it published, so that a recorder can
compare what it holds with what was sent.
"""

import ctypes
import gc
import json
import math
import os
import signal
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterUninitializedException)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from maglev_common.topics import DIAGNOSTICS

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
#: subscription that rclpy's time source makes; the depth is that of the samples,
#: so that a recorder of /clock is held back by the same flow control.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.RELIABLE)

#: /diagnostics of every node: reliable, volatile, keep-last 10 (rclpy's default profile); one status a
#: second needs no history.
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)

#: Longest wall time a node waits at shutdown for its readers to acknowledge what it published.
FLUSH_TIMEOUT_S = 5.0

DIAGNOSTICS_PERIOD_S = 1.0
SWITCH_INTERVAL_S = 0.25e-3

#: The limits of a ROS IntegerRange (int64).
INT64 = (-2 ** 63, 2 ** 63 - 1)

_TYPES = {
    'bool': Parameter.Type.BOOL,
    'int': Parameter.Type.INTEGER,
    'float': Parameter.Type.DOUBLE,
    'str': Parameter.Type.STRING,
    'floats': Parameter.Type.DOUBLE_ARRAY,
    'strs': Parameter.Type.STRING_ARRAY,
}


def parameter_descriptor(spec, ranged=True):
    """The ``ParameterDescriptor`` of a :class:`~maglev_common.parameters.ParameterSpec`.

    Type, read-only, the description with its unit, the allowed range as text in
    ``additional_constraints`` (also a list's per-element range and a string's choices) and, for a
    number with ``ranged``, as ROS's ``FloatingPointRange`` or ``IntegerRange``, which ``ros2 param
    describe`` and parameter GUIs show: the spec's inclusive ``[low, high]`` (an integer range rounded
    inward), step 0.  An infinite bound becomes the largest double (an integer's: the int64 limit), so
    that every value the spec accepts is inside.  A strict bound a model needs beyond the spec (a mass
    above 0) is that model's check, not the range's.
    """
    descriptor = ParameterDescriptor(
        name=spec.name, type=_TYPES[spec.kind].value, read_only=spec.read_only,
        description=f'{spec.description} ({spec.unit})' if spec.unit else spec.description,
        additional_constraints=spec.range_text())
    if ranged and spec.kind == 'float':
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=max(spec.low, -sys.float_info.max), to_value=min(spec.high, sys.float_info.max), step=0.0)]
    elif ranged and spec.kind == 'int':
        low = INT64[0] if math.isinf(spec.low) else max(math.ceil(spec.low), INT64[0])
        high = INT64[1] if math.isinf(spec.high) else min(math.floor(spec.high), INT64[1])
        descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=0)]
    return descriptor


def _declare(node, spec, descriptor):
    if spec.kind in ('floats', 'strs') and not spec.default:
        # An empty list has no type in rclpy: declare the type, default to [].
        node.declare_parameter(spec.name, _TYPES[spec.kind], descriptor)
    else:
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        node.declare_parameter(spec.name, default, descriptor)


def declare_parameters(node, specs, on_change=None):
    """Declare ``specs`` on ``node`` with descriptors (:func:`parameter_descriptor`) and return the
    validated values.

    Every value is checked by its spec, whose message names the node, the parameter, the range and
    the unit: at start-up, and at run time before ROS's own range check (which runs first in rclpy
    and says less), through the node's ``set_parameters_atomically``, which the parameter services
    (``ros2 param set``) call.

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
    for spec in specs:
        field = f'{node.get_name()}.{spec.name}'
        try:
            try:
                _declare(node, spec, parameter_descriptor(spec))
            except InvalidParameterValueException:
                # Outside the ROS range: declared without it, so that the check below refuses the value
                # with the spec's message.
                _declare(node, spec, parameter_descriptor(spec, ranged=False))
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

    ros_set = node.set_parameters_atomically

    def set_parameters_atomically(parameters):
        # Read-only parameters are left to ROS, which refuses them as read-only.
        result = validate([p for p in parameters if p.name in by_name and not by_name[p.name].read_only])
        return ros_set(parameters) if result.successful else result

    node.set_parameters_atomically = set_parameters_atomically
    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(apply)
    return values


#: How a node's status begins when its loop was not scheduled (:meth:`StageDiagnostics.stalled`).
STALLED = 'not scheduled for'
_OK = DiagnosticStatus.OK   # (a class property of the generated type: read once)


class StageDiagnostics:
    """Publishes one DiagnosticStatus for the node on /diagnostics, once per second.

    The timer runs on the steady (wall) clock, so a stalled simulation clock
    still produces diagnostics that say which stage stopped.  Safe to update from
    a thread of the node's own (the serial driver's reader).  :attr:`values` holds
    the key/values as given (numbers, strings); they become strings when published.
    """

    def __init__(self, node, hardware_id='simulation'):
        self._node = node
        self._publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self._name = node.get_fully_qualified_name()
        self._hardware_id = hardware_id
        self.level = DiagnosticStatus.OK
        self.message = 'waiting for the first sample'
        self.values = {'last_sample': '-1'}
        self.rejected = 0
        self._count_keys = {}
        self._lock = threading.RLock()
        self._timer = node.create_timer(DIAGNOSTICS_PERIOD_S, self.heartbeat,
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

    def running(self, last_sample, message='running'):
        """OK ``message`` at ``last_sample``: :meth:`set` as every sample calls it (its hot path, without
        the keyword dict; OK is never worse than a level, so nothing is published at once)."""
        with self._lock:
            self.level, self.message = _OK, message
            self.values['last_sample'] = last_sample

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

    def count(self, topic, kind='published'):
        """Count one publication on ``topic`` (its name, or the publisher), the ``<kind> <topic>`` value:
        ``published`` (the first publication of a sample), ``republished`` (an answer to a repeated
        sample) or ``fallback`` (a safe-state command: not the sample's answer, which may still follow)."""
        key = self._count_keys.get((kind, topic))
        if key is None:   # (a hot path: every publication; the key is formatted once, the name read once)
            name = topic if isinstance(topic, str) else topic.topic_name
            key = self._count_keys[(kind, topic)] = f'{kind} {name}'
        with self._lock:
            self.values[key] = self.values.get(key, 0) + 1

    def stalled(self, seconds):
        """Report that the node's loop was not scheduled for ``seconds`` (its process stopped or
        starved, or a callback ran that long): WARN :data:`STALLED` at once, published, unless the
        status says something else at WARN or worse (then only ``last_stall_ms`` changes, published
        too); the next status the node sets replaces it."""
        with self._lock:
            self.values['last_stall_ms'] = round(seconds * 1e3)
            if self.level < DiagnosticStatus.WARN or self.message.startswith(STALLED):
                self.level = DiagnosticStatus.WARN
                self.message = f'{STALLED} {seconds * 1e3:.0f} ms (its process stopped or starved)'
            self.publish()

    def publish_final(self, exit_status=0):
        """Publish the last status of the node's life (``final: true``, with the final counts and the
        node's exit status: how a runner on another host learns how the plant ended)."""
        with self._lock:
            self.values['final'] = 'true'
            self.values['exit_status'] = exit_status
        self.publish()

    def heartbeat(self):
        """The periodic status, with ``unmatched_inputs``: the node's subscriptions that have no publisher
        matched (comma-separated; empty once its inputs are all discovered, until one goes)."""
        unmatched = ','.join(s.topic_name for s in list(self._node.subscriptions) if not s.get_publisher_count())
        with self._lock:
            self.values['unmatched_inputs'] = unmatched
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
    """Publishes a stage's outputs of a sample and answers repeats of it (see module docstring).

    Parameters
    ----------
    diagnostics : StageDiagnostics
        Where the publications are counted (message accounting).
    """

    def __init__(self, diagnostics):
        self.sample = -1
        self.messages = ()
        self._diagnostics = diagnostics

    def replay(self, sample):
        """True if ``sample`` was already computed (an old or repeated sample): its cached outputs, if
        they are the latest, are sent again (the lockstep's re-send), and the caller computes nothing."""
        if sample > self.sample:
            return False
        self.republish(sample)
        return True

    def publish(self, sample, *messages):
        """Publish the outputs of ``sample``, ``(publisher, message)`` pairs, and keep them for repeats."""
        self.sample = sample
        self.messages = messages
        for publisher, message in messages:
            publisher.publish(message)
            self._diagnostics.count(publisher)

    def republish(self, sample):
        """Send the cached outputs again if they are for ``sample``."""
        if sample == self.sample:
            for publisher, message in self.messages:
                publisher.publish(message)
                self._diagnostics.count(publisher, 'republished')


def run_node(node_factory, args=None):
    """Entry point of a node executable: init, build, spin until shutdown, end the process with the exit
    status (:func:`run_nodes` with ``end_process``).

    A :class:`ConfigError` while building the node is reported on stderr as
    ``<field>: <message>`` and exits with status 2, before any topic is used.
    """
    return run_nodes([node_factory], args, end_process=True)


def end_process_now(status):
    """End this process now with ``status``, its streams flushed, without the interpreter's finalization:
    tearing down numpy, numba and rclpy's modules takes a node process 0.25-0.35 s of CPU, and the ten
    processes of a graph end at once, on a small machine one after another (BENCHMARKS.md, levers).
    Only for a process whose work is done: its nodes destroyed, rclpy shut down."""
    sys.stdout.flush()
    sys.stderr.flush()
    ctypes.CDLL(None).fflush(None)   # the C streams too (rcutils' console output)
    os._exit(status)


def run_nodes(node_factories, args=None, intra_process=False, end_process=False):
    """Build every node from its factory and spin them all in this process.

    ``intra_process``: deliver messages between these nodes in-process (see
    :mod:`maglev_common.executor`; ``MAGLEV_INTRA_PROCESS=0`` turns it off).  The exit status is the
    first non-zero ``exit_status`` of a node (the plant's verdict), 2 for invalid parameters, else 0;
    with ``end_process`` the process then ends with it (:func:`end_process_now`), else it is returned.

    SIGINT and SIGTERM end the spin, not the context: each node then publishes its
    final status (:meth:`StageDiagnostics.publish_final`, in the nodes' order, while
    the in-process routes still stand: a recorder among them, last, takes them all)
    and every publisher is flushed (:func:`flush_publishers`) before the nodes are
    destroyed, so that nothing a node published dies with its process.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    status = 0
    stop = _StopOnSignal()
    finals = []

    def publish_finals():
        if rclpy.ok() and not finals:
            finals.append(True)
            for node in nodes:
                diagnostics = getattr(node, 'diagnostics', None)
                if diagnostics is not None:
                    diagnostics.publish_final(getattr(node, 'exit_status', 0))
    try:
        for factory in node_factories:
            nodes.append(factory())
        spin_nodes(nodes, intra_process=intra_process, stop=stop, finish=publish_finals)
    except ConfigError as error:
        print(f'invalid parameter {error}', file=sys.stderr)
        status = 2
    except (StopNode, KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.restore()
        publish_finals()
        if rclpy.ok():
            flush_publishers(nodes)
        for node in nodes:
            status = status or getattr(node, 'exit_status', 0)
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    if end_process:
        end_process_now(status)
    return status


def flush_publishers(nodes, timeout_s=FLUSH_TIMEOUT_S):
    """Wait (up to ``timeout_s`` in all) until every reliable reader matched to a publisher of
    ``nodes`` has acknowledged everything published; the topics still unacknowledged are logged."""
    deadline = wall_time() + timeout_s
    for node in nodes:
        for publisher in list(node.publishers):
            left = max(0.0, deadline - wall_time())
            try:
                acked = publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
            except Exception:   # noqa: BLE001 - a publisher whose context is already gone
                continue
            if not acked:
                print(f'[{node.get_name()}] {publisher.topic_name}: not every reader acknowledged '
                      f'within {timeout_s:g} s', file=sys.stderr, flush=True)


class _StopOnSignal:
    """SIGINT / SIGTERM handler that ends the spin of :func:`spin_nodes` (not the context)."""

    def __init__(self):
        self.executor = None
        self._previous = {sig: signal.signal(sig, self._handle) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _handle(self, signum, frame):
        stop = getattr(self.executor, 'stop', None)
        if stop is None:
            raise StopNode()   # the stock executor: leave its spin from here
        stop()

    def restore(self):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def spin_nodes(nodes, context=None, intra_process=False, stop=None, finish=None):
    """Spin ``nodes`` on one lean executor (:mod:`maglev_common.executor`) until shutdown.

    ``MAGLEV_EXECUTOR=stock`` selects rclpy's SingleThreadedExecutor instead;
    ``MAGLEV_PROFILE_DIR=<dir>`` times every subscription callback and writes
    ``<dir>/callbacks-<pid>.json`` (``{"<node> <- <topic>": [calls, seconds]}``)
    at shutdown.

    ``stop`` (from :func:`run_nodes`) gets the executor, to end the spin on a signal.
    Once the spin has ended, what is queued in-process is delivered, then ``finish()``
    is called (the nodes' final statuses) and what it published is delivered in turn,
    before the executor shuts down: an in-process reader misses nothing of its publishers.

    The start-up heap is frozen for the spin (:func:`freeze_startup_heap`).  The interpreter's
    thread switch interval is set to :data:`SWITCH_INTERVAL_S`: a
    node's own thread (the serial driver's reader) waiting for the GIL while the
    loop computes would otherwise wait up to Python's default 5 ms, a whole
    control period at 200 Hz.
    """
    switch_interval = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    if os.environ.get('MAGLEV_EXECUTOR') == 'stock':
        executor = SingleThreadedExecutor(context=context)
    else:
        executor = make_executor(context, logger=nodes[0].get_logger(), profile=profiling(),
                                 intra_process=intra_process and os.environ.get('MAGLEV_INTRA_PROCESS') != '0')
    for node in nodes:
        executor.add_node(node)
    if stop is not None:
        stop.executor = executor
    if hasattr(executor, 'on_stall'):
        reporters = [node.diagnostics for node in nodes if isinstance(getattr(node, 'diagnostics', None),
                                                                      StageDiagnostics)]

        def report_stall(seconds):
            for diagnostics in reporters:
                diagnostics.stalled(seconds)
        executor.on_stall = report_stall
    flush = getattr(executor, 'flush', lambda: 0)
    freeze_startup_heap()
    try:
        executor.spin()
        flush()
        if finish is not None:
            finish()
            flush()
    finally:
        gc.unfreeze()
        sys.setswitchinterval(switch_interval)
        executor.shutdown()
        write_callback_profile(executor)


def freeze_startup_heap():
    """Move every object alive now (modules, designs, the nodes) out of the garbage collector's reach
    (``gc.freeze``): a full collection then traverses only what the loop has made since.  Python
    collects the whole heap now and then; a container's start-up heap of several hundred thousand
    objects took tens of ms to traverse, holding the interpreter (a 20-minute soak's driver reader
    "was not scheduled for 55 ms").  ``gc.unfreeze`` gives them back."""
    gc.collect()
    gc.freeze()


def profiling():
    """True when ``MAGLEV_PROFILE_DIR`` asks for the callbacks to be timed."""
    return bool(os.environ.get('MAGLEV_PROFILE_DIR'))


def write_callback_profile(executor):
    """Write a profiling lean executor's callback times to ``$MAGLEV_PROFILE_DIR/callbacks-<pid>.json``
    (``{"<node> <- <topic>": [calls, seconds]}``); nothing when not profiling."""
    profile_dir = os.environ.get('MAGLEV_PROFILE_DIR')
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
        self._abandoned = set()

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
        """Stop waiting for ``sample``: return what arrived of it.  It stays open: should its missing
        inputs still come (a lockstep re-send), :meth:`add` completes it; :meth:`pending` no longer
        reports it."""
        self._abandoned.add(sample)
        return dict(self._partial.get(sample, {}))

    def _drop_through(self, sample):
        self.completed = max(self.completed, sample)
        for old in [s for s in self._partial if s <= sample]:
            del self._partial[old]
            del self._first_seen[old]
        self._abandoned = {s for s in self._abandoned if s > sample}

    def pending(self):
        """``(sample, missing keys, seconds waiting)`` of the oldest incomplete sample, or None."""
        waiting = [s for s in self._partial if s not in self._abandoned]
        if not waiting:
            return None
        sample = min(waiting)
        missing = [k for k in self.keys if k not in self._partial[sample]]
        return sample, missing, wall_time() - self._first_seen[sample]
