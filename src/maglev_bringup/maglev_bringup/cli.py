"""``maglev``: the command-line entry point.

``maglev run <scenario.yaml> --out <dir>``
    Start the node graph (one process per node), run the scenario in lockstep,
    stop everything, print a results table and write ``<dir>/metrics.json``;
    every topic is recorded in ``<dir>/bag`` (rosbag2, MCAP) unless ``--no-bag``.
``maglev run ... --composed``
    The same nodes in one container process on one lean executor.
``maglev run ... --no-ros``
    The same closed loop in one Python process without ROS (same models).
``maglev compare <experiment.yaml> --out <dir>``
    Run one experiment under several controller sets and tabulate them side by
    side with the seed's figures (seed 001 Table 6.1), with overlay figures.
``maglev record --out <bag> [--topics T ...]``
    Record a running graph into a rosbag2 bag (MCAP) until Ctrl-C or SIGTERM.
``maglev report <run> [--compare <run> ...]``
    Recompute the metrics from the bag of a run, draw the figures, write report.md.
``maglev bench [--duration S] [--write BENCHMARKS.md]``
    Lockstep cost of the graph at 1 and 5 kHz against the no-ROS floor.

Exit status: 0 when the run completed (stable or not: a diverging run is a
result), 1 when it failed (a stage went silent or crashed), 2 for bad input.
"""

import argparse
import json
import math
import shutil
import signal
import os
import platform
import sys
import time

from maglev_common.validation import ConfigError

from .metrics import compute_metrics
from .scenario import compile_scenario

def _progress_printer(stream):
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


