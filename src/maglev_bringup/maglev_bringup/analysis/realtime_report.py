"""The report of a wall-clock run (``maglev run --realtime``): loop timing and the device's truth.

A real-time run directory holds ``device.json`` (the emulated device's log, one
entry per tick: late or not, the sensor-to-command latency of every command
that came, the true sensor gaps, device and wall time) and ``metrics.json``
(stability, the timing summary and the closed-loop window, written by
:func:`maglev_bringup.run.hil.run_realtime`).  There is no plant truth in its bag
(the plant is inside the device), so the report is drawn from these two files:
``latency.png`` (histogram, one period marked), ``true_gaps.png`` (the device's
true gaps, closed-loop window shaded) and ``report.md``.

``maglev report RUN --compare OTHER`` with a second run of the same scenario (a lockstep
``maglev run``, or another wall-clock run) also overlays the two records and diffs them sample by
sample (:func:`compare_runs`: ``compare.png`` and a table in report.md): the first sample at which
they part, column by column, and the largest difference.  Against the run's own lockstep twin
through the device (metrics.json ``twin``, :mod:`maglev_bringup.analysis.device_twin`) a run that missed no
deadline is equal bit for bit; a plain lockstep run has no DAQ between its stages, so the two
records part from sample 0 by the DAQ's A/D and D/A quantisation and what the loop makes of it.
"""

import json
import os

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (backend first)
import numpy as np  # noqa: E402

DEVICE_LOG = 'device.json'


def is_realtime_run(path):
    """True if ``path`` is the directory of a ``maglev run --realtime``."""
    return os.path.isfile(os.path.join(path, DEVICE_LOG))


def latency_figure(latency_s, rate_hz, title, path):
    """Histogram of the sensor-to-command latencies (s) with one control period marked."""
    latency_ms = np.asarray(latency_s, dtype=float) * 1e3
    figure, axes = plt.subplots(figsize=(6, 3.5))
    if latency_ms.size:
        axes.hist(latency_ms, bins=50)
        axes.axvline(1e3 / rate_hz, color='k', linestyle='--', label='one period')
        axes.legend()
    axes.set_title(title, fontsize=9)
    _save(figure, axes, 'sensor-to-command latency [ms]', 'samples', path)


def gaps_figure(log, window, path):
    """The device's true sensor gaps (mm) over device time, the closed-loop window shaded."""
    time_s = np.asarray(log.get('time_s', []), dtype=float)
    gaps_mm = np.asarray(log.get('true_gaps', []), dtype=float) * 1e3
    figure, axes = plt.subplots(figsize=(10, 3.5))
    if time_s.size:
        axes.plot(time_s, gaps_mm, linewidth=1.0)
        first, last = window
        if last > first:
            axes.axvspan(time_s[first], time_s[min(last, time_s.size) - 1], color='0.9', label='loop closed')
            axes.legend(fontsize=7)
    axes.grid(True, alpha=0.3)
    _save(figure, axes, 'device time [s]', 'true gap [mm]', path)


def _save(figure, axes, xlabel, ylabel, path):
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def compare_runs(run_dir, other_dir, out_dir):
    """Overlay and diff the records of two runs of one scenario (their bags: sensor volts, measured
    coordinates, efforts, coil commands) over the samples both hold; draws ``compare.png`` into
    ``out_dir`` and returns ``(rows, parted)``: per column ``(column, samples, first differing sample or
    None, largest |difference|)``, and the first sample at which the records part (``None``: equal)."""
    from maglev_bringup.compile.scenario import compile_scenario

    from .device_twin import COLUMNS, wall_clock_samples
    plan = compile_scenario(os.path.join(run_dir, 'scenario.yaml'))
    other_plan = compile_scenario(os.path.join(other_dir, 'scenario.yaml'))
    if (other_plan.scenario, other_plan.control_rate_hz, other_plan.actuation) != \
            (plan.scenario, plan.control_rate_hz, plan.actuation):
        raise ValueError(f'{other_dir} runs {other_plan.scenario} at {other_plan.control_rate_hz:g} Hz, '
                         f'{other_plan.actuation}; {run_dir} runs {plan.scenario} at {plan.control_rate_hz:g} Hz, '
                         f'{plan.actuation}: not the same loop')
    records = [wall_clock_samples(os.path.join(d, 'bag'), plan) for d in (run_dir, other_dir)]
    rows, parted = [], None
    for column in COLUMNS:
        common = sorted(set(records[0][column]) & set(records[1][column]))
        if not common:
            rows.append((column, 0, None, float('nan')))
            continue
        a = np.array([records[0][column][k] for k in common], dtype=float)
        b = np.array([records[1][column][k] for k in common], dtype=float)
        differs = np.flatnonzero(np.any(a != b, axis=1))
        first = common[int(differs[0])] if differs.size else None
        rows.append((column, len(common), first, float(np.max(np.abs(a - b)))))
        if first is not None and (parted is None or first < parted):
            parted = first
    _compare_figure(plan, records, os.path.basename(os.path.normpath(run_dir)),
                    os.path.basename(os.path.normpath(other_dir)), os.path.join(out_dir, 'compare.png'))
    return rows, parted


