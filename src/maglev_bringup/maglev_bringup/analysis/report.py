"""``maglev report``: metrics, figures and a markdown report from the bags of one or more runs.

A run directory written by ``maglev run`` holds ``bag/`` (every topic),
``scenario.yaml`` (the scenario as run) and ``metrics.json``.  The report reads
only the bag and the scenario: it rebuilds the per-sample record
(:class:`~maglev_bringup.simulate.record.RecordBuilder`), recomputes the metrics with
the same functions as the run (:mod:`maglev_bringup.analysis.metrics`), says whether
they match metrics.json and whether the bag holds every sample of every topic
once (:func:`record_problems`; exit status 1 if not), draws the figures (runs overlaid, scenario events
marked) and writes ``report.md`` with a table next to the seed's figures.  A
wall-clock run (``maglev run --realtime``) has no plant truth in its bag: its
report is the loop timing and the device's truth (:mod:`maglev_bringup.analysis.realtime_report`).

Coil currents are the plant's (with the seed's static power stage, ``v / k_pot``,
k_pot = 1.68 V/A, eq. C.3; with coil dynamics, the integrated currents).
"""

import json
import math
import os
import sys

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (backend first)
import numpy as np  # noqa: E402

from maglev_bringup.compile.scenario import compile_scenario, load_yaml  # noqa: E402
from maglev_bringup.share import config_dir
from maglev_bringup.simulate.record import RecordBuilder  # noqa: E402
from maglev_common.topics import CLOCK, qualified

from .accounting import TopicLedger, audit, clock_period_samples, stamp_sample  # noqa: E402
from .bag import read_messages, readable_bag  # noqa: E402
from .metrics import compute_metrics, json_safe, nominal_signals  # noqa: E402
from .realtime_report import is_realtime_run, write_realtime_report  # noqa: E402

#: Seed 001 sec. 5.8 simulation figures (heave case, eq. 5.49).
SEED_HEAVE_STEP = {'rise_time_s': 0.092, 'settling_time_s': 0.48, 'overshoot_pct': 39.6,
                   'peak_deviation': 1.4e-3}
#: The Table 6.1 experiment, which holds seed 001's Table 6.1 (in SI units) per controller set.
TABLE_6_1_EXPERIMENT = ('experiments', 'costa_table_6_1.yaml')


def seed_table_6_1(controller):
    """Seed 001 Table 6.1's RMS figures (SI) for the controller set ``controller``; {} if the table has none."""
    spec = load_yaml(os.path.join(config_dir(), *TABLE_6_1_EXPERIMENT), 'experiment')
    for entry in spec.get('runs', []):
        if entry.get('controllers') == controller:
            return dict((entry.get('seed') or {}).get('rms') or {})
    return {}

class IncompleteRecord(Exception):
    """A bag that holds too few complete samples (every topic of a sample) to report on."""


