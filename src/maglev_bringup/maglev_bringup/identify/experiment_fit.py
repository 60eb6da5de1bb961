"""Fit a rig's undocumented parameters to an experiment's published RMS table, one set's column held out.

An experiment file (``maglev compare``'s, :func:`~maglev_bringup.studies.compare.load_experiment`)
gives, per controller set, the seed's RMS deviation of each signal (``seed.rms``, SI units: m for
gaps and heave, rad for angles) and its verdict (``seed.stable``).  :class:`ExperimentProblem` runs
the experiment's scenario under each set in the no-ROS loop
(:class:`~maglev_bringup.simulate.closed_loop.ClosedLoop`, the scenario's fixed ``noise_seed``: common
random numbers, so the residual is a deterministic function of the parameters) with the parameters'
edits, and returns the residual

* per cell of a *fitted* set (a set the seed reports stable, with RMS figures): ``log(RMS_ours /
  RMS_seed)``, dimensionless and scale-free (a factor of e is one unit in every cell); a cell whose
  run ended before the RMS window or whose RMS is not finite is :data:`DIVERGED_CELL`;
* per set with a seed verdict, except the left-out one: :data:`VERDICT_PENALTY` when the run's verdict
  (:func:`~maglev_bringup.analysis.metrics.compute_metrics`) differs from the seed's, else 0.  A set
  the seed reports unstable (seed 001's rigid RLQ) enters by this row only: the RMS of a run that
  drifts to its stops measures how long it took, not the model.

The left-out set enters no row; after the fit it is run at the fitted values and its RMS column is
the prediction.  :func:`fit_experiment` runs the fit (:func:`~maglev_bringup.identify.fit.least_squares_fit`,
evaluations as Dask tasks: :class:`~maglev_bringup.identify.evaluation.DaskEvaluator`) and
:func:`write_results` writes ``identified.json``, ``table.md`` / ``table.json`` and the fitted rig file.
"""

import json
import math
import os
import shlex
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import yaml

from maglev_bringup.analysis.metrics import compute_metrics, json_safe
from maglev_bringup.compile.overrides import get_value
from maglev_bringup.compile.scenario import compile_spec, load_rig, load_yaml, scenario_documents
from maglev_bringup.simulate.closed_loop import ClosedLoop
from maglev_bringup.studies.compare import TABLE_NAMES, load_experiment, rank, run_spec
from maglev_common.validation import ConfigError

from .fit import RELATIVE_STEP, least_squares_fit
from .parameters import edits, model_scenario, parse_parameters, rig_sections

#: Residual of one RMS cell whose run gives no finite RMS (diverged before or during the window).
DIVERGED_CELL = 10.0
#: Residual of a set whose verdict differs from the seed's (as much as a factor e^2 in one cell).
VERDICT_PENALTY = 2.0
#: Forward-difference step of the fit, as a fraction of each parameter's start.  The residual is
#: rough at small steps: a run's RMS moves by up to a few percent, in jumps, when a parameter moves
#: by 1e-4 of itself (12-bit quantisation of the sensors, a stop contact that happens or not), so a
#: Jacobian from :data:`~maglev_bringup.identify.fit.RELATIVE_STEP` steps is noise.  The step is set
#: through each parameter's ``scale`` (step = ``RELATIVE_STEP * scale``).
DEFAULT_STEP = 0.02
#: Significant digits of the fitted rig file's values.
DIGITS = 6


@dataclass
class ExperimentSet:
    """One controller set of the experiment and its role in the fit.

    ``role``: ``'fitted'`` (its RMS cells and verdict are residual rows), ``'verdict'`` (its verdict
    only: the seed reports it unstable or gives no RMS) or ``'left_out'`` (no row: predicted).
    ``seed_rms``: ``{signal: RMS}`` in SI units (m, rad); ``seed_stable``: bool or None.
    """

    label: str
    controllers: str
    seed_rms: dict
    seed_stable: object
    role: str


