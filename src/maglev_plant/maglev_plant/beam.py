"""A pivoted beam lifted at one end by a coil acting on a permanent magnet (seed 000, eqs. 5.1-5.4).

Coordinate: the beam angle ``theta`` from the horizontal (rad), one mechanical
DOF (named ``pitch``: a rotation about the pivot axis), and the coil current
``i`` (A); input the coil voltage ``u`` (V)::

    theta'' = (C_e / J) (i / (l sin theta))^2 - m g r cos(theta) / J
    i'      = (u - R i) / L

(eq. 5.1 as printed lacks the minus sign of the gravity term; eqs. 5.3-5.4
carry it).  ``C_e i^2 / (l sin theta)^2`` enters as a torque, as the seed's
numbers do.  The law is singular at ``theta = 0``: ``|sin theta|`` is floored at
``sin(singular_angle)``.  Mechanical stops: at ``min_angle`` the magnet reaches
the surface (seed: -0.029 rad), at ``max_angle`` the beam meets its upper limit
(not in the seed).  RK4 under a zero-order hold, in the sampled interface of
:class:`~maglev_plant.body.MagnetSuspendedBody`; the "gaps" reported are the
angle itself (what the Hall sensor sees).
"""

import math
from dataclasses import dataclass

from maglev_common.validation import ConfigError, finite, non_negative, positive

from .body import BodySample
from .single_coil import SingleCoilBody


@dataclass
class BeamParameters:
    """Parameters of :class:`PivotedBeam` (SI units; defaults: seed 000, Table 6)."""

    mass: float = 0.15
    magnet_arm: float = 0.23           # l
    cm_offset: float = 0.014           # r
    inertia: float = 0.967             # J (Table 6; a 0.15 kg beam would have ~2.6e-3, see docs)
    force_constant: float = 3.0e-7     # C_e
    resistance: float = 1.6
    inductance: float = 0.96e-3
    gravity: float = 9.81
    min_angle: float = -0.029
    max_angle: float = 0.1
    singular_angle: float = 1e-4
    stop_stiffness: float = 1e4        # N m/rad
    stop_damping: float = 50.0         # N m s/rad
    substeps: int = 4
    dof_names: tuple = ('pitch',)

    def __post_init__(self):
        for name in ('mass', 'magnet_arm', 'cm_offset', 'inertia', 'force_constant', 'resistance', 'inductance',
                     'gravity', 'singular_angle', 'stop_stiffness'):
            setattr(self, name, positive(f'plant.{name}', getattr(self, name)))
        self.stop_damping = non_negative('plant.stop_damping', self.stop_damping)
        if not self.min_angle < self.max_angle:
            raise ConfigError('plant.min_angle', f'must be below plant.max_angle ({self.max_angle:g} rad)')

    def equilibrium_current(self, angle):
        """``i = sqrt(m g r cos(theta) (l sin theta)^2 / C_e)`` (eq. 5.8): 0.0603 A at 0.001 rad."""
        arm = self.magnet_arm * max(abs(math.sin(angle)), math.sin(self.singular_angle))
        return math.sqrt(self.mass * self.gravity * self.cm_offset * math.cos(angle) * arm * arm
                         / self.force_constant)


class PivotedBeam(SingleCoilBody):
    """State and integration of the beam and its coil (see the module docstring).

    Parameters
    ----------
    params : BeamParameters
    angle : float
        Initial angle, rad; the beam starts at rest there with the current that holds it.
    """

    def __init__(self, params, angle):
        self.p = params
        angle = finite('plant.initial_position', angle, 'rad')
        if not params.min_angle <= angle <= params.max_angle:
            raise ConfigError('plant.initial_position', f'{angle:g} rad is outside the stops '
                                                        f'[{params.min_angle:g}, {params.max_angle:g}] rad')
        current = params.equilibrium_current(angle)
        super().__init__(params, angle, current, params.resistance * current, unipolar=True)

    def _derivatives(self, theta, omega, i, u):
        p = self.p
        arm = p.magnet_arm * max(abs(math.sin(theta)), math.sin(p.singular_angle))
        ratio = i / arm
        torque = p.force_constant * ratio * ratio - p.mass * p.gravity * p.cm_offset * math.cos(theta) \
            + self.torques[0]
        if theta < p.min_angle:
            torque += max(-p.stop_stiffness * (theta - p.min_angle) - p.stop_damping * omega, 0.0)
        elif theta > p.max_angle:
            torque += min(-p.stop_stiffness * (theta - p.max_angle) - p.stop_damping * omega, 0.0)
        return omega, torque / p.inertia, (u - p.resistance * i) / p.inductance

    def stops(self):
        """``(min_angle, max_angle)``, rad."""
        return self.p.min_angle, self.p.max_angle

    def sample(self):
        """Measure the beam now (angular acceleration: the left limit under the held voltage)."""
        p = self.p
        x, v, i = self.position[0], self.velocity[0], self.current
        _, acceleration, _ = self._derivatives(x, v, i, self.coil_volts[0])
        arm = p.magnet_arm * max(abs(math.sin(x)), math.sin(p.singular_angle))
        return BodySample(position=(x,), velocity=(v,), magnet_gaps=(x,), sensor_gaps=(x,),
                          sensor_accelerations=(acceleration,),
                          magnet_forces=(p.force_constant * (i / arm) * (i / arm) / p.magnet_arm,),
                          at_stop=(x <= p.min_angle or x >= p.max_angle,), coil_currents=(i,))
