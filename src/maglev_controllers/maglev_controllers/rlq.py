"""RLQ (LQR by root-square locus) per degree of freedom, seed 001 ch. 4 and 5.

Per-DOF model with integral action (sec. 5.2)::

    x = [e, ydot, integral(e)],  e = ref - y
    A = [[0, -1, 0], [0, 0, 0], [1, 0, 0]],   B = [0, b, 0]^T

with ``b = -1/M`` for heave (input ``F_z``, gap positive downward, so lift
decreases the gap) and ``b = +1/I`` for roll, pitch and torsion (input the
moment).  The design output ``yhat = Chat x`` puts a double auxiliary zero at
``zhat`` (eq. 5.24): ``Chat = [2 zhat, 1, -zhat^2]`` and ``Q = Chat^T Chat``.
``rho`` is chosen on the root-square locus (eq. 4.17) and
``K = lqr(A, B, Q, rho)``.

Control law (sec. 5.3, Annex D)::

    u = -(K1 e + K2 ydot + K3 integral(e))

with the integral discretised by Tustin at the controller's rate.

With ``actuation: next_tick`` (:mod:`maglev_common.actuation`) the command computed from
sample ``k`` acts from tick ``k + 1`` on, and the design is made on the delay-augmented
discrete model instead (:func:`design_rlq_next_tick`)::

    X_k = [e_k, ydot_k, zeta_k, u_k-1],   X_k+1 = Phi X_k + Gamma u_k
    Phi = [[Phi_p, 0, Gamma_p], [T, 0, 1, 0], [0, 0, 0, 0]],   Gamma = [0, 0, 0, 1]^T

``(Phi_p, Gamma_p)`` the zero-order-hold model of ``[e, ydot]`` at the period ``T``,
``zeta_k+1 = zeta_k + T e_k`` the controller's own (forward-rectangle) integral, and
``K = dlqr(Phi, Gamma, T diag(Q, 0), T rho)``: the continuous cost sampled at ``T``, so that
the gains tend to the continuous ones as ``T -> 0``.  The law is then
``u_k = -(K1 e_k + K2 ydot_k + K3 zeta_k + K4 u_k-1)``.

python-control is imported by the functions that design (and by the continuous law's Tustin
integral); the loop poles of given gains (:func:`loop_poles`, :func:`delayed_loop_poles`) and the
next-tick law need numpy only.
"""

from dataclasses import dataclass

import numpy as np

from maglev_common.discrete import DiscreteFilter
from maglev_common.validation import ConfigError, finite, in_range, positive

DOF_MODEL_A = ((0.0, -1.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))

#: Sign of the input column ``B[1]``: heave and SISO corners are forces on a
#: downward gap, the angular DOFs are moments on an angle.
INPUT_SIGN = {'heave': -1.0, 'roll': 1.0, 'pitch': 1.0, 'torsion': 1.0, 'corner': -1.0}


def dof_input_sign(dof):
    """``-1`` for heave and corner gaps (``gap_1``..), ``+1`` for angles."""
    if dof.startswith('gap_'):
        return INPUT_SIGN['corner']
    if dof not in INPUT_SIGN:
        raise ConfigError('controller.dof', f'{dof!r} is not heave, roll, pitch, torsion or gap_<i>')
    return INPUT_SIGN[dof]


def dof_model(inertia, input_sign):
    """State-space ``(A, B)`` of one DOF with integral action (sec. 5.2)."""
    inertia = positive('controller.inertia', inertia, 'kg or kg m^2')
    a = np.array(DOF_MODEL_A)
    b = np.array([[0.0], [input_sign / inertia], [0.0]])
    return a, b


def auxiliary_zero_weights(zero):
    """``Q = Chat^T Chat`` placing a double auxiliary zero at ``zero`` (eq. 5.24)."""
    zero = in_range('controller.auxiliary_zero', zero, high=0.0, high_open=True, unit='rad/s')
    c_hat = np.array([[2.0 * zero, 1.0, -zero * zero]])
    return c_hat.T @ c_hat


