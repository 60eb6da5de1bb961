"""``maglev compare``: one experiment under several controller sets, side by side with the seed.

An experiment file (``config/experiments/<name>.yaml``) names a base scenario
and a list of runs, each a controller set with a label and, optionally, the
seed's figures for it (``seed.stable``, ``seed.rms`` in SI units).  Every run
is the base scenario with its ``controllers`` replaced (and the ``--set``
values of ``maglev compare --set PATH=VALUE``), run like ``maglev run`` into
``<out>/<controllers>/``.  The comparison writes ``comparison.md`` (the
Table 6.1 layout: RMS deviation of z1..z4, z, phi, theta, xi per set, ours next to
the seed's, "unstable" for a set that lost levitation; then the step and
disturbance metrics the scenario asks for), ``comparison.json`` and the overlay
figures of all runs.

Ranking (:func:`rank`, when the scenario computes RMS): stable sets first,
ordered by the mean over the signals of each set's RMS divided by the smallest
RMS of that signal among the stable sets; unstable sets last.  Applied to the seed's Table 6.1 it gives the seed's own
order (non-rigid, SISO, H2/Hinf; rigid unstable).
"""

import json
import math
import os
import sys
import tempfile

import yaml

from maglev_bringup.analysis.metrics import json_safe
from maglev_bringup.analysis.report import Run, write_figures
from maglev_bringup.compile.scenario import compile_scenario, load_yaml
from maglev_bringup.run.runs import run_mode, run_scenario
from maglev_bringup.share import config_dir
from maglev_common.validation import ConfigError, known_keys, non_negative

#: Table 6.1 names of the vehicle's signals (others are shown by their own name).
TABLE_NAMES = {'gap_1': 'z1', 'gap_2': 'z2', 'gap_3': 'z3', 'gap_4': 'z4', 'heave': 'z', 'roll': 'phi',
               'pitch': 'theta', 'torsion': 'xi'}
ANGLES = ('roll', 'pitch', 'torsion')
#: Step and disturbance rows: (metrics.json group, key, label, scale, unit).
RESPONSE_ROWS = (('reference_step', 'rise_time_s', 't_r', 1.0, 's'),
                 ('reference_step', 'settling_time_s', 't_s', 1.0, 's'),
                 ('reference_step', 'overshoot_pct', 'M_p', 1.0, '%'),
                 ('disturbance', 'peak_deviation', 'd_e', None, None),
                 ('disturbance', 'settling_time_s', 't_p', 1.0, 's'))


def load_experiment(path, overrides=()):
    """The validated experiment: ``{'name', 'description', 'scenario', 'runs': [...]}``.

    ``overrides``: ``[(path, value)]`` set on every run's scenario (``maglev compare --set``).
    """
    spec = load_yaml(path, 'experiment')
    known_keys('experiment', spec, ('name', 'description', 'scenario', 'runs'))
    for key in ('scenario', 'runs'):
        if key not in spec:
            raise ConfigError(f'experiment.{key}', 'is required')
    scenario = os.path.join(config_dir(), 'scenarios', f'{spec["scenario"]}.yaml')
    plan = compile_scenario(scenario, overrides)
    signals = tuple(plan.gaps) + tuple(plan.dofs)
    if not isinstance(spec['runs'], list) or not spec['runs']:
        raise ConfigError('experiment.runs', 'must be a non-empty list of {label, controllers[, seed]}')
    runs, seen = [], set()
    for i, entry in enumerate(spec['runs']):
        where = f'experiment.runs[{i}]'
        known_keys(where, entry, ('label', 'controllers', 'seed'))
        for key in ('label', 'controllers'):
            if not isinstance(entry.get(key), str) or not entry[key]:
                raise ConfigError(f'{where}.{key}', 'is required (a string)')
        if entry['controllers'] in seen:
            raise ConfigError(f'{where}.controllers', f'{entry["controllers"]!r} is already in the experiment')
        seen.add(entry['controllers'])
        seed = known_keys(f'{where}.seed', entry.get('seed', {}), ('stable', 'rms'))
        if 'stable' in seed and not isinstance(seed['stable'], bool):
            raise ConfigError(f'{where}.seed.stable', f'{seed["stable"]!r} must be true or false')
        rms = known_keys(f'{where}.seed.rms', seed.get('rms', {}), signals)
        rms = {k: non_negative(f'{where}.seed.rms.{k}', v) for k, v in rms.items()}
        runs.append({'label': entry['label'], 'controllers': entry['controllers'],
                     'seed_stable': seed.get('stable'), 'seed_rms': rms})
    # Every run's scenario compiles before the first one starts.
    with open(scenario, encoding='utf-8') as stream:
        base = yaml.safe_load(stream)
    for i, run in enumerate(runs):
        with tempfile.TemporaryDirectory() as tmp:
            variant = os.path.join(tmp, 'scenario.yaml')
            with open(variant, 'w', encoding='utf-8') as stream:
                yaml.safe_dump(run_spec(base, run['controllers']), stream)
            try:
                compile_scenario(variant, overrides)
            except ConfigError as error:
                raise ConfigError(f'experiment.runs[{i}] ({run["controllers"]})', str(error)) from None
    return {'name': spec.get('name', os.path.splitext(os.path.basename(path))[0]),
            'description': spec.get('description', ''), 'scenario': scenario, 'runs': runs,
            'signals': signals, 'metrics': plan.metrics,
            'angles': tuple(plan.gaps) if plan.gap_unit == 'mrad' else ()}


