"""``maglev compare``: one experiment under several controller sets, side by side with the seed.

An experiment file (``config/experiments/<name>.yaml``) names a base scenario
and a list of runs, each a controller set with a label and, optionally, the
seed's figures for it (``seed.stable``, ``seed.rms`` in SI units).  Every run
is the base scenario with its ``controllers`` replaced, run like ``maglev run``
into ``<out>/<controllers>/``.  The comparison writes ``comparison.md`` (the
Table 6.1 layout: RMS deviation of z1..z4, z, phi, theta, xi per set, ours next to
the seed's, "unstable" for a set that lost levitation), ``comparison.json`` and
the overlay figures of all runs.

Ranking (:func:`rank`): stable sets first, ordered by the mean over the signals of
each set's RMS divided by the smallest RMS of that signal among the stable sets;
unstable sets last.  Applied to the seed's Table 6.1 it gives the seed's own
order (non-rigid, SISO, H2/Hinf; rigid unstable).
"""

import json
import math
import os
import sys

import yaml

from maglev_common.validation import ConfigError, known_keys, non_negative

from .cli import _json_safe, run_mode, run_scenario
from .report import Run, write_figures
from .scenario import config_dir, load_yaml

SIGNALS = ('gap_1', 'gap_2', 'gap_3', 'gap_4', 'heave', 'roll', 'pitch', 'torsion')
TABLE_NAMES = {'gap_1': 'z1 [mm]', 'gap_2': 'z2 [mm]', 'gap_3': 'z3 [mm]', 'gap_4': 'z4 [mm]',
               'heave': 'z [mm]', 'roll': 'phi [rad]', 'pitch': 'theta [rad]', 'torsion': 'xi [rad]'}


def load_experiment(path):
    """The validated experiment: ``{'name', 'description', 'scenario', 'runs': [...]}``."""
    spec = load_yaml(path, 'experiment')
    known_keys('experiment', spec, ('name', 'description', 'scenario', 'runs'))
    for key in ('scenario', 'runs'):
        if key not in spec:
            raise ConfigError(f'experiment.{key}', 'is required')
    scenario = os.path.join(config_dir(), 'scenarios', f'{spec["scenario"]}.yaml')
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
        rms = known_keys(f'{where}.seed.rms', seed.get('rms', {}), SIGNALS)
        rms = {k: non_negative(f'{where}.seed.rms.{k}', v) for k, v in rms.items()}
        runs.append({'label': entry['label'], 'controllers': entry['controllers'],
                     'seed_stable': seed.get('stable'), 'seed_rms': rms})
    return {'name': spec.get('name', os.path.splitext(os.path.basename(path))[0]),
            'description': spec.get('description', ''), 'scenario': scenario, 'runs': runs}


def rank(results):
    """Labels in ranking order (see the module docstring) from ``[(label, stable, {signal: rms})]``."""
    stable = [(label, rms) for label, ok, rms in results if ok]
    best = {s: min(rms[s] for _, rms in stable if s in rms) for s in SIGNALS
            if any(s in rms for _, rms in stable)}

    def score(rms):
        ratios = [rms[s] / best[s] for s in best if s in rms and best[s] > 0]
        return sum(ratios) / len(ratios) if ratios else math.inf
    order = sorted(stable, key=lambda item: score(item[1]))
    return [label for label, _ in order] + [label for label, ok, _ in results if not ok]


def _cell(value, scale):
    return '-' if value is None or not math.isfinite(value) else f'{value * scale:.4g}'


def comparison_table(experiment, results):
    """Markdown lines of the Table 6.1 layout, this run beside the seed for every set."""
    header = '| | ' + ' | '.join(f'{r["label"]} (ours) | {r["label"]} (seed)' for r in results) + ' |'
    lines = [header, '|---|' + '---|---|' * len(results)]
    lines.append('| stable | ' + ' | '.join(
        f'{"yes" if r["stable"] else "**no**"} | '
        f'{"-" if r["seed_stable"] is None else "yes" if r["seed_stable"] else "no"}' for r in results) + ' |')
    for signal in SIGNALS:
        scale = 1e3 if signal.startswith('gap') or signal == 'heave' else 1.0
        cells = []
        for r in results:
            ours = _cell(r['rms'].get(signal), scale)
            if not r['stable'] and signal.startswith('gap'):
                ours = f'unstable ({ours})'
            seed = r['seed_rms'].get(signal)
            seed = ('unstable' if r['seed_stable'] is False and signal.startswith('gap') else '-') \
                if seed is None else _cell(seed, scale)
            cells.append(f'{ours} | {seed}')
        lines.append(f'| {TABLE_NAMES[signal]} | ' + ' | '.join(cells) + ' |')
    return lines


def command_compare(args):
    """``maglev compare``."""
    try:
        experiment = load_experiment(args.experiment)
        with open(experiment['scenario'], encoding='utf-8') as stream:
            base = yaml.safe_load(stream)
    except (ConfigError, OSError) as error:
        print(f'maglev compare: invalid experiment {args.experiment}: {error}', file=sys.stderr)
        return 2
    mode = run_mode(args)
    results, runs = [], []
    for entry in experiment['runs']:
        out = os.path.join(args.out, entry['controllers'])
        os.makedirs(out, exist_ok=True)
        scenario = dict(base, name=f'{base.get("name", "scenario")}_{entry["controllers"]}',
                        controllers=entry['controllers'])
        path = os.path.join(out, 'scenario.yaml')
        with open(path, 'w', encoding='utf-8') as stream:
            yaml.safe_dump(scenario, stream, sort_keys=False)
        try:
            plan, arrays, metrics, failure = run_scenario(path, out, mode, not args.no_bag, args.domain_id)
        except ConfigError as error:
            print(f'maglev compare: {entry["label"]}: invalid scenario: {error}', file=sys.stderr)
            return 2
        if failure:
            print(f'maglev compare: {entry["label"]} failed: {failure}', file=sys.stderr)
            return 1
        runs.append(Run(entry['label'], plan, arrays))
        results.append(dict(entry, stable=metrics['stable'], stability=metrics['stability'],
                            rms={s: metrics['signals'][s].get('rms_deviation') for s in SIGNALS}))
    ours = rank([(r['label'], r['stable'], r['rms']) for r in results])
    seed = rank([(r['label'], r['seed_stable'] is not False, r['seed_rms']) for r in results])
    table = comparison_table(experiment, results)
    lines = [f'# {experiment["name"]}', '', experiment['description'], '',
             f'Base scenario `{os.path.basename(experiment["scenario"])}`, mode {mode}.  RMS deviation from '
             'nominal (eq. 6.1) of the measured signals after the perturbation.', '', *table, '',
             f'Ranking, this run: {" > ".join(ours)}', '', f'Ranking, seed: {" > ".join(seed)}', '',
             *[f'- {r["label"]}: {r["stability"]}' for r in results], '']
    figures = write_figures(runs, args.out)
    lines += ['## Figures', ''] + [f'![{name}]({name})' for name in figures] + ['']
    with open(os.path.join(args.out, 'comparison.md'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))
    with open(os.path.join(args.out, 'comparison.json'), 'w', encoding='utf-8') as stream:
        json.dump(_json_safe({'experiment': experiment['name'], 'mode': mode, 'runs': results,
                              'ranking': ours, 'seed_ranking': seed}), stream, indent=2, allow_nan=False)
    print('\n'.join(table))
    print(f'ranking: {" > ".join(ours)}\nseed ranking: {" > ".join(seed)}')
    print(f'wrote {os.path.join(args.out, "comparison.md")}')
    return 0
