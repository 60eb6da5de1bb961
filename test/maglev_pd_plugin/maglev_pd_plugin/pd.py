"""The PD law, its parameters, its builder and its :class:`ControllerType` (no ROS here).

The law acts on one coordinate (here the levitated ball's ``heave``, its gap below the
coil, m, growing downward)::

    effort = feedforward * reference + kp * (position - reference) + kd * rate

clipped to ``[min_effort, max_effort]``.  ``feedforward`` is the effort that holds the
coordinate at the reference (the ball: ``R sqrt(m g / k)`` volts per metre of gap, the coil
voltage of equilibrium being ``R i0`` with ``i0 = x0 sqrt(m g / k)``); ``rate`` is the
measured velocity (``dof_state``).  The defaults place the closed-loop poles of the
linearised seed-002 ball (``x'' = 2 g / x0 dx - 2 k i0 / (m x0^2) di``, ``L di/dt = v - R i``) at
``-80`` and ``-20 +- 20j`` rad/s: ``kp = 99.69 V/m``, ``kd = 2.159 V s/m``.

The runner's module: the scenario compiler imports it to find the type (the entry point
``maglev.controller_types: pd = maglev_pd_plugin.pd:PD_TYPE``), so it imports no rclpy.
"""

from maglev_common.parameters import ParameterSpec as P
from maglev_controllers.config import (BuiltController, ControllerType, loop_parameters, reference_schedule,
                                       refuse_next_tick)

PD_PARAMETERS = [p for p in loop_parameters('') if p.name not in ('inertia', 'initial_effort')] + [
    P('kp', 99.69, 'gain on the position error (position - reference)', 'effort/m', -1e9, 1e9),
    P('kd', 2.159, 'gain on the measured rate', 'effort s/m', -1e9, 1e9),
    P('feedforward', 75.17, 'effort per unit of reference that holds the coordinate there (the ball: '
      'R sqrt(m g / k))', 'effort/m', -1e9, 1e9),
    P('min_effort', 0.0, 'lowest effort (the ball: the unipolar driver, 0 V)', 'effort', -1e9, 1e9),
    P('max_effort', 12.0, 'highest effort (the ball: 12 V)', 'effort', -1e9, 1e9),
]


class PdLaw:
    """``effort = feedforward * reference + kp (position - reference) + kd rate``, clipped."""

    def __init__(self, kp, kd, feedforward, min_effort, max_effort):
        self.kp, self.kd, self.feedforward = kp, kd, feedforward
        self.limits = (min_effort, max_effort)

    def step(self, reference, position, rate):
        """The effort of this sample."""
        effort = self.feedforward * reference + self.kp * (position - reference) + self.kd * rate
        low, high = self.limits
        return low if effort < low else high if effort > high else effort


def build_pd(values):
    """The :class:`BuiltController` (law, no design, reference schedule) from validated pd_node values."""
    refuse_next_tick(values, 'pd_node', 'PD law (continuous gains)')
    law = PdLaw(values['kp'], values['kd'], values['feedforward'], values['min_effort'], values['max_effort'])
    return BuiltController(law, None, reference_schedule(values, 'pd_node'))


#: The controller type ``pd``: the node's console script, its class, its parameters and builder;
#: it does not design for ``actuation: next_tick`` (the scenario's actuation is then on_arrival).
PD_TYPE = ControllerType(executable='pd_node', plugin='maglev_pd_plugin.pd_node:PdNode', parameters=PD_PARAMETERS,
                         build=build_pd, next_tick=False)
