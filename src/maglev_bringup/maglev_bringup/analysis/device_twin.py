"""The lockstep twin of a wall-clock run through the DAQ, and where the two records part.

With ``actuation: next_tick`` (:mod:`maglev_common.actuation`) the command of sample ``k`` acts from
tick ``k + 1`` whatever its latency inside the period, so a wall-clock run through the emulated
device and the same loop stepped in lockstep are one discrete-time system.  :func:`device_twin`
steps that loop without a clock: the scenario's :class:`~maglev_bringup.device.device.EmulatedDevice` (the
firmware's core, the plant, sensor models and noise seeds, the A/D and D/A converters), given START
and then each COMMAND as frames, and the graph's own stages as plain objects (measurement,
controllers, allocation), in the graph's order and float64 arithmetic.
A wall-clock run whose every command met its deadline records the same samples as the twin, bit
for bit: the sensor volts (the A/D codes), the measured coordinates, the efforts and the coil
commands.  :func:`first_parting` names the first sample where they differ: a missed deadline of
tick ``m`` (its command not there at tick ``m + 1``: command ``m - 1`` held over ``[t_m+1, t_m+2)``)
changes the plant from ``t_m+2`` on, so the records part at sample ``m + 2`` at the earliest.
"""

import numpy as np

from maglev_bringup.device import firmware
from maglev_bringup.device.device import EmulatedDevice
from maglev_bringup.simulate.closed_loop import ClosedLoop
from maglev_common.timebase import sample_stamp_ns, split_ns, stamp_seconds
from maglev_common.topics import COIL_COMMAND, DOF_STATE, GAP_STATE, NAMESPACE, effort, qualified
from maglev_hardware.protocol import COMMAND, START, Frame, command_payload

from .bag import read_messages

#: Columns compared, in the data-flow order (the first that differs at a sample is named).
COLUMNS = ('sensor_volts', 'measured_position', 'measured_velocity', 'measured_gaps', 'effort', 'coil_volts')


def device_twin(plan, samples, fraction=0.0):
    """``{column: (samples, ...) array}`` of the loop through the emulated device, stepped in lockstep:
    :data:`COLUMNS`, and ``true_sensor_gaps`` (m), the device's truth at each sample.

    Parameters
    ----------
    plan : GraphPlan
    samples : int
        Samples 0..samples-1.
    fraction : float
        When each command arrives, as a fraction (0..1) of the period after its sample: with
        ``next_tick`` the record does not depend on it (it is the contract); with ``on_arrival`` it does.
    """
    loop, device = ClosedLoop(plan), EmulatedDevice(plan)
    sizes = [len(stage.channel_ids) for stage in device.sensors]
    names = loop.dofs + loop.gap_names
    rows = {column: [] for column in COLUMNS + ('true_sensor_gaps',)}
    seq = 0
    flags = device.on_frame(Frame(START, 0, b''))
    for k in range(samples):
        if not flags & firmware.TICK or device.failure:
            break
        volts = [device.adc.to_volts(c) for c in device.codes]
        split, start = [], 0
        for size in sizes:
            split.append(volts[start:start + size])
            start += size
        t = stamp_seconds(*split_ns(sample_stamp_ns(k, plan.control_rate_hz)))
        state = loop.models.process(t, split)
        if state.fault:
            break
        positions = dict(zip(names, list(state.dof_position) + list(state.gap_position)))
        rates = dict(zip(names, list(state.dof_velocity) + list(state.gap_velocity)))
        efforts = [built.law.step(built.reference.value_at(t), positions[d], rates[d]) for d, built in loop.controllers]
        command = loop.allocation.volts(efforts, state.gap_position)
        for column, value in zip(rows, (volts, state.dof_position, state.dof_velocity, state.gap_position,
                                        efforts, command, device.truth.sensor_gaps)):
            rows[column].append(list(value))
        seq += 1
        flags = device.on_frame(Frame(COMMAND, seq, command_payload(k, [device.dac.to_code(v) for v in command])),
                                fraction)
        if not flags & firmware.TICK:           # the clock runs: the next tick a period on
            flags = device.on_period()
    return {column: np.array(values, dtype=float) for column, values in rows.items()}


def wall_clock_samples(bag_path, plan, namespace=NAMESPACE):
    """``{column: {sample: values}}`` of a wall-clock run's bag, the first message of each sample (the
    start handshake sends sample 0 again until it is answered; the repeats carry the same data)."""
    sensor_topics = [qualified(topic, namespace) for topic in plan.sensor_topics]
    handlers = {qualified(DOF_STATE, namespace): ('measured_position', 'measured_velocity'),
                qualified(GAP_STATE, namespace): ('measured_gaps',),
                qualified(COIL_COMMAND, namespace): ('coil_volts',)}
    effort_topics = {qualified(effort(dof), namespace): dof for dof in plan.controlled}
    out = {column: {} for column in COLUMNS}
    sensors, efforts = {}, {}
    for topic, _, _, msg in read_messages(bag_path, set(sensor_topics) | set(handlers) | set(effort_topics)):
        k = msg.sample
        if topic in sensor_topics:
            sensors.setdefault(k, {}).setdefault(topic, list(msg.volts))
        elif topic in effort_topics:
            efforts.setdefault(k, {}).setdefault(effort_topics[topic], msg.effort)
        elif topic == qualified(COIL_COMMAND, namespace):
            if not msg.safe_state:
                out['coil_volts'].setdefault(k, list(msg.volts))
        elif topic == qualified(GAP_STATE, namespace):
            out['measured_gaps'].setdefault(k, list(msg.position))
        else:
            out['measured_position'].setdefault(k, list(msg.position))
            out['measured_velocity'].setdefault(k, list(msg.velocity))
    for k, by_topic in sensors.items():
        if len(by_topic) == len(sensor_topics):
            out['sensor_volts'][k] = [v for topic in sensor_topics for v in by_topic[topic]]
    for k, by_dof in efforts.items():
        if len(by_dof) == len(plan.controlled):
            out['effort'][k] = [by_dof[d] for d in plan.controlled]
    return out


def first_parting(wall, twin, last):
    """``(sample, column)`` of the first of samples ``0..last`` where the wall-clock record ``wall``
    (:func:`wall_clock_samples`) differs from ``twin`` (:func:`device_twin`) or lacks the sample, or
    ``None`` if they are equal throughout."""
    for k in range(last + 1):
        for column in COLUMNS:
            recorded = wall[column].get(k)
            if recorded is None or k >= len(twin[column]) or not np.array_equal(recorded, twin[column][k]):
                return k, column
    return None
