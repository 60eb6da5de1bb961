"""Lead compensators of seed 003 (da Silva, Cutin, Machado 2001, sec. 6) and their decoupled redesign.

The seed designs one loop per plate point on the 1-DOF model (eq. 5.12-5.16)::

    G(s) = -k_i/m / (s^2 - k_x/m) = -23.2 / (s^2 - 2400)      (m/A; k_x = 60 N/m, k_i = 0.58 N/A, m = 25 g)

with the lead ``C(s) = K (s + 49) / (s + 149)`` (eq. 6.3): the zero cancels the
stable plant pole, and unity feedback gives ``s^2 + 100 s - 7301 - 23.2 K``
(eq. 6.5), stable for ``K < -314.7`` (eq. 6.7).  Tustin at h = 1 ms (eq. 6.11;
the seed drops the factor ``(2 + 49 h) / (2 + 149 h)``, which is kept here).

:func:`design_modal_lead` is the fix the seed names but did not build: the same
lead shape on each plate coordinate (heave, roll, pitch) behind the decoupling
allocation, designed on that coordinate's own inertia so that every coordinate
has the closed-loop poles of the seed's 1-DOF design.

Sign convention: the effort is ``u = bias + gain L(e)``, ``e = reference -
position``, with ``L(s) = (s + zero) / (s + pole)``.  A gap coordinate needs a
negative gain (more lift when the gap opens, the seed's ``K < 0``); the angle
coordinates a positive one (:func:`maglev_controllers.rlq.dof_input_sign`).
"""

from dataclasses import dataclass

import control
import numpy as np

from maglev_common.discrete import DiscreteFilter
from maglev_common.validation import ConfigError, finite, positive

#: Seed 003 1-DOF model and lead (eqs. 5.12, 6.3): k_x/m (1/s^2), k_i/m (N/(A kg)), zero and pole (rad/s).
SEED_PLANT_STIFFNESS = 2400.0
SEED_PLANT_GAIN = 23.2
SEED_LEAD_ZERO = 49.0
SEED_LEAD_POLE = 149.0


def seed_point_plant():
    """``G(s) = -23.2 / (s^2 - 2400)`` (eq. 5.16), gap (m) per coil current (A)."""
    return control.tf([-SEED_PLANT_GAIN], [1.0, 0.0, -SEED_PLANT_STIFFNESS])


def lead_shape(zero, pole):
    """``(s + zero) / (s + pole)``."""
    return control.tf([1.0, zero], [1.0, pole])


def point_loop_poles(gain, zero=SEED_LEAD_ZERO, pole=SEED_LEAD_POLE):
    """The three closed-loop poles (rad/s) of ``K (s+zero)/(s+pole)`` on the seed's 1-DOF model (eq. 5.16),
    unity feedback, sorted by real part.

    Two are the roots of eq. 6.5, ``s^2 + 100 s - 7301 - 23.2 K``; the third sits
    near the lead zero (it cancels the stable plant pole at -sqrt(2400) = -48.99
    only approximately).
    """
    loop = control.feedback(gain * lead_shape(zero, pole) * seed_point_plant())
    return tuple(sorted((complex(p) for p in control.poles(loop)), key=lambda p: (p.real, p.imag)))


def continuous_stability_bound(zero=SEED_LEAD_ZERO, pole=SEED_LEAD_POLE):
    """The seed's Routh bound (eq. 6.7): the loop is stable for ``K`` below this (A/m).

    The constant term of ``(s+pole)(s^2 - 2400) + (-23.2 K)(s + zero)`` must be positive:
    ``-2400 pole - 23.2 K zero > 0``.
    """
    return -SEED_PLANT_STIFFNESS * pole / (SEED_PLANT_GAIN * zero)


def sampled_point_loop(mass, stiffness, current_gain, gain, sample_rate_hz, driver_time_constant=0.0,
                       zero=SEED_LEAD_ZERO, pole=SEED_LEAD_POLE):
    """Discrete closed loop of one point lead on a linearised gap, for stability analysis.

    Plant ``m g'' = k_x g - k_i i`` (``stiffness`` k_x > 0 N/m, ``current_gain``
    k_i N/A), behind a current driver ``1 / (tau s + 1)`` (``tau = 0``: ideal), held
    by a zero-order hold; lead ``gain (s + zero)/(s + pole)`` (A/m) by Tustin;
    unity negative feedback.  Three identical point loops on the plate decouple
    into its modes, each seeing the loop with ``mass`` = that mode's mass
    (:func:`maglev_plant.plate.modal_masses`); a point levitating alone sees the
    diagonal of :func:`maglev_plant.plate.point_mass_matrix`.

    Returns
    -------
    control.TransferFunction
        Reference gap to gap, sampled at ``sample_rate_hz``.
    """
    plant = control.tf([-current_gain], [mass, 0.0, -stiffness])
    if driver_time_constant > 0.0:
        plant = plant * control.tf([1.0], [driver_time_constant, 1.0])
    h = 1.0 / positive('sample_rate_hz', sample_rate_hz, 'Hz')
    lead = control.sample_system(gain * lead_shape(zero, pole), h, method='tustin')
    return control.feedback(control.sample_system(plant, h, method='zoh') * lead)


