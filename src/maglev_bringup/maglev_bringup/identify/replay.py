"""The two replays a fit compares a recording with: open loop and closed loop.

Both build the model from the scenario the run names with the fitted values set
(:func:`~maglev_bringup.compile.scenario.compile_spec`, the same plan a ``maglev run --set`` would
compile) and with the sensors' noise and quantisation taken out (:data:`SMOOTHED`): a
simulation-error fit compares the model's noiseless prediction with the record, the noise and the
A/D steps are what is left over (their RMS per channel is reported), and a quantised prediction would
be a staircase in the parameters that no finite-difference Jacobian can follow.

* :class:`OpenLoopReplay`: the recorded coil commands drive the plant and the sensor models; the
  residual is the recorded sensor volts minus the predicted ones.  An EMS plant is unstable open
  loop (its heave pole is about sqrt(2 g / z0) = 63 rad/s at 5 mm), so no replay of a whole run stays
  near the record: the run is cut into windows (``window_s``, 0.05 s by default, e^3 of growth), each
  started from a state of its own that the fit estimates with the parameters (multiple shooting:
  ``2 n`` nuisance values per window, started at the recorded measured coordinates and rates).
  The commands act as the plan's ``actuation`` says (``next_tick``: command ``k`` over
  ``[t_k+1, t_k+2)``).  A wall-clock run's missed deadlines held a command a period longer; they are
  not in its bag, but the emulated device logs the command in force at every tick (``device.json``),
  and a run that has that log is replayed on it.  A real device does not report it: there a missed
  deadline is a model error of one period.
* :class:`ClosedLoopReplay`: the scenario's own loop (its controllers, measurement and allocation) in
  the no-ROS closed loop (compiled for the vehicle's RLQ sets); the residual is the recorded measured
  coordinates and coil commands minus the replayed ones.  It needs no state estimate and is stable, but
  it sees the plant only through the controllers.

Each residual is weighted per channel by the recording's own noise level
(:func:`~maglev_bringup.identify.recording.noise_scale`), so one unit is about one standard deviation of
the noise.  A replay object is what the Dask workers receive: plain data and the scenario mapping.
"""

import numpy as np

from maglev_bringup.compile.plan import Role
from maglev_bringup.compile.scenario import compile_spec
from maglev_bringup.compile.stages import rig_models
from maglev_bringup.simulate.closed_loop import ClosedLoop
from maglev_common.actuation import NEXT_TICK
from maglev_common.validation import ConfigError
from maglev_plant.plant import UnphysicalState

from .fit import Nuisance
from .parameters import edits
from .recording import noise_scale

#: The sensor values a replay sets in every rig section that has them: no noise, no quantisation, no
#: clipping at the converter's range (a window that starts far off and runs into a rail would give the
#: fit no gradient to bring it back by; a levitating record is inside the range).
SMOOTHED = {'noise_volts': 0.0, 'noise_density': 0.0, 'adc_bits': 0, 'adc_low': -100.0, 'adc_high': 100.0}
#: Nuisance scales of a window's initial state: positions (m, rad) and rates (m/s, rad/s).
POSITION_SCALE, VELOCITY_SCALE = 1e-4, 1e-3
#: The fewest samples a window may have.
MIN_WINDOW_SAMPLES = 5


def smoothing_edits(rig, plan):
    """Edits setting :data:`SMOOTHED`'s values in every section of the rig document ``rig`` that has them,
    and the measurement's frozen-channel check off where ``plan``'s measurement has one (``frozen_samples: 0``, as ``sensors:
    ideal`` does: a noise-free reading repeats itself whenever the body is still, which is no evidence of a
    frozen channel)."""
    edits = [('identify (noiseless replay)', f'rig.{section}.{key}', value)
             for section, values in rig.items() if isinstance(values, dict)
             for key, value in SMOOTHED.items() if key in values]
    if isinstance(rig.get('measurement'), dict) and any('frozen_samples' in n.parameters for n in plan.nodes
                                                          if n.role == Role.MEASUREMENT):
        edits.append(('identify (noiseless replay)', 'rig.measurement.frozen_samples', 0))
    return edits


def segment_rows(valid, first, end):
    """Indices in ``[first, end)`` where ``valid`` is true."""
    return np.flatnonzero(valid[first:end]) + first


class _Replay:
    """What both replays share: the scenario, the fitted parameters, the rows compared and their weights."""

    name = ''
    columns = ()            # recording columns the residual compares
    needs = ()              # recording columns the replay reads

    def __init__(self, spec, default_name, parameters, rig, recording):
        self.spec = spec
        self.default_name = default_name
        self.parameters = list(parameters)
        self.smoothing = smoothing_edits(rig, compile_spec(spec, default_name))
        self.rate = recording.rate_hz
        self.recorded = {c: getattr(recording, c) for c in self.columns}
        self.sigma = {c: noise_scale(self.recorded[c]) for c in self.columns}

    @property
    def n(self):
        return len(self.parameters)

    def plan(self, values):
        """The plan the replay runs at parameter ``values`` (the noiseless, unquantised sensors)."""
        return compile_spec(self.spec, self.default_name, edits(self.parameters, values) + self.smoothing)

    def channel_names(self, plan, sensor_names):
        """``{column: [channel name]}`` of the compared columns."""
        names = {'sensor_volts': list(sensor_names), 'measured_position': list(plan.dofs),
                 'coil_volts': [f'coil_{i + 1}' for i in range(len(plan.allocation().parameters['safe_volts']))]}
        return {c: names[c] for c in self.columns}


