"""Measurement processing of seed 001 ("Processamento de Medidas", sec. 2.3-2.5, 3.4).

Per sample, from raw sensor volts to the state the per-DOF controllers use:

1. gap volts to metres with each sensor's calibration line (Annex B), plus
   any scheduled offset on a channel (the chapter-6 experiment adds it here,
   in software, after the conversion: ``ze4 := ze4 + perturbacao``);
2. accelerometer reference: the mean output over a start-up window at rest
   by the recursive mean of eq. 2.4;
3. corner acceleration ``(ref_p - U_p) g / S_p`` (eq. 2.5), m/s^2, downward;
4. corner velocity by a high-pass ``s/(s+w_c)`` followed by an integrator
   ``1/s``, i.e. ``1/(s+w_c)``, discretised by Tustin at the node's rate
   (eq. 2.6; the seed's final ``w_c`` is 8 rad/s, ``w_c = 0`` is a plain
   integrator);
5. gap-to-DOF transform ``T`` for positions and rates (eqs. 3.42-3.56).

Not in the seed: every raw reading first passes a dead/frozen channel check
(:mod:`maglev_sensors.channel_health`); the first fault found is latched in
:attr:`MeasuredState.fault`, and the stage's users stop the loop on it.

``T`` is computed as the pseudo-inverse of the sensor geometry ``S``
(``s = S q``).  Because the columns of ``S`` are orthogonal, this gives
exactly the seed's matrix: rows ``1/4``, ``±1/(2b)``, ``±1/(2l)``, for the
rigid (3-DOF), non-rigid (4-DOF) and SISO (identity) variants alike.
"""

from dataclasses import dataclass
from operator import mul

import numpy as np

from maglev_common.discrete import DiscreteFilter
from maglev_common.validation import ConfigError, non_negative, positive, vector


def gap_to_dof_matrix(sensor_geometry):
    """``T = pinv(S)``: rows map the sensor gaps to the generalised coordinates."""
    t = np.linalg.pinv(np.array(sensor_geometry, dtype=float))
    return tuple(tuple(float(x) for x in row) for row in t)


def velocity_filter_coefficients(cutoff_rad_s, sample_rate_hz):
    """``(numerator, denominator)`` of the corner-velocity filter ``1/(s + w_c)`` discretised by
    Tustin at ``sample_rate_hz`` (python-control, imported here), in descending powers of ``z``.

    Parameters
    ----------
    cutoff_rad_s : float
        ``w_c``, rad/s (0: a plain integrator).
    sample_rate_hz : float
        Rate of the samples, Hz.
    """
    import control
    cutoff = non_negative('measurement.cutoff_rad_s', cutoff_rad_s, 'rad/s')
    velocity = DiscreteFilter.from_continuous(control.tf([1.0], [1.0, cutoff]), sample_rate_hz)
    return velocity.b, velocity.a


def check_velocity_filter(numerator, denominator, cutoff_rad_s, sample_rate_hz, field):
    """``(numerator, denominator)`` as tuples of float if they are the Tustin image of
    ``1/(s + w_c)`` at ``sample_rate_hz`` (two coefficients each, ``a0 = 1``, the gain
    ``T/(2 + w_c T)`` within a relative 1e-9, the pole ``(1 - w_c T/2)/(1 + w_c T/2)`` within 1e-9), else a
    :class:`ConfigError` naming ``field``: coefficients made elsewhere (the runner's,
    :func:`velocity_filter_coefficients`) checked with no python-control.
    """
    b, a = tuple(float(c) for c in numerator), tuple(float(c) for c in denominator)
    if len(b) != 2 or len(a) != 2:
        raise ConfigError(field, f'numerator {list(b)} and denominator {list(a)} must have two coefficients '
                                 'each (a first-order filter)')
    period = 1.0 / positive('measurement.sample_rate_hz', sample_rate_hz, 'Hz')
    cutoff = non_negative('measurement.cutoff_rad_s', cutoff_rad_s, 'rad/s')
    gain = period / (2.0 + cutoff * period)
    pole = (1.0 - cutoff * period / 2.0) / (1.0 + cutoff * period / 2.0)
    expected = (gain, gain, 1.0, -pole)
    if not (np.allclose(b, expected[:2], rtol=1e-9, atol=0.0) and np.allclose(a, expected[2:], rtol=0.0, atol=1e-9)):
        raise ConfigError(field, f'numerator {list(b)} and denominator {list(a)} are not 1/(s + {cutoff:g}) '
                                 f'discretised by Tustin at {1.0 / period:g} Hz (about {list(expected[:2])} '
                                 f'and {list(expected[2:])})')
    return b, a


@dataclass
class MeasuredState:
    """Output of :meth:`MeasurementProcessor.update` (SI units)."""

    dof_position: list
    dof_velocity: list
    gap_position: list
    gap_velocity: list
    calibrating: bool
    fault: str = ''   # the latched sensor-channel fault ('' while every channel is healthy)


