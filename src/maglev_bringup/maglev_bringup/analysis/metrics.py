"""Run metrics with the seed's definitions (seed 001 sec. 5.8 and 6.2).

* Reference step: python-control's :func:`control.step_info` on the response
  normalised to the step, with the seed's definitions: rise time 0-100 %
  (``RiseTimeLimits=(0, 1)``; a scenario may ask for another, e.g. seed 000's
  10-90 %), settling time to a 2 % band of the step,
  overshoot in percent of the step.
* Disturbance: ``d_e``, the peak deviation from the reference after the
  disturbance, and its settling time, the last time the deviation leaves a
  band of 2 % of that peak.
* RMS deviation (Table 6.1, eq. 6.1): ``sqrt(mean((x(k) - X0)^2))`` over
  ``points`` samples taken every ``period_s`` from the perturbation on (the
  seed logged 500 points every 41 control samples, 8.2 ms), with ``X0`` the
  nominal value (the reference).
* ``stable``: see :func:`stability`.

Signals: heave, roll, pitch, torsion and gap_1..gap_4 as measured (the
measurement node's output: what the controllers hold and what the seed
logged for Table 6.1; with ideal sensors it equals the truth, as in the
seed's sec. 5.8 simulations).  The true final values are reported beside.
"""

import json
import math

import control
import numpy as np

from maglev_bringup.compile.scenario_fields import RMS_PERIOD_S, RMS_POINTS

#: Final-window tolerances of :func:`stability`.
FINAL_WINDOW_S = 0.5
HEAVE_TOLERANCE_M = 0.2e-3
ANGLE_TOLERANCE_RAD = 2.0e-3


def step_metrics(time, signal, start_s, until_s, initial, final, rise_limits=(0.0, 1.0)):
    """Seed-definition step metrics of ``signal`` for a step ``initial -> final`` at ``start_s``."""
    window = (time >= start_s - 1e-12) & (time <= until_s + 1e-12)
    if np.count_nonzero(window) < 2 or final == initial:
        # The run ended before the step, or the reference does not change there.
        return {'rise_time_s': float('nan'), 'settling_time_s': float('nan'), 'overshoot_pct': float('nan')}
    t = time[window] - start_s
    normalised = (signal[window] - initial) / (final - initial)
    if np.max(normalised) < rise_limits[1]:
        # Never reaches the top of the rise band in the window: no rise time, no overshoot
        # (python-control's step_info cannot take this case).
        outside = np.nonzero(np.abs(normalised - 1.0) > 0.02)[0]
        settled = outside.size and outside[-1] + 1 < t.size
        return {'rise_time_s': float('nan'), 'overshoot_pct': 0.0,
                'settling_time_s': float(t[outside[-1] + 1]) if settled else float('nan')}
    info = control.step_info(normalised, t, final_output=1.0, SettlingTimeThreshold=0.02,
                             RiseTimeLimits=tuple(rise_limits))
    return {'rise_time_s': info['RiseTime'], 'settling_time_s': info['SettlingTime'],
            'overshoot_pct': info['Overshoot']}


def disturbance_metrics(time, signal, reference, start_s):
    """Peak deviation from ``reference`` after ``start_s`` and its 2 %-of-peak settling time."""
    after = time >= start_s - 1e-12
    if not np.any(after):
        return {'peak_deviation': float('nan'), 'settling_time_s': float('nan')}
    t = time[after] - start_s
    deviation = signal[after] - reference[after]
    peak = float(np.max(np.abs(deviation)))
    if peak == 0.0:
        return {'peak_deviation': 0.0, 'settling_time_s': 0.0}
    outside = np.nonzero(np.abs(deviation) > 0.02 * peak)[0]
    settling = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else float('nan')
    return {'peak_deviation': peak, 'settling_time_s': settling if outside.size else 0.0}


def rms_deviation(time, signal, nominal, start_s, period_s=RMS_PERIOD_S, points=RMS_POINTS):
    """Table 6.1 RMS: ``points`` samples every ``period_s`` from ``start_s`` on.

    Returns ``(rms, points_used)``; fewer points are used if the run ends first.
    """
    wanted = start_s + period_s * np.arange(points)
    wanted = wanted[wanted <= time[-1] + 1e-12]
    if wanted.size == 0:
        return float('nan'), 0
    index = np.clip(np.searchsorted(time, wanted - 1e-12), 0, time.size - 1)
    deviation = signal[index] - nominal[index]
    return float(np.sqrt(np.mean(deviation ** 2))), int(index.size)


