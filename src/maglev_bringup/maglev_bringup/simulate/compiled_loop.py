"""The seed-001 vehicle's closed loop compiled whole (numba), for the no-ROS run.

:class:`~maglev_bringup.simulate.closed_loop.ClosedLoop` steps the stages' Python objects one sample at a
time (~60-80 us a sample, most of it the interpreter).  For the vehicle with RLQ controllers
(the non-rigid, rigid and SISO sets) this module runs the same chain as one compiled loop over
array state: the plant's own kernels (:func:`maglev_plant.body.measure`,
:func:`~maglev_plant.body.advance_rk4`), then the gap sensors and accelerometers (calibration
line or ``U_rest - S a/g``, white noise, the 12-bit A/D, stuck/dropout faults), the channel
health checks, the measurement (calibration, the accelerometer reference mean, the Tustin
``1/(s + w_c)`` velocity filter, ``T = pinv(S)``), the RLQ laws (Tustin integral; with
``actuation: next_tick`` the forward-rectangle integral and ``K4`` on the previous effort) and the
allocation (exact inverse, min-max or pass-through, then the inverse force law), the command
taking effect at once or at the next tick as the plant's ``actuation`` says.

Every operation is the Python stage's, in the same order, on the same float64 values; the
inputs that do not depend on the loop are evaluated before it by the stages' own objects (the
noise drawn from each sensor's generator in the order the sensor draws it, the references,
disturbances, gap offsets and fault kinds from their schedules), so the record is identical to
the Python loop's, and so to the graph's (``test/test_compiled_loop.py`` checks every column with
``np.array_equal``).  :func:`compiled_loop` returns ``None`` for a plan it does not cover (other
rigs and controller types), and the Python loop runs it.
"""

import math

import numpy as np
from numba import njit

from maglev_common.actuation import NEXT_TICK
from maglev_controllers import allocation
from maglev_controllers.allocation import ExactInverseAllocation, MinMaxAllocation
from maglev_controllers.config import controller_type
from maglev_plant.body import STATIC_STAGE, advance_rk4, finite_state, measure, rows_dot

from .record import RunRecord

RUNNING, DIVERGED, UNPHYSICAL, SENSOR_FAULT = 0, 1, 2, 3
EXACT, MIN_MAX, PASS_THROUGH = 0, 1, 2
OK, STUCK, DROPOUT = 0, 1, 2          # maglev_sensors.faults.KINDS
CHUNK = 2000                          # samples per compiled call (progress is reported between them)
# The allocation's own min-max functions, compiled here (the allocation node runs them as plain Python
# and does not import numba: it would add ~0.5 s to the start of every controller process).
admissible_rigid_efforts = njit(cache=True)(allocation.admissible_rigid_efforts)
min_max_forces = njit(cache=True)(allocation.min_max_forces)


@njit(cache=True)
def _convert(v, low, high, lsb, top):
    """:meth:`maglev_sensors.adc.AdcChannel.convert` (``np.rint``: Python's ``round``, half to even)."""
    v = high if v > high else low if v < low else v
    if lsb == 0.0:
        return v
    code = np.rint((v - low) / lsb)
    code = top if code > top else code
    return low + code * lsb


@njit(cache=True)
def _faults(volts, kinds, healthy, has_healthy):
    """:meth:`maglev_sensors.faults.ChannelFaults.apply` with the kinds in effect (in place)."""
    for i in range(volts.size):
        if kinds[i] == OK:
            healthy[i] = volts[i]
            has_healthy[i] = True
        elif kinds[i] == STUCK:
            if has_healthy[i]:
                volts[i] = healthy[i]
        else:
            volts[i] = 0.0


@njit(cache=True)
def _health(volts, dead, clipped, frozen, dead_samples, dead_step, last, has_last, repeats, low, railed, previous,
            has_previous):
    """:meth:`maglev_sensors.channel_health.ChannelHealth.check`: ``(kind, channel, count)``, kind 0 if healthy."""
    for i in range(volts.size):
        v = volts[i]
        before, had_before = previous[i], has_previous[i]
        previous[i], has_previous[i] = v, True
        if v <= dead:
            if low[i] == 0 and not railed[i]:
                railed[i] = had_before and before - v < dead_step
            if not railed[i]:
                low[i] += 1
                if low[i] >= dead_samples:
                    return 1, i, low[i]
            repeats[i] = 0
            has_last[i] = False
            continue
        low[i] = 0
        railed[i] = False
        repeated = has_last[i] and v == last[i] and v < clipped
        repeats[i] = repeats[i] + 1 if repeated else 1
        last[i] = v
        has_last[i] = True
        if frozen and repeats[i] >= frozen:
            return 2, i, repeats[i]
    return 0, 0, 0


