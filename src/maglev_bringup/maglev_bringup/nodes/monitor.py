"""The run's monitor: the nodes' statuses, and the graph's topics taken into a bag and a record with
every sample accounted for (:mod:`maglev_bringup.analysis.accounting`).

Three parts, by what they do: :class:`NodeStatuses` (/diagnostics: heartbeats, counts, final statuses),
:class:`SampleTopics` (every sample once, counted, in the bag; what a wall-clock run takes) and
:class:`LockstepRecord` (that, with the record and the lockstep's floor, which :class:`FlowControl`
publishes for the plant).  They live on a node the runner owns or on
:mod:`~maglev_bringup.nodes.graph_recorder_node` inside the wall-clock graph's container, and know
nothing of processes: the runner decides when a run is over from what they hold.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from maglev_msgs.msg import CoilCommand, DofEffort, DofState, PlantTruth, RecordProgress, SensorSample
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from maglev_bringup.analysis.accounting import TopicLedger, cdr_sample, clock_period_samples, clock_sample, stamp_sample
from maglev_bringup.analysis.bag import offered_qos
from maglev_bringup.simulate.record import RecordBuilder
from maglev_common.node import CLOCK_QOS, DIAGNOSTICS_QOS, SAMPLE_QOS
from maglev_common.topics import (CLOCK, COIL_COMMAND, DIAGNOSTICS, DOF_STATE, GAP_STATE, NAMESPACE, RECORD_PROGRESS,
                                  TRUTH, effort, qualified)

#: The monitor says how far it is at least every this many samples, and every PROGRESS_REPEAT_S.
PROGRESS_STEP = 16
PROGRESS_REPEAT_S = 0.1


class NodeStatuses:
    """Every node's latest status on /diagnostics: its heartbeat, the counts it reports of what it
    published, when it was last heard, and whether its final status (at its end) has arrived.

    With a ``bag`` every /diagnostics message is also written to it as received.  ``in_process``: the
    graph's nodes share this node's executor, which hands over the message objects (else the CDR bytes).
    """

    def __init__(self, node, bag=None, in_process=False, callback_group=None):
        self.heartbeats = {}    # node name -> (level, message, last sample)
        self.statuses = {}      # node name -> latest key/values
        self.finals = set()     # nodes whose final status arrived
        self.heard = {}         # node name -> time.monotonic() of its latest status
        self._bag = bag
        if bag is not None:
            bag.add_topic(DIAGNOSTICS, _type_name(DiagnosticArray), [offered_qos(DIAGNOSTICS_QOS)])
        if in_process:
            node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_message, SAMPLE_QOS,
                                     callback_group=callback_group)
        else:
            node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_raw, SAMPLE_QOS, raw=True,
                                     callback_group=callback_group)

    def _on_raw(self, data):
        if self._bag is not None:
            self._bag.write(DIAGNOSTICS, time.time_ns(), data)
        self._take(deserialize_message(data, DiagnosticArray))

    def _on_message(self, msg):
        if self._bag is not None:
            self._bag.write(DIAGNOSTICS, time.time_ns(), serialize_message(msg))
        self._take(msg)

    def _take(self, msg):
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


def sample_topics(plan, bag=None, lockstep=True):
    """``{topic: message type}`` a run takes: the record's (with the truth in lockstep), and with a
    ``bag`` also /clock and the sensor topics.  A wall-clock run without a bag takes none: it is
    judged by the device's log."""
    if not lockstep and bag is None:
        return {}
    types = {qualified(DOF_STATE): DofState, qualified(GAP_STATE): DofState, qualified(COIL_COMMAND): CoilCommand,
             **{qualified(effort(dof)): DofEffort for dof in plan.controlled}}
    if lockstep:
        types[qualified(TRUTH)] = PlantTruth
    if bag is not None:
        # Only the bag needs these: a topic nobody outside a container reads is not published
        # on DDS at all (maglev_common.executor), so without a bag they cost nothing.
        types[CLOCK] = Clock
        types.update({qualified(topic): SensorSample for topic in plan.sensor_topics})
    return types


