"""Parameter sweeps: one scenario run per point of a grid or a Monte Carlo sample, on Dask.

A sweep file (``config/sweeps/<name>.yaml``) names a base scenario and the
values to vary, each by a dotted path (:mod:`maglev_bringup.compile.overrides`) into one of the
three documents a scenario is made of:

* ``rig.<section>.<key>`` (``rig.plant.magnet_kv``, ``rig.plant.stiffness[3]``): the rig file,
* ``controller_set.<key>...`` (``controller_set.controllers.heave.inverse_rho``): the controller set,
* anything else (``disturbances.added_mass[0].value_kg``, ``noise_seed``, ``controllers``): the scenario.

A value is given (``values``), or is the base value times a factor (``scale``,
element by element for a list).  ``grid`` is a list of axes whose product is
run; an axis with several ``paths`` varies them together (``values`` then holds
one list per point).  ``monte_carlo`` draws ``samples`` points from
``uniform: [low, high]``, ``normal: [mean, sd]``, ``integers: [low, high]``
or ``scale_uniform: [low, high]`` per path, from ``seed``.  ``maglev sweep
--set PATH=VALUE`` sets a value of the base scenario for every point.  Every
point is compiled (validated) before anything runs.

Each point is one run (``no-ros`` by default, or the node graph in a DDS domain
of its own) executed as a Dask task: on an embedded ``LocalCluster``, or on the
cluster of ``--scheduler tcp://host:port``.  Out: ``results.csv`` and
``results.parquet`` (the point's parameters, stable, every metric, the error of a
failed point), ``points/<index>.json`` (what makes a rerun skip finished
points), figures (a stability map over a 2-D grid, metric against parameter
over a 1-D one) and ``sweep.json`` (timing, the ``--set`` values).  The table is the same whatever
the number of workers: it is ordered by point and holds no timing.
"""

import hashlib
import itertools
import json
import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from maglev_bringup.analysis.metrics import json_safe
from maglev_bringup.compile.overrides import get_value, parse_path
from maglev_bringup.compile.scenario import compile_documents, compile_scenario, load_yaml, scenario_documents
from maglev_bringup.share import config_dir
from maglev_common.validation import ConfigError, choice, known_keys, require_module

SWEEP_KEYS = ('name', 'description', 'scenario', 'mode', 'grid', 'monte_carlo', 'figure_metric')
MODES = ('no-ros', 'graph')
DISTRIBUTIONS = ('uniform', 'normal', 'integers', 'scale_uniform')
#: DDS domains of graph-mode points: 100 + index % 100 (the test suite uses 1-100).
GRAPH_DOMAIN_BASE = 100


@dataclass(frozen=True)
class Point:
    """One run of a sweep: its index, the value set at each path (a path -> value mapping) and the values
    the sweep sets on its base scenario for every point (``maglev sweep --set``: ``((path, value), ...)``)."""

    index: int
    values: dict
    overrides: tuple = ()

    def key(self):
        """A digest of the point's values and overrides: a finished point is reused only if it is the same
        point."""
        identity = dict(self.values, **{f'--set {path}': value for path, value in self.overrides})
        return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]


@dataclass
class Sweep:
    """A validated sweep file."""

    name: str
    description: str
    scenario: str            # path of the base scenario
    mode: str
    points: list             # Point, in order
    paths: list              # the varied paths, in the order of the table's columns
    axes: list               # grid: [(label, [values of the axis' first path])]; monte carlo: []
    figure_metric: str
    overrides: tuple = ()    # ((path, value), ...) set on the base scenario (--set)


def _scaled(field_name, base, factor):
    if isinstance(base, bool) or not isinstance(base, (int, float, list)):
        raise ConfigError(field_name, f'a scale needs a number or a list of numbers, the base is {base!r}')
    if isinstance(base, list):
        return [_scaled(field_name, b, factor) for b in base]
    return float(base) * float(factor)


def _scale(factor):
    """The edit value (:func:`~maglev_bringup.compile.overrides.apply_edits`) that is the value there times ``factor``."""
    def value(field_name, documents, path):
        try:
            base = get_value(field_name, documents, path)
        except ConfigError as error:
            raise ConfigError(error.field, f'{error.message}: a scale needs a base value (give values instead)') \
                from None
        return _scaled(field_name, base, factor)
    return value


