"""graph_recorder_node: a run's recorder inside the graph's container (the wall-clock graph, composed).

The runner's :mod:`~maglev_bringup.nodes.monitor` as a node of its own, loaded into the
container beside the nodes it records, as rosbag2's recorder component is loaded into an rclcpp
container for intra-process recording.  The lean executor hands it every message of the graph's
in-process publishers as the object published (the nodes' own stamps and sample numbers), when the
loop is otherwise idle (:class:`~maglev_common.executor.BackgroundCallbackGroup`); it writes
each to a rosbag2 bag (MCAP; receive times on the system clock) and counts the samples of each
topic.  Nothing of a sample then crosses to another process for the record: the container pays one
serialisation per message for the bag instead of a DDS publication, and the runner deserialises
nothing.  Topics with no publisher in the container (a split run's sensor samples, from the rig's
host) come over DDS as usual.

Its status on /diagnostics carries ``recorded <topic>`` and ``repeats <topic>`` of every topic; its
final one (``final: true``, after every other node of the container has published its own, which it
records too) is what the runner audits against the nodes' ``published`` counts
(:func:`~maglev_bringup.analysis.accounting.audit_counts`, :func:`recorded_counts`).  The bag is closed
(metadata.yaml) when the node is destroyed; a container killed with it leaves an MCAP file that
:func:`maglev_bringup.analysis.bag.recover` rebuilds.

Parameters: ``scenario`` (the scenario file the graph runs: its topics and rate) and ``output``
(the bag directory to create).
"""

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node

from maglev_bringup.analysis.bag import open_output_bag
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.nodes.monitor import NodeStatuses, SampleTopics, sample_topics
from maglev_common.executor import BackgroundCallbackGroup
from maglev_common.node import StageDiagnostics, declare_parameters
from maglev_common.parameters import ParameterSpec as P
from maglev_common.validation import ConfigError

NODE_NAME = 'graph_recorder'
GRAPH_RECORDER_PARAMETERS = [
    P('scenario', '', 'the scenario file the graph runs (its topics and rate)'),
    P('output', '', 'bag directory to create (must not exist)'),
]


def recorded_counts(values):
    """``{topic: (recorded, repeats)}`` from the recorder's status key/values (strings)."""
    counts = {}
    for key, value in values.items():
        kind, _, topic = key.partition(' ')
        if kind == 'recorded' and topic:
            counts[topic] = (int(value), int(values.get(f'repeats {topic}', 0)))
    return counts


class _RecorderDiagnostics(StageDiagnostics):
    """The recorder's status, with the counts of every topic as of its publication."""

    def __init__(self, node, ledgers):
        super().__init__(node)
        self._ledgers = list(ledgers)

    def publish(self):
        with self._lock:
            for ledger in self._ledgers:
                self.values[f'recorded {ledger.topic}'] = ledger.count
                self.values[f'repeats {ledger.topic}'] = ledger.repeats
        super().publish()


class GraphRecorderNode(Node):
    """The bag and the message accounting of a graph, in its container (module docstring)."""

    def __init__(self, **node_options):
        super().__init__(NODE_NAME, **node_options)
        self.values = declare_parameters(self, GRAPH_RECORDER_PARAMETERS)
        if not self.values['scenario']:
            raise ConfigError(f'{NODE_NAME}.scenario', 'is required: the scenario file the graph runs')
        plan = compile_scenario(self.values['scenario'])
        self.bag = open_output_bag(f'{NODE_NAME}.output', self.values['output'])
        # Recorded when the loop is idle (the lean executor's background readers): no sample waits for its record.
        background = BackgroundCallbackGroup()
        self.samples = SampleTopics(self, plan, sample_topics(plan, self.bag, lockstep=False), self.bag,
                                    in_process=True, callback_group=background)
        self.statuses = NodeStatuses(self, self.bag, in_process=True, callback_group=background)
        self.diagnostics = _RecorderDiagnostics(self, self.samples.ledgers.values())
        self.diagnostics.set(DiagnosticStatus.OK, f'recording {len(self.samples.ledgers)} sample topics and '
                                                  f'/diagnostics to {self.values["output"]}')

    def destroy_node(self):
        """Close the bag (metadata.yaml) before the node goes."""
        self.bag.close()
        return super().destroy_node()