@dataclass
class ExperimentProblem:
    """The picklable residual of an experiment's RMS table (module docstring).

    Attributes
    ----------
    spec : dict
        The experiment's scenario mapping, with its rig and controller-set overrides removed
        (:func:`~maglev_bringup.identify.parameters.model_scenario`) and ``rig`` set to the rig fitted.
    sets : list of ExperimentSet
    parameters : list of Bounded
    signals : tuple of str
        The RMS signals in table order (``gap_1..gap_4, heave, roll, pitch, torsion``).
    """

    spec: dict
    sets: list
    parameters: list
    signals: tuple
    name: str = 'experiment'

    def set_spec(self, entry):
        """The scenario mapping of one set."""
        return run_spec(self.spec, entry.controllers)

    def run_set(self, entry, x):
        """``{'stable', 'stability', 'rms': {signal: RMS or None}}`` of ``entry``'s run at parameters ``x``."""
        plan = compile_spec(self.set_spec(entry), self.name, edits(self.parameters, x))
        loop = ClosedLoop(plan)
        record = loop.run()
        metrics = compute_metrics(record.arrays(), plan, completed=not loop.failure)
        rms = {}
        for signal in self.signals:
            value = metrics['signals'].get(signal, {}).get('rms_deviation')
            rms[signal] = float(value) if value is not None and math.isfinite(value) else None
        return {'stable': bool(metrics['stable']), 'stability': metrics['stability'], 'rms': rms}

    def rows(self):
        """The residual's row names, in order (``'RLQ / SISO: z1'``, ``'RLQ / rigid: verdict'``)."""
        names = []
        for entry in self.sets:
            if entry.role == 'fitted':
                names += [f'{entry.label}: {TABLE_NAMES.get(s, s)}' for s in self.signals if s in entry.seed_rms]
            if entry.role != 'left_out' and entry.seed_stable is not None:
                names.append(f'{entry.label}: verdict')
        return names

    def residual_of(self, entry, result):
        """The residual rows of one set's run ``result`` (:meth:`run_set`)."""
        rows = []
        if entry.role == 'fitted':
            for signal in self.signals:
                if signal not in entry.seed_rms:
                    continue
                ours, seed = result['rms'][signal], entry.seed_rms[signal]
                rows.append(math.log(ours / seed) if ours is not None and ours > 0.0 and seed > 0.0
                            else DIVERGED_CELL)
        if entry.role != 'left_out' and entry.seed_stable is not None:
            rows.append(0.0 if result['stable'] == entry.seed_stable else VERDICT_PENALTY)
        return rows

    def residual(self, x):
        """The residual (:meth:`rows`) at parameters ``x`` (the parameters' units), dimensionless."""
        rows = []
        for entry in self.sets:
            if entry.role != 'left_out':
                rows += self.residual_of(entry, self.run_set(entry, x))
        return np.array(rows, dtype=float)


