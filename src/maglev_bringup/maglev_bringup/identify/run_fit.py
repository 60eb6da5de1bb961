"""``maglev identify RUN_DIR --params PATH[,PATH...] --out DIR``: a rig's parameters fitted to a recorded run.

The steps, each refusing bad input before any fitting: the run's scenario (``RUN_DIR/scenario.yaml``
or ``--scenario``) without the overrides of its rig (:func:`~maglev_bringup.identify.parameters.model_scenario`:
the fit starts from the rig file); the parameters (:func:`~maglev_bringup.identify.parameters.parse_parameters`);
the bag and the topics the replay needs (:func:`~maglev_bringup.identify.recording.read_recording`); the replay
(:mod:`~maglev_bringup.identify.replay`); a check that the replay's prediction moves with every parameter
(a parameter it cannot see, e.g. a noise level in a noiseless replay, is refused); then the fit
(:func:`~maglev_bringup.identify.fit.least_squares_fit`, its evaluations Dask tasks) over the run but for
its start-up (``from_s``: the lift-off, whose stop contacts a replay cannot time to the sample and which
would then decide the fit) and its last ``hold_out`` fraction, which is then predicted (closed loop: replayed; open loop: its windows'
states fitted, half windows first as in the fit, with the parameters held) and its error reported beside the rig file's.

Writes ``DIR/identified.json``, ``DIR/<rig>_identified.yaml`` (``extends:`` the run's rig, the
determined values), ``DIR/report.md`` and ``DIR/residuals_<column>.png``.
"""

import json
import os
import sys
import time

import numpy as np
import yaml

from maglev_bringup.analysis.metrics import json_safe
from maglev_bringup.compile.overrides import parse_path
from maglev_bringup.compile.scenario import compile_spec, load_yaml, scenario_documents
from maglev_common.validation import ConfigError

from .evaluation import DaskEvaluator
from .fit import Bounded, least_squares_fit
from .parameters import model_scenario, parse_parameters, rig_sections
from .recording import read_recording
from .replay import SMOOTHED, ClosedLoopReplay, OpenLoopReplay, segment_rows

REPLAYS = {'open_loop': OpenLoopReplay, 'closed_loop': ClosedLoopReplay}
#: The visibility check's step, as a fraction of a parameter's scale.
VISIBILITY_STEP = 0.1


class FixedValues:
    """A replay with its parameters held at ``values``: only its nuisance values are fitted (picklable)."""

    def __init__(self, replay, values):
        self.replay, self.values = replay, np.asarray(values, dtype=float)

    def residual(self, x):
        return self.replay.residual(np.concatenate([self.values, x]))


def load_run(run_dir, params_text, replay_name, scenario=None):
    """``(spec, name, documents, parameters, recording, removed, plan)`` of a run (``plan``: the scenario
    compiled at the rig file's values); a :class:`ConfigError` naming
    what is wrong."""
    if replay_name not in REPLAYS:
        raise ConfigError('--replay', f'{replay_name!r} is not one of {", ".join(REPLAYS)}')
    scenario = scenario or os.path.join(run_dir, 'scenario.yaml')
    if not os.path.exists(scenario):
        raise ConfigError('--scenario', f'{scenario}: the scenario of the run is needed (pass --scenario for a bare bag)')
    spec, removed = model_scenario(load_yaml(scenario, 'scenario'))
    name = spec.get('name') or os.path.splitext(os.path.basename(scenario))[0]
    scenario_spec, rig, controller_set = scenario_documents(spec)
    documents = {'scenario': scenario_spec, 'rig': rig, 'controller_set': controller_set}
    parameters = parse_parameters(params_text, documents)
    plan = compile_spec(spec, name)
    recording = read_recording(run_dir, plan, REPLAYS[replay_name].needs)
    return spec, name, documents, parameters, recording, removed, plan


def check_visible(evaluate, replay, parameters, x0):
    """Refuse (:class:`ConfigError`) the parameters whose step leaves the replay's residual unchanged."""
    points = [x0]
    for i, p in enumerate(parameters):
        point = x0.copy()
        step = VISIBILITY_STEP * p.scale
        point[i] = p.start + step if p.start + step <= p.high else p.start - step
        points.append(point)
    residuals = evaluate(points)
    for p, r in zip(parameters, residuals[1:]):
        if np.array_equal(r, residuals[0]):
            key = parse_path('--params', p.name)[1]
            why = (f'the replay is noiseless ({", ".join(SMOOTHED)} set to 0: the noise is what the fit leaves '
                   'over, and its RMS per channel is reported)' if key and key[-1] in SMOOTHED else
                   'the replay\'s prediction does not depend on it')
            raise ConfigError(f'--params {p.name}', f'the {replay.name} replay cannot see it: {why}')


