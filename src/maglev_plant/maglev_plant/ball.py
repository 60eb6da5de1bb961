"""A ball levitated under one coil, with the coil's R-L dynamics (seed 002, eq. 10).

Coordinates and signs: ``x`` is the gap from the coil face to the ball, positive
**downward** (gravity opens it), as seed 002 and the vehicle's heave.  States
``[x, v, i]`` (m, m/s, A); input the coil voltage ``u`` (V)::

    x' = v
    v' = g - (k / m) (i / x)^2
    i' = (u - R i + 2 k v i / x^2) / L

(eq. 10: the force ``k (i/x)^2`` and the motional term of ``L(x) = L + 2k/x``,
with the constant ``L`` in front of ``di/dt`` as the seed writes it; the
printed eq. 5 has the motional term squared in ``i``, a misprint that eq. 10
does not carry).  Mechanical stops: the ball touches the coil at ``min_gap``
and rests on its support at ``rest_gap`` (stiff penalty contacts; the seed
gives neither).  Integrated with RK4 under a zero-order hold on ``u``, in the
same sampled interface as :class:`~maglev_plant.body.MagnetSuspendedBody`.
"""

import math
from dataclasses import dataclass

from maglev_common.validation import ConfigError, finite, positive

from .body import GAP_FLOOR_FRACTION, BodySample, check_stops
from .single_coil import SingleCoilBody


@dataclass
class BallParameters:
    """Parameters of :class:`LevitatedBall` (SI units; defaults: seed 002, Table of sec. 3).

    Attributes
    ----------
    mass : float
        kg (0.04).
    force_constant : float
        ``k`` of ``F = k (i / x)^2``, N m^2/A^2 (1e-4).
    resistance : float
        Coil resistance, ohm (1.2).
    inductance : float
        Coil inductance ``L``, H (0.01).
    rest_gap, min_gap : float
        Gap at which the ball rests on its support, and at which it touches the coil, m.
    contact_stiffness, contact_damping : float
        Penalty contact at a stop, N/m and N s/m.
    gravity : float
        m/s^2 (9.81).
    substeps : int
        RK4 steps per :meth:`LevitatedBall.advance`.
    """

    mass: float = 0.04
    force_constant: float = 1e-4
    resistance: float = 1.2
    inductance: float = 0.01
    rest_gap: float = 0.02
    min_gap: float = 0.002
    contact_stiffness: float = 2.0e4
    contact_damping: float = 20.0
    gravity: float = 9.81
    substeps: int = 4
    dof_names: tuple = ('heave',)

    def __post_init__(self):
        self.mass = positive('plant.mass', self.mass, 'kg')
        self.force_constant = positive('plant.force_constant', self.force_constant, 'N m^2/A^2')
        self.resistance = positive('plant.coil_resistance', self.resistance, 'ohm')
        self.inductance = positive('plant.coil_inductance', self.inductance, 'H')
        check_stops(self)

    def equilibrium_current(self, gap):
        """``i0 = x0 sqrt(m g / k)`` (eq. 12): 0.7517 A at 12 mm."""
        return gap * math.sqrt(self.mass * self.gravity / self.force_constant)


class LevitatedBall(SingleCoilBody):
    """State and integration of the ball and its coil (see the module docstring).

    Parameters
    ----------
    params : BallParameters
    gap : float
        Initial gap, m; the ball starts at rest with the coil carrying the
        current that holds it there (levitating in equilibrium) or, at the
        rest gap, with the coil off if ``energised`` is false.
    energised : bool
        Start with the equilibrium current (True) or none.
    """

    def __init__(self, params, gap, energised=True):
        self.p = params
        gap = finite('plant.initial_position', gap, 'm')
        if not params.min_gap <= gap <= params.rest_gap:
            raise ConfigError('plant.initial_position', f'{gap * 1e3:.3f} mm is outside the stops '
                                                        f'[{params.min_gap * 1e3:g}, {params.rest_gap * 1e3:g}] mm')
        current = params.equilibrium_current(gap) if energised else 0.0
        super().__init__(params, gap, current, params.resistance * current, unipolar=False)

    def _contact(self, x, v):
        p = self.p
        if x > p.rest_gap:
            f = p.contact_stiffness * (x - p.rest_gap) + p.contact_damping * v
            return f if f > 0.0 else 0.0
        if x < p.min_gap:
            f = p.contact_stiffness * (x - p.min_gap) + p.contact_damping * v
            return f if f < 0.0 else 0.0
        return 0.0

    def _derivatives(self, x, v, i, u):
        p = self.p
        mass = p.mass + self.added_mass
        floor = GAP_FLOOR_FRACTION * p.min_gap
        z = x if x > floor else floor
        ratio = i / z
        force = p.force_constant * ratio * ratio   # a product overflows to inf, not an exception
        acceleration = p.gravity - (force + self._contact(x, v) - self.torques[0]) / mass
        current_rate = (u - p.resistance * i + 2.0 * p.force_constant * v * i / (z * z)) / p.inductance
        return v, acceleration, current_rate

    def stops(self):
        """``(min_gap, rest_gap)``, m."""
        return self.p.min_gap, self.p.rest_gap

    def sample(self):
        """Measure the ball now (accelerations: the left limit under the held voltage)."""
        p = self.p
        x, v, i = self.position[0], self.velocity[0], self.current
        _, acceleration, _ = self._derivatives(x, v, i, self.coil_volts[0])
        floor = GAP_FLOOR_FRACTION * p.min_gap
        z = x if x > floor else floor
        return BodySample(position=(x,), velocity=(v,), magnet_gaps=(x,), sensor_gaps=(x,),
                          sensor_accelerations=(acceleration,),
                          magnet_forces=(p.force_constant * (i / z) * (i / z),),
                          at_stop=(x >= p.rest_gap or x <= p.min_gap,), coil_currents=(i,))
