"""rlq_node: the RLQ controller of one degree of freedom (seed 001 ch. 4-5).

Subscribes ``dof_state`` (or ``gap_state`` for a corner gap ``gap_<i>``;
maglev_msgs/DofState), picks the coordinate named by the ``dof`` parameter,
and publishes ``<dof>/effort`` (maglev_msgs/DofEffort):
``u = -(K1 e + K2 ydot + K3 integral(e))``, ``e = reference - position``.
The gains are designed at start-up from ``inertia``, ``auxiliary_zero`` and
``inverse_rho`` with python-control's lqr (``design: lqr``), or taken from ``gains`` (``design: explicit``).

Run one loop by itself::

    ros2 run maglev_controllers rlq_node --ros-args -r __ns:=/maglev \
        --params-file runs/offset/params/heave_rlq.yaml   # written by maglev run
"""

from maglev_common.node import run_node

from .config import RLQ_PARAMETERS, build_rlq
from .controller_node import DofControllerNode


class RlqNode(DofControllerNode):
    """Thin ROS wrapper of :class:`maglev_controllers.rlq.RlqController`."""

    def __init__(self, **node_options):
        super().__init__('rlq_node', RLQ_PARAMETERS, build_rlq, **node_options)

    def describe(self, design):
        """Log the gains (and the designed closed-loop poles)."""
        k1, k2, k3 = self.controller.gains
        if design is not None:
            poles = ', '.join(f'{p.real:.2f}{p.imag:+.2f}j' for p in design.closed_loop_poles)
            self.get_logger().info(f'{self.dof}: designed K = [{k1:.2f}, {k2:.2f}, {k3:.2f}], '
                                   f'closed-loop poles {poles}')
        self.diagnostics.values.update(K1=f'{k1:.6g}', K2=f'{k2:.6g}', K3=f'{k3:.6g}')


def main(args=None):
    """Console script ``rlq_node``."""
    return run_node(RlqNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