@dataclass(frozen=True)
class RlqDesign:
    """Result of :func:`design_rlq` or :func:`design_rlq_next_tick`.

    Attributes
    ----------
    gains : tuple of float
        ``(K1, K2, K3)`` on ``[e, ydot, integral(e)]`` (continuous design), or
        ``(K1, K2, K3, K4)`` on ``[e, ydot, zeta, u_prev]`` (next-tick design).
    closed_loop_poles : tuple of complex
        Eigenvalues of ``A - B K`` (rad/s), or of ``Phi - Gamma K`` (z-plane) for the next-tick design.
    rho : float
        Control weight.
    period_s : float or None
        Sample period of a discrete (next-tick) design, s; ``None`` for the continuous one.
    handed_over : bool
        True if the gains were designed by the runner and handed to the node (``design: handed_over``):
        the poles are then the node's eigenvalues of its loop with them (:func:`loop_poles`,
        :func:`delayed_loop_poles`).
    """

    gains: tuple
    closed_loop_poles: tuple
    rho: float
    period_s: float = None
    handed_over: bool = False


def design_rlq(inertia, input_sign, auxiliary_zero, inverse_rho):
    """LQR gains of one DOF from its inertia, auxiliary zero and ``1/rho``.

    Parameters
    ----------
    inertia : float
        Mass (kg) for heave/corner, moment of inertia (kg m^2) otherwise.
    input_sign : float
        ``B[1]`` sign, see :func:`dof_input_sign`.
    auxiliary_zero : float
        Double auxiliary zero ``zhat`` < 0, rad/s (seed: -32, torsion -40).
    inverse_rho : float
        ``1/rho`` > 0 (seed: heave 184000, roll 700, pitch 1340, torsion
        1800, SISO corner 13300).
    """
    import control
    a, b = dof_model(inertia, input_sign)
    q = auxiliary_zero_weights(auxiliary_zero)
    rho = 1.0 / positive('controller.inverse_rho', inverse_rho)
    gains, _, poles = control.lqr(a, b, q, np.array([[rho]]))
    return RlqDesign(gains=tuple(float(k) for k in np.ravel(gains)),
                     closed_loop_poles=tuple(complex(p) for p in poles), rho=rho)


def _delayed(sampled_a, sampled_b, period_s):
    """``(Phi, Gamma)`` of :func:`delayed_dof_model` from the zero-order-hold ``[e, ydot]`` model."""
    phi = np.zeros((4, 4))
    phi[:2, :2] = sampled_a
    phi[:2, 3] = np.ravel(sampled_b)
    phi[2, 0], phi[2, 2] = period_s, 1.0
    gamma = np.array([[0.0], [0.0], [0.0], [1.0]])
    return phi, gamma


def delayed_dof_model(inertia, input_sign, period_s):
    """``(Phi, Gamma)`` of one DOF with the controller's integral and a one-period command delay
    (see the module docstring): state ``[e, ydot, zeta, u_prev]``, input the command ``u_k``; the
    zero-order hold by python-control's ``c2d`` (the model :func:`design_rlq_next_tick` designs on)."""
    import control
    period_s = positive('controller.period_s', period_s, 's')
    a, b = dof_model(inertia, input_sign)
    sampled = control.c2d(control.ss(a[:2, :2], b[:2], np.eye(2), np.zeros((2, 1))), period_s, 'zoh')
    return _delayed(sampled.A, sampled.B, period_s)


def delayed_loop_poles(gains, inertia, input_sign, period_s):
    """z-plane poles of the law ``u_k = -(K1 e + K2 ydot + K3 zeta + K4 u_prev)`` on the model of
    :func:`delayed_dof_model` (``gains`` of 3 elements: ``K4 = 0``), numpy only: the ``[e, ydot]``
    model's matrix is nilpotent, so its zero-order hold is exact in closed form
    (``Phi_p = [[1, -T], [0, 1]]``, ``Gamma_p = b [-T^2/2, T]``; ``c2d`` gives the same within rounding)."""
    period_s = positive('controller.period_s', period_s, 's')
    _, b = dof_model(inertia, input_sign)
    rate_input = b[1, 0]
    phi, gamma = _delayed(np.array([[1.0, -period_s], [0.0, 1.0]]),
                          np.array([-rate_input * period_s * period_s / 2.0, rate_input * period_s]), period_s)
    k = np.array([list(gains) + [0.0] * (4 - len(gains))])
    return tuple(complex(p) for p in np.linalg.eigvals(phi - gamma @ k))


