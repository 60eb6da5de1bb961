"""Piecewise schedules: the value of a signal as a function of time.

Scenarios describe disturbances and references as steps and ramps: "from
3.0 s on, the added mass is 10 kg", "from 2.0 s the heave reference moves to
5 mm over 0.5 s".  A :class:`StepSchedule` holds an initial value and a list
of ``(time_s, value, ramp_s)`` breakpoints and answers ``value_at(t)``.
"""

import bisect

import numpy as np

from .validation import ConfigError, finite, non_negative, vector


class StepSchedule:
    """Piecewise signal: ``initial``, then at each ``times_s[i]`` a step or ramp to ``values[i]``.

    Parameters
    ----------
    field : str
        Name used in error messages.
    initial : float
        Value before the first breakpoint.
    times_s : sequence of float
        Breakpoint instants in seconds, strictly increasing.
    values : sequence of float
        Value reached at each breakpoint, same length as ``times_s``.
    ramps_s : sequence of float, optional
        Duration of the linear ramp from the previous value to ``values[i]``
        (0: a step, the default); a ramp must end before the next breakpoint.
    """

    def __init__(self, field, initial=0.0, times_s=(), values=(), ramps_s=None):
        self.initial = finite(f'{field}.initial', initial)
        self.times_s = vector(f'{field}.times_s', list(times_s))
        self.values = vector(f'{field}.values', list(values), length=len(self.times_s))
        ramps = [0.0] * len(self.times_s) if ramps_s is None or len(ramps_s) == 0 else ramps_s
        self.ramps_s = vector(f'{field}.ramps_s', list(ramps), len(self.times_s), non_negative)
        for i in range(1, len(self.times_s)):
            if self.times_s[i] <= self.times_s[i - 1]:
                raise ConfigError(f'{field}.times_s[{i}]', 'step times must be strictly increasing')
            if self.times_s[i - 1] + self.ramps_s[i - 1] > self.times_s[i]:
                raise ConfigError(f'{field}.ramps_s[{i - 1}]', 'a ramp must end before the next step starts')

    def value_at(self, t):
        """Value of the signal at time ``t`` (s); a step at ``t`` is already in effect."""
        # The 1 ps margin keeps a step at exactly k / rate from slipping one
        # sample late through floating-point rounding of the sample time.
        i = bisect.bisect_right(self.times_s, t + 1e-12)
        if i == 0:
            return self.initial
        target, ramp = self.values[i - 1], self.ramps_s[i - 1]
        elapsed = t - self.times_s[i - 1]
        if ramp <= 0.0 or elapsed >= ramp:
            return target
        start = self.initial if i == 1 else self.values[i - 2]
        return start + (target - start) * max(elapsed, 0.0) / ramp

    def values_at(self, times):
        """:meth:`value_at` of every time in ``times`` (s), as a float array: the same arithmetic, element by
        element, so the values are identical."""
        t = np.asarray(times, dtype=float)
        out = np.full(t.shape, self.initial)
        if not self.times_s:
            return out
        steps = np.array(self.times_s)
        i = np.searchsorted(steps, t + 1e-12, side='right')
        for j in range(len(steps)):   # breakpoint j is in effect where i == j + 1
            held = i == j + 1
            target, ramp = self.values[j], self.ramps_s[j]
            elapsed = t[held] - steps[j]
            if ramp <= 0.0:
                out[held] = target
                continue
            start = self.initial if j == 0 else self.values[j - 1]
            ramped = start + (target - start) * np.maximum(elapsed, 0.0) / ramp
            out[held] = np.where(elapsed >= ramp, target, ramped)
        return out

    def __bool__(self):
        return bool(self.times_s) or self.initial != 0.0
