"""Inductive proximity (gap) sensors of seed 001 (Annex B).

Each sensor was calibrated with spacers and a least-squares line
``gap_mm = k_i * volts + c_i`` (eqs. B.3-B.6).  The model inverts that line,
``volts = (gap - c_i) / k_i``, adds white noise, and passes the result through
the 0-10 V, 12-bit A/D input of the DAQ (channels 0-3 of the CAD 12/36).

Note that sensor 2 (``0.79 V/mm, -1.3 mm``) exceeds 10 V above about 6.6 mm,
so at the 7.5 mm rest gap its reading clips, as on the real rig.
"""

import numpy as np

from maglev_common.validation import ConfigError, finite, non_negative, positive, vector

from .adc import AdcChannel
from .faults import ChannelFaults


class GapSensorArray:
    """A set of linear gap sensors sampled by one A/D converter.

    Parameters
    ----------
    slopes : sequence of float
        Calibration slope of each sensor, m/V (seed: 0.83e-3, 0.79e-3, 0.83e-3, 0.83e-3).
    offsets : sequence of float
        Calibration offset of each sensor, m (seed: -0.2e-3, -1.3e-3, 0, 0.1e-3).
    noise_volts : float
        Standard deviation of the white output noise, V.
    adc : AdcChannel or None
        Converter of every channel; ``None`` for an ideal (unclipped,
        unquantised) reading.
    seed : int
        Seed of the noise generator (runs are reproducible per seed).
    faults : ChannelFaults, optional
        Stuck or dropped-out channels over time.
    """

    def __init__(self, slopes, offsets, noise_volts=0.0, adc=None, seed=0, faults=None):
        self.slopes = vector('gap_sensors.slopes', slopes, check=positive, unit='m/V')
        self.offsets = vector('gap_sensors.offsets', offsets, len(self.slopes))
        self.noise_volts = non_negative('gap_sensors.noise_volts', noise_volts, 'V')
        if adc is not None and not isinstance(adc, AdcChannel):
            raise ConfigError('gap_sensors.adc', 'must be an AdcChannel or None')
        self.adc = adc
        self._rng = np.random.default_rng(seed)
        self.faults = faults or ChannelFaults('gap_sensors.fault')

    def noise_draws(self, samples):
        """The standard normal draws of the next ``samples`` calls of :meth:`measure` at once,
        ``(samples, channels)``, from this array's generator in the order :meth:`measure` draws them
        (``measure`` scales them by the noise level); the generator moves on past them."""
        return self._rng.standard_normal((samples, len(self.slopes)))

    def measure(self, gaps, t=0.0):
        """Output voltages (V) for the true gaps (m) at the sensors at time ``t`` (s)."""
        if len(gaps) != len(self.slopes):
            raise ConfigError('gap_sensors.gaps', f'got {len(gaps)} gaps for {len(self.slopes)} sensors')
        volts = [(finite('gap_sensors.gaps', g) - c) / k for g, c, k in zip(gaps, self.offsets, self.slopes)]
        if self.noise_volts:
            noise = self._rng.standard_normal(len(volts)) * self.noise_volts
            volts = [v + float(n) for v, n in zip(volts, noise)]
        if self.adc is not None:
            volts = [self.adc.convert(v) for v in volts]
        return self.faults.apply(t, volts)
