"""state_feedback_node: discrete state feedback with integral tracking and an observer (seed 002).

Subscribes ``dof_state`` (maglev_msgs/DofState) and uses the **position** of ``dof``
(the ball's gap); publishes ``<dof>/effort`` (maglev_msgs/DofEffort) whose effort
is the **coil voltage**, V (allocation ``method: direct``).  The gains are
computed at start-up by pole placement on the linearised ball model at
``control_rate_hz`` (:mod:`maglev_controllers.state_feedback`); ``linearisation:
printed`` reproduces the seed's published gains, ``exact`` the redesign; with ``actuation:
next_tick`` the design includes the one-period delay of the command.

Run one loop by itself::

    ros2 run maglev_controllers state_feedback_node --ros-args -r __ns:=/maglev \
        --params-file runs/ball/params/heave_state_feedback.yaml   # written by maglev run
"""

import numpy as np

from maglev_common.node import run_node

from .config import STATE_FEEDBACK_PARAMETERS, build_state_feedback
from .controller_node import DofControllerNode


class StateFeedbackNode(DofControllerNode):
    """Thin ROS wrapper of :class:`maglev_controllers.state_feedback.ObserverStateFeedback`."""

    def __init__(self, **node_options):
        super().__init__('state_feedback_node', STATE_FEEDBACK_PARAMETERS, build_state_feedback, **node_options)

    def describe(self, design):
        """Log the designed gains."""
        f = ', '.join(f'{x:.4f}' for x in design.F)
        lo = ', '.join(f'{x:.4f}' for x in design.L)
        poles = np.linalg.eigvals(design.G)
        loop = ''
        if design.next_tick:
            loop = ', next_tick closed-loop poles ' + ', '.join(f'{p.real:.4f}{p.imag:+.4f}j'
                                                                for p in design.closed_loop_poles)
        self.get_logger().info(f'{self.dof}: F = [{f}], f_a = {design.f_a:.4f}, L = [{lo}] '
                               f'(open-loop |z| {", ".join(f"{abs(p):.4f}" for p in poles)}{loop})')
        self.diagnostics.values.update(F=f, f_a=f'{design.f_a:.6g}', L=lo)


def main(args=None):
    """Console script ``state_feedback_node``."""
    return run_node(StateFeedbackNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