class Run:
    """One run's record, plan and metrics, as drawn and tabulated by the report.

    Parameters
    ----------
    label : str
        Name in legends and tables.
    plan : GraphPlan
        The compiled scenario of the run.
    arrays : dict
        :meth:`RunRecord.arrays` of the run.
    saved : dict, optional
        The run's metrics.json, to check the recomputed metrics against.
    """

    def __init__(self, label, plan, arrays, saved=None):
        self.label = label
        self.plan = plan
        self.arrays = arrays
        self.metrics = compute_metrics(arrays, plan)
        self.nominal = nominal_signals(arrays, plan)
        self.saved = saved

    @classmethod
    def read(cls, path, scenario=None, progress=None):
        """A run read back from its directory (bag/, scenario.yaml, metrics.json) or a bare bag."""
        scenario = scenario or os.path.join(path, 'scenario.yaml')
        if not os.path.exists(scenario):
            raise FileNotFoundError(f'{scenario}: the scenario of the run is needed for its metrics '
                                    f'(pass --scenario)')
        plan = compile_scenario(scenario)
        bag, recovery = readable_bag(path)
        if recovery:
            print(f'  {bag}: {recovery}', file=sys.stderr)
        builder = RecordBuilder(plan.dofs, plan.gaps, plan.controlled)
        rate = plan.control_rate_hz
        clock_every = clock_period_samples(plan)
        ledgers = {topic: TopicLedger(topic, clock_every if topic == CLOCK else 1)
                   for topic in [*builder.handlers, CLOCK, *(qualified(t) for t in plan.sensor_topics)]}
        for topic, _, _, message in read_messages(bag, topics=set(ledgers), progress=progress):
            if topic == CLOCK:
                ledgers[topic].add(stamp_sample(message.clock.sec * 1_000_000_000 + message.clock.nanosec, rate))
                continue
            if getattr(message, 'safe_state', False):
                continue    # the allocation's fallback: no sample's answer (maglev_bringup.nodes.monitor.SampleTopics)
            ledgers[topic].add(message.sample)
            if topic in builder.handlers:
                builder.handlers[topic](message)
        saved = None
        if os.path.exists(os.path.join(path, 'metrics.json')):
            with open(os.path.join(path, 'metrics.json'), encoding='utf-8') as stream:
                saved = json.load(stream)
        arrays = builder.record.arrays()
        if arrays['sample'].size < 2:
            raise IncompleteRecord(f'{path}: incomplete record: {arrays["sample"].size} complete samples in the '
                                   'bag (a sample needs every topic of the record)')
        run = cls(os.path.basename(os.path.normpath(path)), plan, arrays, saved)
        run.problems = record_problems(ledgers, saved)
        planned = round(plan.duration_s * rate)
        if saved is None and int(arrays['sample'][-1]) < planned:
            run.problems.append(f'the record ends at sample {int(arrays["sample"][-1])} of the scenario\'s '
                                f'{planned}, and there is no metrics.json: the run did not finish')
        return run

    problems = ()   # what is missing from the bag, from :func:`record_problems`

    def matches_saved(self, rel=1e-9):
        """True if the recomputed signal metrics equal those in metrics.json."""
        if self.saved is None:
            return False
        return metrics_match(self.metrics['signals'], self.saved.get('signals'), rel) and \
            self.metrics['stable'] == self.saved.get('stable')

    def events(self):
        """``(time_s, label)`` of every scheduled step of the scenario."""
        events = []
        for node in self.plan.nodes:
            for key, value in node.parameters.items():
                if key.endswith('.times_s'):
                    label = f'{node.name}: {key[:-len(".times_s")]}'
                    events += [(t, label) for t in value]
        return sorted(set(events))


def record_problems(ledgers, saved=None):
    """Sample continuity of a bag's topics (:func:`~maglev_bringup.analysis.accounting.audit`): every topic of
    ``ledgers`` with a message must hold samples 0 to the last sample any topic holds, each once;
    with the run's metrics.json (``saved``) its published counts must match too.  A topic the bag
    does not have at all (a bag recorded without the sensor topics) is not checked."""
    present = [ledger for ledger in ledgers.values() if ledger.count]
    if not present:
        return ['the bag holds no sample topic']
    last = max(ledger.last_held for ledger in present)
    published = None
    if saved and saved.get('messages'):
        published = {topic: (entry['published'], entry.get('republished'))
                     for topic, entry in saved['messages'].items() if entry.get('published') is not None}
    _, problems = audit(present, last, published)
    problems += [f'{ledger.topic}: {ledger.repeats} repeated samples in the bag' for ledger in present
                 if ledger.repeats]
    return problems


def metrics_match(recomputed, saved, rel):
    """True if ``recomputed`` (NaN: a metric that never settled) equals ``saved`` as metrics.json holds it
    (NaN as null): the same keys, every number within the relative tolerance ``rel``."""
    return _close(json_safe(recomputed), saved, rel)


def _close(a, b, rel):
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k], rel) for k in a)
    if isinstance(a, float) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=rel, abs_tol=1e-15)
    return a == b