class OpenLoopReplay(_Replay):
    """The recorded coil commands through the plant and sensor models, window by window.

    Parameters
    ----------
    spec, default_name : the scenario mapping the fit starts from, and its name
    parameters : list of Bounded
    rig : dict, the rig document (for :func:`smoothing_edits`)
    recording : Recording
    fit_range : (first, end) samples the fit uses; ``windows`` are cut from it
    window_s : float, s
    """

    name = 'open_loop'
    columns = ('sensor_volts',)
    needs = ('sensor_volts', 'coil_volts', 'measured_position', 'measured_velocity')

    def __init__(self, spec, default_name, parameters, rig, recording, fit_range, window_s=0.05):
        super().__init__(spec, default_name, parameters, rig, recording)
        plan = self.plan([p.start for p in self.parameters])
        self.next_tick = plan.plant().parameters.get('actuation') == NEXT_TICK
        models = rig_models(plan)
        if not hasattr(models.plant.body, 'restart'):
            raise ConfigError('--replay', f'open_loop replays a rig whose plant is a magnet-suspended body; '
                                          f'{plan.rig} ({plan.kind}) is not one: use --replay closed_loop')
        self.dofs = len(plan.dofs)
        # The command in force over [t_k, t_k+1) is row k of ``in_force``: the device's own log where there
        # is one, else the recorded commands shifted by the actuation's delay.
        if recording.applied_volts is not None:
            self.in_force = recording.applied_volts
        else:
            lag = 1 if self.next_tick else 0
            self.in_force = np.full(recording.coil_volts.shape, np.nan)
            self.in_force[lag:] = recording.coil_volts[:recording.samples - lag]
        finite = np.isfinite(self.in_force).all(axis=1)
        valid = np.isfinite(recording.sensor_volts).all(axis=1) & finite
        valid[1:] &= finite[:-1]      # a window's first sample is read under the command before it
        valid[0] = False
        self.valid = valid
        length = max(int(round(window_s * self.rate)), MIN_WINDOW_SAMPLES)
        self.windows = self._cut(*fit_range, length)
        if not self.windows:
            raise ConfigError('--window-s', f'no window of {MIN_WINDOW_SAMPLES} or more recorded samples '
                                            f'(sensor volts and commands) lies in samples {fit_range[0]}..{fit_range[1]}')
        self.measured = (recording.measured_position, recording.measured_velocity)
        self.start_states = np.array([self._recorded_state(s) for s, _ in self.windows])

    def _cut(self, first, end, length):
        """``[(start, end)]`` windows of up to ``length`` contiguous valid samples in ``[first, end)``."""
        windows, k = [], first
        while k < end:
            if not self.valid[k]:
                k += 1
                continue
            stop = k
            while stop < min(end, k + length) and self.valid[stop]:
                stop += 1
            if stop - k >= MIN_WINDOW_SAMPLES:
                windows.append((k, stop))
            k = stop
        return windows

    def _recorded_state(self, k):
        """``[q, qd]`` at sample ``k`` from the recorded measured coordinates (the nearest finite sample)."""
        position, velocity = self.measured
        finite = np.flatnonzero(np.isfinite(position).all(axis=1) & np.isfinite(velocity).all(axis=1))
        if not finite.size:
            raise ConfigError('RUN_DIR', 'the bag has no complete dof_state sample to start a window from')
        j = finite[np.argmin(np.abs(finite - k))]
        return np.concatenate([position[j], velocity[j]])

    def with_windows(self, windows, start_states):
        """A copy replaying ``windows`` from ``start_states`` (a held-out segment's)."""
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        other.windows, other.start_states = list(windows), np.asarray(start_states, dtype=float)
        return other

    def halves(self):
        """``(replay, first halves)``: a copy whose windows are this one's cut in two (a window shorter than
        two of :data:`MIN_WINDOW_SAMPLES` kept whole), started from the recorded states, and for each of this
        replay's windows the index of its first half there; a fit of the halves' states gives this replay's
        windows their start states."""
        windows, firsts = [], []
        for start, end in self.windows:
            firsts.append(len(windows))
            half = (end - start) // 2
            windows += [(start, start + half), (start + half, end)] if half >= MIN_WINDOW_SAMPLES else [(start, end)]
        return self.with_windows(windows, [self._recorded_state(s) for s, _ in windows]), firsts

    def cut(self, first, end, window_s):
        """``(windows, start states)`` of ``[first, end)``, as :meth:`with_windows` takes them (the states
        recorded at each window's first sample)."""
        length = max(int(round(window_s * self.rate)), MIN_WINDOW_SAMPLES)
        windows = self._cut(first, end, length)
        return windows, np.array([self._recorded_state(s) for s, _ in windows])

    def applied(self, k):
        """The command in force over ``[t_k, t_k+1)``, V."""
        return self.in_force[k]

    def nuisance(self):
        """The windows' initial states as :class:`~maglev_bringup.identify.fit.Nuisance` (one group per
        state component: the windows' rows are disjoint)."""
        size = 2 * self.dofs
        channels = self.recorded['sensor_volts'].shape[1]
        rows, offset = [], 0
        for start, end in self.windows:
            block = np.arange(offset, offset + (end - start) * channels)
            rows += [block] * size
            offset = block[-1] + 1
        scale = np.tile(np.r_[np.full(self.dofs, POSITION_SCALE), np.full(self.dofs, VELOCITY_SCALE)],
                        len(self.windows))
        groups = [np.arange(i, size * len(self.windows), size) for i in range(size)]
        return Nuisance(start=self.start_states.ravel().copy(), groups=groups, rows=rows, scale=scale)

    def predict(self, x):
        """``[(samples, channels)]`` predicted sensor volts of each window at ``x = [values, states]``
        (NaN from where a window's state diverged or left the physical range)."""
        values, states = x[:self.n], np.asarray(x[self.n:], dtype=float).reshape(len(self.windows), -1)
        models = rig_models(self.plan(values))
        plant, body = models.plant, models.plant.body
        out = []
        for (start, end), state in zip(self.windows, states):
            volts = np.full((end - start, self.recorded['sensor_volts'].shape[1]), np.nan)
            body.restart(state[:self.dofs], state[self.dofs:], self.applied(start - 1))
            for k in range(start, end):
                t = k / self.rate
                truth = plant.sample(k)
                volts[k - start] = np.concatenate([stage.measure(t, truth) for stage in models.sensors])
                if k + 1 == end:
                    break
                try:
                    body.advance(self.applied(k), plant.period)
                    plant.check_physical()
                except UnphysicalState:
                    break
                if not body.is_finite():
                    break
            out.append(volts)
        return out

    def residual(self, x):
        """The weighted residual, window after window, sample after sample, channel after channel."""
        recorded, sigma = self.recorded['sensor_volts'], self.sigma['sensor_volts']
        parts = [((recorded[s:e] - p) / sigma).ravel() for (s, e), p in zip(self.windows, self.predict(x))]
        return np.concatenate(parts)

    def series(self, x):
        """``{column: (N, channels) predicted}`` over the recording's rows (NaN outside the windows)."""
        recorded = self.recorded['sensor_volts']
        out = np.full(recorded.shape, np.nan)
        for (s, e), p in zip(self.windows, self.predict(x)):
            out[s:e] = p
        return {'sensor_volts': out}


