"""ADXL105 accelerometers at the corners of the seed-001 vehicle (ch. 2, Annex A).

Output model, per sensor ``p``::

    U_p = U_rest,p - S_p * a_p / g + noise

* ``a_p``: inertial acceleration of the corner along the gap axis, m/s^2,
  positive **downward** (gap opening), as in eq. 2.5, whose sign
  ``(ref - U)`` means that a rising output is an upward acceleration.
* ``U_rest,p``: output at rest under 1 g, trimmed to about 2.5 V (sec. 2.2).
* ``S_p``: sensitivity, V/g (Table 2.2: 0.88, 0.90, 0.88, 0.89).
* noise: white, ``density * sqrt(bandwidth)`` g rms referred to the input
  (225 ug/sqrt(Hz) over the 10 kHz sensor bandwidth, 22.5 mg rms; the seed
  mentions no anti-alias filter, so the full band aliases into every sample).
* the 0-5 V, 12-bit A/D input (channels 12-15 of the CAD 12/36).
"""

import math

import numpy as np

from maglev_common.validation import ConfigError, finite, non_negative, positive, vector

from .adc import AdcChannel
from .faults import ChannelFaults


class AccelerometerArray:
    """A set of single-axis accelerometers sampled by one A/D converter.

    Parameters
    ----------
    sensitivities : sequence of float
        V/g of each sensor.
    rest_volts : sequence of float
        Output of each sensor at rest under 1 g, V.
    noise_density : float
        Input-referred noise density, g/sqrt(Hz).
    bandwidth_hz : float
        Noise bandwidth, Hz.
    gravity : float
        m/s^2.
    adc : AdcChannel or None
        Converter; ``None`` for ideal readings.
    seed : int
        Seed of the noise generator.
    faults : ChannelFaults, optional
        Stuck or dropped-out channels over time.
    """

    def __init__(self, sensitivities, rest_volts, noise_density=0.0, bandwidth_hz=1.0e4,
                 gravity=9.807, adc=None, seed=0, faults=None):
        self.sensitivities = vector('accelerometers.sensitivities', sensitivities,
                                    check=positive, unit='V/g')
        self.rest_volts = vector('accelerometers.rest_volts', rest_volts, len(self.sensitivities))
        density = non_negative('accelerometers.noise_density', noise_density, 'g/sqrt(Hz)')
        bandwidth = positive('accelerometers.bandwidth_hz', bandwidth_hz, 'Hz')
        self.noise_g = density * math.sqrt(bandwidth)
        self.gravity = positive('accelerometers.gravity', gravity, 'm/s^2')
        if adc is not None and not isinstance(adc, AdcChannel):
            raise ConfigError('accelerometers.adc', 'must be an AdcChannel or None')
        self.adc = adc
        self._rng = np.random.default_rng(seed)
        self.faults = faults or ChannelFaults('accelerometers.fault')

    def noise_draws(self, samples):
        """The standard normal draws of the next ``samples`` calls of :meth:`measure` at once,
        ``(samples, channels)``, from this array's generator in the order :meth:`measure` draws them
        (``measure`` scales them by the noise level); the generator moves on past them."""
        return self._rng.standard_normal((samples, len(self.sensitivities)))

    def measure(self, accelerations, t=0.0):
        """Output voltages (V) for the corner accelerations (m/s^2, positive downward) at ``t`` (s)."""
        if len(accelerations) != len(self.sensitivities):
            raise ConfigError('accelerometers.accelerations',
                              f'got {len(accelerations)} values for {len(self.sensitivities)} sensors')
        g = self.gravity
        inputs_g = [finite('accelerometers.accelerations', a) / g for a in accelerations]
        if self.noise_g:
            noise = self._rng.standard_normal(len(inputs_g)) * self.noise_g
            inputs_g = [a + float(n) for a, n in zip(inputs_g, noise)]
        volts = [u0 - s * a for u0, s, a in zip(self.rest_volts, self.sensitivities, inputs_g)]
        if self.adc is not None:
            volts = [self.adc.convert(v) for v in volts]
        return self.faults.apply(t, volts)