def _figure(runs, title, panels, path):
    """One PNG: ``panels`` is a list of (name, ylabel, function(run) -> [(t, y, style, label)])."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.4 * len(panels)), sharex=True, squeeze=False)
    for ax, (name, ylabel, series) in zip(axes[:, 0], panels):
        for index, run in enumerate(runs):
            color = f'C{index}'
            for t, y, style, label in series(run):
                ax.plot(t, y, style, color=color, linewidth=1.0,
                        label=f'{run.label} {label}'.strip() if len(runs) > 1 or label else None)
        for t, _ in runs[0].events():
            ax.axvline(t, color='0.6', linestyle=':', linewidth=0.8)
        ax.set_ylabel(ylabel)
        ax.set_title(name, fontsize=9, loc='left')
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc='best')
    axes[-1, 0].set_xlabel('time [s]  (dotted: scenario events)')
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_figures(runs, out_dir):
    """gaps.png, dofs.png, velocities.png, coils.png; returns their file names."""
    dofs = list(runs[0].plan.dofs)
    gaps = list(runs[0].plan.gaps)
    gap_label = 'angle' if runs[0].plan.gap_unit == 'mrad' else 'gap'
    coils = runs[0].arrays['coil_volts'].shape[1]
    units = {'heave': 'mm', 'roll': 'mrad', 'pitch': 'mrad', 'torsion': 'mrad'}
    files = []

    def gap_panel(i):
        return (gaps[i], f'{gap_label} [{runs[0].plan.gap_unit}]', lambda r: [
            (r.arrays['time'], 1e3 * r.arrays['measured_gaps'][:, i], '-', 'measured'),
            (r.arrays['time'], 1e3 * r.arrays['true_sensor_gaps'][:, i], '--', 'true')])

    def dof_panel(j, name):
        return (name, f'{name} [{units.get(name, "")}]', lambda r: [
            (r.arrays['time'], 1e3 * r.arrays['measured_position'][:, j], '-', 'measured'),
            (r.arrays['time'], 1e3 * r.nominal[0][:, j], ':', 'reference')])

    def velocity_panel(j, name):
        return (f'{name} rate', f'[{units.get(name, "")}/s]', lambda r: [
            (r.arrays['time'], 1e3 * r.arrays['measured_velocity'][:, j], '-', 'estimated'),
            (r.arrays['time'], 1e3 * r.arrays['true_velocity'][:, j], '--', 'true')])

    def coil_panel(i, current):
        column, unit = ('coil_currents', 'A') if current else ('coil_volts', 'V')
        return (f'coil {i + 1} {"current" if current else "command"}', f'[{unit}]', lambda r: [
            (r.arrays['time'], r.arrays[column][:, i], '-', '')])

    for name, panels in (('gaps.png', [gap_panel(i) for i in range(len(gaps))]),
                         ('dofs.png', [dof_panel(j, d) for j, d in enumerate(dofs)]),
                         ('velocities.png', [velocity_panel(j, d) for j, d in enumerate(dofs)]),
                         ('coils.png', [coil_panel(i, False) for i in range(coils)] +
                          [coil_panel(i, True) for i in range(coils)])):
        _figure(runs, f'{name[:-4]}: {", ".join(r.label for r in runs)}', panels, os.path.join(out_dir, name))
        files.append(name)
    return files


def _fmt(value, scale=1.0, digits=4):
    return '-' if value is None or (isinstance(value, float) and not math.isfinite(value)) \
        else f'{value * scale:.{digits}g}'


def seed_comparison(run):
    """Markdown rows placing the run's figures next to the seed's, with the difference."""
    lines = []
    if run.plan.kind != 'ems_vehicle':
        return lines   # the seed figures below are seed 001's
    heave = run.metrics['signals'].get('heave', {})
    if 'reference_step' in heave:
        step, dist = heave['reference_step'], heave.get('disturbance', {})
        lines += ['| seed 001 sec. 5.8 (heave) | seed | this run | difference |', '|---|---|---|---|']
        for key, value, unit, scale in (('rise_time_s', step.get('rise_time_s'), 's', 1.0),
                                        ('settling_time_s', step.get('settling_time_s'), 's', 1.0),
                                        ('overshoot_pct', step.get('overshoot_pct'), '%', 1.0),
                                        ('peak_deviation', dist.get('peak_deviation'), 'mm', 1e3)):
            seed = SEED_HEAVE_STEP[key]
            diff = '-' if value is None else f'{100 * (value - seed) / seed:+.1f} %'
            lines.append(f'| {key} [{unit}] | {_fmt(seed, scale)} | {_fmt(value, scale)} | {diff} |')
    table = seed_table_6_1(run.plan.controller)
    if table and any('rms_deviation' in e for e in run.metrics['signals'].values()):
        lines += ['', f'| Table 6.1, {run.plan.controller} (RMS) | seed | this run | ratio |', '|---|---|---|---|']
        for name, seed in table.items():
            value = run.metrics['signals'].get(name, {}).get('rms_deviation')
            scale, unit = (1e3, 'mm') if name.startswith('gap') or name == 'heave' else (1.0, 'rad')
            ratio = '-' if value is None else f'{value / seed:.2f}'
            lines.append(f'| {name} [{unit}] | {_fmt(seed, scale)} | {_fmt(value, scale)} | {ratio} |')
    return lines


def write_report(runs, out_dir):
    """Write the figures and report.md into ``out_dir``; returns the report path."""
    os.makedirs(out_dir, exist_ok=True)
    figures = write_figures(runs, out_dir)
    lines = [f'# Report: {", ".join(r.label for r in runs)}', '']
    for run in runs:
        m = run.metrics
        lines += [f'## {run.label}', '',
                  f'- scenario `{run.plan.scenario}`, rig `{run.plan.rig}`, controllers `{run.plan.controller}`, '
                  f'{run.plan.control_rate_hz:g} Hz, {m["samples"]} samples from the bag',
                  f'- stable: **{m["stable"]}** ({m["stability"]})',
                  f'- record: {"**incomplete**: " + "; ".join(run.problems) if run.problems else "complete (every sample of every topic, once)"}',
                  f'- metrics recomputed from the bag match metrics.json: '
                  f'**{"yes" if run.matches_saved() else "no" if run.saved else "no metrics.json"}**',
                  f'- events: {", ".join(f"{t:g} s {label}" for t, label in run.events()) or "none"}', '',
                  '| signal | final | t_r [s] | t_s [s] | M_p [%] | d_e | t_p [s] | RMS |',
                  '|---|---|---|---|---|---|---|---|']
        for name, entry in m['signals'].items():
            step, dist = entry.get('reference_step', {}), entry.get('disturbance', {})
            lines.append(f'| {name} | {_fmt(entry["final"])} | {_fmt(step.get("rise_time_s"))} | '
                         f'{_fmt(step.get("settling_time_s"))} | {_fmt(step.get("overshoot_pct"))} | '
                         f'{_fmt(dist.get("peak_deviation"))} | {_fmt(dist.get("settling_time_s"))} | '
                         f'{_fmt(entry.get("rms_deviation"))} |')
        comparison = seed_comparison(run)
        if comparison:
            lines += ['', *comparison]
        lines.append('')
    lines += ['## Figures', ''] + [f'![{name}]({name})' for name in figures] + ['']
    path = os.path.join(out_dir, 'report.md')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))
    return path


def command_report(args):
    """``maglev report``."""
    if is_realtime_run(args.run):
        if args.compare and len(args.compare) > 1:
            raise SystemExit('maglev report: a wall-clock (--realtime) run is compared with one run at a time')
        try:
            report, metrics = write_realtime_report(args.run, args.out or os.path.join(args.run, 'report'),
                                                    args.compare[0] if args.compare else None)
        except (ValueError, OSError) as error:
            raise SystemExit(f'maglev report: {error}') from None
        print(f'  {args.run}: stable {metrics["stable"]}, missed deadlines {metrics["timing"]["late_rate"]:.1%}')
        print(f'wrote {report}')
        return 0
    paths = [args.run] + list(args.compare or [])
    runs = []
    for i, path in enumerate(paths):
        def progress(done, total, path=path, i=i):
            print(f'\r  reading {path} ({i + 1}/{len(paths)}): {done}/{total} messages '
                  f'({100.0 * done / max(total, 1):5.1f} %)', end='\n' if done == total else '',
                  file=sys.stderr, flush=True)
        try:
            runs.append(Run.read(path, args.scenario if i == 0 else None, progress))
        except IncompleteRecord as error:
            print(f'maglev report: {error}', file=sys.stderr)
            return 1
    out = args.out or os.path.join(args.run, 'report')
    report = write_report(runs, out)
    for run in runs:
        print(f'  {run.label}: stable {run.metrics["stable"]}, {run.metrics["samples"]} samples, '
              f'matches metrics.json: {run.matches_saved()}')
        for problem in run.problems:
            print(f'  {run.label}: incomplete record: {problem}', file=sys.stderr)
    print(f'wrote {report}')
    return 0 if all((r.saved is None or r.matches_saved()) and not r.problems for r in runs) else 1


def record_arrays_equal(a, b):
    """True if two record arrays dicts hold the same samples (used by tests)."""
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