def nominal_signals(arrays, plan):
    """``(dof nominal (N, n_dof), gap nominal (N, 4))``: where each measured signal should be.

    From the controllers' references: a DOF set's references (0 for an
    uncontrolled DOF: the rigid set's torsion) map to the gaps by the sensor
    geometry ``S``; the SISO set's corner references map to the DOFs by
    ``T = pinv(S)``.  A gap without a controller (the seed-003 plate with one
    point levitating, the others resting) is nominal where it is measured.
    """
    sensors = np.array(plan.sensor_geometry, dtype=float)
    reference = arrays['reference']
    controlled = list(plan.controlled)
    if set(controlled) <= set(plan.gaps):
        gaps = np.array(arrays['measured_gaps'], dtype=float, copy=True)
        for i, name in enumerate(controlled):
            gaps[:, plan.gaps.index(name)] = reference[:, i]
        return gaps @ np.linalg.pinv(sensors).T, gaps
    dofs = np.zeros((reference.shape[0], len(plan.dofs)))
    for j, name in enumerate(plan.dofs):
        if name in controlled:
            dofs[:, j] = reference[:, controlled.index(name)]
    return dofs, dofs @ sensors.T


#: Lift-off: every judged magnet this fraction of the stop-to-stop travel clear of both stops.
LIFT_CLEARANCE = 0.01


def contact_verdict(time, at_stop, magnet_gaps, stops, true_gaps, gap_range):
    """``''`` if the plant levitated over the whole record, else why not.

    Levitating: it lifted off (a sample with every judged magnet clear of both stops by
    :data:`LIFT_CLEARANCE` of the travel: a run may start on, or at, the pads) and from then
    on no magnet touched a stop (rail or pads) and every true gap stayed inside ``gap_range``
    (the sensors' range).

    Parameters
    ----------
    time : (N,) s
    at_stop, magnet_gaps : (N, m) bool and m (rad for the beam), of the magnets judged (a point
        set's controlled points only)
    stops : (low, high), the mechanical stops of a magnet gap
    true_gaps : (N, n) m, at the sensors
    gap_range : (low, high) m
    """
    low, high = stops
    clearance = LIFT_CLEARANCE * (high - low)
    clear = np.all((magnet_gaps > low + clearance) & (magnet_gaps < high - clearance), axis=1)
    if not np.any(clear):
        return 'never lifted off: a magnet stayed on or near a stop through the run'
    lift = int(np.argmax(clear))
    touched = np.flatnonzero(np.any(at_stop[lift:], axis=1))
    if touched.size:
        i = lift + int(touched[0])
        magnets = ', '.join(str(j + 1) for j in np.flatnonzero(at_stop[i]))
        return f'magnet {magnets} touched a stop at t = {time[i]:.3f} s, after lift-off'
    low, high = gap_range
    outside = np.flatnonzero(np.any((true_gaps[lift:] < low) | (true_gaps[lift:] > high), axis=1))
    if outside.size:
        return f'a true gap left the sensor range at t = {time[lift + int(outside[0])]:.3f} s'
    return ''


