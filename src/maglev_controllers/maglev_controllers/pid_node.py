"""pid_node: parallel PID of one coordinate (seed 000, the pivoted beam).

Subscribes ``dof_state`` (maglev_msgs/DofState) and uses the **position** of
``dof``; publishes ``<dof>/effort`` (maglev_msgs/DofEffort) whose effort is the
**coil voltage**, V (allocation ``method: direct``): the equilibrium voltage
plus ``K_p e + K_i integral(e) - K_d d(H y)/dt`` with ``e = H (ref - y)`` in
sensor volts (:mod:`maglev_controllers.pid`).  At start-up the node logs the
closed-loop poles of the linear design (``feedback(G_c G_p, H)``, seed 000 Table 8).

Run one loop by itself::

    ros2 run maglev_controllers pid_node --ros-args -r __ns:=/maglev -p dof:=pitch \
        -p kp:=37.15 -p ki:=87.09 -p kd:=3.82
"""

from maglev_common.node import run_node

from .config import PID_PARAMETERS, build_pid
from .controller_node import DofControllerNode


class PidNode(DofControllerNode):
    """Thin ROS wrapper of :class:`maglev_controllers.pid.PidController`."""

    def __init__(self, **node_options):
        super().__init__('pid_node', PID_PARAMETERS, build_pid, **node_options)

    def describe(self, design):
        """Log the gains and the linear closed-loop poles."""
        c = self.controller
        poles = ', '.join(f'{p.real:.2f}{p.imag:+.2f}j' for p in sorted(design.poles(), key=lambda p: p.real))
        self.get_logger().info(f'{self.dof}: K_p {c.kp:g}, K_i {c.ki:g}, K_d {c.kd:g}; linear closed-loop '
                               f'poles {poles}')
        self.diagnostics.values.update(kp=f'{c.kp:g}', ki=f'{c.ki:g}', kd=f'{c.kd:g}')


def main(args=None):
    """Console script ``pid_node``."""
    return run_node(PidNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
