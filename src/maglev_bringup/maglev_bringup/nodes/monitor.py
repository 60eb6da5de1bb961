"""The run's monitor: the graph's topics taken into a bag and a record, every sample accounted for.

:class:`GraphMonitor` lives on a node the runner owns (the lockstep graph, the wall-clock graph's
runner) or on :mod:`~maglev_bringup.nodes.graph_recorder_node` inside the wall-clock graph's
container. It knows nothing of processes: the runner decides when a run is over from what it holds.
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


class GraphMonitor:
    """Subscribes raw to the graph's topics, records them to a bag, fills a :class:`RunRecord`, and
    accounts for every sample (:mod:`maglev_bringup.analysis.accounting`).

    With a ``bag`` every topic of the graph is taken and written to it exactly as
    received, else only the topics of the record and /diagnostics; the ones
    the metrics need are also deserialised into the record by sample
    (:class:`~maglev_bringup.simulate.record.RecordBuilder`, which the report also uses on bags).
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
    wall-clock graph's container with :mod:`~maglev_bringup.nodes.graph_recorder_node`), which hands it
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
            qualified(DOF_STATE): DofState, qualified(GAP_STATE): DofState,
            qualified(COIL_COMMAND): CoilCommand,
            **{qualified(effort(dof)): DofEffort for dof in plan.controlled}}
        if not hardware:
            types[qualified(TRUTH)] = PlantTruth
        if bag is not None:
            # Only the bag needs these: a topic nobody outside a container reads is not published
            # on DDS at all (maglev_common.executor), so without a bag they cost nothing.
            types[CLOCK] = Clock
            types.update({qualified(topic): SensorSample for topic in plan.sensor_topics})
        clock_every = clock_period_samples(plan)
        self.ledgers = {topic: TopicLedger(topic, clock_every if topic == CLOCK else 1) for topic in types}
        # A driver's run is judged by the device's log, not by a record: its messages are only counted
        # and written to the bag (held in memory, the record would grow with every sample).
        handlers = {} if hardware else dict(self.builder.handlers, **{qualified(TRUTH): self._on_truth})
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
        if bag is not None:
            bag.add_topic(DIAGNOSTICS, _type_name(DiagnosticArray), [offered_qos(DIAGNOSTICS_QOS)])
        if in_process:
            node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics_message, SAMPLE_QOS,
                                     callback_group=callback_group)
        else:
            node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics_raw, SAMPLE_QOS, raw=True,
                                     callback_group=callback_group)
        self.complete_through = -1
        self._at_floor = len(self.ledgers)
        self._progress = None
        self._published_progress = -2
        self._last = round(plan.duration_s * rate)
        if flow_control and not hardware:
            self._progress = node.create_publisher(RecordProgress, RECORD_PROGRESS, 10)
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
            self._bag.write(DIAGNOSTICS, time.time_ns(), data)
        self._on_diagnostics(deserialize_message(data, DiagnosticArray))

    def _on_diagnostics_message(self, msg):
        if self._bag is not None:
            self._bag.write(DIAGNOSTICS, time.time_ns(), serialize_message(msg))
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


def _type_name(msg_type):
    """``pkg/msg/Name`` of a generated message class."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'