def _compare_figure(plan, records, label, other_label, path):
    """Measured coordinates and coil commands of both records over sample time, and their difference."""
    panels = [('measured_position', j, name) for j, name in enumerate(plan.dofs)] + \
             [('coil_volts', i, f'coil {i + 1} [V]') for i in range(len(plan.gaps))]
    figure, axes = plt.subplots(len(panels), 2, figsize=(12, 2.0 * len(panels)), squeeze=False)
    for row, (column, index, name) in enumerate(panels):
        common = sorted(set(records[0][column]) & set(records[1][column]))
        time_s = np.array(common, dtype=float) / plan.control_rate_hz
        a = np.array([records[0][column][k][index] for k in common], dtype=float)
        b = np.array([records[1][column][k][index] for k in common], dtype=float)
        axes[row, 0].plot(time_s, a, linewidth=1.0, label=label)
        axes[row, 0].plot(time_s, b, linewidth=1.0, linestyle='--', label=other_label)
        axes[row, 0].set_ylabel(name, fontsize=8)
        axes[row, 1].plot(time_s, a - b, linewidth=1.0, color='C3')
        axes[row, 1].set_ylabel(f'difference', fontsize=8)
        for axis in axes[row]:
            axis.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    for axis in axes[-1]:
        axis.set_xlabel('sample time [s]')
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _comparison_lines(other_dir, rows, parted, twin):
    lines = [f'## Against {os.path.basename(os.path.normpath(other_dir))}', '',
             f'- the records part at sample **{parted}**' if parted is not None else
             '- the records are **equal**, bit for bit, over every sample both hold']
    if twin:
        lines.append(f'- against its lockstep twin through the device (metrics.json): {twin["summary"]}')
    lines += ['', '| column | samples compared | first differing sample | largest difference |', '|---|---|---|---|']
    lines += [f'| {c} | {n} | {"-" if k is None else k} | {d:.3g} |' for c, n, k, d in rows]
    return lines + ['', '![compare.png](compare.png)', '']


def write_realtime_report(run_dir, out_dir, compare=None):
    """Figures and report.md of the real-time run in ``run_dir`` (and, with ``compare``, its comparison
    with that run: :func:`compare_runs`); returns ``(report path, metrics)``."""
    with open(os.path.join(run_dir, DEVICE_LOG), encoding='utf-8') as stream:
        log = json.load(stream)
    metrics_path = os.path.join(run_dir, 'metrics.json')
    if not os.path.isfile(metrics_path):
        raise FileNotFoundError(f'{metrics_path}: a real-time run writes it at its end (was it stopped?)')
    with open(metrics_path, encoding='utf-8') as stream:
        metrics = json.load(stream)
    os.makedirs(out_dir, exist_ok=True)
    rate = metrics['control_rate_hz']
    timing = metrics['timing']
    latency_figure(log.get('latency_s', []), rate, f'{metrics["scenario"]}, {rate:g} Hz, {metrics["mode"]}: '
                   f'late {timing["late_rate"]:.1%}', os.path.join(out_dir, 'latency.png'))
    gaps_figure(log, metrics.get('closed_loop_window', (0, 0)), os.path.join(out_dir, 'true_gaps.png'))

    def ms(key):
        value = timing.get(key)
        return 'n/a' if value is None or value != value else f'{value * 1e3:.2f}'
    lines = [f'# Report: {os.path.basename(os.path.normpath(run_dir))} (wall clock)', '',
             f'- scenario `{metrics["scenario"]}`, rig `{metrics["rig"]}`, controllers `{metrics["controller"]}`, '
             f'{rate:g} Hz, {metrics["mode"]}, through the emulated device',
             f'- stable: **{metrics["stable"]}** ({metrics["stability"]})',
             f'- link: {metrics.get("link") or "no damage counted"}', '',
             f'- actuation: {metrics.get("actuation", "on_arrival")}', '',
             '| closed-loop samples | missed deadlines | missed rate | latency p50 [ms] | p99 [ms] | max [ms] |',
             '|---|---|---|---|---|---|',
             f'| {timing["samples"]} | {timing["late_commands"]} | {timing["late_rate"]:.1%} | {ms("latency_p50_s")} '
             f'| {ms("latency_p99_s")} | {ms("latency_max_s")} |', '',
             '## Figures', '', '![latency.png](latency.png)', '', '![true_gaps.png](true_gaps.png)', '']
    if compare is not None:
        rows, parted = compare_runs(run_dir, compare, out_dir)
        lines += _comparison_lines(compare, rows, parted, metrics.get('twin'))
    path = os.path.join(out_dir, 'report.md')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))
    return path, metrics
