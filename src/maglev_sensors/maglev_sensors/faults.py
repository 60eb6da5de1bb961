"""Sensor channel faults: a channel that sticks at its last value or drops out to 0 V.

Scheduled per channel as ``(time_s, kind)`` steps with kind ``ok``, ``stuck``
(the output holds the last healthy reading, as a frozen A/D channel does) or
``dropout`` (the signal is lost and the A/D reads 0 V, as with a broken wire).
"""

import bisect

import numpy as np

from maglev_common.validation import ConfigError, choice, vector

KINDS = ('ok', 'stuck', 'dropout')


class ChannelFaults:
    """Faults of the channels of one sensor array.

    Parameters
    ----------
    field : str
        Name used in error messages.
    schedules : dict of int to (times_s, kinds)
        Per channel index, the fault steps.
    """

    def __init__(self, field, schedules=None):
        self._schedules = {}
        for channel, (times, kinds) in (schedules or {}).items():
            times = vector(f'{field}[{channel}].times_s', list(times))
            if len(kinds) != len(times):
                raise ConfigError(f'{field}[{channel}].kinds', f'has {len(kinds)} entries, times_s has {len(times)}')
            for i, kind in enumerate(kinds):
                choice(f'{field}[{channel}].kinds[{i}]', kind, KINDS)
            if any(b <= a for a, b in zip(times, times[1:])):
                raise ConfigError(f'{field}[{channel}].times_s', 'must be strictly increasing')
            self._schedules[channel] = (times, list(kinds))
        self._healthy = {}

    def kind_at(self, channel, t):
        """Fault kind of ``channel`` at time ``t``."""
        times, kinds = self._schedules.get(channel, ((), ()))
        i = bisect.bisect_right(times, t + 1e-12)
        return 'ok' if i == 0 else kinds[i - 1]

    def kinds_over(self, times, channels):
        """``(len(times), channels)`` int array of the fault kind of each channel at each time (the
        index into :data:`KINDS`), as :meth:`kind_at` gives them."""
        t = np.asarray(times, dtype=float)
        out = np.zeros((t.size, channels), dtype=np.int64)
        for channel, (steps, kinds) in self._schedules.items():
            i = np.searchsorted(np.array(steps), t + 1e-12, side='right')
            codes = np.array([0] + [KINDS.index(kind) for kind in kinds])
            out[:, channel] = codes[i]
        return out

    def apply(self, t, volts):
        """The readings of all channels at time ``t`` with the faults in effect (V)."""
        if not self._schedules:
            return volts
        out = list(volts)
        for channel in range(len(out)):
            kind = self.kind_at(channel, t)
            if kind == 'ok':
                self._healthy[channel] = out[channel]
            elif kind == 'stuck':
                out[channel] = self._healthy.get(channel, out[channel])
            else:
                out[channel] = 0.0
        return out