def build_problem(experiment_path, params_text, leave_out, rig=None, step=DEFAULT_STEP):
    """The :class:`ExperimentProblem` of an experiment file, with every input checked before any fit.

    Parameters
    ----------
    experiment_path : str
        ``config/experiments/<name>.yaml``.
    params_text : str
        ``--params``, ``PATH[=START][@LOW:HIGH]`` comma-separated
        (:func:`~maglev_bringup.identify.parameters.parse_parameters`), starts from the rig file.
    leave_out : str
        Label of the set left out of the fit (its column is predicted); ``''`` or None leaves none out.
    rig : str, optional
        The rig the experiment runs on (``config/rigs/<rig>.yaml``), default the scenario's.
    step : float
        The fit's forward-difference step as a fraction of each parameter's start (of its bounds'
        width for a start of 0): :data:`DEFAULT_STEP`.

    Raises
    ------
    ConfigError
        Naming the unknown label, the path that names no parameter of some set's documents, or an
        experiment that leaves no RMS cell to fit.
    """
    overrides = [('rig', rig)] if rig else []
    experiment = load_experiment(experiment_path, overrides)
    labels = [r['label'] for r in experiment['runs']]
    if leave_out and leave_out not in labels:
        raise ConfigError('--leave-out', f'{leave_out!r} is not a set of {experiment["name"]} '
                                         f'(its sets: {", ".join(repr(l) for l in labels)})')
    spec, _ = model_scenario(load_yaml(experiment['scenario'], 'scenario'))
    if rig:
        spec = dict(spec, rig=rig)
    sets = []
    for run in experiment['runs']:
        if run['label'] == leave_out:
            role = 'left_out'
        elif run['seed_rms'] and run['seed_stable'] is not False:
            role = 'fitted'
        else:
            role = 'verdict'
        sets.append(ExperimentSet(run['label'], run['controllers'], dict(run['seed_rms']), run['seed_stable'], role))
    fitted = [s for s in sets if s.role == 'fitted']
    if not fitted:
        raise ConfigError('--leave-out', f'leaving out {leave_out!r} leaves no set with the seed\'s RMS and a '
                                         f'stable verdict to fit')
    _, rig_doc, ctrl = scenario_documents(run_spec(spec, fitted[0].controllers))
    parameters = parse_parameters(params_text, {'scenario': spec, 'rig': rig_doc, 'controller_set': ctrl})
    if not 0.0 < step < 1.0:
        raise ConfigError('--step', f'{step:g} must be a fraction in (0, 1)')
    for p in parameters:
        size = abs(p.start) or (p.high - p.low)
        p.scale = size * step / RELATIVE_STEP
    for entry in sets:
        _, rig_doc, ctrl = scenario_documents(run_spec(spec, entry.controllers))
        for p in parameters:
            try:
                get_value(f'--params {p.name}', {'scenario': spec, 'rig': rig_doc, 'controller_set': ctrl}, p.name)
            except ConfigError as error:
                raise ConfigError(f'--params {p.name}', f'names no parameter of set {entry.label!r} '
                                                        f'({entry.controllers}): {error.message}') from None
    problem = ExperimentProblem(spec, sets, parameters, tuple(experiment['signals']), experiment['name'])
    # Each set compiles at the starts (an edit a set cannot take is named now, not in a worker).
    for entry in sets:
        compile_spec(problem.set_spec(entry), problem.name, edits(parameters, [p.start for p in parameters]))
    return problem


@dataclass
class ExperimentFit:
    """What :func:`fit_experiment` found.

    ``fit``: the :class:`~maglev_bringup.identify.fit.FitResult`; ``table``: :func:`evaluate_table` at the
    shipped values, ``before`` at the rig file's own; ``shipped``: ``{path: value}`` the fitted rig file
    carries (:func:`shipped_values`);
    ``wall_time_s`` of the fit; ``evaluations`` of the residual (each runs every non-left-out set).
    """

    problem: ExperimentProblem
    fit: object
    shipped: dict
    table: dict
    before: dict
    wall_time_s: float
    scheduler: str = ''
    workers: int = 0
    evaluations: int = 0
    extra: dict = field(default_factory=dict)


def shipped_values(problem, fit):
    """The values a fitted rig carries: every parameter at the fit's optimum.  An undetermined one
    (standard error at least half its value) is kept at its fitted value too, and named so in the
    rig file's header: the linearised error does not see the verdict rows' steps, and the rig
    must reproduce the table it was fitted to (the rig file's own value can change a verdict).  Rounded
    to :data:`DIGITS` significant digits, as written: the table is computed at exactly these."""
    return {p.name: float(f'{v:.{DIGITS}g}') for p, v in zip(problem.parameters, fit.values)}


def rig_values(problem, shipped):
    """The parameter vector of :class:`ExperimentProblem` for a rig: ``shipped`` values (``{path: value}``),
    the rest at the rig file's (``{}``: the rig file as it is)."""
    _, rig_doc, ctrl = scenario_documents(problem.set_spec(problem.sets[0]))
    documents = {'scenario': problem.spec, 'rig': rig_doc, 'controller_set': ctrl}
    return [shipped.get(p.name, float(get_value(p.name, documents, p.name))) for p in problem.parameters]


