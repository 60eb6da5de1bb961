"""rlq_node: the RLQ controller of one degree of freedom (seed 001 ch. 4-5).

Subscribes ``dof_state`` (maglev_msgs/DofState), picks the coordinate named by
the ``dof`` parameter, and publishes ``<dof>/effort`` (maglev_msgs/DofEffort):
``u = -(K1 e + K2 ydot + K3 integral(e))``, ``e = reference - position``.
The gains are designed at start-up from ``inertia``, ``auxiliary_zero`` and
``inverse_rho`` with python-control's lqr, unless ``gains`` is given.

Run one loop by itself::

    ros2 run maglev_controllers rlq_node --ros-args -r __ns:=/maglev \
        --params-file runs/offset/params/heave_rlq.yaml   # written by maglev run
"""

import math

from diagnostic_msgs.msg import DiagnosticStatus
from maglev_msgs.msg import DofEffort, DofState
from rclpy.node import Node

from maglev_common.node import SAMPLE_QOS, SampleCache, StageDiagnostics, declare_parameters, run_node
from maglev_common.timebase import stamp_seconds

from .config import RLQ_PARAMETERS, build_rlq


class RlqNode(Node):
    """Thin ROS wrapper of :class:`maglev_controllers.rlq.RlqController`."""

    def __init__(self, **node_options):
        super().__init__('rlq_node', **node_options)
        self.values = declare_parameters(self, RLQ_PARAMETERS, on_change=self._on_parameter)
        self.controller, design, self.reference = build_rlq(self.values)
        self.dof = self.values['dof']
        self._reference_override = None
        self._index = None
        self._cache = SampleCache()
        k1, k2, k3 = self.controller.gains
        if design is not None:
            poles = ', '.join(f'{p.real:.2f}{p.imag:+.2f}j' for p in design.closed_loop_poles)
            self.get_logger().info(f'{self.dof}: designed K = [{k1:.2f}, {k2:.2f}, {k3:.2f}], '
                                   f'closed-loop poles {poles}')
        self._publisher = self.create_publisher(DofEffort, f'{self.dof}/effort', SAMPLE_QOS)
        self.create_subscription(DofState, 'dof_state', self._on_state, SAMPLE_QOS)
        self.diagnostics = StageDiagnostics(self)
        self.diagnostics.values.update(K1=f'{k1:.6g}', K2=f'{k2:.6g}', K3=f'{k3:.6g}')

    def _on_parameter(self, name, value):
        if name == 'reference':
            self._reference_override = value

    def _on_state(self, msg):
        if self._cache.repeat(msg.sample):
            self._cache.republish(msg.sample)
            return
        if len(msg.position) != len(msg.names) or len(msg.velocity) != len(msg.names):
            self._reject(msg.sample, f'dof_state has {len(msg.names)} names, {len(msg.position)} positions '
                                     f'and {len(msg.velocity)} velocities; they must be equal')
            return
        if self._index is None:
            if self.dof not in msg.names:
                self._reject(msg.sample, f'dof_state has no {self.dof!r} (names: {list(msg.names)})')
                return
            self._index = list(msg.names).index(self.dof)
        position, rate = msg.position[self._index], msg.velocity[self._index]
        if not (math.isfinite(position) and math.isfinite(rate)):
            self._reject(msg.sample, f'dof_state {self.dof} position/velocity not finite: {position}, {rate}')
            return
        t = stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec)
        reference = self._reference_override
        if reference is None:
            reference = self.reference.value_at(t)
        error = reference - position
        out = DofEffort(header=msg.header, sample=msg.sample, dof=self.dof,
                        effort=self.controller.update(error, rate), reference=reference, error=error)
        self._publisher.publish(out)
        self._cache.store(msg.sample, (self._publisher, out))
        self.diagnostics.set(DiagnosticStatus.OK, 'running', last_sample=msg.sample)

    def _reject(self, sample, reason):
        self.diagnostics.reject(self.get_logger(), sample, reason, self._cache.sample)


def main(args=None):
    """Console script ``rlq_node``."""
    return run_node(RlqNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