@dataclass(frozen=True)
class LeadDesign:
    """A lead ``gain (s + zero) / (s + pole)`` and the closed-loop poles it was designed for."""

    gain: float
    zero: float
    pole: float
    closed_loop_poles: tuple


def design_modal_lead(inertia, closed_loop_poles, input_sign):
    """The lead of one decoupled plate coordinate.

    Behind the exact-inverse allocation, whose force law uses the measured gaps,
    the magnets' negative stiffness is cancelled and the coordinate is a pure
    inertia, ``I q'' = s u`` (``u`` its effort, ``s = input_sign``; heave:
    ``M z'' = M g - F_z``, the angles: the effort is the generalised moment).  With ``u = bias + gain (s + zero)/(s + pole) e`` the
    closed loop is ``s^3 + pole s^2 + (|gain|/I) s + (|gain|/I) zero``; the three
    parameters place its three roots at ``closed_loop_poles`` (rad/s).  Two
    integrators in the loop: no steady-state error to a reference step.

    Parameters
    ----------
    inertia : float
        Mass (heave, kg) or moment of inertia (kg m^2) of the coordinate.
    closed_loop_poles : sequence of three complex
        Stable, real or in conjugate pairs (e.g. :func:`point_loop_poles`).
    input_sign : float
        -1 for heave (the effort is the upward lift), +1 for the angles.
    """
    inertia = positive('lead.inertia', inertia, 'kg or kg m^2')
    poles = np.asarray(closed_loop_poles, dtype=complex)
    if poles.shape != (3,) or not np.all(poles.real < 0) or abs(poles.imag.sum()) > 1e-9 * abs(poles).max():
        raise ConfigError('lead.closed_loop_poles', f'{list(closed_loop_poles)} must be three stable poles '
                                                    '(real or in conjugate pairs)')
    _, c2, c1, c0 = np.poly(poles).real
    return LeadDesign(gain=float(input_sign * c1 * inertia), zero=float(c0 / c1), pole=float(c2),
                      closed_loop_poles=tuple(complex(p) for p in poles))


class LeadCompensator:
    """``u = bias + gain L(e)``, ``L(s) = (s + zero)/(s + pole)`` Tustin-discretised, one sample per call.

    Parameters
    ----------
    gain : float
        Effort per unit of error at high frequency (the seed's ``K``), e.g. V/m or N/m.
    zero, pole : float
        Corner frequencies, rad/s (> 0; ``zero < pole`` for a lead).
    sample_rate_hz : float
        Rate of :meth:`step`, Hz (seed: 1 kHz).
    bias : float
        Effort at zero error (the equilibrium command: the lead has no integrator).
    min_effort, max_effort : float
        Output limits (the driver's command range).
    """

    def __init__(self, gain, zero, pole, sample_rate_hz, bias=0.0, min_effort=-np.inf, max_effort=np.inf):
        self.gain = finite('controller.gain', gain)
        self.zero = positive('controller.zero_rad_s', zero, 'rad/s')
        self.pole = positive('controller.pole_rad_s', pole, 'rad/s')
        self.bias = finite('controller.bias', bias)
        if not min_effort < max_effort:
            raise ConfigError('controller.max_effort', f'{max_effort:g} must exceed min_effort {min_effort:g}')
        self.min_effort, self.max_effort = float(min_effort), float(max_effort)
        self._filter = DiscreteFilter.from_continuous(self.gain * lead_shape(self.zero, self.pole),
                                                      sample_rate_hz)

    def step(self, reference, position, rate=None):
        """Effort from the reference and position (``rate`` unused: the lead acts on position only)."""
        u = self.bias + self._filter.step(reference - position)
        return self.min_effort if u < self.min_effort else self.max_effort if u > self.max_effort else u
