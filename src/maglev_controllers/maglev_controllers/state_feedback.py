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

With ``actuation: next_tick`` (:mod:`maglev_common.actuation`: the command computed from sample ``k``
acts from tick ``k + 1``) the design is made on the delay-augmented model instead
(:func:`design_state_feedback_next_tick`): ``z = [x, p]`` with ``p_k`` the deviation in force over
``[t_k, t_k+1)`` (the previous command), ``z+ = [[G, H], [0, 0]] z + [0, 1]^T du``, integral tracking
on it with the seed's four poles and one more at 0 for the delay (deadbeat), and a *current*
estimator of ``x`` with the seed's observer poles (the period the delay gives is the time to use the
sample just taken)::

    xbar_k = G xhat_k-1 + H p_k-1,   xhat_k = xbar_k + L (y_k - C xbar_k),
    u_k = f_a x_a,k - F [xhat_k, p_k],   x_a,k+1 = x_a,k + e_k

with ``L = acker(G^T, (C G)^T, poles)^T`` (estimate error ``(G - L C G)``).  ``p`` needs no estimate:
it is the command the law itself sent a sample before.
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
    """Result of :func:`design_state_feedback` or :func:`design_state_feedback_next_tick` (discrete, at
    ``period_s``): ``G, H, C`` the ZOH model of ``x``; ``F`` on ``x`` (and, next_tick, on ``p``, its
    last element); ``L`` the observer of ``x``; ``closed_loop_poles`` of the next-tick loop (z-plane)."""

    G: np.ndarray
    H: np.ndarray
    C: np.ndarray
    F: tuple
    f_a: float
    L: tuple
    period_s: float
    next_tick: bool = False
    closed_loop_poles: tuple = ()


def design_state_feedback(a, b, c, period_s, controller_poles, observer_poles):
    """ZOH model, integral-tracking gains and observer gains by Ackermann's formula."""
    period_s, n, g, h = _sampled(a, b, c, period_s, controller_poles, observer_poles)
    g_aug = np.block([[g, np.zeros((n, 1))], [-c, np.ones((1, 1))]])
    h_aug = np.vstack([h, [[0.0]]])
    # Ackermann's formula needs a reachable (and, for the observer, observable) sampled model; an
    # unstable plant sampled too slowly loses both to rounding (e^(p T) of its fast pole).
    _placeable(g_aug, h_aug, g, c, period_s)
    k = np.asarray(control.acker(g_aug, h_aug, controller_poles)).ravel()
    l_obs = np.asarray(control.acker(g.T, c.T, observer_poles)).ravel()
    return StateFeedbackDesign(G=g, H=h, C=c, F=tuple(float(x) for x in k[:n]), f_a=float(-k[n]),
                               L=tuple(float(x) for x in l_obs), period_s=period_s)


def _sampled(a, b, c, period_s, controller_poles, observer_poles):
    """``(period_s, n, G, H)``: the period and the pole counts checked, and the ZOH model at ``period_s``."""
    period_s = positive('controller.period_s', period_s, 's')
    n = a.shape[0]
    if len(controller_poles) != n + 1 or len(observer_poles) != n:
        raise ConfigError('controller.poles', f'need {n + 1} controller and {n} observer poles, got '
                                              f'{len(controller_poles)} and {len(observer_poles)}')
    discrete = control.c2d(control.ss(a, b, c, 0.0), period_s, 'zoh')
    return period_s, n, np.asarray(discrete.A), np.asarray(discrete.B)


def _placeable(g_aug, h_aug, g, c, period_s):
    """Raise if the sampled model lost reachability or observability to rounding (see below)."""
    n_aug, n = g_aug.shape[0], g.shape[0]
    reachable = np.linalg.matrix_rank(control.ctrb(g_aug, h_aug)) == n_aug
    observable = np.linalg.matrix_rank(control.obsv(g, c)) == n
    for ok, what in ((reachable, 'reachable'), (observable, 'observable')):
        if not ok:
            raise ConfigError('controller.period_s', f'the ZOH model at T = {period_s:g} s is not {what} in '
                                                     'floating point: no pole placement at this rate (sample faster)')


