"""What a run leaves for analysis: per-sample arrays of truth, measurements and commands.

Both ways of running a scenario (the node graph and the no-ROS closed loop)
fill a :class:`RunRecord` sample by sample, and :mod:`maglev_bringup.analysis.metrics`
works on it alone.
"""

from dataclasses import dataclass, field

import numpy as np

from maglev_common.timebase import stamp_seconds
from maglev_common.topics import COIL_COMMAND, DOF_STATE, GAP_STATE, NAMESPACE, TRUTH, effort, qualified


@dataclass
class RunRecord:
    """Samples of one run, one row per control sample (SI units).

    Attributes
    ----------
    dof_names, gap_names : list of str
    controlled : list of str
        Coordinates with a controller (a DOF set, or the corner gaps of the SISO set).
    time : (N,) s
    true_position, true_velocity : (N, n_dof) m, rad and rates
    true_sensor_gaps, magnet_gaps : (N, 4) m
    at_stop : (N, 4) bool
    coil_currents : (N, 4) A
    measured_position, measured_velocity : (N, n_dof) from dof_state
    measured_gaps : (N, 4) m from gap_state
    reference : (N, n_controlled) m or rad, from the controllers' efforts
    effort : (N, n_controlled) N or N m
    coil_volts : (N, 4) V applied from each sample on
    """

    dof_names: list
    gap_names: list
    controlled: list
    rows: dict = field(default_factory=dict)
    columns: dict = None    # whole columns (:meth:`from_arrays`) instead of rows

    COLUMNS = ('time', 'true_position', 'true_velocity', 'true_sensor_gaps', 'magnet_gaps', 'at_stop',
               'coil_currents',                'measured_position', 'measured_velocity', 'measured_gaps', 'reference', 'effort',
               'coil_volts')

    @classmethod
    def from_arrays(cls, dof_names, gap_names, controlled, columns):
        """A record of whole columns, ``{column: (N, ...) array}`` for samples ``0..N-1`` (a compiled loop's)."""
        return cls(dof_names, gap_names, controlled, columns=dict(columns))

    def add(self, sample, column, value):
        """Store ``value`` for ``sample`` (a repeat of a sample overwrites it with the same data)."""
        self.rows.setdefault(sample, {})[column] = value

    def complete_samples(self):
        """Sample indices that have every column, in order."""
        if self.columns is not None:
            return list(range(len(self.columns['time'])))
        return [k for k in sorted(self.rows) if len(self.rows[k]) == len(self.COLUMNS)]

    def arrays(self):
        """Dict of numpy arrays over the complete samples."""
        if self.columns is not None:
            size = len(self.columns['time'])
            return {'sample': np.arange(size, dtype=np.int64), **{c: self.columns[c] for c in self.COLUMNS}}
        samples = self.complete_samples()
        out = {'sample': np.array(samples, dtype=np.int64)}
        for column in self.COLUMNS:
            values = [self.rows[k][column] for k in samples]
            dtype = bool if column == 'at_stop' else float
            out[column] = np.array(values, dtype=dtype)
        return out


class RecordBuilder:
    """Fills a :class:`RunRecord` from the graph's messages (live from DDS or read from a bag).

    Parameters
    ----------
    dof_names, gap_names : list of str
    namespace : str
        Namespace of the graph's topics.
    """

    def __init__(self, dof_names, gap_names, controlled, namespace=NAMESPACE):
        self._controlled = list(controlled)
        self.record = RunRecord(list(dof_names), list(gap_names), self._controlled)
        self.last_truth = -1
        self._efforts = {}
        self.handlers = {qualified(TRUTH, namespace): self.on_truth,
                         qualified(DOF_STATE, namespace): self.on_dof_state,
                         qualified(GAP_STATE, namespace): self.on_gap_state,
                         qualified(COIL_COMMAND, namespace): self.on_command}
        self.handlers.update({qualified(effort(dof), namespace): self.on_effort for dof in self._controlled})

    def on_truth(self, msg):
        add, k = self.record.add, msg.sample
        add(k, 'time', stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec))
        add(k, 'true_position', list(msg.dof_position))
        add(k, 'true_velocity', list(msg.dof_velocity))
        add(k, 'true_sensor_gaps', list(msg.sensor_gaps))
        add(k, 'magnet_gaps', list(msg.magnet_gaps))
        add(k, 'at_stop', [bool(x) for x in msg.at_stop])
        add(k, 'coil_currents', list(msg.coil_currents))
        self.last_truth = max(self.last_truth, k)

    def on_dof_state(self, msg):
        self.record.add(msg.sample, 'measured_position', list(msg.position))
        self.record.add(msg.sample, 'measured_velocity', list(msg.velocity))

    def on_gap_state(self, msg):
        self.record.add(msg.sample, 'measured_gaps', list(msg.position))

    def on_effort(self, msg):
        efforts = self._efforts.setdefault(msg.sample, {})
        efforts[msg.dof] = (msg.effort, msg.reference)
        if len(efforts) == len(self._controlled):
            del self._efforts[msg.sample]
            self.record.add(msg.sample, 'effort', [efforts[d][0] for d in self._controlled])
            self.record.add(msg.sample, 'reference', [efforts[d][1] for d in self._controlled])

    def on_command(self, msg):
        self.record.add(msg.sample, 'coil_volts', list(msg.volts))
