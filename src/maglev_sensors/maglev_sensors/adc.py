"""Analogue-to-digital conversion: range clipping and uniform quantisation."""

from maglev_common.validation import ConfigError, finite, integer


class AdcChannel:
    """A unipolar or bipolar A/D input with ``bits`` of resolution over ``[low, high]`` V.

    A reading is clipped to the input range and rounded to the nearest code,
    ``lsb = (high - low) / 2**bits``; ``bits = 0`` means no quantisation.
    """

    def __init__(self, low, high, bits, field='adc'):
        self.low = finite(f'{field}.low', low, 'V')
        self.high = finite(f'{field}.high', high, 'V')
        if self.high <= self.low:
            raise ConfigError(f'{field}.high', f'must be above {field}.low ({self.low:g} V)')
        self.bits = integer(f'{field}.bits', bits, 0, 24)
        self.lsb = (self.high - self.low) / 2 ** self.bits if self.bits else 0.0
        self.top_code = 2 ** self.bits - 1

    def convert(self, volts):
        """Volts as the converter reports them."""
        v = self.high if volts > self.high else self.low if volts < self.low else volts
        if not self.lsb:
            return v
        code = round((v - self.low) / self.lsb)
        code = self.top_code if code > self.top_code else code
        return self.low + code * self.lsb
