"""rlq_node: the RLQ controller of one degree of freedom (seed 001 ch. 4-5).

Subscribes ``dof_state`` (or ``gap_state`` for a corner gap ``gap_<i>``;
maglev_msgs/DofState), picks the coordinate named by the ``dof`` parameter,
and publishes ``<dof>/effort`` (maglev_msgs/DofEffort):
``u = -(K1 e + K2 ydot + K3 integral(e))``, ``e = reference - position``
(``actuation: next_tick``: ``u_k = -(K1 e_k + K2 ydot_k + K3 zeta_k + K4 u_k-1)``, the command
taking effect one period after its sample).  The gains are designed at start-up from
``inertia``, ``auxiliary_zero`` and ``inverse_rho`` with python-control's lqr (next_tick: dlqr
on the delay-augmented discrete model, :mod:`maglev_controllers.rlq`) (``design: lqr``), or
taken from ``gains``: the same design made by the runner (``design: handed_over``, what
``maglev run`` gives its rlq_node processes, which then import no python-control) or a user's
(``design: explicit``).  Given gains are checked with numpy only (the loop with the one-period
delay must be stable).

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
        """Log the gains (and the designed closed-loop poles: rad/s, or z-plane for the next-tick design),
        saying whether the node designed them or the runner handed them over."""
        gains = self.controller.gains
        if design is not None:
            digits = 2 if design.period_s is None else 5
            poles = ', '.join(f'{p.real:.{digits}f}{p.imag:+.{digits}f}j' for p in design.closed_loop_poles)
            plane = 's-plane' if design.period_s is None else f'z-plane at {1.0 / design.period_s:g} Hz, next_tick'
            listed = ', '.join(f'{k:.2f}' for k in gains)
            gains_text = (f'K = [{listed}] handed over by the runner (its lqr design)' if design.handed_over
                          else f'designed K = [{listed}]')
            self.get_logger().info(f'{self.dof}: {gains_text}, closed-loop poles ({plane}) {poles}')
        self.diagnostics.values.update({f'K{i + 1}': f'{k:.6g}' for i, k in enumerate(gains)})


def main(args=None):
    """Console script ``rlq_node``."""
    return run_node(RlqNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