class ClosedLoopReplay(_Replay):
    """The scenario's closed loop at the fitted values, compared with the recorded measured coordinates and
    coil commands over ``rows`` (sample indices)."""

    name = 'closed_loop'
    columns = ('measured_position', 'coil_volts')
    needs = ('measured_position', 'measured_velocity', 'coil_volts')

    def __init__(self, spec, default_name, parameters, rig, recording, fit_range):
        super().__init__(spec, default_name, parameters, rig, recording)
        valid = np.ones(recording.samples, dtype=bool)
        for column in self.columns:
            valid &= np.isfinite(self.recorded[column]).all(axis=1)
        self.valid = valid
        self.rows = segment_rows(valid, *fit_range)
        if self.rows.size < MIN_WINDOW_SAMPLES:
            raise ConfigError('RUN_DIR', f'fewer than {MIN_WINDOW_SAMPLES} samples with dof_state and coil_command '
                                         f'lie in samples {fit_range[0]}..{fit_range[1]}')

    def nuisance(self):
        return None

    def with_rows(self, rows):
        """A copy comparing ``rows`` (a held-out segment's)."""
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        other.rows = np.asarray(rows)
        return other

    def series(self, x):
        """``{column: (N, channels) replayed}`` over the recording's rows (NaN past the replay's end)."""
        record = ClosedLoop(self.plan(x[:self.n])).run().arrays()
        out = {}
        for column in self.columns:
            replayed = np.full(self.recorded[column].shape, np.nan)
            size = min(record[column].shape[0], replayed.shape[0])
            replayed[:size] = record[column][:size]
            out[column] = replayed
        return out

    def residual(self, x):
        """The weighted residual over :attr:`rows`, column after column."""
        series = self.series(x)
        return np.concatenate([((self.recorded[c][self.rows] - series[c][self.rows]) / self.sigma[c]).ravel()
                               for c in self.columns])
