"""recorder_node: record topics of a running graph into a rosbag2 bag (MCAP), like ``ros2 bag record``.

Subscribes raw (the CDR bytes as received, nothing is re-serialised) to every
topic it discovers, or to ``topics`` only, minus ``exclude``, and appends each
message to ``output`` with its receive time.  The subscription QoS follows the
publishers' (reliable if they all are), and the bag lists the profiles they offer
as DDS discovery reports them (as ``ros2 bag record`` does: history ``unknown``,
depth 0, which discovery does not carry).  Ctrl-C or SIGTERM closes the bag
cleanly: metadata.yaml is written and every message received is in it.

    ros2 run maglev_bringup recorder_node --ros-args -p output:=runs/bag1
"""

import importlib
import sys

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from maglev_bringup.analysis.bag import offered_qos, open_output_bag
from maglev_common.node import StageDiagnostics, declare_parameters, run_node
from maglev_common.parameters import ParameterSpec as P

RECORDER_PARAMETERS = [
    P('output', '', 'bag directory to create (must not exist)'),
    P('topics', [], 'topics to record (empty: every topic discovered)', strings=True),
    P('exclude', ['/rosout', '/parameter_events'], 'topics never recorded'),
    P('discovery_period_s', 0.5, 'how often new topics are looked for', 's', 0.01, 60.0),
    P('progress', False, 'print the message count on stderr once per second'),
]


def message_class(msgtype):
    """Python class of ``pkg/msg/Name``."""
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


class RecorderNode(Node):
    """Raw topic recorder writing a rosbag2 bag through :class:`~maglev_bringup.analysis.bag.BagWriter`."""

    def __init__(self, **node_options):
        super().__init__('recorder_node', **node_options)
        self.values = declare_parameters(self, RECORDER_PARAMETERS)
        self.bag = open_output_bag('recorder_node.output', self.values['output'])
        self._subscribed = set()
        self.diagnostics = StageDiagnostics(self)
        self.discover()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.values['discovery_period_s'], self.discover, clock=steady)
        if self.values['progress']:
            self.create_timer(1.0, self._show_progress, clock=steady)

    def _show_progress(self):
        print(f'\r  recording: {self.bag.count} messages on {len(self._subscribed)} topics',
              end='', file=sys.stderr, flush=True)

    def _wanted(self, topic):
        wanted = self.values['topics']
        return (not wanted or topic in wanted) and topic not in self.values['exclude']

    def discover(self):
        """Subscribe to every wanted topic that has appeared since the last look."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscribed or not self._wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.VOLATILE)
            self.bag.add_topic(topic, types[0], [offered_qos(p.qos_profile) for p in publishers])
            self.create_subscription(message_class(types[0]), topic,
                                     lambda data, topic=topic: self._on_message(topic, data), qos, raw=True)
            self._subscribed.add(topic)
            self.get_logger().info(f'recording {topic} ({types[0]})')

    def _on_message(self, topic, data):
        self.bag.write(topic, self.get_clock().now().nanoseconds, data)
        self.diagnostics.values['messages'] = str(self.bag.count)

    def destroy_node(self):
        """Close the bag (metadata.yaml) before the node goes."""
        self.bag.close()
        # print, not the logger: after a signal the context (and /rosout) is already gone.
        print(f'[recorder_node] closed {self.values["output"]} with {self.bag.count} messages',
              file=sys.stderr, flush=True)
        return super().destroy_node()


def main(args=None):
    """Console script ``recorder_node``."""
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