def evaluate_table(problem, x):
    """Every set's run at ``x``: ``{'sets': [{label, role, stable, stability, seed_stable, cells:
    {signal: {ours, seed, ratio}}}], 'ranking', 'seed_ranking', 'residual_rms'}`` (RMS in SI units)."""
    sets, results, residual = [], [], []
    for entry in problem.sets:
        result = problem.run_set(entry, x)
        if entry.role != 'left_out':
            residual += problem.residual_of(entry, result)
        cells = {}
        for signal in problem.signals:
            ours, seed = result['rms'][signal], entry.seed_rms.get(signal)
            cells[signal] = {'ours': ours, 'seed': seed,
                             'ratio': ours / seed if ours is not None and seed else None}
        sets.append({'label': entry.label, 'controllers': entry.controllers, 'role': entry.role,
                     'stable': result['stable'], 'stability': result['stability'],
                     'seed_stable': entry.seed_stable, 'cells': cells})
        results.append((entry.label, result['stable'], result['rms']))
    seeded = all(e.seed_stable is not None for e in problem.sets)
    seed = rank([(e.label, e.seed_stable, e.seed_rms) for e in problem.sets]) if seeded else []
    residual = np.array(residual, dtype=float)
    stable = {e.label: r[1] for e, r in zip(problem.sets, results)}
    return {'sets': sets, 'ranking': rank(results), 'seed_ranking': seed,
            'ranking_text': ranking_text(rank(results), stable),
            'seed_ranking_text': ranking_text(seed, {e.label: e.seed_stable for e in problem.sets}) if seeded else '',
            'residual_rms': float(np.sqrt(np.mean(residual ** 2))) if residual.size else None}


def fit_experiment(problem, starts=4, scheduler=None, workers=None, max_evaluations=None, seed=0, progress=None):
    """Fit ``problem``'s parameters from ``starts`` starts with its evaluations on Dask; an :class:`ExperimentFit`.

    ``scheduler``: ``tcp://host:port`` of a running Dask scheduler, else an embedded cluster of
    ``workers`` processes.  ``max_evaluations``: per start (``least_squares``' ``max_nfev``).
    """
    from .evaluation import DaskEvaluator
    before = evaluate_table(problem, rig_values(problem, {}))
    began = time.monotonic()
    with DaskEvaluator(problem, scheduler, workers) as evaluator:
        result = least_squares_fit(evaluator, problem.parameters, starts=starts, seed=seed,
                                   max_evaluations=max_evaluations, progress=progress)
        cluster, count = evaluator.scheduler, evaluator.workers
    wall = time.monotonic() - began
    shipped = shipped_values(problem, result)
    table = evaluate_table(problem, rig_values(problem, shipped))
    return ExperimentFit(problem, result, shipped, table, before, wall, cluster, count, result.evaluations)


def ranking_text(order, stable):
    """``'A > B > (not stable: C, D)'`` of a ranking (:func:`~maglev_bringup.studies.compare.rank`)."""
    ranked = [label for label in order if stable[label]]
    rest = [label for label in order if not stable[label]]
    return ' > '.join(ranked + ([f'(not stable: {", ".join(rest)})'] if rest else []))


def _fmt(value, signal):
    if value is None:
        return '-'
    return f'{value * 1e3:.4g}' if signal.startswith('gap') or signal == 'heave' else f'{value:.3g}'