class MeasurementProcessor:
    """Raw volts to DOF state, one sample at a time (see the module docstring).

    Parameters
    ----------
    gap_slopes, gap_offsets : sequence of float
        Calibration of each gap sensor, ``gap = slope * volts + offset`` (m/V, m).
    accel_sensitivities : sequence of float
        V/g of each accelerometer, as the processing believes them to be.
    sensor_geometry : sequence of sequence of float
        ``S`` of the controlled coordinates (``len(S)`` = number of corners).
    sample_rate_hz : float
        Rate of :meth:`update`, Hz; the velocity filter is discretised for it.
    cutoff_rad_s : float
        ``w_c`` of the high-pass + integrator, rad/s (0 = plain integrator).
    reference_time_s : float
        Length of the start-up window that averages the accelerometers at
        rest, s; velocities are reported as 0 until it ends.
    gravity : float
        m/s^2.
    gap_offsets_schedule : dict of int to StepSchedule, optional
        Offset added to the measured gap of channel ``i`` (0-based), m.
    gap_health, accel_health : ChannelHealth, optional
        Dead/frozen checks of the raw gap and accelerometer readings (none: every reading is
        taken at its word, as in the seed).
    velocity_filter : (sequence of float, sequence of float), optional
        ``(numerator, denominator)`` of the velocity filter already discretised for ``cutoff_rad_s``
        and ``sample_rate_hz`` (and checked: :func:`check_velocity_filter`); none: discretised here
        (:func:`velocity_filter_coefficients`, python-control).
    """

    def __init__(self, gap_slopes, gap_offsets, accel_sensitivities, sensor_geometry,
                 sample_rate_hz, cutoff_rad_s=8.0, reference_time_s=0.2, gravity=9.807,
                 gap_offsets_schedule=None, gap_health=None, accel_health=None, velocity_filter=None):
        self.gap_slopes = vector('measurement.gap_slopes', gap_slopes, check=positive, unit='m/V')
        n = len(self.gap_slopes)
        self.gap_offsets = vector('measurement.gap_offsets', gap_offsets, n)
        self.accel_sensitivities = vector('measurement.accel_sensitivities', accel_sensitivities,
                                          n, positive, unit='V/g')
        if len(sensor_geometry) != n:
            raise ConfigError('measurement.sensor_geometry', f'has {len(sensor_geometry)} rows for {n} sensors')
        self.transform = gap_to_dof_matrix(sensor_geometry)
        rate = positive('measurement.sample_rate_hz', sample_rate_hz, 'Hz')
        self.cutoff = non_negative('measurement.cutoff_rad_s', cutoff_rad_s, 'rad/s')
        reference_time = positive('measurement.reference_time_s', reference_time_s, 's')
        self.reference_samples = max(1, round(reference_time * rate))
        self.gravity = positive('measurement.gravity', gravity, 'm/s^2')
        for channel in (gap_offsets_schedule or {}):
            if not 0 <= channel < n:
                raise ConfigError('measurement.gap_offsets_schedule', f'channel {channel} is not in 0..{n - 1}')
        self.offset_schedules = sorted((gap_offsets_schedule or {}).items())
        numerator, denominator = velocity_filter or velocity_filter_coefficients(self.cutoff, rate)
        self.velocity_filters = [DiscreteFilter(numerator, denominator) for _ in range(n)]
        self.reference_volts = [0.0] * n
        self._samples_averaged = 0
        self.gap_health, self.accel_health = gap_health, accel_health

    @property
    def calibrating(self):
        """True while the accelerometer reference is still being averaged."""
        return self._samples_averaged < self.reference_samples

    def gaps_from_volts(self, volts, t):
        """Measured gaps (m) from gap-sensor volts at time ``t`` (offsets applied)."""
        gaps = [k * v + c for k, v, c in zip(self.gap_slopes, volts, self.gap_offsets)]
        for channel, schedule in self.offset_schedules:
            gaps[channel] += schedule.value_at(t)
        return gaps

    def _corner_velocities(self, accel_volts):
        if self.calibrating:
            n = self._samples_averaged + 1
            self.reference_volts = [r + (u - r) / n for r, u in zip(self.reference_volts, accel_volts)]
            self._samples_averaged = n
            return [0.0] * len(accel_volts)
        g = self.gravity
        accelerations = [(r - u) * g / s for r, u, s in
                         zip(self.reference_volts, accel_volts, self.accel_sensitivities)]
        return [f.step(a) for f, a in zip(self.velocity_filters, accelerations)]

    def _apply_transform(self, values):
        return [sum(map(mul, row, values)) for row in self.transform]

    def update(self, t, gap_volts, accel_volts):
        """Process one sample taken at time ``t`` (s); returns a :class:`MeasuredState`."""
        n = len(self.gap_slopes)
        if len(gap_volts) != n or len(accel_volts) != n:
            raise ConfigError('measurement.inputs',
                              f'expected {n} gap and {n} accelerometer channels, '
                              f'got {len(gap_volts)} and {len(accel_volts)}')
        fault = ''
        for health, volts in ((self.gap_health, gap_volts), (self.accel_health, accel_volts)):
            if health is not None:
                fault = fault or health.check(volts, t)
        gaps = self.gaps_from_volts(gap_volts, t)
        calibrating = self.calibrating
        corner_velocities = self._corner_velocities(accel_volts)
        return MeasuredState(
            dof_position=self._apply_transform(gaps),
            dof_velocity=self._apply_transform(corner_velocities),
            gap_position=gaps,
            gap_velocity=corner_velocities,
            calibrating=calibrating,
            fault=fault,
        )
