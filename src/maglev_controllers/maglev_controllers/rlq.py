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
"""

from dataclasses import dataclass

import control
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
    """Result of :func:`design_rlq`.

    Attributes
    ----------
    gains : tuple of float
        ``(K1, K2, K3)`` on ``[e, ydot, integral(e)]``.
    closed_loop_poles : tuple of complex
        Eigenvalues of ``A - B K``, rad/s.
    rho : float
        Control weight.
    """

    gains: tuple
    closed_loop_poles: tuple
    rho: float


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
    a, b = dof_model(inertia, input_sign)
    q = auxiliary_zero_weights(auxiliary_zero)
    rho = 1.0 / positive('controller.inverse_rho', inverse_rho)
    gains, _, poles = control.lqr(a, b, q, np.array([[rho]]))
    return RlqDesign(gains=tuple(float(k) for k in np.ravel(gains)),
                     closed_loop_poles=tuple(complex(p) for p in poles), rho=rho)


class RlqController:
    """Discrete RLQ law for one DOF, stepped once per sample.

    Parameters
    ----------
    gains : sequence of float
        ``(K1, K2, K3)``.
    sample_rate_hz : float
        Rate of :meth:`update`, Hz (the integral is discretised for it).
    initial_effort : float
        Output at zero error and rate on the first sample, N or N m: the
        integrator is preloaded with it so that a run can start levitating in
        equilibrium (the seed's rig built it up during take-off).
    """

    def __init__(self, gains, sample_rate_hz, initial_effort=0.0):
        if len(gains) != 3:
            raise ConfigError('controller.gains', f'has {len(gains)} elements, 3 are required')
        self.gains = tuple(finite(f'controller.gains[{i}]', k) for i, k in enumerate(gains))
        rate = positive('controller.sample_rate_hz', sample_rate_hz, 'Hz')
        self.integral = DiscreteFilter.from_continuous(control.tf([self.gains[2]], [1.0, 0.0]), rate)
        self.integral.reset(output=-finite('controller.initial_effort', initial_effort))

    def update(self, error, rate):
        """Effort for this sample from the error ``ref - y`` and the rate ``ydot``."""
        k1, k2, _ = self.gains
        return -(self.integral.step(error) + k1 * error + k2 * rate)

    def step(self, reference, position, rate):
        """Effort for this sample from the reference, position and rate (the nodes' interface)."""
        return self.update(reference - position, rate)