def table_lines(problem, table):
    """Markdown of ``table`` (:func:`evaluate_table`): per set ours, the seed's and their ratio; the verdicts."""
    sets = table['sets']
    header = '| | ' + ' | '.join(f'{s["label"]} ({s["role"].replace("_", " ")}): ours | seed | ratio'
                                  for s in sets) + ' |'
    lines = [header, '|---|' + '---|---|---|' * len(sets)]
    lines.append('| stable | ' + ' | '.join(
        f'{"yes" if s["stable"] else "**no**"} | '
        f'{"-" if s["seed_stable"] is None else "yes" if s["seed_stable"] else "no"} | '
        f'{"" if s["seed_stable"] is None else "agrees" if s["stable"] == s["seed_stable"] else "**differs**"}'
        for s in sets) + ' |')
    for signal in problem.signals:
        unit = 'mm' if signal.startswith('gap') or signal == 'heave' else 'rad'
        cells = []
        for s in sets:
            c = s['cells'][signal]
            ratio = '-' if c['ratio'] is None else f'{c["ratio"]:.2f}'
            cells.append(f'{_fmt(c["ours"], signal)} | {_fmt(c["seed"], signal)} | {ratio}')
        lines.append(f'| {TABLE_NAMES.get(signal, signal)} [{unit}] | ' + ' | '.join(cells) + ' |')
    return lines


def identified(outcome):
    """``identified.json``'s content: per path its value, standard error, undetermined, bound hit."""
    fit, problem = outcome.fit, outcome.problem
    entries = {}
    for i, p in enumerate(problem.parameters):
        error = float(fit.standard_errors[i])
        entries[p.name] = {'value': float(fit.values[i]), 'standard_error': error if math.isfinite(error) else None,
                           'undetermined': bool(fit.undetermined[i]), 'bound_hit': fit.at_bound[i] or None,
                           'start': p.start, 'bounds': [p.low, p.high], 'shipped': p.name in outcome.shipped}
    left = [s.label for s in problem.sets if s.role == 'left_out']
    return {'experiment': problem.name, 'rig': problem.spec['rig'], 'left_out': left[0] if left else None,
            'parameters': entries, 'cost': fit.cost, 'residual_rms': fit.rms,
            'residual': dict(zip(problem.rows(), fit.residual.tolist())),
            'starts': fit.starts, 'evaluations': outcome.evaluations, 'wall_time_s': outcome.wall_time_s,
            'scheduler': outcome.scheduler, 'workers': outcome.workers}


def rig_document(problem, shipped, name, header=''):
    """YAML text of the fitted rig: ``extends`` the rig fitted, with only the shipped values (a list
    element's whole list, as ``extends`` replaces a key whole)."""
    base = load_rig(problem.spec['rig'])
    rig = {'name': name, 'extends': problem.spec['rig'],
           'description': f'{base.get("description", problem.spec["rig"])}; {", ".join(shipped) or "nothing"} '
                          f'fitted to {problem.name}'}
    rig.update(rig_sections(base, {path: float(f'{value:.{DIGITS}g}') for path, value in shipped.items()}))
    text = yaml.safe_dump(rig, sort_keys=False, default_flow_style=None)
    return ''.join(f'# {line}\n' if line else '#\n' for line in header.splitlines()) + text


def _error_text(entry):
    return 'inf' if entry['standard_error'] is None else f'{entry["standard_error"]:.2g}'


def _parameter_text(path, entry):
    text = f'`{path}` {entry["value"]:.4g} +- {_error_text(entry)}'
    if entry['undetermined']:
        text += ' (undetermined)'
    if entry['bound_hit']:
        text += f' (at its {entry["bound_hit"]} bound)'
    return text


