"""A wall-clock run judged from the device's log: the closed-loop window, the timing, the verdict, the
lockstep twin.

The emulated device (:mod:`maglev_bringup.device.emulator`) logs, per tick, the wall time, whether the
tick's command came in time, the latency and the plant's truth; a run's verdict comes from that truth
over the whole window in which the graph's loop was closed (:func:`realtime_stability`), not from its
last moment, and the twin (:mod:`~maglev_bringup.analysis.device_twin`) says whether the graph's record
is the lockstep loop's, bit for bit (:func:`twin_comparison`).  No ROS: these work on a run directory.
"""

import numpy as np

from maglev_bringup.simulate.closed_loop import ClosedLoop

from .device_twin import device_twin, first_parting, wall_clock_samples
from .metrics import ANGLE_TOLERANCE_RAD, FINAL_WINDOW_S, HEAVE_TOLERANCE_M, contact_verdict, judged, nominal_signals


def closed_loop_window(log, landing_s=None):
    """``(first, last)`` tick indices of the emulator log between the first and the last command in
    time before ``landing_s`` (the deactivate request, monotonic clock): the part of the run with the
    graph's loop closed (not start-up, not the landing)."""
    late = np.asarray(log.get('late', []), dtype=bool)
    if landing_s is not None and log.get('wall_s'):
        late = late[:int(np.searchsorted(np.asarray(log['wall_s'][1:]), landing_s))]
    answered = np.flatnonzero(~late)
    return (int(answered[0]) + 1, int(answered[-1]) + 1) if answered.size else (0, 0)


def summary(log, landing_s=None):
    """Late-command rate over the closed-loop window (every sample if fewer than 10 commands were ever
    in time) and the latency percentiles (s) of every command that arrived, late ones included."""
    first, last = closed_loop_window(log, landing_s)
    late = np.asarray(log.get('late', []), dtype=bool)
    late = late[first - 1:last] if (~late).sum() >= 10 else late
    latency = np.asarray(log.get('latency_s', []), dtype=float)
    out = {'samples': int(late.size), 'late_commands': int(late.sum()),
           'late_rate': float(late.mean()) if late.size else float('nan')}
    # A tick whose command had not come by the next tick is a missed deadline: the device held the
    # previous command a period longer (with next_tick actuation the only way the loop's latency shows).
    out['missed_deadlines'], out['missed_rate'] = out['late_commands'], out['late_rate']
    for name, q in (('p50', 50), ('p99', 99)):
        out[f'latency_{name}_s'] = float(np.percentile(latency, q)) if latency.size else float('nan')
    out['latency_max_s'] = float(latency.max()) if latency.size else float('nan')
    return out


