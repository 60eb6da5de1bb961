"""The ROS side every per-DOF controller node shares (rlq_node, hinf_node).

A controller node controls one coordinate, ``dof``.  It subscribes the state
topic that carries it (``dof_state`` for heave, roll, pitch, torsion;
``gap_state`` for a corner gap of the SISO set), takes the reference from its
schedule (or from a run-time ``reference`` parameter change), and publishes
``<dof>/effort`` (maglev_msgs/DofEffort) with the effort, reference and error of
the sample.  The control law is a plain object with
``step(reference, position, rate) -> effort`` built by a factory of
:mod:`maglev_controllers.config`.
"""

import math

from maglev_msgs.msg import DofEffort, DofState
from rclpy.node import Node

from maglev_common.messages import MessageBuilder
from maglev_common.node import SAMPLE_QOS, SampleCache, StageDiagnostics, declare_parameters
from maglev_common.timebase import stamp_seconds
from maglev_common.topics import effort

from .config import state_topic

build_effort = MessageBuilder(DofEffort)


class DofControllerNode(Node):
    """Base of the per-DOF controller nodes.

    Parameters
    ----------
    node_name : str
        Default node name.
    parameters : list of ParameterSpec
        The node's parameters (``dof``, rate, reference and the law's own).
    build : callable
        ``build(values) -> BuiltController`` (:mod:`maglev_controllers.config`).
    node_options
        Passed to :class:`rclpy.node.Node`.
    """

    def __init__(self, node_name, parameters, build, **node_options):
        super().__init__(node_name, **node_options)
        self.values = declare_parameters(self, parameters, on_change=self._on_parameter)
        built = build(self.values)
        self.controller, self.reference = built.law, built.reference
        self.dof = self.values['dof']
        self._reference_override = None
        self._index = None
        self.diagnostics = StageDiagnostics(self)
        self._cache = SampleCache(self.diagnostics)
        self.describe(built.design)
        self._publisher = self.create_publisher(DofEffort, effort(self.dof), SAMPLE_QOS)
        self.create_subscription(DofState, state_topic(self.dof), self._on_state, SAMPLE_QOS)

    def describe(self, design):
        """Log the design and put its figures on /diagnostics (per law)."""
        raise NotImplementedError

    def _on_parameter(self, name, value):
        if name == 'reference':
            self._reference_override = value

    def _on_state(self, msg):
        if self._cache.replay(msg.sample):
            return
        if len(msg.position) != len(msg.names) or len(msg.velocity) != len(msg.names):
            self._reject(msg.sample, f'{state_topic(self.dof)} has {len(msg.names)} names, {len(msg.position)} '
                                     f'positions and {len(msg.velocity)} velocities; they must be equal')
            return
        if self._index is None:
            if self.dof not in msg.names:
                self._reject(msg.sample, f'{state_topic(self.dof)} has no {self.dof!r} (names: {list(msg.names)})')
                return
            self._index = list(msg.names).index(self.dof)
        position, rate = msg.position[self._index], msg.velocity[self._index]
        if not (math.isfinite(position) and math.isfinite(rate)):
            self._reject(msg.sample, f'{state_topic(self.dof)} {self.dof} position/velocity not finite: '
                                     f'{position}, {rate}')
            return
        t = stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec)
        reference = self._reference_override
        if reference is None:
            reference = self.reference.value_at(t)
        out = build_effort(header=msg.header, sample=msg.sample, dof=self.dof,
                           effort=self.controller.step(reference, position, rate), reference=reference,
                           error=reference - position)
        self._cache.publish(msg.sample, (self._publisher, out))
        self.diagnostics.running(msg.sample)

    def _reject(self, sample, reason):
        self.diagnostics.reject(self.get_logger(), sample, reason, self._cache.sample)