def design_state_feedback_next_tick(a, b, c, period_s, controller_poles, observer_poles, next_tick_pole=0.0):
    """Integral-tracking gains on the delay-augmented ZOH model and the current estimator of ``x``
    (see the module docstring): ``controller_poles`` as for :func:`design_state_feedback` (n + 1) plus
    ``next_tick_pole`` for the delay state; ``observer_poles`` (n)."""
    period_s, n, g, h = _sampled(a, b, c, period_s, controller_poles, observer_poles)
    g_d = np.block([[g, h], [np.zeros((1, n)), np.zeros((1, 1))]])
    h_d = np.vstack([np.zeros((n, 1)), [[1.0]]])
    c_d = np.hstack([c, [[0.0]]])
    g_aug = np.block([[g_d, np.zeros((n + 1, 1))], [-c_d, np.ones((1, 1))]])
    h_aug = np.vstack([h_d, [[0.0]]])
    _placeable(g_aug, h_aug, g, c, period_s)
    k = np.asarray(control.acker(g_aug, h_aug, list(controller_poles) + [next_tick_pole])).ravel()
    l_obs = np.asarray(control.acker(g.T, (c @ g).T, observer_poles)).ravel()    # the current estimator
    design = StateFeedbackDesign(G=g, H=h, C=c, F=tuple(float(x) for x in k[:n + 1]), f_a=float(-k[n + 1]),
                                 L=tuple(float(x) for x in l_obs), period_s=period_s, next_tick=True)
    return StateFeedbackDesign(**{**design.__dict__,
                                  'closed_loop_poles': tuple(complex(p) for p in next_tick_loop_poles(design, g, h))})


def next_tick_loop_poles(design, plant_g, plant_h):
    """Eigenvalues of the next-tick law (:func:`design_state_feedback_next_tick`) around a discrete plant
    ``(G_p, H_p)`` whose input acts one sample late.  State ``[x, p, xbar, x_a]``::

        xhat = xbar + L C (x - xbar),   u = f_a x_a - F_x xhat - F_p p,
        x+ = G_p x + H_p p,   p+ = u,   xbar+ = G xhat + H p,   x_a+ = x_a - C x
    """
    g, h, c = design.G, design.H, design.C
    n = g.shape[0]
    f_x, f_p = np.array([design.F[:n]]), design.F[n]
    lc = np.array([design.L]).T @ c
    correct = np.hstack([lc, np.zeros((n, 1)), np.eye(n) - lc, np.zeros((n, 1))])   # xhat in the state
    zeros = np.zeros
    rows = [np.hstack([plant_g, plant_h, zeros((n, n)), zeros((n, 1))]),
            -f_x @ correct + np.hstack([zeros((1, n)), [[-f_p]], zeros((1, n)), [[design.f_a]]]),
            g @ correct + np.hstack([zeros((n, n)), h, zeros((n, n)), zeros((n, 1))]),
            np.hstack([-c, zeros((1, 1)), zeros((1, n)), np.ones((1, 1))])]
    return np.linalg.eigvals(np.vstack(rows))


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
        if self.design.next_tick:
            return self._step_next_tick(reference, position)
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

    def _step_next_tick(self, reference, position):
        """The next-tick law (module docstring): the prediction corrected with this sample, ``u_k`` from it
        and ``p_k``, then the prediction and the integral for ``k + 1``."""
        n = len(self._h)
        f, p = self.design.F, self._previous_du
        innovation = (position - self.x0) - self._estimate[0]
        current = [xi + li * innovation for xi, li in zip(self._estimate, self.design.L)]
        u = self.design.f_a * self._integral - sum(fi * xi for fi, xi in zip(f[:n], current)) - f[n] * p
        low, high = self.limits
        u = low if u < low else high if u > high else u
        self._estimate = [sum(gij * xj for gij, xj in zip(row, current)) + hi * p
                          for row, hi in zip(self._g, self._h)]
        self._integral += reference - position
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
