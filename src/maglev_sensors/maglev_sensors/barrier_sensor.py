"""Optical light-barrier position sensors: an emitter, a receiver and the object in the beam.

Seed 002 (the ball) names an optoelectronic emitter/receiver pair and seed 003
(the triangular plate) a lamp and a phototransistor; neither gives a
characteristic, so the model is the plain geometry of a shadow: the beam
window spans the gaps ``[window_low, window_low + window_height]``, the object
(larger than the window) fills every gap beyond its edge ``x``, and the receiver
output falls linearly with the blocked fraction ``f``::

    f = clip((window_low + window_height - x) / window_height, 0, 1)
    V = dark_volts + (light_volts - dark_volts) (1 - f)

so it is cut off (``dark_volts``) with the window fully blocked and saturated
(``light_volts``) with it clear; then white noise and the A/D input.  The
inverse inside the window is the line
``x = window_low + window_height (V - dark_volts) / (light_volts - dark_volts)``
(:func:`barrier_calibration`), which the measurement applies.
"""

import numpy as np

from maglev_common.validation import ConfigError, finite, non_negative, positive, vector

from .adc import AdcChannel
from .faults import ChannelFaults


def barrier_calibration(window_low, window_height, dark_volts, light_volts):
    """``(slope m/V, offset m)`` of the line gap = slope * volts + offset inside the window."""
    if light_volts == dark_volts:
        raise ConfigError('barrier.light_volts', 'must differ from dark_volts')
    slope = window_height / (light_volts - dark_volts)
    return slope, window_low - slope * dark_volts


class LightBarrierArray:
    """One light barrier per channel, sampled by one A/D converter.

    Parameters
    ----------
    window_low, window_height : sequence of float
        Gap where each beam window starts and its height, m.
    dark_volts, light_volts : sequence of float
        Receiver output with the window fully blocked (cut-off) and clear (saturation), V.
    noise_volts : float
        Standard deviation of the white output noise, V.
    adc : AdcChannel or None
        ``None``: an ideal (unclipped, unquantised) reading.
    seed : int
        Seed of the noise generator.
    faults : ChannelFaults, optional
    """

    def __init__(self, window_low, window_height, dark_volts, light_volts, noise_volts=0.0, adc=None, seed=0,
                 faults=None):
        self.window_low = vector('barrier.window_low', window_low, unit='m')
        n = len(self.window_low)
        self.window_height = vector('barrier.window_height', window_height, n, positive, unit='m')
        self.dark_volts = vector('barrier.dark_volts', dark_volts, n, unit='V')
        self.light_volts = vector('barrier.light_volts', light_volts, n, unit='V')
        self.noise_volts = non_negative('barrier.noise_volts', noise_volts, 'V')
        if adc is not None and not isinstance(adc, AdcChannel):
            raise ConfigError('barrier.adc', 'must be an AdcChannel or None')
        self.adc = adc
        self._rng = np.random.default_rng(seed)
        self.faults = faults or ChannelFaults('barrier.fault')

    def measure(self, gaps, t=0.0):
        """Receiver volts for the true object edges ``gaps`` (m) at time ``t`` (s)."""
        if len(gaps) != len(self.window_low):
            raise ConfigError('barrier.gaps', f'got {len(gaps)} gaps for {len(self.window_low)} barriers')
        volts = []
        for x, low, height, dark, light in zip(gaps, self.window_low, self.window_height, self.dark_volts,
                                               self.light_volts):
            blocked = (low + height - finite('barrier.gaps', x)) / height
            blocked = 0.0 if blocked < 0.0 else 1.0 if blocked > 1.0 else blocked
            volts.append(dark + (light - dark) * (1.0 - blocked))
        if self.noise_volts:
            noise = self._rng.standard_normal(len(volts)) * self.noise_volts
            volts = [v + float(e) for v, e in zip(volts, noise)]
        if self.adc is not None:
            volts = [self.adc.convert(v) for v in volts]
        return self.faults.apply(t, volts)
