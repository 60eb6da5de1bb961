"""Measurement processing of the position-only rigs (seeds 000, 002, 003).

Per sample: each channel's volts to a gap with its calibration line
``gap = slope * volts + offset``, then the coordinates ``q = T s`` with
``T = pinv(S)`` of the sensor geometry ``s = S q`` (the ball: ``S = [[1]]``; the
plate: its three points), and rates by a backward difference
``(q_k - q_{k-1}) / T_s`` (these rigs have no velocity sensor; their
controllers use positions, and the difference is published for analysis).
"""

from dataclasses import dataclass

import numpy as np

from maglev_common.validation import ConfigError, positive, vector


@dataclass
class PositionState:
    """Output of :meth:`PositionMeasurement.update` (SI units)."""

    dof_position: list
    dof_velocity: list
    gap_position: list
    gap_velocity: list
    fault: str = ''   # no channel checks on these rigs (their scenarios have no sensor faults)


class PositionMeasurement:
    """Volts to gaps and coordinates, one sample at a time.

    Parameters
    ----------
    slopes, offsets : sequence of float
        Calibration line of each channel, m/V and m.
    sensor_geometry : sequence of sequence of float
        ``S``: one row per channel, one column per coordinate.
    sample_rate_hz : float
        Rate of :meth:`update`, Hz.
    """

    def __init__(self, slopes, offsets, sensor_geometry, sample_rate_hz):
        self.slopes = vector('measurement.slopes', slopes, unit='m/V')
        n = len(self.slopes)
        self.offsets = vector('measurement.offsets', offsets, n, unit='m')
        if len(sensor_geometry) != n:
            raise ConfigError('measurement.sensor_geometry', f'has {len(sensor_geometry)} rows for {n} channels')
        s = np.array(sensor_geometry, dtype=float)
        if np.linalg.matrix_rank(s) < s.shape[1]:
            raise ConfigError('measurement.sensor_geometry', 'the channels do not determine every coordinate')
        self.transform = [list(map(float, row)) for row in np.linalg.pinv(s)]
        self.rate = positive('measurement.sample_rate_hz', sample_rate_hz, 'Hz')
        self._previous = None

    def update(self, volts):
        """Process one sample of channel volts; returns a :class:`PositionState`."""
        if len(volts) != len(self.slopes):
            raise ConfigError('measurement.inputs', f'expected {len(self.slopes)} channels, got {len(volts)}')
        gaps = [k * v + c for k, v, c in zip(self.slopes, volts, self.offsets)]
        dofs = [sum(t * g for t, g in zip(row, gaps)) for row in self.transform]
        previous = self._previous or (gaps, dofs)
        self._previous = (gaps, dofs)
        rate = self.rate
        return PositionState(dof_position=dofs, dof_velocity=[(q - p) * rate for q, p in zip(dofs, previous[1])],
                             gap_position=gaps, gap_velocity=[(g - p) * rate for g, p in zip(gaps, previous[0])])
