"""Sensor channel health: dead and frozen channels found from the readings alone.

The seed-001 processing takes every reading at its word; a broken wire or a frozen A/D
channel then steers the loop: a dropped-out gap sensor reads 0 V (its calibration offset,
a corner apparently on the rail, so the loop pulls that corner down), a stuck one holds
its last value while the corner moves.  Two checks, per channel, per sample:

* **dead**: ``dead_samples`` readings in a row at or below ``dead_volts``, reached by a drop of at
  least ``dead_step_volts`` in one sample (or from the first reading on).  The inductive gap
  sensors output ``(gap - offset) / slope``, ~5-9 V while levitating, so a lost signal drops
  to 0 V at once; a corner driven beyond its sensor's range (the sensors sit further out than
  the magnets: a vehicle rolled onto its stops) gets there through the readings in between, at
  most ~2 V a sample at 200 Hz and 0.35 m/s, and is railed, not dead.  The accelerometers sit at ~2.5 V under 1 g and reach
  0 V at ~2.8 g upward: an impact on the stops does that for one sample (the contact transient
  is shorter than a millisecond), a lost signal for good, so their count spans 20 ms.
* **frozen**: ``frozen_samples`` bit-identical readings in a row strictly between
  ``dead_volts`` and ``clipped_volts``.  A sensor with noise of about two codes through a
  12-bit converter repeats a code in consecutive samples with probability ~0.14, twenty in
  a row ~1e-17; a reading at the converter's top is clipped, not frozen (the seed's gap
  sensor 2 clips above 6.6 mm, at the 7.5 mm operating gap).  Ideal (noise-free) sensors
  give no such evidence: ``frozen_samples = 0`` turns the check off.

A fault latches: the first one found is the array's verdict until :meth:`ChannelHealth.reset`.
"""

from maglev_common.validation import ConfigError, finite, integer

DEAD, FROZEN = 1, 2   # fault kinds (:meth:`ChannelHealth.fault_message`)


class ChannelHealth:
    """Dead- and frozen-channel checks of one sensor array (see the module docstring).

    Parameters
    ----------
    names : sequence of str
        Channel ids, in reading order (named in the fault).
    dead_volts : float
        A reading at or below this is a dead channel, V.
    clipped_volts : float
        A reading at or above this is clipped (never counted as frozen), V.
    frozen_samples : int
        Identical readings in a row that make a frozen channel (0: no frozen check).
    dead_samples : int
        Readings in a row at or below ``dead_volts`` that make a dead channel (>= 1).
    dead_step_volts : float
        The least one-sample drop into the dead band that is a lost signal, V (0: any).
    field : str
        Prefix of the parameter names in error messages (``<field>dead_volts``...).
    """

    def __init__(self, names, dead_volts, clipped_volts, frozen_samples, dead_samples=1, dead_step_volts=0.0,
                 field='health.'):
        self.names = list(names)
        self.dead_volts = finite(f'{field}dead_volts', dead_volts, 'V')
        self.clipped_volts = finite(f'{field}clipped_volts', clipped_volts, 'V')
        if self.clipped_volts <= self.dead_volts:
            raise ConfigError(f'{field}clipped_volts', f'must be above dead_volts ({self.dead_volts:g} V)')
        self.frozen_samples = integer(f'{field}frozen_samples', frozen_samples, 0, 1_000_000)
        self.dead_samples = integer(f'{field}dead_samples', dead_samples, 1, 1_000_000)
        self.dead_step_volts = finite(f'{field}dead_step_volts', dead_step_volts, 'V')
        self.reset()

    def reset(self):
        """Forget the history and any latched fault."""
        self.fault = ''
        self._last = [None] * len(self.names)
        self._repeats = [0] * len(self.names)
        self._low = [0] * len(self.names)
        self._railed = [False] * len(self.names)
        self._previous = [None] * len(self.names)

    def fault_message(self, kind, channel, count, volts, t):
        """The fault as :meth:`check` names it: ``kind`` :data:`DEAD` or :data:`FROZEN` of channel index
        ``channel`` after ``count`` readings, the last ``volts`` (V), at ``t`` (s)."""
        name = self.names[channel]
        if kind == DEAD:
            return (f'{name} dead: {count} reading(s) in a row at or below {self.dead_volts:g} V '
                    f'(last {volts:.3f} V: a lost signal, or a corner beyond the sensor\'s range) at t = {t:.3f} s')
        return f'{name} frozen: {count} identical readings of {volts:.4f} V in a row at t = {t:.3f} s'

    def check(self, volts, t):
        """Feed one reading per channel (V) taken at ``t`` (s); returns the latched fault, ``''`` if none."""
        if self.fault:
            return self.fault
        for i, v in enumerate(volts):
            previous, self._previous[i] = self._previous[i], v
            if v <= self.dead_volts:
                if not self._low[i] and not self._railed[i]:   # entering the dead band
                    self._railed[i] = previous is not None and previous - v < self.dead_step_volts
                if not self._railed[i]:
                    self._low[i] += 1
                    if self._low[i] >= self.dead_samples:
                        self.fault = self.fault_message(DEAD, i, self._low[i], v, t)
                        return self.fault
                self._repeats[i], self._last[i] = 0, None   # low: the dead check's, never frozen
                continue
            self._low[i], self._railed[i] = 0, False
            repeated = v == self._last[i] and v < self.clipped_volts
            self._repeats[i] = self._repeats[i] + 1 if repeated else 1
            self._last[i] = v
            if self.frozen_samples and self._repeats[i] >= self.frozen_samples:
                self.fault = self.fault_message(FROZEN, i, self._repeats[i], v, t)
                return self.fault
        return ''