def _number(field_name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(field_name, f'{value!r} must be a finite number')
    return value


def _grid_axes(grid):
    """``[(paths, [[value per path] per step], kind per path)]`` of the ``grid`` entries."""
    if not isinstance(grid, list) or not grid:
        raise ConfigError('sweep.grid', 'must be a non-empty list of {path or paths, values or scale}')
    axes = []
    for i, entry in enumerate(grid):
        where = f'sweep.grid[{i}]'
        known_keys(where, entry, ('path', 'paths', 'values', 'scale'))
        if ('path' in entry) == ('paths' in entry):
            raise ConfigError(where, 'needs one of path (one value per step) or paths (varied together)')
        if ('values' in entry) == ('scale' in entry):
            raise ConfigError(where, 'needs one of values or scale')
        paths = [entry['path']] if 'path' in entry else entry['paths']
        if not isinstance(paths, list) or not paths:
            raise ConfigError(f'{where}.paths', 'must be a non-empty list of dotted paths')
        for j, path in enumerate(paths):
            parse_path(f'{where}.paths[{j}]' if 'paths' in entry else f'{where}.path', path)
        kind = 'values' if 'values' in entry else 'scale'
        steps = entry[kind]
        if not isinstance(steps, list) or not steps:
            raise ConfigError(f'{where}.{kind}', 'must be a non-empty list')
        rows = []
        for k, step in enumerate(steps):
            row = step if 'paths' in entry else [step]
            if not isinstance(row, list) or len(row) != len(paths):
                raise ConfigError(f'{where}.{kind}[{k}]', f'must hold one value per path ({len(paths)})')
            if kind == 'scale':
                row = [_number(f'{where}.scale[{k}]', v) for v in row]
            rows.append(row)
        axes.append((paths, rows, kind))
    return axes


def _monte_carlo(spec):
    """``(paths, [[value per path] per sample], kinds)`` of a ``monte_carlo`` section."""
    known_keys('sweep.monte_carlo', spec, ('samples', 'seed', 'parameters'))
    samples, seed = spec.get('samples'), spec.get('seed', 1)
    for key, value, low in (('samples', samples, 1), ('seed', seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f'sweep.monte_carlo.{key}', f'{value!r} must be an integer >= {low}')
    parameters = spec.get('parameters')
    if not isinstance(parameters, list) or not parameters:
        raise ConfigError('sweep.monte_carlo.parameters', 'must be a non-empty list of {path, <distribution>}')
    rng = np.random.default_rng(seed)
    paths, columns, kinds = [], [], []
    for i, entry in enumerate(parameters):
        where = f'sweep.monte_carlo.parameters[{i}]'
        known_keys(where, entry, ('path',) + DISTRIBUTIONS)
        parse_path(f'{where}.path', entry.get('path'))
        given = [d for d in DISTRIBUTIONS if d in entry]
        if len(given) != 1:
            raise ConfigError(where, f'needs exactly one distribution of {", ".join(DISTRIBUTIONS)}')
        name = given[0]
        bounds = entry[name]
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise ConfigError(f'{where}.{name}', 'must be [low, high] (normal: [mean, sd])')
        a, b = (_number(f'{where}.{name}', v) for v in bounds)
        if name == 'normal':
            if b < 0:
                raise ConfigError(f'{where}.normal', f'sd {b!r} must be >= 0')
            column = rng.normal(a, b, samples).tolist()
        elif name == 'integers':
            if b < a:
                raise ConfigError(f'{where}.integers', f'[{a}, {b}] must not fall')
            column = [int(v) for v in rng.integers(int(a), int(b) + 1, samples)]
        else:
            if b < a:
                raise ConfigError(f'{where}.{name}', f'[{a}, {b}] must not fall')
            column = rng.uniform(a, b, samples).tolist()
        paths.append(entry['path'])
        columns.append(column)
        kinds.append('scale' if name == 'scale_uniform' else 'values')
    return paths, [list(row) for row in zip(*columns)], kinds


def load_sweep(path, overrides=()):
    """The validated :class:`Sweep` of a sweep file: every point compiles before anything runs.

    ``overrides``: ``[(path, value)]`` set on the base scenario for every point, before the point's own
    values (``maglev sweep --set``; an error names the ``--set`` that causes it).
    """
    spec = load_yaml(path, 'sweep')
    known_keys('sweep', spec, SWEEP_KEYS)
    if 'scenario' not in spec:
        raise ConfigError('sweep.scenario', 'is required (a file in config/scenarios/)')
    if ('grid' in spec) == ('monte_carlo' in spec):
        raise ConfigError('sweep', 'needs one of grid or monte_carlo')
    mode = choice('sweep.mode', spec.get('mode', 'no-ros'), MODES)
    scenario = os.path.join(config_dir(), 'scenarios', f'{spec["scenario"]}.yaml')
    overrides = tuple(overrides)
    compile_scenario(scenario, overrides)
    base = load_yaml(scenario, 'sweep.scenario')
    if 'grid' in spec:
        axes = _grid_axes(spec['grid'])
        paths = [p for axis_paths, _, _ in axes for p in axis_paths]
        kinds = [kind for axis_paths, _, kind in axes for _ in axis_paths]
        rows = [[v for step in combination for v in step] for combination in itertools.product(*(r for _, r, _ in axes))]
        labels = [(axis_paths[0] + (' (scale)' if kind == 'scale' else ''), [row[0] for row in rows_])
                  for axis_paths, rows_, kind in axes]
    else:
        paths, rows, kinds = _monte_carlo(spec['monte_carlo'])
        labels = []
    if len(set(paths)) != len(paths):
        raise ConfigError('sweep', f'a path is varied twice: {paths}')
    points = []
    for index, row in enumerate(rows):
        values = {}
        for path, kind, value in zip(paths, kinds, row):
            values[path] = {'scale': value} if kind == 'scale' else value
        point = Point(index, values, overrides)
        point_documents(base, point, spec['scenario'])    # validates: named errors before anything runs
        points.append(point)
    figure_metric = spec.get('figure_metric', 'stable')
    if not isinstance(figure_metric, str):
        raise ConfigError('sweep.figure_metric', 'must be a metric column name (e.g. heave.rms_deviation)')
    return Sweep(name=spec.get('name', os.path.splitext(os.path.basename(path))[0]),
                 description=spec.get('description', ''), scenario=scenario, mode=mode, points=points,
                 paths=paths, axes=labels, figure_metric=figure_metric, overrides=overrides)


def point_documents(spec, point, name):
    """``(plan, (scenario, rig, controller set))`` of ``point`` applied to the base scenario mapping ``spec``
    (after its ``overrides`` and the sweep's ``--set``); ``name`` names the scenario if it has no ``name``."""
    edits = [(f'--set {path}', path, value) for path, value in point.overrides]
    edits += [(path, path, _scale(value['scale']) if isinstance(value, dict) else value)
              for path, value in point.values.items()]
    try:
        documents = scenario_documents(spec, edits)
        return compile_documents(*documents, name), documents
    except ConfigError as error:
        raise ConfigError(f'sweep point {point.index} ({_describe(point)}): {error.field}', error.message) from None


def _describe(point):
    return ', '.join(f'{path} = {_shown(value)}' for path, value in point.values.items())


def _shown(value):
    return f'x{value["scale"]:g}' if isinstance(value, dict) else (f'{value:g}' if isinstance(value, float) else str(value))


def run_point(scenario, mode, point):
    """Run one point (a Dask task): ``{index, key, stable, stability, error, metrics...}``.

    A point that fails (an invalid combination, a run that fails) is a row with its
    ``error``, not an exception: the sweep goes on.
    """
    from maglev_bringup.analysis.metrics import compute_metrics
    from maglev_bringup.simulate.closed_loop import ClosedLoop
    row = {'index': point.index, 'key': point.key()}
    try:
        plan, _ = point_documents(load_yaml(scenario, 'sweep.scenario'), point,
                                  os.path.splitext(os.path.basename(scenario))[0])
        if mode == 'no-ros':
            loop = ClosedLoop(plan)
            record, failure = loop.run(), loop.failure
        else:
            import tempfile

            from maglev_bringup.run.graph import run_graph
            with tempfile.TemporaryDirectory(prefix='maglev_sweep_') as tmp:
                result = run_graph(plan, tmp, domain_id=GRAPH_DOMAIN_BASE + point.index % 100)
            record, failure = result.record, result.failure
        metrics = compute_metrics(record.arrays(), plan, not failure)
        row.update(stable=bool(metrics['stable']), stability=metrics['stability'], error=failure or '')
        row.update(flatten(json_safe(metrics['signals'])))
    except ConfigError as error:
        row.update(stable=False, stability='', error=str(error))
    except Exception as error:   # noqa: BLE001 - a point's crash is its row, the sweep goes on
        row.update(stable=False, stability='', error=f'{type(error).__name__}: {error}')
    return row


def flatten(signals):
    """``{'<signal>.<metric>[.<sub>]': number}`` of the metrics' ``signals`` mapping."""
    out = {}
    for name, entry in signals.items():
        for key, value in entry.items():
            if isinstance(value, dict):
                out.update({f'{name}.{key}.{k}': v for k, v in value.items()})
            else:
                out[f'{name}.{key}'] = value
    return out


def run_sweep(sweep, out, scheduler=None, workers=None, progress=None):
    """Run every point not already finished in ``out``; returns ``(rows, summary)``.

    ``scheduler``: the address of a running Dask scheduler (``tcp://host:port``); without it an
    embedded ``LocalCluster`` of ``workers`` processes (default: the machine's cores) runs them.
    """
    distributed = require_module('dask.distributed', 'sweep.workers', 'distributed')
    Client, LocalCluster, as_completed = distributed.Client, distributed.LocalCluster, distributed.as_completed
    points_dir = os.path.join(out, 'points')
    os.makedirs(points_dir, exist_ok=True)
    rows, todo = {}, []
    for point in sweep.points:
        row = _finished(points_dir, point)
        if row is None:
            todo.append(point)
        else:
            rows[point.index] = row
    start = time.monotonic()
    cluster = None
    if todo:
        if scheduler:
            client = Client(scheduler)
        else:
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
        try:
            futures = [client.submit(run_point, sweep.scenario, sweep.mode, point, key=f'{sweep.name}-{point.key()}-{point.index}',
                                     pure=False) for point in todo]
            for done, future in enumerate(as_completed(futures), 1):
                row = future.result()
                with open(os.path.join(points_dir, f'{row["index"]}.json'), 'w', encoding='utf-8') as stream:
                    json.dump(dict(row, values=sweep.points[row['index']].values), stream, indent=1)
                rows[row['index']] = row
                if progress is not None:
                    progress(done, len(todo))
            workers_used = len(client.scheduler_info().get('workers', {}))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        workers_used = 0
    summary = {'sweep': sweep.name, 'mode': sweep.mode, 'points': len(sweep.points), 'run': len(todo),
               'reused': len(sweep.points) - len(todo), 'workers': workers_used,
               'scheduler': scheduler or 'embedded LocalCluster', 'wall_time_s': time.monotonic() - start,
               'failed': sum(1 for r in rows.values() if r.get('error')), 'overrides': dict(sweep.overrides)}
    return [rows[p.index] for p in sweep.points], summary


def _finished(points_dir, point):
    path = os.path.join(points_dir, f'{point.index}.json')
    if not os.path.exists(path):
        return None
    with open(path, encoding='utf-8') as stream:
        row = json.load(stream)
    if row.get('key') != point.key():
        return None    # the sweep file changed: that index is another point now
    row.pop('values', None)
    return row


def results_table(sweep, rows):
    """The results as a pandas DataFrame: index, the varied values, stable, error, every metric."""
    import pandas as pd
    records = []
    for point, row in zip(sweep.points, rows):
        record = {'point': point.index}
        for path, value in point.values.items():
            record[f'{path} (scale)' if isinstance(value, dict) else path] = \
                value['scale'] if isinstance(value, dict) else value
        record.update({k: v for k, v in row.items() if k not in ('index', 'key')})
        records.append(record)
    frame = pd.DataFrame.from_records(records)
    first = [c for c in frame.columns if c in ('point', 'stable', 'stability', 'error')]
    varied = [c for c in frame.columns if c.split(' (scale)')[0] in sweep.paths]
    metrics = sorted(c for c in frame.columns if c not in first and c not in varied)
    return frame[['point'] + varied + ['stable', 'error', 'stability'] + metrics]


def _axis_positions(column, values):
    """Positions of a grid axis' values along a figure axis (their order in the sweep file) and the
    tick labels: numbers stay numbers, anything else (a model name, a list) is placed by its rank."""
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    if numeric:
        return column.astype(float), None
    order = list(dict.fromkeys(str(v) for v in values))
    return column.map(lambda v: order.index(str(v))).astype(float), order


def write_figures(sweep, frame, out):
    """A stability map over a 2-D grid (with ``figure_metric`` shaded), the metric against the parameter
    over a 1-D grid; returns the file names."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    metric = sweep.figure_metric if sweep.figure_metric in frame.columns else 'stable'
    values = frame[metric].astype(float)
    if len(sweep.axes) == 1:
        (label, steps), = sweep.axes
        x, ticks = _axis_positions(frame[label], steps)
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(x, values, 'o-')
        lost = ~frame['stable'].astype(bool)
        ax.plot(x[lost], values[lost], 'rx', markersize=10)
        ax.set_xlabel(label)
        ax.set_ylabel(metric)
        ax.set_title(f'{sweep.name}: {metric} (x: not stable)')
        ax.grid(True)
        name = 'metric.png'
    elif len(sweep.axes) == 2:
        (first, first_steps), (second, second_steps) = sweep.axes
        x, x_ticks = _axis_positions(frame[first], first_steps)
        y, y_ticks = _axis_positions(frame[second], second_steps)
        fig, ax = plt.subplots(figsize=(7, 5))
        scatter = ax.scatter(x, y, c=values, s=400, marker='s', cmap='viridis')
        fig.colorbar(scatter, ax=ax, label=metric)
        for xi, yi, ok in zip(x, y, frame['stable']):
            ax.annotate('stable' if ok else 'LOST', (xi, yi), ha='center', va='center', fontsize=7,
                        color='white' if ok else 'red')
        for ticks, axis in ((x_ticks, ax.xaxis), (y_ticks, ax.yaxis)):
            if ticks is not None:
                axis.set_ticks(range(len(ticks)), ticks, fontsize=7)
        ax.set_xlabel(first)
        ax.set_ylabel(second)
        ax.set_title(f'{sweep.name}: stability and {metric}')
        name = 'stability_map.png'
    else:
        return []
    fig.tight_layout()
    fig.savefig(os.path.join(out, name), dpi=110)
    plt.close(fig)
    return [name]


def command_sweep(args):
    """``maglev sweep``."""
    try:
        sweep = load_sweep(args.sweep, args.overrides)
    except ConfigError as error:
        print(f'maglev sweep: invalid sweep {args.sweep}: {error}', file=sys.stderr)
        return 2
    if args.graph:
        sweep.mode = 'graph'
    os.makedirs(args.out, exist_ok=True)
    print(f'maglev sweep: {sweep.name}, {len(sweep.points)} points of {os.path.basename(sweep.scenario)} '
          f'({sweep.mode}) on {args.scheduler or "an embedded LocalCluster"}', flush=True)

    def progress(done, total):
        print(f'\r  point {done} / {total} done', end='\n' if done == total else '', file=sys.stderr, flush=True)
    rows, summary = run_sweep(sweep, args.out, args.scheduler, args.workers, progress)
    frame = results_table(sweep, rows)
    frame.to_csv(os.path.join(args.out, 'results.csv'), index=False)
    frame.to_parquet(os.path.join(args.out, 'results.parquet'), index=False)
    summary['figures'] = write_figures(sweep, frame, args.out)
    with open(os.path.join(args.out, 'sweep.json'), 'w', encoding='utf-8') as stream:
        json.dump(json_safe(summary), stream, indent=2, allow_nan=False)
    stable = int(frame['stable'].sum())
    print(f'{len(frame)} points: {stable} stable, {summary["failed"]} failed, {summary["reused"]} reused; '
          f'{summary["wall_time_s"]:.1f} s on {summary["workers"] or "no"} workers')
    for _, row in frame[frame['error'] != ''].iterrows():
        print(f'  point {row["point"]}: {row["error"]}', file=sys.stderr)
    print(f'wrote {os.path.join(args.out, "results.csv")}')
    return 0