def realtime_stability(plan, log, landing_s=None, safe_states=()):
    """``(stable, reason)`` of a wall-clock run, from the emulator's truth over the whole closed-loop window.

    Stable means: the plant neither diverged nor left the physical range; it lifted off (every
    controlled magnet clear of its stops, :func:`~maglev_bringup.analysis.metrics.contact_verdict`) and after lift-off never touched a stop (rail or pads) and kept
    every true gap inside the sensors' range; over the window's last :data:`FINAL_WINDOW_S` every
    coordinate's mean is within tolerance (heave 0.2 mm, angles 2 mrad) of where its reference holds
    it (:func:`settled_offset`: the step response settled); no node fell back to a safe state
    (``safe_states``: the driver's latch, the allocation's safe command) and the device's watchdog
    did not switch the coils off while the loop ran.
    """
    if 'unphysical' in log:
        return False, f'the plant left the physical range at t = {log["unphysical"]["at_s"]:.3f} s: ' \
                      f'{log["unphysical"]["reason"]}'
    if 'diverged_at_s' in log:
        return False, f'the plant diverged at t = {log["diverged_at_s"]:.3f} s'
    if safe_states:
        return False, f'a safe state while the loop ran ({safe_states[0]})'
    tripped = log.get('watchdog_at_s')
    if tripped is not None and (landing_s is None or not log.get('wall_s')
                                or tripped < _device_time_at(log, landing_s)):
        return False, f'the device\'s watchdog switched the coils off at t = {tripped:.3f} s (no command in time)'
    first, last = closed_loop_window(log, landing_s)
    if last - first < 2:
        return False, 'the loop never closed (no command answered in time)'
    time_s = np.asarray(log['time_s'], dtype=float)[first:last]
    sensor_gaps = np.asarray(log['true_gaps'], dtype=float)[first:last]
    reason = contact_verdict(time_s, judged(np.asarray(log['at_stop'], dtype=bool)[first:last], plan),
                             judged(np.asarray(log['magnet_gaps'], dtype=float)[first:last], plan), plan.gap_stops,
                             sensor_gaps, plan.gap_range)
    if reason:
        return False, reason
    position = np.asarray(log['true_position'], dtype=float)[first:last]
    final = time_s >= time_s[-1] - FINAL_WINDOW_S
    schedules = [built.reference for _, built in ClosedLoop(plan).controllers]
    reference = np.array([[s.value_at(t) for s in schedules] for t in time_s[final]])
    nominal, _ = nominal_signals({'reference': reference, 'measured_gaps': sensor_gaps[final]}, plan)
    errors = np.abs(np.mean(position[final] - nominal, axis=0) - settled_offset(plan))
    for name, error in zip(plan.dofs, errors):
        tolerance = HEAVE_TOLERANCE_M if name == 'heave' else ANGLE_TOLERANCE_RAD
        if error > tolerance:
            return False, f'true {name} settled {error:.3g} away from where its reference holds it ' \
                          f'(tolerance {tolerance:g})'
    return True, ('levitating over the whole closed-loop window: off the stops after lift-off, gaps in range, '
                  'within tolerance of the reference at the end, no safe state')


def _device_time_at(log, wall_s):
    """The device's time (s) at the monotonic wall time ``wall_s`` of its log."""
    k = min(int(np.searchsorted(np.asarray(log['wall_s']), wall_s)), len(log['time_s']) - 1)
    return log['time_s'][k]


def settled_offset(plan):
    """Mean of ``truth - nominal`` (n_dof) over the final window of the scenario's no-ROS twin.

    The controllers hold the *measured* coordinates on the references; with the sensor models
    the truth sits apart by the sensors' static error (the vehicle's gap sensors: calibration
    residuals of tenths of a millimetre, Annex B) and moves with their noise (at 250 Hz about
    +-0.3 mm of heave).  The twin (the same models and noise seeds, in lockstep, with prompt
    commands) gives where the truth settles, on average, when the loop holds its references.
    """
    twin = ClosedLoop(plan).run().arrays()
    nominal, _ = nominal_signals(twin, plan)
    final = twin['time'] >= twin['time'][-1] - FINAL_WINDOW_S
    return np.mean(twin['true_position'][final] - nominal[final], axis=0)


def twin_comparison(plan, log, landing_s, bag_path):
    """How the run's record compares with its lockstep twin (:mod:`~maglev_bringup.analysis.device_twin`) over the
    closed-loop window: ``{'samples', 'first_missed_deadline', 'parted_at', 'column', 'equal', 'summary'}``.
    ``equal``: every sample through the window's end is the twin's, bit for bit (expected with
    ``actuation: next_tick`` and no missed deadline); else ``parted_at`` is the first sample that differs
    and ``column`` what differs first."""
    _, last = closed_loop_window(log, landing_s)
    late = np.asarray(log.get('late', []), dtype=bool)[:last]
    missed = np.flatnonzero(late)
    first_missed = int(missed[0]) if missed.size else None
    parting = first_parting(wall_clock_samples(bag_path, plan), device_twin(plan, last), last - 1)
    out = {'samples': last, 'actuation': plan.actuation, 'first_missed_deadline': first_missed,
           'parted_at': None if parting is None else parting[0], 'column': None if parting is None else parting[1],
           'equal': parting is None}
    if parting is None:
        out['summary'] = f'samples 0..{last - 1} equal to the lockstep twin, bit for bit'
    else:
        missed_text = 'no missed deadline' if first_missed is None else f'first missed deadline at tick {first_missed}'
        out['summary'] = f'parts from the lockstep twin at sample {parting[0]} ({parting[1]}); {missed_text}'
    return out
