"""Discrete state feedback with integral tracking and a full-order observer (seed 002, sec. 3-4).

Design (all computed, python-control):

1. linear model of the levitated ball about the gap ``x0`` (states: gap, velocity,
   current deviations; input: coil-voltage deviation; output: gap)::

       A = [[0, 1, 0], [a21, 0, -2 k i0 / (m x0^2)], [0, 2 k i0 / (L x0^2), -R/L]]
       B = [0, 0, 1/L]^T,  C = [1, 0, 0],  i0 = x0 sqrt(m g / k)

   with ``a21 = 2 g / x0``, the derivative of eq. 10 (``linearisation='exact'``),
   or ``a21 = g / x0`` as printed in eq. 14 (``'printed'``: the seed's erratum,
   which its published gains were computed with);
2. ZOH discretisation at the sample period (``control.c2d``), eq. 15;
3. integral tracking (eqs. 18-21): augmented ``[G 0; -C 1]``, ``[H; 0]``, and
   ``K = acker(...)`` on the desired z-plane poles (the seed: ``0.9199 +- 0.0774j``,
   0, 0), ``u = f_a x_a - F x`` with ``F = K[:3]``, ``f_a = -K[3]``;
4. observer ``L = acker(G^T, C^T, poles)^T`` (the seed: ``0.46 +- 0.0387j``, 0).

The law runs as the seed's Simulink scripts (Figs. 3-4): per sample, the
estimate is corrected with the current measurement,
``xhat <- G xhat + H du_prev + L (y - C xhat)``, the integrator adds the previous
error, ``x_a <- x_a + e_prev``, and ``u = f_a x_a - F xhat``.  That timing is the
seed's, not the textbook predictor that :func:`closed_loop_poles` analyses: run
on the design's own linear model the scripts' loop decays at about 0.95-0.96 per
sample (dominant poles 0.949 +- 0.071j for the seed's gains on its printed model,
0.960 +- 0.064j for the redesign on the correct one) instead of the placed |z| = 0.923,
and has an extra lightly damped pair; it is kept because it is what the seed
ran.  In absolute units
the integrator is preloaded so that ``f_a x_a = u0 = R i0`` (the equilibrium
voltage), and the observer sees the applied deviation ``u - u0``.
"""

import math
from dataclasses import dataclass

import control
import numpy as np

from maglev_common.validation import ConfigError, choice, finite, positive


def ball_linear_model(mass, force_constant, resistance, inductance, gap, gravity, linearisation='exact'):
    """``(A, B, C, i0)`` of the ball linearised at ``gap`` (see the module docstring)."""
    m = positive('controller.mass', mass, 'kg')
    k = positive('controller.force_constant', force_constant, 'N m^2/A^2')
    r = positive('controller.resistance', resistance, 'ohm')
    l_coil = positive('controller.inductance', inductance, 'H')
    x0 = positive('controller.equilibrium_gap', gap, 'm')
    g = positive('controller.gravity', gravity, 'm/s^2')
    linearisation = choice('controller.linearisation', linearisation, ('exact', 'printed'))
    i0 = x0 * math.sqrt(m * g / k)
    a21 = (2.0 if linearisation == 'exact' else 1.0) * g / x0
    a = np.array([[0.0, 1.0, 0.0],
                  [a21, 0.0, -2.0 * k * i0 / (m * x0 ** 2)],
                  [0.0, 2.0 * k * i0 / (l_coil * x0 ** 2), -r / l_coil]])
    return a, np.array([[0.0], [0.0], [1.0 / l_coil]]), np.array([[1.0, 0.0, 0.0]]), i0


@dataclass(frozen=True)
class StateFeedbackDesign:
    """Result of :func:`design_state_feedback` (discrete, at ``period_s``)."""

    G: np.ndarray
    H: np.ndarray
    C: np.ndarray
    F: tuple
    f_a: float
    L: tuple
    period_s: float


