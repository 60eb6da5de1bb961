"""What a run leaves for analysis: per-sample arrays of truth, measurements and commands.

Both ways of running a scenario (the node graph and the no-ROS closed loop)
fill a :class:`RunRecord` sample by sample, and :mod:`maglev_bringup.metrics`
works on it alone.
"""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class RunRecord:
    """Samples of one run, one row per control sample (SI units).

    Attributes
    ----------
    dof_names, gap_names : list of str
    time : (N,) s
    true_position, true_velocity : (N, n_dof) m, rad and rates
    true_sensor_gaps, magnet_gaps : (N, 4) m
    at_stop : (N, 4) bool
    measured_position, measured_velocity : (N, n_dof) from dof_state
    measured_gaps : (N, 4) m from gap_state
    reference : (N, n_dof) m or rad, from the controllers' efforts
    effort : (N, n_dof) N or N m
    coil_volts : (N, 4) V applied from each sample on
    """

    dof_names: list
    gap_names: list
    rows: dict = field(default_factory=dict)

    COLUMNS = ('time', 'true_position', 'true_velocity', 'true_sensor_gaps', 'magnet_gaps', 'at_stop',
               'measured_position', 'measured_velocity', 'measured_gaps', 'reference', 'effort',
               'coil_volts')

    def add(self, sample, column, value):
        """Store ``value`` for ``sample`` (a repeat of a sample overwrites it with the same data)."""
        self.rows.setdefault(sample, {})[column] = value

    def complete_samples(self):
        """Sample indices that have every column, in order."""
        return [k for k in sorted(self.rows) if len(self.rows[k]) == len(self.COLUMNS)]

    def arrays(self):
        """Dict of numpy arrays over the complete samples."""
        samples = self.complete_samples()
        out = {'sample': np.array(samples, dtype=np.int64)}
        for column in self.COLUMNS:
            values = [self.rows[k][column] for k in samples]
            dtype = bool if column == 'at_stop' else float
            out[column] = np.array(values, dtype=dtype)
        return out
