"""The report of a wall-clock run (``maglev run --realtime``): loop timing and the device's truth.

A real-time run directory holds ``device.json`` (the emulated device's log, one
entry per tick: late or not, the sensor-to-command latency of every command
that came, the true sensor gaps, device and wall time) and ``metrics.json``
(stability, the timing summary and the closed-loop window, written by
:func:`maglev_bringup.hil.run_realtime`).  There is no plant truth in its bag
(the plant is inside the device), so the report is drawn from these two files:
``latency.png`` (histogram, one period marked), ``true_gaps.png`` (the device's
true gaps, closed-loop window shaded) and ``report.md``.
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


def write_realtime_report(run_dir, out_dir):
    """Figures and report.md of the real-time run in ``run_dir``; returns ``(report path, metrics)``."""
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
             '| closed-loop samples | late commands | late rate | latency p50 [ms] | p99 [ms] | max [ms] |',
             '|---|---|---|---|---|---|',
             f'| {timing["samples"]} | {timing["late_commands"]} | {timing["late_rate"]:.1%} | {ms("latency_p50_s")} '
             f'| {ms("latency_p99_s")} | {ms("latency_max_s")} |', '',
             '## Figures', '', '![latency.png](latency.png)', '', '![true_gaps.png](true_gaps.png)', '']
    path = os.path.join(out_dir, 'report.md')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))
    return path, metrics