def design_state_feedback(a, b, c, period_s, controller_poles, observer_poles):
    """ZOH model, integral-tracking gains and observer gains by Ackermann's formula."""
    period_s = positive('controller.period_s', period_s, 's')
    n = a.shape[0]
    if len(controller_poles) != n + 1 or len(observer_poles) != n:
        raise ConfigError('controller.poles', f'need {n + 1} controller and {n} observer poles, got '
                                              f'{len(controller_poles)} and {len(observer_poles)}')
    discrete = control.c2d(control.ss(a, b, c, 0.0), period_s, 'zoh')
    g, h = np.asarray(discrete.A), np.asarray(discrete.B)
    g_aug = np.block([[g, np.zeros((n, 1))], [-c, np.ones((1, 1))]])
    h_aug = np.vstack([h, [[0.0]]])
    # Ackermann's formula needs a reachable (and, for the observer, observable) sampled model; an
    # unstable plant sampled too slowly loses both to rounding (e^(p T) of its fast pole).
    reachable = np.linalg.matrix_rank(control.ctrb(g_aug, h_aug)) == n + 1
    observable = np.linalg.matrix_rank(control.obsv(g, c)) == n
    for ok, what in ((reachable, 'reachable'), (observable, 'observable')):
        if not ok:
            raise ConfigError('controller.period_s', f'the ZOH model at T = {period_s:g} s is not {what} in '
                                                     'floating point: no pole placement at this rate (sample faster)')
    k = np.asarray(control.acker(g_aug, h_aug, controller_poles)).ravel()
    l_obs = np.asarray(control.acker(g.T, c.T, observer_poles)).ravel()
    return StateFeedbackDesign(G=g, H=h, C=c, F=tuple(float(x) for x in k[:n]), f_a=float(-k[n]),
                               L=tuple(float(x) for x in l_obs), period_s=period_s)


def conjugate_poles(real, imag, field):
    """Poles from real and imaginary parts (a complex pole needs its conjugate listed too)."""
    if len(real) != len(imag):
        raise ConfigError(field, f'{len(real)} real parts and {len(imag)} imaginary parts')
    poles = [complex(finite(f'{field}[{i}]', re), finite(f'{field}[{i}]', im))
             for i, (re, im) in enumerate(zip(real, imag))]
    for p in poles:
        if p.imag and not any(abs(q - p.conjugate()) < 1e-12 for q in poles):
            raise ConfigError(field, f'pole {p} has no conjugate in the list')
        if abs(p) >= 1.0:
            raise ConfigError(field, f'pole {p} is not inside the unit circle')
    return poles


class ObserverStateFeedback:
    """The seed's discrete law with its observer, in absolute units (see the module docstring).

    Parameters
    ----------
    design : StateFeedbackDesign
    equilibrium_gap : float
        ``x0``, m.
    equilibrium_volts : float
        ``u0``, V: the integrator is preloaded with it.
    min_volts, max_volts : float
        Range of the coil voltage the driver can apply, V; the observer uses the
        applied (limited) value.
    """

    def __init__(self, design, equilibrium_gap, equilibrium_volts, min_volts, max_volts):
        if max_volts <= min_volts:
            raise ConfigError('controller.max_volts', f'must be above min_volts ({min_volts:g} V)')
        self.design = design
        self.x0 = equilibrium_gap
        self.u0 = equilibrium_volts
        self.limits = (min_volts, max_volts)
        self._g = [list(map(float, row)) for row in design.G]
        self._h = [float(x) for x in np.ravel(design.H)]
        self._estimate = [0.0] * len(self._h)
        self._integral = equilibrium_volts / design.f_a if design.f_a else 0.0
        self._previous_error = 0.0
        self._previous_du = 0.0

    @property
    def estimate(self):
        """Estimated deviation state ``[dx, v, di]`` (m, m/s, A)."""
        return tuple(self._estimate)

    def step(self, reference, position, rate=None):
        """Coil voltage for this sample from the reference and the measured gap (m)."""
        g, h, lo = self._g, self._h, self.design.L
        x = self._estimate
        innovation = (position - self.x0) - x[0]
        self._estimate = [sum(gij * xj for gij, xj in zip(row, x)) + hi * self._previous_du + li * innovation
                          for row, hi, li in zip(g, h, lo)]
        self._integral += self._previous_error
        self._previous_error = reference - position
        u = self.design.f_a * self._integral - sum(f * xi for f, xi in zip(self.design.F, self._estimate))
        low, high = self.limits
        u = low if u < low else high if u > high else u
        self._previous_du = u - self.u0
        return u


def closed_loop_poles(design, plant_g, plant_h):
    """Eigenvalues of the design's loop (prediction observer) around a discrete plant ``(G_p, H_p)``.

    State ``[x, xhat, x_a]``: ``x+ = G_p x + H_p u``, ``xhat+ = G xhat + H u + L C (x - xhat)``,
    ``x_a+ = x_a - C x``, ``u = f_a x_a - F xhat``.  With the design's own model this is
    the placed poles (separation); with another plant it shows what the gains do there.
    """
    g, h, c = design.G, design.H, design.C
    f = np.array([design.F])
    lo = np.array([design.L]).T
    n = g.shape[0]
    top = np.hstack([plant_g, -plant_h @ f, plant_h * design.f_a])
    middle = np.hstack([lo @ c, g - h @ f - lo @ c, h * design.f_a])
    bottom = np.hstack([-c, np.zeros((1, n)), np.ones((1, 1))])
    return np.linalg.eigvals(np.vstack([top, middle, bottom]))
