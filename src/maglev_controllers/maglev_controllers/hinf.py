"""The H2/Hinf output-feedback controller of seed 001 (sec. 5.7, eq. 5.48) and a rule for its gain.

The seed gives the controller's shape, the same for every DOF::

    G_c(s) = K_c (s+0.8)(s+60)(s+62.6)(s+100) / [s (s+57.5)(s+71.5)(s+301.7 +- 299.2j)]

but not ``K_c``, which was tuned on the rig.  With the exact force inversion each
DOF is a pure inertia, ``P(s) = 1 / (I s^2)`` (heave: ``1/(M s^2)``), so the loop
is ``L(s) = K_c G_c(s) / (I s^2)``.  :func:`max_phase_margin_gain` chooses
``K_c`` as the gain with the largest phase margin, a computed, documented rule
(docs/seeds/001_costa_vehicle.md sec. 8: about 28.7 deg near 130 rad/s).
"""

from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import minimize_scalar

from maglev_common.discrete import DiscreteCascade
from maglev_common.validation import finite, positive

ZEROS = (-0.8, -60.0, -62.6, -100.0)
POLES = (0.0, -57.5, -71.5, -301.7 + 299.2j, -301.7 - 299.2j)


def controller_shape():
    """``G_c(s) / K_c`` of eq. 5.48 as a python-control transfer function."""
    return control.zpk(ZEROS, POLES, 1.0)


def loop(gain, inertia):
    """Open loop ``K_c G_c(s) / (I s^2)``."""
    inertia = positive('controller.inertia', inertia, 'kg or kg m^2')
    return gain * controller_shape() * control.tf([1.0], [inertia, 0.0, 0.0])


@dataclass(frozen=True)
class GainChoice:
    """Result of :func:`max_phase_margin_gain`: the gain and the loop's margins there."""

    gain: float
    phase_margin_deg: float
    crossover_rad_s: float
    gain_margin: float


def loop_phase_deg(w):
    """Continuous phase of ``G_c(jw) / (jw)^2`` in degrees (three poles at the origin: -270 deg at DC)."""
    phase = sum(np.arctan2(w, -z) for z in ZEROS)
    phase -= sum(np.arctan2(w - p.imag, -p.real) for p in map(complex, POLES) if p != 0)
    return np.degrees(phase) - 270.0


def max_phase_margin_gain(inertia):
    """``K_c`` that maximises the phase margin of ``K_c G_c / (I s^2)``.

    The phase of the loop does not depend on ``K_c`` (nor on ``I``); the gain only
    moves the crossover.  So the best crossover is the frequency of maximum
    phase, and ``K_c`` sets the loop magnitude to 1 there.
    """
    best = minimize_scalar(lambda log_w: -loop_phase_deg(10.0 ** log_w), bounds=(0.0, 3.0),
                           method='bounded', options={'xatol': 1e-9})
    w = 10.0 ** best.x
    gain = 1.0 / abs(loop(1.0, inertia)(1j * w))
    gm, pm, _, wc = control.margin(loop(gain, inertia))
    return GainChoice(gain=float(gain), phase_margin_deg=float(pm), crossover_rad_s=float(wc),
                      gain_margin=float(gm))


class HinfController:
    """``K_c G_c(s)`` of eq. 5.48 on the position error, Tustin-discretised in sections, one sample per call.

    Sign convention as the RLQ laws (the thesis states none; the project's, see
    docs/seeds/001_costa_vehicle.md sec. 8): ``u = s K_c G_c (ref - y)``
    with ``s = input_sign`` (-1 for heave and corner gaps, +1 for the angles),
    which is negative feedback on ``P = s / (I s^2)``.

    Parameters
    ----------
    gain : float
        ``K_c`` > 0.
    input_sign : float
        See :func:`maglev_controllers.rlq.dof_input_sign`.
    sample_rate_hz : float
        Rate of :meth:`update`, Hz.
    initial_effort : float
        Output at zero error on the first sample, N or N m: ``G_c`` has an
        integrator, whose state is preloaded so a run can start in equilibrium.
    """

    def __init__(self, gain, input_sign, sample_rate_hz, initial_effort=0.0):
        self.gain = positive('controller.gain', gain)
        self.input_sign = float(input_sign)
        self._filter = DiscreteCascade.from_zpk(ZEROS, POLES, self.gain, sample_rate_hz)
        self._filter.reset(output=self.input_sign * finite('controller.initial_effort', initial_effort))

    def update(self, error):
        """Effort for this sample from the position error ``ref - y``."""
        return self.input_sign * self._filter.step(error)

    def step(self, reference, position, rate=None):
        """Effort from the reference and position (``rate`` is not used: no accelerometers)."""
        return self.update(reference - position)