def stability(arrays, nominal, plan, completed):
    """``(stable, reason)`` of a run.

    A run is stable when it completed and reached ``duration_s`` (a diverged
    run stops early), every value is finite, the plant levitated over the whole
    record (:func:`contact_verdict` on the truth: after lift-off no magnet touched a
    stop, of a point set no controlled point's magnet, the others may rest on
    purpose, and every true gap at the sensors stayed inside their range,
    ``plan.gap_range``; the vehicle's Annex B calibration, 2.1-8.5 mm), and over
    the final ``FINAL_WINDOW_S`` every measured DOF is within tolerance of its
    reference (heave 0.2 mm, angles 2 mrad: the responses settled).
    """
    if not completed:
        return False, 'run did not complete'
    time = arrays['time']
    if time.size == 0:
        return False, 'no samples'
    if time[-1] < plan.duration_s - 1e-9:
        return False, f'the run stopped at t = {time[-1]:.4g} s, before {plan.duration_s:g} s (plant diverged)'
    for key in ('true_position', 'measured_position', 'coil_volts'):
        if not np.all(np.isfinite(arrays[key])):
            return False, f'{key} is not finite'
    reason = contact_verdict(time, judged(arrays['at_stop'], plan), judged(arrays['magnet_gaps'], plan),
                             plan.gap_stops, arrays['true_sensor_gaps'], plan.gap_range)
    if reason:
        return False, reason
    final = time >= time[-1] - FINAL_WINDOW_S
    errors = np.abs(arrays['measured_position'][final] - nominal[final])
    for j, name in enumerate(plan.dofs):
        tolerance = HEAVE_TOLERANCE_M if name == 'heave' else ANGLE_TOLERANCE_RAD
        if np.max(errors[:, j]) > tolerance:
            return False, f'{name} error {np.max(errors[:, j]):.3g} exceeds {tolerance:g} in the final window'
    return True, 'levitating: off the stops after lift-off, gaps in range, settled within tolerance'


def judged(per_magnet, plan):
    """The columns of ``per_magnet`` (N, magnets) the verdict judges: every magnet, or of a point set
    (controllers on gaps) the controlled points only."""
    per_magnet = np.asarray(per_magnet)
    if set(plan.controlled) <= set(plan.gaps):
        return per_magnet[:, [plan.gaps.index(name) for name in plan.controlled]]
    return per_magnet


def _signals(arrays, nominal, dof_names, gap_names):
    """name -> (measured signal, nominal, true signal)."""
    dof_nominal, gap_nominal = nominal
    signals = {}
    for j, name in enumerate(dof_names):
        signals[name] = (arrays['measured_position'][:, j], dof_nominal[:, j], arrays['true_position'][:, j])
    for i, name in enumerate(gap_names):
        signals[name] = (arrays['measured_gaps'][:, i], gap_nominal[:, i], arrays['true_sensor_gaps'][:, i])
    return signals


def compute_metrics(arrays, plan, completed=True):
    """metrics.json content (without run-time figures) from recorded arrays."""
    dof_names = list(plan.dofs)
    time = arrays['time']
    nominal = nominal_signals(arrays, plan) if time.size else (None, None)
    stable, reason = stability(arrays, nominal[0], plan, completed)
    out = {'stable': stable, 'stability': reason, 'samples': int(time.size), 'signals': {}}
    if time.size < 2:
        return out
    spec = plan.metrics
    for name, (signal, nominal, true) in _signals(arrays, nominal, dof_names, plan.gaps).items():
        entry = {'final': float(signal[-1]), 'final_true': float(true[-1])}
        step = spec.get('reference_step')
        if step and step['signal'] == name:
            before = time < step['time_s']
            initial = float(nominal[before][-1]) if np.any(before) else float(nominal[0])
            final = float(nominal[min(np.searchsorted(time, step['time_s']), time.size - 1)])
            entry['reference_step'] = step_metrics(time, signal, step['time_s'],
                                                   step.get('until_s', plan.duration_s), initial, final,
                                                   step.get('rise_limits', (0.0, 1.0)))
        disturbance = spec.get('disturbance')
        if disturbance and disturbance['signal'] == name:
            entry['disturbance'] = disturbance_metrics(time, signal, nominal, disturbance['time_s'])
        rms = spec.get('rms')
        if rms:
            value, used = rms_deviation(time, signal, nominal, rms['time_s'], rms.get('period_s', RMS_PERIOD_S),
                                        rms.get('points', RMS_POINTS))
            entry['rms_deviation'] = value
            entry['rms_points'] = used
        out['signals'][name] = entry
    return out


def json_safe(value):
    """``value`` with NaN and infinities (a metric that never settled in the run) as JSON null."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_metrics(path, metrics):
    """Write ``metrics`` as JSON, NaN as null (strict JSON: every reader takes it)."""
    with open(path, 'w', encoding='utf-8') as stream:
        json.dump(json_safe(metrics), stream, indent=2, allow_nan=False)