@njit(cache=True)
def _product(matrix, values):
    """``sum(m * v for m, v in zip(row, values))`` of each row, from 0 as Python's ``sum`` starts."""
    out = np.empty(matrix.shape[0])
    for i in range(matrix.shape[0]):
        total = 0.0
        for j in range(values.size):
            total += matrix[i, j] * values[j]
        out[i] = total
    return out


@njit(cache=True)
def _run(first, end, last, inputs, body, sensors, processing, control, state, out):
    """Samples ``first`` to ``end - 1``; returns ``(status, sample)`` (:data:`RUNNING` with ``end``)."""
    (times, plant_mass, torques, gap_noise, accel_noise, gap_kinds, accel_kinds, gap_offsets, offset_mask,
     references) = inputs
    (geometry, sensor_rows, kv, contact, mass, gravity, inertias, stiffness, damping, model, coil, kf, substeps,
     period, high_gap, stage_gain) = body
    (gap_slopes, gap_offsets_v, gap_adc, accel_sens, accel_rest, accel_g, accel_adc, gap_has_adc,
     accel_has_adc, gap_noisy, accel_noisy) = sensors
    (m_slopes, m_offsets, m_sens, transform, m_gravity, reference_samples, vel_b, vel_a, health_v,
     health_n) = processing
    (gains, int_b, int_a, sources, from_gaps, allocation, matrix, b_l, alloc_kv, max_volts, clamp, next_tick) = control
    (q, qd, c, volts, next_volts, previous_efforts, held_mass, held_torques, gap_healthy, gap_has, accel_healthy, accel_has, reference_volts,
     averaged, vel_state, int_state, h_last, h_has, h_repeats, h_low, h_railed, h_previous, h_has_previous,
     fault) = state
    (o_time, o_q, o_qd, o_sensor_gaps, o_magnet_gaps, o_at_stop, o_currents, o_pos, o_vel, o_gaps, o_ref,
     o_effort, o_volts) = out
    n_gap = gap_slopes.size
    for k in range(first, end):
        t = times[k]
        gaps, sensor_gaps, sensor_acc, _, at_stop = measure(
            q, qd, c, volts, geometry, sensor_rows, kv, contact, mass + held_mass[0], gravity, inertias, stiffness,
            damping, held_torques, model, coil)
        o_q[k], o_qd[k], o_sensor_gaps[k], o_magnet_gaps[k], o_at_stop[k] = q, qd, sensor_gaps, gaps, at_stop
        if model == STATIC_STAGE:
            for i in range(volts.size):
                o_currents[k, i] = max(volts[i], 0.0) / stage_gain
        else:
            o_currents[k] = c
        held_mass[0] = plant_mass[k]
        held_torques[:] = torques[k]
        # The gap sensors and accelerometers (maglev_sensors.gap_sensor, .accelerometer).
        gap_volts = np.empty(n_gap)
        accel_volts = np.empty(n_gap)
        for i in range(n_gap):
            v = (sensor_gaps[i] - gap_offsets_v[i]) / gap_slopes[i]
            if gap_noisy:
                v = v + gap_noise[k, i]
            gap_volts[i] = _convert(v, gap_adc[0], gap_adc[1], gap_adc[2], gap_adc[3]) if gap_has_adc else v
            a = sensor_acc[i] / accel_g
            if accel_noisy:
                a = a + accel_noise[k, i]
            v = accel_rest[i] - accel_sens[i] * a
            accel_volts[i] = _convert(v, accel_adc[0], accel_adc[1], accel_adc[2], accel_adc[3]) \
                if accel_has_adc else v
        _faults(gap_volts, gap_kinds[k], gap_healthy, gap_has)
        _faults(accel_volts, accel_kinds[k], accel_healthy, accel_has)
        # The measurement (maglev_sensors.measurement, .channel_health).
        for array in range(2):
            readings = gap_volts if array == 0 else accel_volts
            if health_n[array, 0] >= 0:
                kind, channel, count = _health(readings, health_v[array, 0], health_v[array, 1], health_n[array, 0],
                                               health_n[array, 1], health_v[array, 2], h_last[array], h_has[array],
                                               h_repeats[array], h_low[array], h_railed[array], h_previous[array],
                                               h_has_previous[array])
                if kind:
                    fault[0], fault[1], fault[2], fault[3], fault[4] = kind, array, channel, count, readings[channel]
                    return SENSOR_FAULT, k
        measured = np.empty(n_gap)
        for i in range(n_gap):
            measured[i] = m_slopes[i] * gap_volts[i] + m_offsets[i]
            if offset_mask[i]:
                measured[i] += gap_offsets[k, i]
        velocities = np.zeros(n_gap)
        if averaged[0] < reference_samples:
            samples = averaged[0] + 1
            for i in range(n_gap):
                reference_volts[i] = reference_volts[i] + (accel_volts[i] - reference_volts[i]) / samples
            averaged[0] = samples
        else:
            for i in range(n_gap):
                acceleration = (reference_volts[i] - accel_volts[i]) * m_gravity / m_sens[i]
                y = vel_b[0] * acceleration + vel_state[i]
                vel_state[i] = vel_b[1] * acceleration - vel_a[1] * y
                velocities[i] = y
        positions, rates = _product(transform, measured), _product(transform, velocities)
        # The RLQ laws (maglev_controllers.rlq).
        efforts = np.empty(gains.shape[0])
        for j in range(gains.shape[0]):
            position = measured[sources[j]] if from_gaps[j] else positions[sources[j]]
            rate = velocities[sources[j]] if from_gaps[j] else rates[sources[j]]
            error = references[k, j] - position
            y = int_b[j, 0] * error + int_state[j]
            int_state[j] = int_b[j, 1] * error - int_a[j, 1] * y
            if next_tick:
                efforts[j] = -(y + gains[j, 0] * error + gains[j, 1] * rate + gains[j, 3] * previous_efforts[j])
                previous_efforts[j] = efforts[j]
            else:
                efforts[j] = -(y + gains[j, 0] * error + gains[j, 1] * rate)
        # The allocation (maglev_controllers.allocation).
        if allocation == EXACT:
            forces = _product(matrix, efforts)
        elif allocation == MIN_MAX:
            fz, mx, my = admissible_rigid_efforts(efforts[0], efforts[1], efforts[2], b_l[0], b_l[1])
            forces = np.array(min_max_forces(fz, mx, my, b_l[0], b_l[1]))
        else:
            forces = efforts.copy()
        command = np.empty(alloc_kv.size)
        for i in range(alloc_kv.size):
            force = forces[i]
            if force < 0.0:
                force = 0.0 if clamp else -force
            v = abs(measured[i]) * math.sqrt(force / alloc_kv[i])
            command[i] = v if v < max_volts else max_volts
        o_time[k], o_pos[k], o_vel[k], o_gaps[k] = t, positions, rates, measured
        o_ref[k], o_effort[k], o_volts[k] = references[k], efforts, command
        if k < last:
            if next_tick:       # the command of sample k acts from tick k + 1: the previous one over this period
                volts[:] = next_volts
                next_volts[:] = command
            else:
                volts[:] = command
            q_new, qd_new, c_new = advance_rk4(q, qd, c, volts, period, substeps, geometry, kv, contact,
                                               mass + held_mass[0], gravity, inertias, stiffness, damping,
                                               held_torques, model, coil, kf)
            q[:], qd[:] = q_new, qd_new
            if c.size:
                c[:] = c_new
            if not finite_state(q, qd):
                return DIVERGED, k + 1
            magnet_gaps = rows_dot(geometry, q)
            if magnet_gaps.min() < 0.0 or magnet_gaps.max() > high_gap:
                return UNPHYSICAL, k + 1
    return RUNNING, end


