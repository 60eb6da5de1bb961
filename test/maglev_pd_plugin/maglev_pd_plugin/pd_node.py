"""pd_node: the PD law of :mod:`maglev_pd_plugin.pd` on one coordinate, as a ROS 2 node.

Subscribes ``dof_state`` (or ``gap_state`` for a corner gap) and publishes ``<dof>/effort``, as
every per-DOF controller node does (:class:`maglev_controllers.controller_node.DofControllerNode`).
"""

from maglev_common.node import run_node
from maglev_controllers.controller_node import DofControllerNode

from .pd import PD_PARAMETERS, build_pd


class PdNode(DofControllerNode):
    """The PD law's node: its parameters and builder, and what it logs."""

    def __init__(self, **node_options):
        super().__init__('pd_node', PD_PARAMETERS, build_pd, **node_options)

    def describe(self, design):
        """Log the gains and put them on /diagnostics."""
        law = self.controller
        self.get_logger().info(f'{self.dof}: PD kp {law.kp:.6g}, kd {law.kd:.6g}, feedforward {law.feedforward:.6g}')
        self.diagnostics.values.update(kp=f'{law.kp:.6g}', kd=f'{law.kd:.6g}')


def main(args=None):
    """Console script ``pd_node``."""
    return run_node(PdNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