class SampleTopics:
    """The graph's sample topics taken: each sample once in its topic's ledger
    (:class:`~maglev_bringup.analysis.accounting.TopicLedger`), written to the ``bag`` as received.

    A repeat of a sample already held (the lockstep's re-sends) is counted and dropped, so the bag
    holds each sample of each topic once (besides the allocation's safe-state commands, which are no
    sample's answer: in the bag as sent, never handed on).  This is what the wall-clock runs take
    (a device may skip ticks, so nothing is complete through a sample); :class:`LockstepRecord` adds
    the record and the lockstep's floor.

    ``in_process``: the graph's nodes share this node's executor (:class:`~maglev_bringup.run.graph.ComposedGraph`,
    or the wall-clock graph's container with :mod:`~maglev_bringup.nodes.graph_recorder_node`), which
    hands over their message objects: only the bag's copy is serialised (raw subscriptions would cost a
    serialisation and a deserialisation per message).  Each message is written to the bag with its
    receive time on the system clock (as ``ros2 bag record`` without ``--use-sim-time``), also inside a
    container whose nodes run on sim time.  ``callback_group``: of every subscription (a
    :class:`~maglev_common.executor.BackgroundCallbackGroup` records when the loop is idle).
    """

    def __init__(self, node, plan, types, bag=None, in_process=False, callback_group=None, handlers=None):
        self._bag = bag
        rate = plan.control_rate_hz
        clock_every = clock_period_samples(plan)
        self.ledgers = {topic: TopicLedger(topic, clock_every if topic == CLOCK else 1) for topic in types}
        handlers = handlers or {}
        for topic, msg_type in types.items():
            if bag is not None:
                publishers = CLOCK_QOS if topic == CLOCK else SAMPLE_QOS    # what the stages publish with
                bag.add_topic(topic, _type_name(msg_type), [offered_qos(publishers)])
            if in_process:
                number = (lambda msg: stamp_sample(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec, rate)) \
                    if topic == CLOCK else (lambda msg: msg.sample)
            else:
                number = (lambda data: clock_sample(data, rate)) if topic == CLOCK else cdr_sample
            node.create_subscription(msg_type, topic, self._callback(topic, msg_type, handlers.get(topic), number,
                                                                     raw=not in_process),
                                     SAMPLE_QOS, raw=not in_process, callback_group=callback_group)

    def _callback(self, topic, msg_type, handler, number, raw):
        """The subscription callback of ``topic``: given the CDR bytes (``raw``, from DDS) or the message
        object (in-process); ``number(data)`` is the sample it holds, ``handler(msg)`` takes a new one."""
        bag, ledger = self._bag, self.ledgers[topic]
        commands = msg_type is CoilCommand
        decode = (lambda data: deserialize_message(data, msg_type)) if raw else (lambda msg: msg)
        encode = (lambda data: data) if raw else serialize_message

        def on_sample(data):
            msg = decode(data) if handler is not None or commands else None
            if commands and msg.safe_state:
                # The allocation's fallback, not the sample's answer: in the bag as sent, not in the record.
                if bag is not None:
                    bag.write(topic, time.time_ns(), encode(data))
                return
            if not ledger.add(number(data)):
                return    # a repeat (the plant re-sent a sample): held already
            if bag is not None:
                bag.write(topic, time.time_ns(), encode(data))
            if handler is not None:
                handler(msg)
        return on_sample


class LockstepRecord(SampleTopics):
    """A lockstep run's topics (:func:`sample_topics`) taken as :class:`SampleTopics` does, the ones the
    metrics need deserialised into the record by sample (:class:`~maglev_bringup.simulate.record.RecordBuilder`,
    which the report also uses on bags), and the floor: the sample through which every topic is complete.

    With ``flow_control`` the floor is published on ``record_progress`` (:class:`FlowControl`), which the
    plant's ``record_window`` waits for, so that the recorder never falls behind by more than the
    publishers' history holds.
    """

    def __init__(self, node, plan, bag=None, in_process=False, flow_control=True):
        self.builder = RecordBuilder(plan.dofs, plan.gaps, plan.controlled, NAMESPACE)
        self.record = self.builder.record
        self.last_truth_wall = None   # time.monotonic() of the last truth sample's arrival
        self.closed_wall = None       # time.monotonic() when sample 0 was first held on every topic
        self.complete_through = -1
        self._flow = FlowControl(node, round(plan.duration_s * plan.control_rate_hz)) if flow_control else None
        handlers = dict(self.builder.handlers, **{qualified(TRUTH): self._on_truth})
        super().__init__(node, plan, sample_topics(plan, bag), bag, in_process, handlers=handlers)
        self._at_floor = len(self.ledgers)

    @property
    def last_truth(self):
        """Highest truth sample received."""
        return self.builder.last_truth

    def behind(self, last):
        """The recorded topics that do not yet hold every sample through ``last``."""
        return [ledger for ledger in self.ledgers.values() if ledger.complete_through < last]

    def _callback(self, topic, msg_type, handler, number, raw):
        take, ledger = super()._callback(topic, msg_type, handler, number, raw), self.ledgers[topic]

        def on_sample(data):
            behind = ledger.complete_through == self.complete_through
            take(data)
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
        if self._flow is not None:
            self._flow.advance(self.complete_through)

    def _on_truth(self, msg):
        self.last_truth_wall = time.monotonic()
        self.builder.on_truth(msg)


class FlowControl:
    """The lockstep's flow control: how far the recorder holds every sample, on ``record_progress``
    (maglev_msgs/RecordProgress), at least every :data:`PROGRESS_STEP` samples, at the first and the
    ``last`` sample, and re-said every :data:`PROGRESS_REPEAT_S` (the plant may match after a progress
    message went out)."""

    def __init__(self, node, last):
        self.complete_through = -1
        self._last = last
        self._published = -2
        self._clock = node.get_clock()
        self._publisher = node.create_publisher(RecordProgress, RECORD_PROGRESS, 10)
        node.create_timer(PROGRESS_REPEAT_S, self._publish, clock=RosClock(clock_type=ClockType.STEADY_TIME))

    def advance(self, complete_through):
        """The record is complete through ``complete_through``."""
        self.complete_through = complete_through
        if (complete_through >= self._published + PROGRESS_STEP or complete_through >= self._last
                or self._published < 0 <= complete_through):
            self._publish()

    def _publish(self):
        msg = RecordProgress(complete_through=self.complete_through)
        msg.header.stamp = self._clock.now().to_msg()
        self._publisher.publish(msg)
        self._published = self.complete_through


def _type_name(msg_type):
    """``pkg/msg/Name`` of a generated message class."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'