def sample_times(samples, rate):
    """The stamps' seconds of samples ``0..samples-1``: :func:`~maglev_common.timebase.sample_stamp_ns`,
    :func:`~maglev_common.timebase.split_ns` and :func:`~maglev_common.timebase.stamp_seconds` on arrays
    (``np.rint`` rounds half to even as ``round`` does)."""
    ns = np.rint(np.arange(samples) * 1e9 / rate).astype(np.int64)
    return (ns // 1_000_000_000).astype(float) + (ns % 1_000_000_000).astype(float) * 1e-9


def compiled_loop(plan, models, controllers, allocation):
    """A :class:`CompiledLoop` of ``plan`` over the stages a
    :class:`~maglev_bringup.simulate.closed_loop.ClosedLoop` built, or ``None`` if the plan is not the vehicle
    with RLQ controllers."""
    if plan.kind != 'ems_vehicle':
        return None
    if any(n.plugin != controller_type('rlq').plugin for n in plan.controller_nodes()):
        return None
    return CompiledLoop(plan, models, controllers, allocation)


class CompiledLoop:
    """The vehicle's stages, run by :func:`_run` (see the module docstring).

    Parameters
    ----------
    plan : GraphPlan
        The vehicle's plan (its rate, duration, DOFs and gaps).
    models : RigModels
        The plant, the gap sensors and accelerometers (the sensor stages' models, in that order) and the
        measurement, as :func:`~maglev_bringup.compile.stages.rig_models` builds them.
    controllers : list of (str, BuiltController)
        The RLQ laws and references, one per controlled DOF or gap, in the plan's order.
    allocation : object
        The allocation (:func:`maglev_controllers.config.build_allocation`).
    """

    def __init__(self, plan, models, controllers, allocation):
        self.plan = plan
        self.plant = models.plant
        self.gaps, self.accels = (stage.model for stage in models.sensors)
        self.measurement = models.measurement
        self.controllers = controllers
        self.allocation = allocation
        self.failure = ''

    def _inputs(self, samples):
        rate = self.plan.control_rate_hz
        times = sample_times(samples, rate)
        plant_times = np.arange(samples) / rate          # the plant's disturbances: k / rate (Plant.time)
        plant = self.plant
        n = len(plant.body.position)
        torques = np.zeros((samples, n))
        for index, schedule in plant.torque_schedules:
            torques[:, index] = schedule.values_at(plant_times)
        channels = len(self.gaps.slopes)

        def noise(array, scale):
            return array.noise_draws(samples) * scale if scale else np.zeros((samples, channels))
        offsets = np.zeros((samples, channels))
        mask = np.zeros(channels, dtype=np.bool_)
        for channel, schedule in self.measurement.offset_schedules:
            offsets[:, channel], mask[channel] = schedule.values_at(times), True
        references = np.column_stack([built.reference.values_at(times) for _, built in self.controllers])
        return (times, plant.added_mass.values_at(plant_times), torques, noise(self.gaps, self.gaps.noise_volts),
                noise(self.accels, self.accels.noise_g), self.gaps.faults.kinds_over(times, channels),
                self.accels.faults.kinds_over(times, channels), offsets, mask, references)

    def _constants(self):
        body, p = self.plant.body, self.plant.body.p
        k = body.kernel_constants()
        body_args = (k['geometry'], k['sensors'], k['kv'], k['contact'], p.mass, k['gravity'], k['inertias'],
                     k['stiffness'], k['damping'], k['model'], k['coil'], k['kf'], k['substeps'], self.plant.period,
                     2.0 * p.rest_gap - p.min_gap, p.power_stage_gain)

        def adc(array):
            a = array.adc
            return (np.array([a.low, a.high, a.lsb, float(a.top_code)]) if a is not None else np.zeros(4)), a is not None
        gap_adc, gap_has = adc(self.gaps)
        accel_adc, accel_has = adc(self.accels)
        sensors = (np.array(self.gaps.slopes), np.array(self.gaps.offsets), gap_adc, np.array(self.accels.sensitivities),
                   np.array(self.accels.rest_volts), self.accels.gravity, accel_adc, gap_has, accel_has,
                   bool(self.gaps.noise_volts), bool(self.accels.noise_g))
        m = self.measurement
        velocity = m.velocity_filters[0]
        health = [m.gap_health, m.accel_health]
        health_v = np.array([[h.dead_volts, h.clipped_volts, h.dead_step_volts] if h else [0.0, 0.0, 0.0]
                             for h in health])
        health_n = np.array([[h.frozen_samples, h.dead_samples] if h else [-1, 1] for h in health], dtype=np.int64)
        processing = (np.array(m.gap_slopes), np.array(m.gap_offsets), np.array(m.accel_sensitivities),
                      np.array(m.transform), m.gravity, m.reference_samples, np.array(velocity.b), np.array(velocity.a),
                      health_v, health_n)
        laws = [built.law for _, built in self.controllers]
        dofs, gap_names = list(self.plan.dofs), list(self.plan.gaps)
        sources = np.array([gap_names.index(d) if d in gap_names else dofs.index(d) for d, _ in self.controllers])
        from_gaps = np.array([d in gap_names for d, _ in self.controllers])
        a = self.allocation
        kind = EXACT if isinstance(a, ExactInverseAllocation) else MIN_MAX if isinstance(a, MinMaxAllocation) \
            else PASS_THROUGH
        next_tick = self.plant.actuation == NEXT_TICK
        if any(law.next_tick != next_tick for law in laws):
            raise ValueError(f'compiled_loop: the plant\'s actuation is {self.plant.actuation} but the RLQ laws '
                             'are not all designed for it')
        gains = np.array([tuple(law.gains) + (0.0,) * (4 - len(law.gains)) for law in laws])
        control = (gains, np.array([law.integral.b for law in laws]),
                   np.array([law.integral.a for law in laws]), sources, from_gaps, kind,
                   np.array(a.matrix) if kind == EXACT else np.zeros((1, 1)),
                   np.array([a.lateral, a.longitudinal]) if kind == MIN_MAX else np.zeros(2),
                   np.array(a.magnet_kv), a.max_volts, a.negative_force == 'clamp', next_tick)
        return body_args, sensors, processing, control

    def run(self, progress=None):
        """Run to the plan's duration; returns the filled :class:`RunRecord` (as ``ClosedLoop.run``)."""
        plan, body = self.plan, self.plant.body
        last = round(plan.duration_s * plan.control_rate_hz)
        samples = last + 1
        inputs = self._inputs(samples)
        constants = self._constants()
        n, channels, m = len(body.position), len(self.gaps.slopes), len(self.controllers)
        m_state = self.measurement
        state = (body.position.copy(), body.velocity.copy(), body.currents.copy(), np.array(body.coil_volts),
                 np.array(body.coil_volts),
                 np.array([getattr(built.law, 'previous', 0.0) for _, built in self.controllers]), np.zeros(1), np.zeros(n), np.zeros(channels), np.zeros(channels, dtype=np.bool_), np.zeros(channels),
                 np.zeros(channels, dtype=np.bool_), np.array(m_state.reference_volts, dtype=float),
                 np.zeros(1, dtype=np.int64), np.array([f.state[0] for f in m_state.velocity_filters]),
                 np.array([built.law.integral.state[0] for _, built in self.controllers]),
                 np.zeros((2, channels)), np.zeros((2, channels), dtype=np.bool_),
                 np.zeros((2, channels), dtype=np.int64), np.zeros((2, channels), dtype=np.int64),
                 np.zeros((2, channels), dtype=np.bool_), np.zeros((2, channels)),
                 np.zeros((2, channels), dtype=np.bool_), np.zeros(5))
        out = (np.zeros(samples), np.zeros((samples, n)), np.zeros((samples, n)), np.zeros((samples, channels)),
               np.zeros((samples, channels)), np.zeros((samples, channels), dtype=np.bool_),
               np.zeros((samples, channels)), np.zeros((samples, n)), np.zeros((samples, n)),
               np.zeros((samples, channels)), np.zeros((samples, m)), np.zeros((samples, m)),
               np.zeros((samples, channels)))
        self.failure, status, k = '', RUNNING, 0
        while status == RUNNING and k < samples:
            status, k_end = _run(k, min(k + CHUNK, samples), last, inputs, *constants, state, out)
            if progress is not None:
                progress(min(k_end, samples) - 1, last)
            k = k_end
        kept = k   # the samples before k (a sensor fault's sample is not recorded: its node published nothing)
        if status == UNPHYSICAL:
            body.position = state[0].copy()
            self.failure = f'the plant left the physical range at sample {k}: {body.physical_violation()}'
        elif status == SENSOR_FAULT:
            kind, array, channel, count = (int(x) for x in state[-1][:4])
            health = [m_state.gap_health, m_state.accel_health][array]
            message = health.fault_message(kind, channel, count, float(state[-1][4]), float(inputs[0][k]))
            self.failure = f'the measurement found a sensor fault at sample {k}: {message}'
        columns = dict(zip(RunRecord.COLUMNS, (column[:kept] for column in out)))
        return RunRecord.from_arrays(list(plan.dofs), list(plan.gaps), list(plan.controlled), columns)

