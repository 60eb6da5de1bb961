"""Piecewise-constant schedules: the value of a signal as a function of time.

Scenarios describe disturbances and references as steps: "from 3.0 s on, the
added mass is 10 kg".  A :class:`StepSchedule` holds an initial value and a
list of ``(time_s, value)`` steps and answers ``value_at(t)``.
"""

import bisect

from .validation import ConfigError, finite, vector


class StepSchedule:
    """Piecewise-constant signal: ``initial`` until the first step, then each step's value.

    Parameters
    ----------
    field : str
        Name used in error messages.
    initial : float
        Value before the first step.
    times_s : sequence of float
        Step instants in seconds, strictly increasing.
    values : sequence of float
        Value from each step instant on, same length as ``times_s``.
    """

    def __init__(self, field, initial=0.0, times_s=(), values=()):
        self.initial = finite(f'{field}.initial', initial)
        self.times_s = vector(f'{field}.times_s', list(times_s))
        self.values = vector(f'{field}.values', list(values), length=len(self.times_s))
        for i in range(1, len(self.times_s)):
            if self.times_s[i] <= self.times_s[i - 1]:
                raise ConfigError(f'{field}.times_s[{i}]', 'step times must be strictly increasing')

    def value_at(self, t):
        """Value of the signal at time ``t`` (s); a step at ``t`` is already in effect."""
        # The 1 ps margin keeps a step at exactly k / rate from slipping one
        # sample late through floating-point rounding of the sample time.
        i = bisect.bisect_right(self.times_s, t + 1e-12)
        return self.initial if i == 0 else self.values[i - 1]

    def __bool__(self):
        return bool(self.times_s) or self.initial != 0.0