def _held_out(replay, evaluate, values, held_range, window_s):
    """``{'fitted': rms, 'rig_file': rms, 'samples': n}``: the held-out segment's weighted residual RMS at the
    fitted values and at the rig file's (``None`` if there is no held-out segment)."""
    first, end = held_range
    if end - first < 2:
        return None
    starts = np.array([p.start for p in replay.parameters])
    out = {'first_sample': first, 'end_sample': end}
    if isinstance(replay, ClosedLoopReplay):
        rows = segment_rows(replay.valid, first, end)
        if rows.size == 0:
            return None
        held = replay.with_rows(rows)
        for label, at in (('fitted', values), ('rig_file', starts)):
            evaluate.use(held)
            r = evaluate([at])[0]
            out[label] = float(np.sqrt(np.mean(r ** 2)))
        out['samples'] = int(rows.size)
        return out
    windows, states = replay.cut(first, end, window_s)
    if not windows:
        return None
    held = replay.with_windows(windows, states)
    for label, at in (('fitted', values), ('rig_file', starts)):
        warm, firsts = held.halves()
        evaluate.use(FixedValues(warm, at))
        result = least_squares_fit(evaluate, [], starts=1, nuisance=warm.nuisance())
        whole = held.with_windows(held.windows, result.nuisance.reshape(len(warm.windows), -1)[firsts])
        evaluate.use(FixedValues(whole, at))
        out[label] = least_squares_fit(evaluate, [], starts=1, nuisance=whole.nuisance()).rms
    out['samples'] = int(sum(e - s for s, e in windows))
    return out


