"""PID control of the pivoted beam (seed 000, ch. 6-7): linear design model and the discrete law.

Design model (eq. 5.11, about the equilibrium angle ``theta0``; states angle,
rate, current; input coil voltage; output angle)::

    A = [[0, 1, 0],
         [(m g r / J) sin(theta0) (1 - 2 cot^2 theta0), 0, 2 sqrt(C_e m g r cos theta0) / (J l sin theta0)],
         [0, 0, -R/L]]
    B = [0, 0, 1/L]^T,  C = [1, 0, 0]

which with Table 6 gives ``736.4 / (s^3 + 1666.7 s^2 + 42.6 s + 71013)`` (eq. 7.5
prints it rounded).  The seed's loop is ``feedback(G_c G_p, H)`` with the Hall
gain ``H = 23.57`` V/rad and the parallel PID ``G_c = K_p + K_i/s + K_d s`` on the
error in sensor volts, ``e = H (theta_ref - theta)``.

The discrete law (:class:`PidController`) runs the continuous design at the
node's rate: the integral by Tustin, the derivative **on the measurement**
(a set-point step gives no derivative kick) through a first-order filter
``K_d s / (1 + s / w_d)`` by Tustin (the seed's derivative is ideal, which no
sampled loop can realise; ``w_d`` is stated where it is used), plus the
equilibrium voltage as a bias, output limits of the driver, and conditional
integration (the integral stops while the output is saturated in the error's
direction: anti-windup).
"""

import math

import control
import numpy as np

from maglev_common.discrete import DiscreteFilter
from maglev_common.validation import ConfigError, finite, non_negative, positive


#: The linear model's terms grow as 1/tan^2 of the angle: it is taken no closer to 0 than the
#: plant's own floor of the force law (``singular_angle``, 1e-4 rad).
MIN_ANGLE_RAD = 1e-4


def beam_linear_model(mass, magnet_arm, cm_offset, inertia, force_constant, resistance, inductance, gravity,
                      angle):
    """``(A, B, C)`` of the beam linearised at ``angle`` (see the module docstring)."""
    m, l_arm, r = (positive(f'controller.{n}', v) for n, v in
                   (('mass', mass), ('magnet_arm', magnet_arm), ('cm_offset', cm_offset)))
    j, ce = positive('controller.inertia', inertia), positive('controller.force_constant', force_constant)
    res, ind = positive('controller.resistance', resistance), positive('controller.inductance', inductance)
    g, x0 = positive('controller.gravity', gravity), finite('controller.equilibrium_angle', angle)
    if not MIN_ANGLE_RAD <= abs(x0) < math.pi / 2:
        raise ConfigError('controller.equilibrium_angle', f'{x0:g} rad: the model is singular at 0; |angle| must '
                                                          f'be in [{MIN_ANGLE_RAD:g}, pi/2) rad')
    a21 = m * g * r / j * math.sin(x0) * (1.0 - 2.0 / math.tan(x0) ** 2)
    a23 = 2.0 * math.sqrt(ce * m * g * r * math.cos(x0)) / (j * l_arm * abs(math.sin(x0)))
    a = np.array([[0.0, 1.0, 0.0], [a21, 0.0, a23], [0.0, 0.0, -res / ind]])
    return a, np.array([[0.0], [0.0], [1.0 / ind]]), np.array([[1.0, 0.0, 0.0]])


def beam_transfer_function(a, b):
    """``G_p(s)`` of the beam model: the current drives the rate through ``a23`` only, so
    ``G_p = a23 b3 / det(sI - A)`` exactly (``ss2tf`` would leave rounding-level numerator terms)."""
    return control.tf([a[1, 2] * b[2, 0]], np.poly(a))


def pid_transfer_function(kp, ki, kd):
    """``G_c(s) = (K_d s^2 + K_p s + K_i) / s`` (eq. 6.6, parallel form)."""
    return control.tf([kd, kp, ki], [1.0, 0.0])


def closed_loop(plant, kp, ki, kd, sensor_gain):
    """``feedback(G_c G_p, H)``: reference in sensor volts to angle (the seed's eqs. 7.8, 7.11, 7.14)."""
    return control.feedback(pid_transfer_function(kp, ki, kd) * plant, sensor_gain)


class PidController:
    """Discrete parallel PID with derivative on the measurement, bias, limits and anti-windup.

    Parameters
    ----------
    kp, ki, kd : float
        Gains on the error in sensor units (V: ``e = sensor_gain (ref - y)``).
    sensor_gain : float
        ``H``, sensor units per unit of position (V/rad).
    sample_rate_hz : float
    derivative_cutoff_rad_s : float
        ``w_d`` of the derivative filter.
    bias : float
        Output at zero error (the equilibrium voltage), V.
    min_output, max_output : float
        Driver limits, V.
    """

    def __init__(self, kp, ki, kd, sensor_gain, sample_rate_hz, derivative_cutoff_rad_s, bias, min_output,
                 max_output):
        self.kp = finite('controller.kp', kp)
        self.ki = non_negative('controller.ki', ki)
        self.kd = non_negative('controller.kd', kd)
        self.sensor_gain = finite('controller.sensor_gain', sensor_gain)
        rate = positive('controller.sample_rate_hz', sample_rate_hz, 'Hz')
        wd = positive('controller.derivative_cutoff_rad_s', derivative_cutoff_rad_s, 'rad/s')
        if max_output <= min_output:
            raise ConfigError('controller.max_output', f'must be above min_output ({min_output:g})')
        self.limits = (min_output, max_output)
        self.bias = finite('controller.bias', bias)
        self._half_period = 0.5 / rate
        self._derivative = DiscreteFilter.from_continuous(control.tf([self.kd * wd, 0.0], [1.0, wd]), rate)
        self._integral = 0.0
        self._previous_error = None

    def step(self, reference, position, rate=None):
        """Output for this sample from the reference and the measured position."""
        measured = self.sensor_gain * position
        error = self.sensor_gain * reference - measured
        if self._previous_error is None:
            # First sample: the derivative filter at rest on this measurement (no kick).
            self._derivative.reset(output=0.0, input_value=measured)
            self._previous_error = error
        derivative = self._derivative.step(measured)
        # Tustin integral of K_i e, kept only while the output is not saturated in the error's direction.
        candidate = self._integral + self.ki * self._half_period * (error + self._previous_error)
        self._previous_error = error
        low, high = self.limits
        u = self.bias + self.kp * error + candidate - derivative
        if (u < high or error < 0.0) and (u > low or error > 0.0):
            self._integral = candidate
        else:
            u = self.bias + self.kp * error + self._integral - derivative
        return low if u < low else high if u > high else u