def run_spec(base, controllers):
    """The scenario of one run: the experiment's base scenario with its controller set replaced."""
    return dict(base, name=f'{base.get("name", "scenario")}_{controllers}', controllers=controllers)


def rank(results):
    """Labels in ranking order (see the module docstring) from ``[(label, stable, {signal: rms})]``."""
    stable = [(label, {s: v for s, v in rms.items() if v is not None}) for label, ok, rms in results if ok]
    names = {s for _, rms in stable for s in rms}
    best = {s: min(rms[s] for _, rms in stable if s in rms) for s in names}

    def score(rms):
        ratios = [rms[s] / best[s] for s in best if s in rms and best[s] > 0]
        return sum(ratios) / len(ratios) if ratios else math.inf
    order = sorted(stable, key=lambda item: score(item[1]))
    return [label for label, _ in order] + [label for label, ok, _ in results if not ok]


def _cell(value, scale):
    return '-' if value is None or not math.isfinite(value) else f'{value * scale:.4g}'


def _scale(signal, angles=ANGLES):
    return (1.0, 'rad') if signal in angles else (1e3, 'mm')


def comparison_table(experiment, results):
    """Markdown lines of the Table 6.1 layout, this run beside the seed for every set."""
    header = '| | ' + ' | '.join(f'{r["label"]} (ours) | {r["label"]} (seed)' for r in results) + ' |'
    lines = [header, '|---|' + '---|---|' * len(results)]
    lines.append('| stable | ' + ' | '.join(
        f'{"yes" if r["stable"] else "**no**"} | '
        f'{"-" if r["seed_stable"] is None else "yes" if r["seed_stable"] else "no"}' for r in results) + ' |')
    rms_rows = experiment['signals'] if 'rms' in experiment['metrics'] else ()
    angles = ANGLES + tuple(experiment['angles'])
    for signal in rms_rows:
        scale, unit = _scale(signal, angles)
        cells = []
        for r in results:
            ours = _cell(r['rms'].get(signal), scale)
            if not r['stable'] and signal.startswith('gap'):
                ours = f'unstable ({ours})'
            seed = r['seed_rms'].get(signal)
            seed = ('unstable' if r['seed_stable'] is False and signal.startswith('gap') else '-') \
                if seed is None else _cell(seed, scale)
            cells.append(f'{ours} | {seed}')
        lines.append(f'| {TABLE_NAMES.get(signal, signal)} RMS [{unit}] | ' + ' | '.join(cells) + ' |')
    for group, key, label, scale, unit in RESPONSE_ROWS:
        if group not in experiment['metrics']:
            continue
        signal = experiment['metrics'][group]['signal']
        if scale is None:
            scale, unit = _scale(signal, angles)
        cells = [f'{_cell(r["response"].get(group, {}).get(key), scale)} | -' for r in results]
        lines.append(f'| {label} ({TABLE_NAMES.get(signal, signal)}) [{unit}] | ' + ' | '.join(cells) + ' |')
    return lines