def identify(run_dir, params_text, out, replay_name='open_loop', scenario=None, starts=3, window_s=0.05,
             hold_out=0.2, from_s=0.5, scheduler=None, workers=None, max_evaluations=None, log=print):
    """Fit the parameters of ``params_text`` to ``run_dir``'s bag; writes ``out`` and returns identified.json's
    content.  Raises :class:`ConfigError` for bad input, before any fitting."""
    began = time.monotonic()
    if not 0.0 <= hold_out < 1.0:
        raise ConfigError('--hold-out', f'{hold_out:g} is outside the allowed range [0, 1)')
    if starts < 1:
        raise ConfigError('--starts', f'{starts} is outside the allowed range [1, inf)')
    spec, name, documents, parameters, recording, removed, plan = load_run(run_dir, params_text, replay_name,
                                                                           scenario)
    # The scenario's samples only: a wall-clock run's device streams on while the graph lands the rig.
    samples = min(recording.samples, int(round(plan.duration_s * recording.rate_hz)) + 1)
    recording = recording.truncated(samples)
    first = int(round(from_s * recording.rate_hz))
    if not 0.0 <= from_s or first >= samples:
        raise ConfigError('--from-s', f'{from_s:g} is outside the allowed range [0, {samples / recording.rate_hz:g}) s '
                                      '(the recording)')
    held_first = samples - int(round(hold_out * (samples - first)))
    if replay_name == 'open_loop':
        replay = OpenLoopReplay(spec, name, parameters, documents['rig'], recording, (first, held_first), window_s)
    else:
        replay = ClosedLoopReplay(spec, name, parameters, documents['rig'], recording, (first, held_first))
    nuisance = replay.nuisance()
    x0 = np.array([p.start for p in parameters])
    if nuisance is not None:
        x0 = np.concatenate([x0, nuisance.start])
    log(f'maglev identify: {len(parameters)} parameters, {replay_name} replay of {recording.path} '
        f'(samples {first}..{held_first} of {samples} fitted' + (f', {len(replay.windows)} windows' if nuisance else '') +
        f'), {starts} starts on {scheduler or "an embedded LocalCluster"}')
    with DaskEvaluator(replay, scheduler, workers) as evaluate:
        check_visible(evaluate, replay, parameters, x0)

        def progress(index, entry):
            log(f'  start {index + 1}/{starts}: cost {entry["cost"]:.6g} after {entry["evaluations"]} evaluations '
                f'({entry["status"]})')
        stages = []
        fitted_parameters = parameters
        if nuisance is not None:
            # Half windows first: a window started from a poor state at a poor parameter grows away from
            # the record as e^(63 t), and over the whole window the fit may lose it, over half it does not.
            # Their fitted states then start the whole windows.
            warm, firsts = replay.halves()
            evaluate.use(warm)
            log(f'  warm-up: {len(warm.windows)} half windows')
            result = least_squares_fit(evaluate, parameters, starts=starts, nuisance=warm.nuisance(),
                                       max_evaluations=max_evaluations, progress=progress)
            stages.append({'window_s': window_s / 2, 'values': result.values.tolist(), 'cost': result.cost,
                           'evaluations': result.evaluations, 'starts': result.starts})
            fitted_parameters = [Bounded(p.name, float(np.clip(v, p.low, p.high)), p.low, p.high, p.scale)
                                 for p, v in zip(parameters, result.values)]
            states = result.nuisance.reshape(len(warm.windows), -1)[firsts]
            replay = replay.with_windows(replay.windows, states)
            nuisance = replay.nuisance()
            evaluate.use(replay)
            log(f'  {len(replay.windows)} windows of {window_s:g} s from the warm-up\'s values and states')
        result = least_squares_fit(evaluate, fitted_parameters, starts=1 if stages else starts, nuisance=nuisance,
                                   max_evaluations=max_evaluations, progress=progress)
        stages.append({'window_s': window_s if nuisance is not None else None, 'values': result.values.tolist(),
                       'cost': result.cost, 'evaluations': result.evaluations, 'starts': result.starts})
        x_fit = np.concatenate([result.values, result.nuisance])
        series = {'fitted': replay.series(x_fit), 'rig_file': replay.series(x0)}
        held = _held_out(replay, evaluate, result.values, (held_first, samples), window_s)
        workers_used, tasks = evaluate.workers, evaluate.tasks
    plan = replay.plan(result.values)
    names = replay.channel_names(plan, recording.channel_names)
    channels = {}
    for column in replay.columns:
        residual = replay.recorded[column] - series['fitted'][column]
        fitted_rows = np.zeros(samples, dtype=bool)
        fitted_rows[first:held_first] = True
        for i, channel in enumerate(names[column]):
            values = residual[fitted_rows, i]
            values = values[np.isfinite(values)]
            channels[f'{column}.{channel}'] = {'residual_rms': float(np.sqrt(np.mean(values ** 2))) if values.size
                                               else None, 'noise_scale': float(replay.sigma[column][i])}
    identified = {
        'run': os.path.abspath(run_dir), 'bag': recording.path, 'scenario': name, 'rig': plan.rig,
        'replay': replay_name, 'removed_overrides': removed, 'samples': samples,
        'fitted_samples': [first, held_first], 'window_s': window_s if nuisance is not None else None,
        'parameters': {p.name: {'value': None if bad else float(v), 'fitted': float(v), 'start': p.start,
                                'standard_error': float(e), 'undetermined': bool(bad),
                                'bounds': [p.low, p.high], 'bound_hit': hit or None}
                       for p, v, e, bad, hit in zip(parameters, result.values, result.standard_errors,
                                                    result.undetermined, result.at_bound)},
        'fit': {'weighted_rms': result.rms, 'cost': result.cost,
                'evaluations': sum(stage['evaluations'] for stage in stages), 'dask_tasks': tasks,
                'workers': workers_used, 'scheduler': scheduler or 'embedded LocalCluster', 'stages': stages,
                'wall_time_s': time.monotonic() - began},
        'channels': channels, 'held_out': held,
    }
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, 'identified.json'), 'w', encoding='utf-8') as stream:
        json.dump(json_safe(identified), stream, indent=2, allow_nan=False)
    rig_file = write_rig(out, plan.rig, documents, identified['parameters'], run_dir)
    figures = write_figures(out, recording, replay, series, names, held_first)
    write_report(out, identified, rig_file, figures)
    return identified


def write_rig(out, rig_name, documents, fitted, run_dir):
    """``out/<rig>_identified.yaml``: ``extends: <rig>`` and the determined rig values (a list whole, with its
    fitted elements set); returns its path."""
    body = rig_sections(documents['rig'], {path: entry['value'] for path, entry in fitted.items()
                                           if parse_path('--params', path)[0] == 'rig' and entry['value'] is not None})
    path = os.path.join(out, f'{rig_name}_identified.yaml')
    undetermined = [p for p, e in fitted.items() if e['value'] is None]
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(f'# {rig_name} with the values maglev identify fitted to {os.path.abspath(run_dir)}\n'
                     f'# (identified.json beside this file has each value\'s standard error).\n')
        if undetermined:
            stream.write(f'# Left at the rig file\'s values, undetermined by the run: {", ".join(undetermined)}.\n')
        yaml.safe_dump({'name': f'{rig_name}_identified', 'extends': rig_name,
                        'description': f'{rig_name} identified from a recorded run', **body},
                       stream, sort_keys=False)
    return path


