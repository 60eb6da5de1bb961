"""lead_node: a lead compensator on the position of one coordinate (seed 003, the triangular plate).

Subscribes ``gap_state`` (a plate point ``gap_<i>``) or ``dof_state`` (heave,
roll, pitch) and uses the **position only**; publishes ``<dof>/effort``
(maglev_msgs/DofEffort): ``bias + K (s + zero)/(s + pole)`` on ``e = ref - y``,
Tustin-discretised at ``control_rate_hz`` (:mod:`maglev_controllers.lead`).
With ``design: explicit`` the lead is the seed's (eq. 6.3, effort = driver
volts, allocation ``direct``); with ``design: modal`` it is designed on the
coordinate's inertia and stiffness (effort = force or moment, allocation
``exact_inverse`` with the plate geometry).

Run one point loop by itself::

    ros2 run maglev_controllers lead_node --ros-args -r __ns:=/maglev -p dof:=gap_1 \
        -p gain:=-3000.0 -p initial_effort:=3.06 -p min_effort:=0.0 -p max_effort:=5.0
"""

from maglev_common.node import run_node

from .config import LEAD_PARAMETERS, build_lead
from .controller_node import DofControllerNode


class LeadNode(DofControllerNode):
    """Thin ROS wrapper of :class:`maglev_controllers.lead.LeadCompensator`."""

    def __init__(self, **node_options):
        super().__init__('lead_node', LEAD_PARAMETERS, build_lead, **node_options)

    def describe(self, design):
        """Log the lead (and, for a modal design, the closed-loop poles it places)."""
        c = self.controller
        text = f'{self.dof}: {c.gain:.6g} (s + {c.zero:.4g})/(s + {c.pole:.4g}), bias {c.bias:.6g}'
        if design is not None:
            text += ', placed poles ' + ', '.join(f'{p.real:.2f}{p.imag:+.2f}j' for p in design.closed_loop_poles)
        self.get_logger().info(text)
        self.diagnostics.values.update(gain=f'{c.gain:.6g}', zero=f'{c.zero:.6g}', pole=f'{c.pole:.6g}')


def main(args=None):
    """Console script ``lead_node``."""
    return run_node(LeadNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