def loop_poles(gains, inertia, input_sign):
    """s-plane poles (rad/s) of the continuous law ``u = -(K1 e + K2 ydot + K3 integral(e))`` on
    :func:`dof_model`: the eigenvalues of ``A - B K`` (numpy only)."""
    a, b = dof_model(inertia, input_sign)
    return tuple(complex(p) for p in np.linalg.eigvals(a - b @ np.array([list(gains)])))


def design_rlq_next_tick(inertia, input_sign, auxiliary_zero, inverse_rho, period_s):
    """Discrete LQR gains ``(K1, K2, K3, K4)`` of one DOF whose command takes effect one period
    after its sample (``actuation: next_tick``), from the same weights as :func:`design_rlq`.

    Parameters
    ----------
    inertia, input_sign, auxiliary_zero, inverse_rho
        As :func:`design_rlq`.
    period_s : float
        Sample period ``T`` (and the delay), s.
    """
    import control
    phi, gamma = delayed_dof_model(inertia, input_sign, period_s)
    q = np.zeros((4, 4))
    q[:3, :3] = auxiliary_zero_weights(auxiliary_zero)
    rho = 1.0 / positive('controller.inverse_rho', inverse_rho)
    gains, _, poles = control.dlqr(phi, gamma, q * period_s, np.array([[rho * period_s]]))
    return RlqDesign(gains=tuple(float(k) for k in np.ravel(gains)),
                     closed_loop_poles=tuple(complex(p) for p in poles), rho=rho, period_s=period_s)


class RlqController:
    """Discrete RLQ law for one DOF, stepped once per sample.

    Parameters
    ----------
    gains : sequence of float
        ``(K1, K2, K3)``: the continuous law, its integral by Tustin (a command that acts on
        arrival); ``(K1, K2, K3, K4)``: the next-tick law of :func:`design_rlq_next_tick`,
        its integral the forward-rectangle sum ``zeta`` and ``K4`` on the previous effort.
    sample_rate_hz : float
        Rate of :meth:`update`, Hz (the integral is discretised for it).
    initial_effort : float
        Output at zero error and rate on the first sample, N or N m: the
        integrator is preloaded with it so that a run can start levitating in
        equilibrium (the seed's rig built it up during take-off); for the next-tick
        law it is also the previous effort of the first sample (the command in force).
    """

    def __init__(self, gains, sample_rate_hz, initial_effort=0.0):
        if len(gains) not in (3, 4):
            raise ConfigError('controller.gains', f'has {len(gains)} elements, 3 (K1..K3) or 4 (K1..K4, '
                                                  'the next-tick law) are required')
        self.gains = tuple(finite(f'controller.gains[{i}]', k) for i, k in enumerate(gains))
        rate = positive('controller.sample_rate_hz', sample_rate_hz, 'Hz')
        effort = finite('controller.initial_effort', initial_effort)
        self.next_tick = len(self.gains) == 4
        if self.next_tick:
            self.integral = DiscreteFilter([0.0, self.gains[2] / rate], [1.0, -1.0])
            self.integral.reset(output=-(1.0 + self.gains[3]) * effort)
            self.previous = effort
        else:
            import control
            self.integral = DiscreteFilter.from_continuous(control.tf([self.gains[2]], [1.0, 0.0]), rate)
            self.integral.reset(output=-effort)

    def update(self, error, rate):
        """Effort for this sample from the error ``ref - y`` and the rate ``ydot``."""
        if self.next_tick:
            k1, k2, _, k4 = self.gains
            effort = -(self.integral.step(error) + k1 * error + k2 * rate + k4 * self.previous)
            self.previous = effort
            return effort
        k1, k2, _ = self.gains
        return -(self.integral.step(error) + k1 * error + k2 * rate)

    def step(self, reference, position, rate):
        """Effort for this sample from the reference, position and rate (the nodes' interface)."""
        return self.update(reference - position, rate)