def _json_safe(value):
    """``metrics`` with NaN (a metric that never settled in the run) as JSON null."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _table(metrics):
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


def run_scenario(scenario, out, mode='graph', bag=True, domain_id=None):
    """Run a scenario file into ``out``; returns ``(plan, arrays, metrics, failure)``.

    ``mode`` is ``graph`` (one process per node), ``composed`` or ``no-ros``.
    Writes ``out/scenario.yaml`` (what ``maglev report`` recomputes from),
    ``out/metrics.json`` and, for the graph modes, ``out/bag`` unless ``bag`` is
    false.  Raises :class:`ConfigError` for a bad scenario.
    """
    plan = compile_scenario(scenario)
    os.makedirs(out, exist_ok=True)
    scenario_copy = os.path.join(out, 'scenario.yaml')
    if os.path.abspath(scenario) != os.path.abspath(scenario_copy):
        shutil.copyfile(scenario, scenario_copy)
    print(f'maglev run: {plan.scenario} ({plan.rig}, {plan.controller}), {plan.duration_s:g} s at '
          f'{plan.control_rate_hz:g} Hz, {mode}')
    progress = _progress_printer(sys.stderr)
    start = time.monotonic()
    if mode == 'no-ros':
        from .closed_loop import ClosedLoop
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
                           composed=mode == 'composed', bag_path=bag_path)
        record, completed, failure = result.record, result.completed, result.failure
        wall, exit_codes, messages = result.wall_time_s, result.node_exit_codes, result.messages
        startup = result.startup_s
    arrays = record.arrays()
    metrics = compute_metrics(arrays, plan, completed)
    sim_time = float(arrays['time'][-1]) if arrays['time'].size else 0.0
    metrics = {'rig': plan.rig, 'controller': plan.controller, 'scenario': plan.scenario,
               'mode': mode, 'control_rate_hz': plan.control_rate_hz, 'sim_time_s': sim_time,
               'wall_time_s': wall, 'startup_s': startup,
               'real_time_factor': sim_time / wall if wall > 0 else 0.0,
               'completed': completed, 'failure': failure, 'node_exit_codes': exit_codes, 'messages': messages,
               'machine': f'{platform.node()} {platform.machine()} {os.cpu_count()} cores', **metrics}
    with open(os.path.join(out, 'metrics.json'), 'w', encoding='utf-8') as stream:
        json.dump(_json_safe(metrics), stream, indent=2, allow_nan=False)
    print(_table(metrics))
    print(f"stable: {metrics['stable']} ({metrics['stability']}); {metrics['samples']} samples, "
          f"sim {sim_time:.3f} s in {wall:.1f} s wall (real-time factor {metrics['real_time_factor']:.2f})")
    if failure:
        print(f'maglev run: FAILED: {failure} (node logs in {os.path.join(out, "logs")})', file=sys.stderr)
    return plan, arrays, metrics, failure


def run_mode(args):
    """``graph``, ``composed`` or ``no-ros`` from the --composed / --no-ros flags."""
    return 'no-ros' if args.no_ros else 'composed' if args.composed else 'graph'


def command_run(args):
    """``maglev run``."""
    try:
        if args.realtime:
            if args.no_ros:
                raise ConfigError('--realtime', 'runs the graph on the wall clock; it cannot be --no-ros')
            from maglev_hardware.hil import run_realtime   # the hardware package carries the device path
            failure = run_realtime(args.scenario, args.out, args.composed, not args.no_bag, args.domain_id)['failure']
        else:
            _, _, _, failure = run_scenario(args.scenario, args.out, run_mode(args), not args.no_bag,
                                            args.domain_id)
    except ConfigError as error:
        print(f'maglev run: invalid scenario {args.scenario}: {error}', file=sys.stderr)
        return 2
    if failure:
        return 1
    print(f"wrote {os.path.join(args.out, 'metrics.json')}")
    return 0


def command_record(args):
    """``maglev record``: record a running graph until Ctrl-C (or SIGTERM)."""
    from rclpy.parameter import Parameter

    from maglev_common.node import run_node
    from .recorder_node import RecorderNode

    overrides = [Parameter('output', value=args.out), Parameter('progress', value=True)]
    if args.topics:
        overrides.append(Parameter('topics', value=list(args.topics)))
    if args.domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain_id)
    print(f'maglev record: recording into {args.out}; Ctrl-C to stop', file=sys.stderr)
    return run_node(lambda: RecorderNode(parameter_overrides=overrides), ['maglev_record'])


def _run_options(parser):
    modes = parser.add_mutually_exclusive_group()
    modes.add_argument('--composed', action='store_true',
                       help='every node in one container process on one lean executor')
    modes.add_argument('--no-ros', action='store_true', help='run the closed loop in one process, no ROS')
    parser.add_argument('--no-bag', action='store_true', help='do not record <out>/bag')
    parser.add_argument('--domain-id', type=int, choices=range(0, 233), metavar='[0-232]',
                        help='DDS domain of the graph (default: $ROS_DOMAIN_ID or 0); concurrent runs '
                             'need different domains')


def build_parser():
    parser = argparse.ArgumentParser(prog='maglev', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    run = sub.add_parser('run', help='run a scenario and write metrics.json')
    run.add_argument('scenario', help='scenario YAML, e.g. config/scenarios/costa_heave_step.yaml')
    run.add_argument('--out', required=True, help='output directory')
    run.add_argument('--realtime', action='store_true',
                     help='on the wall clock: the plant and sensor models run in the device emulator behind '
                          'serial_driver_node, holding the last command; writes the loop timing')
    _run_options(run)
    run.set_defaults(func=command_run)
    compare = sub.add_parser('compare', help='one experiment under several controller sets (Table 6.1)')
    compare.add_argument('experiment', help='experiment YAML, e.g. config/experiments/costa_table_6_1.yaml')
    compare.add_argument('--out', required=True, help='output directory (one run directory per set)')
    _run_options(compare)
    compare.set_defaults(func=lambda args: __import__('maglev_bringup.compare', fromlist=['x']).command_compare(args))
    record = sub.add_parser('record', help='record a running graph into a rosbag2 bag until Ctrl-C')
    record.add_argument('--out', required=True, help='bag directory to create')
    record.add_argument('--topics', nargs='+', help='topics to record (default: all)')
    record.add_argument('--domain-id', type=int, choices=range(0, 233), metavar='[0-232]')
    record.set_defaults(func=command_record)
    report = sub.add_parser('report', help='metrics, figures and report.md from the bags of runs')
    report.add_argument('run', help='run directory (with bag/ and scenario.yaml) or a bag')
    report.add_argument('--compare', nargs='+', metavar='RUN', help='more runs to overlay')
    report.add_argument('--scenario', help='scenario of the first run if it is a bare bag')
    report.add_argument('--out', help='report directory (default <run>/report)')
    report.set_defaults(func=lambda args: __import__('maglev_bringup.report', fromlist=['x']).command_report(args))
    bench = sub.add_parser('bench', help='lockstep cost: graph against the no-ROS closed loop')
    bench.add_argument('--duration', type=float, default=1.0, help='simulated seconds per run')
    bench.add_argument('--write', metavar='FILE', help='also write the table to FILE (BENCHMARKS.md)')
    bench.add_argument('--end-to-end', action='store_true',
                       help='also time the shipped scenarios end to end (bag recorded) in all three modes')
    bench.add_argument('--realtime', action='store_true',
                       help='also time the wall-clock loop through the emulated device (bag recorded)')
    bench.set_defaults(func=lambda args: __import__('maglev_bringup.bench', fromlist=['x']).command_bench(args))
    return parser


def _interrupt(signum, frame):
    raise KeyboardInterrupt(f'signal {signum}')


def main(argv=None):
    """Console script ``maglev``.

    SIGTERM and SIGHUP end a run like Ctrl-C: the node processes are stopped and
    the bag is closed before the command exits.
    """
    args = build_parser().parse_args(argv)
    if args.command != 'record':   # the recorder node has rclpy's own handlers
        signal.signal(signal.SIGTERM, _interrupt)
        signal.signal(signal.SIGHUP, _interrupt)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print('maglev: interrupted; node processes stopped', file=sys.stderr)
        return 130


if __name__ == '__main__':
    raise SystemExit(main())