def write_results(outcome, out, rig_name=None, command=''):
    """Write ``identified.json``, ``table.md``, ``table.json`` and ``<rig_name>.yaml`` into ``out``; the paths."""
    problem = outcome.problem
    os.makedirs(out, exist_ok=True)
    rig_name = rig_name or f'{problem.spec["rig"]}_fit'
    data = identified(outcome)
    paths = {}
    paths['identified'] = os.path.join(out, 'identified.json')
    with open(paths['identified'], 'w', encoding='utf-8') as stream:
        json.dump(json_safe(data), stream, indent=2, allow_nan=False)
    paths['table_json'] = os.path.join(out, 'table.json')
    with open(paths['table_json'], 'w', encoding='utf-8') as stream:
        json.dump(json_safe({'experiment': problem.name, 'rig': problem.spec['rig'], 'fitted_rig': rig_name,
                             'shipped': outcome.shipped, 'fitted': outcome.table, 'before': outcome.before}),
                  stream, indent=2, allow_nan=False)
    lines = [f'# {problem.name}: fitted to the seed\'s RMS', '',
             f'Rig `{problem.spec["rig"]}`; fitted: '
             + ', '.join(_parameter_text(p, e) for p, e in data['parameters'].items()) + '.',
             f'Residual RMS {data["residual_rms"]:.3g} (log units) over {len(problem.rows())} rows, '
             f'{outcome.evaluations} evaluations, {outcome.wall_time_s:.1f} s on {outcome.workers} workers.', '',
             '## At the fitted rig', '', *table_lines(problem, outcome.table), '',
             f'Ranking: {outcome.table["ranking_text"]}', '',
             f'Seed ranking: {outcome.table["seed_ranking_text"] or "-"}', '',
             *[f'- {s["label"]}: {s["stability"]}' for s in outcome.table['sets']], '',
             f'## At the values of the rig file `{problem.spec["rig"]}`', '',
             *table_lines(problem, outcome.before), '',
             f'Ranking: {outcome.before["ranking_text"]}', '']
    paths['table_md'] = os.path.join(out, 'table.md')
    with open(paths['table_md'], 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))
    header = (f'{rig_name}: {problem.spec["rig"]} with {", ".join(outcome.shipped) or "no value"} fitted to the '
              f'RMS table of experiment {problem.name}'
              + (f', {data["left_out"]!r} left out' if data['left_out'] else '') + '.\n'
              + ''.join(f'{p} = {e["value"]:.4g} +- {_error_text(e)} (standard error): undetermined by the data, '
                        f'the fit\'s value kept.\n' if e['undetermined'] else
                        f'{p} = {e["value"]:.4g} +- {_error_text(e)} (standard error).\n'
                        for p, e in data['parameters'].items())
              + (f'Produced by: {command}\n' if command else ''))
    paths['rig'] = os.path.join(out, f'{rig_name}.yaml')
    with open(paths['rig'], 'w', encoding='utf-8') as stream:
        stream.write(rig_document(problem, outcome.shipped, rig_name, header))
    return paths


def command_identify_experiment(args):
    """``maglev identify-experiment EXPERIMENT --params ... --leave-out LABEL --out DIR [--rig NAME]
    [--rig-name NAME] [--starts N] [--step FRACTION] [--max-evaluations N] [--scheduler ADDR] [--workers N]``."""
    try:
        problem = build_problem(args.experiment, args.params, args.leave_out, args.rig,
                                args.step)
    except (ConfigError, OSError) as error:
        print(f'maglev identify-experiment: {error}', file=sys.stderr)
        return 2
    left = [s.label for s in problem.sets if s.role == 'left_out']
    print(f'maglev identify-experiment: {problem.name} on {problem.spec["rig"]}: '
          f'{", ".join(p.name for p in problem.parameters)}; {len(problem.rows())} residual rows; '
          f'left out: {left[0] if left else "none"}', flush=True)

    def progress(index, entry):
        print(f'  start {index + 1}: cost {entry["cost"]:.4g} after {entry["evaluations"]} evaluations '
              f'({entry["status"]})', file=sys.stderr, flush=True)
    outcome = fit_experiment(problem, starts=args.starts, scheduler=args.scheduler, workers=args.workers,
                             max_evaluations=args.max_evaluations, progress=progress)
    command = shlex.join(['maglev', 'identify-experiment'] + sys.argv[2:])
    paths = write_results(outcome, args.out, args.rig_name, command)
    with open(paths['table_md'], encoding='utf-8') as stream:
        print(stream.read())
    print(f'wrote {", ".join(paths.values())}')
    return 0