def _response(metrics, spec):
    """The run's step and disturbance metrics of the signals the scenario names."""
    return {group: metrics['signals'].get(spec[group]['signal'], {}).get(group, {})
            for group in ('reference_step', 'disturbance') if group in spec}


def command_compare(args):
    """``maglev compare``."""
    try:
        experiment = load_experiment(args.experiment, args.overrides)
        with open(experiment['scenario'], encoding='utf-8') as stream:
            base = yaml.safe_load(stream)
    except (ConfigError, OSError) as error:
        print(f'maglev compare: invalid experiment {args.experiment}: {error}', file=sys.stderr)
        return 2
    mode = run_mode(args.no_ros, args.composed)
    results, runs = [], []
    for entry in experiment['runs']:
        out = os.path.join(args.out, entry['controllers'])
        os.makedirs(out, exist_ok=True)
        scenario = run_spec(base, entry['controllers'])
        path = os.path.join(out, 'scenario.yaml')
        with open(path, 'w', encoding='utf-8') as stream:
            yaml.safe_dump(scenario, stream, sort_keys=False)
        try:
            outcome = run_scenario(path, out, mode, not args.no_bag, args.domain_id, overrides=args.overrides)
        except ConfigError as error:
            print(f'maglev compare: {entry["label"]}: invalid scenario: {error}', file=sys.stderr)
            return 2
        if outcome.failure:
            print(f'maglev compare: {entry["label"]} failed: {outcome.failure}', file=sys.stderr)
            return 1
        metrics = outcome.metrics
        runs.append(Run(entry['label'], outcome.plan, outcome.arrays))
        results.append(dict(entry, stable=metrics['stable'], stability=metrics['stability'],
                            rms={s: metrics['signals'].get(s, {}).get('rms_deviation') for s in experiment['signals']},
                            response=_response(metrics, experiment['metrics'])))
    ours = rank([(r['label'], r['stable'], r['rms']) for r in results])
    seeded = all(r['seed_stable'] is not None for r in results)
    seed = rank([(r['label'], r['seed_stable'], r['seed_rms']) for r in results]) if seeded else []
    table = comparison_table(experiment, results)
    lines = [f'# {experiment["name"]}', '', experiment['description'], '',
             f'Base scenario `{os.path.basename(experiment["scenario"])}`, mode {mode}.' +
             ('  RMS: deviation from nominal (eq. 6.1) of the measured signals after the perturbation.'
              if 'rms' in experiment['metrics'] else ''), '', *table, '',
             *([f'Ranking, this run: {" > ".join(ours)}', '',
                f'Ranking, seed: {" > ".join(seed) or "- (the seed does not report every run)"}', '']
               if 'rms' in experiment['metrics'] else []),
             *[f'- {r["label"]}: {r["stability"]}' for r in results], '']
    figures = write_figures(runs, args.out)
    lines += ['## Figures', ''] + [f'![{name}]({name})' for name in figures] + ['']
    with open(os.path.join(args.out, 'comparison.md'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))
    with open(os.path.join(args.out, 'comparison.json'), 'w', encoding='utf-8') as stream:
        json.dump(json_safe({'experiment': experiment['name'], 'mode': mode, 'runs': results,
                              'ranking': ours, 'seed_ranking': seed}), stream, indent=2, allow_nan=False)
    print('\n'.join(table))
    if 'rms' in experiment['metrics']:
        print(f'ranking: {" > ".join(ours)}\nseed ranking: {" > ".join(seed) or "-"}')
    print(f'wrote {os.path.join(args.out, "comparison.md")}')
    return 0
