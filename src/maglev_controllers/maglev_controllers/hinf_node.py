"""hinf_node: the H2/Hinf output-feedback controller of one degree of freedom (seed 001 sec. 5.7).

Subscribes ``dof_state`` (or ``gap_state`` for a corner gap; maglev_msgs/DofState)
and uses the **position only** (the seed's H2/Hinf loop had no accelerometers),
publishing ``<dof>/effort`` (maglev_msgs/DofEffort):
``u = s K_c G_c(z) e`` with ``G_c`` of eq. 5.48 Tustin-discretised at
``control_rate_hz``, ``e = reference - position`` and ``s = -1`` for heave and
corner gaps, ``+1`` for angles.  ``gain_rule: max_phase_margin`` (the default) chooses
``K_c`` at start-up as the gain of maximum phase margin of ``K_c G_c / (inertia s^2)``;
``gain_rule: explicit`` takes ``gain``.

Run one loop by itself::

    ros2 run maglev_controllers hinf_node --ros-args -r __ns:=/maglev \
        --params-file runs/hinf/params/heave_hinf.yaml   # written by maglev run
"""

from maglev_common.node import run_node

from .config import HINF_PARAMETERS, build_hinf
from .controller_node import DofControllerNode


class HinfNode(DofControllerNode):
    """Thin ROS wrapper of :class:`maglev_controllers.hinf.HinfController`."""

    def __init__(self, **node_options):
        super().__init__('hinf_node', HINF_PARAMETERS, build_hinf, **node_options)

    def describe(self, choice):
        """Log K_c (and the margins of the maximum-phase-margin rule)."""
        gain = self.controller.gain
        if choice is not None:
            self.get_logger().info(f'{self.dof}: K_c = {gain:.4g} (maximum phase margin '
                                   f'{choice.phase_margin_deg:.1f} deg at {choice.crossover_rad_s:.1f} rad/s, '
                                   f'gain margin {choice.gain_margin:.2f})')
        self.diagnostics.values.update(K_c=f'{gain:.6g}')


def main(args=None):
    """Console script ``hinf_node``."""
    return run_node(HinfNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
