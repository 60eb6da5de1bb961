"""Linear Hall position sensor of the pivoted beam (seed 000: Allegro A1308, Table 5, eq. 7.1).

The seed calibrates the sensor output against the beam angle at 15 points
(Table 5) and fits the line ``V = 23.58 theta + 1.65`` (eq. 7.1).  The model
reproduces the table itself: the output is the piecewise-linear curve through
the calibration points (so the fit's residuals, up to 37 mV, and the
flattening at the top end are in the reading), continued beyond the table by
the least-squares line (:func:`calibration_line`), plus an optional
crosstalk ``k_coil i`` (the seed notes that the sensor also sees the coil's
field, and does not model it), white noise, clipping to the supply and the A/D.
"""

import numpy as np

from maglev_common.validation import ConfigError, finite, non_negative, vector

from .adc import AdcChannel


def calibration_line(angles, volts):
    """``(slope V/rad, offset V)`` of the least-squares line through the calibration (eq. 7.1)."""
    if len(angles) != len(volts) or len(angles) < 2:
        raise ConfigError('hall.calibration', f'needs as many angles as volts, at least 2 (got {len(angles)}, '
                                              f'{len(volts)})')
    slope, offset = np.polyfit(np.asarray(angles, float), np.asarray(volts, float), 1)
    return float(slope), float(offset)


class HallSensor:
    """One Hall sensor reading the beam angle.

    Parameters
    ----------
    calibration_angles, calibration_volts : sequence of float
        The calibration points (rad, V), angles increasing.
    coil_crosstalk : float
        Output change per ampere of coil current, V/A (0: none).
    noise_volts : float
        Standard deviation of the white output noise, V.
    supply_volts : float
        Output clipped to ``[0, supply_volts]``.
    adc : AdcChannel or None
    seed : int
    linear : bool
        Output the least-squares line itself (the seed's pure-gain sensor) instead of the
        curve through the calibration points.
    """

    def __init__(self, calibration_angles, calibration_volts, coil_crosstalk=0.0, noise_volts=0.0,
                 supply_volts=5.0, adc=None, seed=0, linear=False):
        self.angles = vector('hall.calibration_angles', calibration_angles, unit='rad')
        self.volts = vector('hall.calibration_volts', calibration_volts, len(self.angles), unit='V')
        if any(b <= a for a, b in zip(self.angles, self.angles[1:])):
            raise ConfigError('hall.calibration_angles', 'must be strictly increasing')
        self.slope, self.offset = calibration_line(self.angles, self.volts)
        self.coil_crosstalk = finite('hall.coil_crosstalk', coil_crosstalk, 'V/A')
        self.noise_volts = non_negative('hall.noise_volts', noise_volts, 'V')
        self.supply_volts = finite('hall.supply_volts', supply_volts, 'V')
        if adc is not None and not isinstance(adc, AdcChannel):
            raise ConfigError('hall.adc', 'must be an AdcChannel or None')
        self.adc = adc
        self._rng = np.random.default_rng(seed)
        self.linear = bool(linear)

    def output(self, angle):
        """Noise-free output (V) at ``angle`` (rad), before the A/D."""
        if self.linear:
            return self.slope * angle + self.offset
        lo, hi = self.angles[0], self.angles[-1]
        if angle < lo:
            return self.volts[0] + self.slope * (angle - lo)
        if angle > hi:
            return self.volts[-1] + self.slope * (angle - hi)
        return float(np.interp(angle, self.angles, self.volts))

    def measure(self, angles, t=0.0, currents=(0.0,)):
        """``[V]`` for ``angles = [theta]`` (rad) and the coil ``currents`` (A)."""
        if len(angles) != 1:
            raise ConfigError('hall.angles', f'one angle expected, got {len(angles)}')
        v = self.output(finite('hall.angle', angles[0])) + self.coil_crosstalk * currents[0]
        if self.noise_volts:
            v += float(self._rng.standard_normal()) * self.noise_volts
        v = 0.0 if v < 0.0 else self.supply_volts if v > self.supply_volts else v
        return [self.adc.convert(v) if self.adc is not None else v]