def write_figures(out, recording, replay, series, names, held_first):
    """``residuals_<column>.png``: recorded minus replayed, at the rig file's values and the fitted ones, per
    channel against time, the held-out segment shaded; returns the file names."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    time_s = recording.time()
    files = []
    for column in replay.columns:
        channels = names[column]
        figure, axes = plt.subplots(len(channels), 1, figsize=(10, 1.6 * len(channels) + 0.8), sharex=True,
                                    squeeze=False)
        for i, (axis, channel) in enumerate(zip(axes[:, 0], channels)):
            for label, style in (('rig_file', dict(color='0.6', linewidth=0.6)), ('fitted', dict(linewidth=0.8))):
                axis.plot(time_s, replay.recorded[column][:, i] - series[label][column][:, i],
                          label=label.replace('_', ' '), **style)
            if held_first < time_s.size:
                axis.axvspan(time_s[held_first], time_s[-1], color='0.92', label='held out')
            axis.set_ylabel(channel, fontsize=7)
            axis.grid(True, alpha=0.3)
        axes[0, 0].legend(fontsize=7, loc='upper right')
        axes[0, 0].set_title(f'{column}: recorded minus replayed ({replay.name})', fontsize=9)
        axes[-1, 0].set_xlabel('t [s]')
        figure.tight_layout()
        name = f'residuals_{column}.png'
        figure.savefig(os.path.join(out, name), dpi=100)
        plt.close(figure)
        files.append(name)
    return files


def _value(entry):
    if entry['value'] is None:
        return f'undetermined (fit {entry["fitted"]:.5g}, standard error {entry["standard_error"]:.3g})'
    return f'{entry["value"]:.6g} +- {entry["standard_error"]:.2g}'


def write_report(out, identified, rig_file, figures):
    """``out/report.md``."""
    fit = identified['fit']
    lines = [f'# Identification of {identified["rig"]} from {identified["run"]}', '',
             f'Replay: {identified["replay"]}; scenario {identified["scenario"]}; samples '
             f'{identified["fitted_samples"][0]}..{identified["fitted_samples"][1]} of {identified["samples"]} fitted'
             + (f', in windows of {identified["window_s"]:g} s' if identified['window_s'] else '') + '.', '']
    if identified['removed_overrides']:
        lines += [f'Started from the rig file: the run\'s overrides {", ".join(identified["removed_overrides"])} '
                  'were not used.', '']
    lines += ['| parameter | rig file | identified | bounds | bound hit |', '|---|---|---|---|---|']
    for path, entry in identified['parameters'].items():
        lines.append(f'| `{path}` | {entry["start"]:.6g} | {_value(entry)} | [{entry["bounds"][0]:g}, '
                     f'{entry["bounds"][1]:g}] | {entry["bound_hit"] or "no"} |')
    lines += ['', f'Weighted residual RMS {fit["weighted_rms"]:.4g} (1 = the recording\'s own noise level); '
                  f'{fit["evaluations"]} evaluations as {fit["dask_tasks"]} Dask tasks on {fit["workers"]} workers '
                  f'({fit["scheduler"]}), {fit["wall_time_s"]:.1f} s.', '',
              '| stage | window | start | cost | evaluations | status |', '|---|---|---|---|---|---|']
    for number, stage in enumerate(fit['stages'], 1):
        window = f'{stage["window_s"]:g} s' if stage['window_s'] else 'whole run'
        for i, entry in enumerate(stage['starts']):
            lines.append(f'| {number} | {window} | {i + 1} | {entry["cost"]:.6g} | {entry["evaluations"]} | '
                         f'{entry["status"]} |')
    held = identified['held_out']
    if held:
        lines += ['', f'Held-out samples {held["first_sample"]}..{held["end_sample"]} (not fitted): weighted residual '
                      f'RMS {held["fitted"]:.4g} with the identified values, {held["rig_file"]:.4g} with the rig '
                      'file\'s.']
    lines += ['', '| channel | residual RMS | noise scale |', '|---|---|---|']
    for channel, entry in identified['channels'].items():
        rms = 'n/a' if entry['residual_rms'] is None else f'{entry["residual_rms"]:.4g}'
        lines.append(f'| {channel} | {rms} | {entry["noise_scale"]:.4g} |')
    lines += ['', f'Fitted rig: `{os.path.basename(rig_file)}`.', '']
    lines += [f'![{f}]({f})' for f in figures]
    with open(os.path.join(out, 'report.md'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')


def command_identify(args):
    """``maglev identify``."""
    try:
        identified = identify(args.run, args.params, args.out, args.replay, args.scenario, args.starts,
                              args.window_s, args.hold_out, args.from_s, args.scheduler, args.workers,
                              args.max_evaluations)
    except ConfigError as error:
        print(f'maglev identify: {error}', file=sys.stderr)
        return 2
    for path, entry in identified['parameters'].items():
        print(f'  {path}: {_value(entry)}')
    print(f'wrote {os.path.join(args.out, "identified.json")}')
    return 0
