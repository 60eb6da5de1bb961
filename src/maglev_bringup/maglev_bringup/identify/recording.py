"""A recorded run as the arrays a replay compares with: read from its bag, checked before any fit.

Any bag of the graph's topics will do: a lockstep ``maglev run`` (the graph or ``--composed``), a
wall-clock run through the emulated device (``--realtime``) or a real device (``--device``), or a bag
recorded from a rig by ``maglev record`` / ``ros2 bag record``.  Only what hardware also has is read
(the sensor volts, the measured coordinates, the efforts and the coil commands; never the plant's
truth), one message per sample (the first: the start handshake repeats sample 0), by
:func:`~maglev_bringup.analysis.device_twin.wall_clock_samples`, the reading ``maglev report``'s
wall-clock comparison uses.  A sample missing from a column is NaN there.
"""

import json
import os
from dataclasses import dataclass

import numpy as np
from rosbags.rosbag2 import Reader

from maglev_bringup.analysis.bag import readable_bag
from maglev_bringup.analysis.device_twin import wall_clock_samples
from maglev_bringup.analysis.realtime_report import DEVICE_LOG
from maglev_bringup.compile.plan import Role
from maglev_common.topics import COIL_COMMAND, DOF_STATE, qualified
from maglev_common.validation import ConfigError

#: The columns read, with the topics they come from (``sensor`` stands for the plan's sensor topics).
COLUMN_TOPICS = {'sensor_volts': 'sensor', 'measured_position': DOF_STATE, 'measured_velocity': DOF_STATE,
                 'coil_volts': COIL_COMMAND}


@dataclass
class Recording:
    """One run's recorded samples, row ``k`` = sample ``k`` (SI units; NaN where a sample is missing).

    Attributes
    ----------
    path : str
        The bag read.
    rate_hz : float
    sensor_volts : (N, channels) V, the sensor topics' channels in the plan's order
    channel_names : list of str, ``<topic>[i]``
    measured_position, measured_velocity : (N, n_dof) m, rad and rates (dof_state)
    coil_volts : (N, coils) V, the commands of each sample (coil_command)
    applied_volts : (N, coils) V or None
        The command in force over ``[t_k, t_k+1)`` as the device applied it (its D/A output, a command
        held a period longer where its deadline was missed): the emulated device's log
        (``device.json`` ``volts``) where the run has one; a real device does not report it.
    """

    path: str
    rate_hz: float
    sensor_volts: np.ndarray
    channel_names: list
    measured_position: np.ndarray
    measured_velocity: np.ndarray
    coil_volts: np.ndarray
    applied_volts: np.ndarray = None

    @property
    def samples(self):
        """Rows of the arrays (one past the last sample recorded)."""
        return self.coil_volts.shape[0]

    def truncated(self, samples):
        """The first ``samples`` rows."""
        cut = {name: None if value is None else value[:samples] for name, value in vars(self).items()
               if isinstance(value, np.ndarray) or value is None}
        return Recording(**{**vars(self), **cut})

    def time(self):
        """(N,) s: the instant of each sample."""
        return np.arange(self.samples) / self.rate_hz


def bag_topics(bag):
    """``{topic: message count}`` of a bag."""
    with Reader(bag) as reader:
        counts = {}
        for connection in reader.connections:
            counts[connection.topic] = counts.get(connection.topic, 0) + connection.msgcount
        return counts


def needed_topics(plan, columns):
    """The topics holding ``columns`` (names of :data:`COLUMN_TOPICS`) for ``plan``, qualified."""
    topics = []
    for column in columns:
        source = COLUMN_TOPICS[column]
        for topic in (plan.sensor_topics if source == 'sensor' else [source]):
            if qualified(topic) not in topics:
                topics.append(qualified(topic))
    return topics


def find_bag(run_dir):
    """The bag of a run directory (or a bag directory itself), rebuilt if its writer was killed; a
    :class:`ConfigError` naming ``RUN_DIR`` if there is none."""
    if not os.path.isdir(run_dir):
        raise ConfigError('RUN_DIR', f'{run_dir} is not a directory')
    bag, _ = readable_bag(run_dir)
    if not os.path.exists(os.path.join(bag, 'metadata.yaml')):
        raise ConfigError('RUN_DIR', f'{run_dir} has no bag (a --no-ros run records none: record the run with the '
                                     'node graph, --composed or --realtime)')
    return bag


def read_recording(run_dir, plan, columns):
    """The :class:`Recording` of ``run_dir``'s bag for ``plan``; a :class:`ConfigError` naming the topics that
    ``columns`` need and the bag does not hold (or holds no message of), before anything is read."""
    bag = find_bag(run_dir)
    counts = bag_topics(bag)
    missing = [t for t in needed_topics(plan, columns) if not counts.get(t)]
    if missing:
        raise ConfigError('RUN_DIR', f'the bag {bag} has no messages on {", ".join(missing)}, which this replay '
                                     f'needs ({", ".join(columns)})')
    rows = wall_clock_samples(bag, plan)
    size = 1 + max(max(column) for column in rows.values() if column)

    def dense(column, width):
        out = np.full((size, width), np.nan)
        for k, values in rows[column].items():
            out[k] = values
        return out
    names = [f'{sensor.topic}[{i}]' for sensor in plan.role(Role.SENSOR)
             for i in range(len(sensor.parameters['channel_ids']))]
    applied = None
    log_path = os.path.join(run_dir, DEVICE_LOG)
    if os.path.isfile(log_path):
        with open(log_path, encoding='utf-8') as stream:
            volts = np.asarray(json.load(stream).get('volts', []), dtype=float)
        if volts.ndim == 2 and volts.shape[0]:
            applied = np.full((size, volts.shape[1]), np.nan)
            applied[:min(size, volts.shape[0])] = volts[:size]
    return Recording(applied_volts=applied, path=bag, rate_hz=plan.control_rate_hz, sensor_volts=dense('sensor_volts', len(names)),
                     channel_names=names, measured_position=dense('measured_position', len(plan.dofs)),
                     measured_velocity=dense('measured_velocity', len(plan.dofs)),
                     coil_volts=dense('coil_volts', len(plan.allocation().parameters['safe_volts'])))


def noise_scale(values, floor=1e-9):
    """(channels,) a robust estimate of each column's white-noise standard deviation: the median absolute
    deviation of its first differences over sqrt(2) (1.4826 MAD is the normal's sd), at least ``floor``."""
    values = np.asarray(values, dtype=float)
    diff = np.diff(values, axis=0)
    out = []
    for column in diff.T:
        column = column[np.isfinite(column)]
        mad = np.median(np.abs(column - np.median(column))) if column.size else 0.0
        out.append(max(1.4826 * mad / np.sqrt(2.0), floor))
    return np.array(out)
