"""One scenario run, as ``maglev run`` does it, for the CLI, ``maglev compare`` and the benchmark.

:func:`run_scenario` compiles a scenario, runs it in one of the three modes
(``graph``: one process per node, ``composed``, ``no-ros``), computes the
metrics from the record and writes ``metrics.json`` (strict JSON: NaN as null,
:func:`~maglev_bringup.analysis.metrics.write_metrics`).
"""

import math
import os
import platform
import shutil
import sys
import time
from typing import NamedTuple

from maglev_bringup.analysis.metrics import compute_metrics, write_metrics
from maglev_bringup.compile.scenario import compile_scenario, write_scenario_record
from maglev_common.validation import ConfigError


class RunOutcome(NamedTuple):
    """What :func:`run_scenario` returns."""

    plan: object          # the GraphPlan run
    arrays: dict          # the record's columns (RunRecord.arrays())
    metrics: dict         # as written to metrics.json
    failure: str          # '' when the run completed


def progress_printer(stream):
    """``progress(k, last)`` writing ``sample k / last (%)`` to ``stream`` at most once a second."""
    state = {'next': 0.0, 'done': False}

    def progress(k, last):
        now = time.monotonic()
        if state['done']:
            return
        if now >= state['next'] or k >= last:
            state['next'] = now + 1.0
            state['done'] = k >= last
            stream.write(f'\r  sample {max(k, 0):>7d} / {last} ({100.0 * max(k, 0) / max(last, 1):5.1f} %)')
            stream.flush()
            if k >= last:
                stream.write('\n')
    return progress


def results_table(metrics):
    """The per-signal results of ``metrics`` as a text table."""
    lines = [f"{'signal':<9} {'final':>11} {'t_r [s]':>8} {'t_s [s]':>8} {'M_p [%]':>8} "
             f"{'d_e':>11} {'t_p [s]':>8} {'RMS':>11}"]
    for name, entry in metrics['signals'].items():
        step = entry.get('reference_step', {})
        dist = entry.get('disturbance', {})

        def num(d, key, fmt):
            value = d.get(key)
            return format(value, fmt) if value is not None and math.isfinite(value) else '-'
        lines.append(f"{name:<9} {entry['final']:>11.4e} {num(step, 'rise_time_s', '8.3f'):>8} "
                     f"{num(step, 'settling_time_s', '8.3f'):>8} {num(step, 'overshoot_pct', '8.1f'):>8} "
                     f"{num(dist, 'peak_deviation', '11.4e'):>11} {num(dist, 'settling_time_s', '8.3f'):>8} "
                     f"{num(entry, 'rms_deviation', '11.4e'):>11}")
    return '\n'.join(lines)


def run_scenario(scenario, out, mode='graph', bag=True, domain_id=None, nodes='all', overrides=(), live_port=None):
    """Run a scenario file into ``out``; returns its :class:`RunOutcome`.

    ``mode`` is ``graph`` (one process per node), ``composed`` or ``no-ros``; ``nodes``
    ``control`` runs only the control side here, with the rig side on another host
    (:func:`~maglev_bringup.run.graph.run_graph`); ``overrides``: ``[(path, value)]`` set on the
    scenario (``--set``); ``live_port``: serve the graph's topics to Foxglove on that port
    (:mod:`~maglev_bringup.run.live_view`).
    Writes ``out/scenario.yaml`` (the scenario with its overrides: what ``maglev report``
    recomputes from), ``out/metrics.json`` and, for the graph modes, ``out/bag`` unless ``bag`` is
    false.  Raises :class:`ConfigError` for a bad scenario.
    """
    plan = compile_scenario(scenario, overrides)
    if mode == 'no-ros' and live_port is not None:
        raise ConfigError('--live', 'serves the node graph\'s topics; a --no-ros run has none')
    os.makedirs(out, exist_ok=True)
    write_scenario_record(scenario, overrides, out)
    print(f'maglev run: {plan.scenario} ({plan.rig}, {plan.controller}), {plan.duration_s:g} s at '
          f'{plan.control_rate_hz:g} Hz, {mode}' + ('' if nodes == 'all' else f', {nodes} side'))
    progress = progress_printer(sys.stderr)
    start = time.monotonic()
    if mode == 'no-ros':
        from maglev_bringup.simulate.closed_loop import ClosedLoop
        loop = ClosedLoop(plan)
        record = loop.run(progress=progress)
        failure, exit_codes, messages, startup = loop.failure, {}, {}, None
        completed = not failure
        wall = time.monotonic() - start
    else:
        from .graph import run_graph
        bag_path = os.path.join(out, 'bag') if bag else None
        if bag_path and os.path.exists(bag_path):
            shutil.rmtree(bag_path)   # the output directory belongs to this run
        result = run_graph(plan, out, progress=progress, domain_id=domain_id,
                           composed=mode == 'composed', bag_path=bag_path, nodes=nodes, live_port=live_port)
        record, completed, failure = result.record, result.completed, result.failure
        wall, exit_codes, messages = result.wall_time_s, result.node_exit_codes, result.messages
        startup = result.startup_s
    arrays = record.arrays()
    metrics = compute_metrics(arrays, plan, completed)
    sim_time = float(arrays['time'][-1]) if arrays['time'].size else 0.0
    metrics = {'rig': plan.rig, 'controller': plan.controller, 'scenario': plan.scenario,
               'mode': mode, 'nodes': nodes, 'control_rate_hz': plan.control_rate_hz, 'sim_time_s': sim_time,
               'wall_time_s': wall, 'startup_s': startup,
               'real_time_factor': sim_time / wall if wall > 0 else 0.0,
               'completed': completed, 'failure': failure, 'node_exit_codes': exit_codes, 'messages': messages,
               'machine': f'{platform.node()} {platform.machine()} {os.cpu_count()} cores', **metrics}
    write_metrics(os.path.join(out, 'metrics.json'), metrics)
    print(results_table(metrics))
    print(f"stable: {metrics['stable']} ({metrics['stability']}); {metrics['samples']} samples, "
          f"sim {sim_time:.3f} s in {wall:.1f} s wall (real-time factor {metrics['real_time_factor']:.2f})")
    if failure:
        print(f'maglev run: FAILED: {failure} (node logs in {os.path.join(out, "logs")})', file=sys.stderr)
    return RunOutcome(plan, arrays, metrics, failure)


def run_mode(no_ros, composed):
    """``graph``, ``composed`` or ``no-ros`` from the --no-ros / --composed flags."""
    return 'no-ros' if no_ros else 'composed' if composed else 'graph'
