"""``maglev``: the command-line entry point.

``maglev run <scenario.yaml> --out <dir>``
    Start the node graph (one process per node), run the scenario in lockstep,
    stop everything, print a results table and write ``<dir>/metrics.json``;
    every topic is recorded in ``<dir>/bag`` (rosbag2, MCAP) unless ``--no-bag``.
``maglev run ... --composed``
    The same nodes in one container process on one lean executor.
``maglev run ... --no-ros``
    The same closed loop in one Python process without ROS (same models).
``maglev run ... --set PATH=VALUE [--set ...]``
    A value of the scenario, its rig or its controller set set by dotted path
    (``control_rate_hz=5000``, ``rig.plant.mass=90.0``), validated as the file is and
    recorded in ``<dir>/scenario.yaml``; also for ``maglev compare`` and ``maglev sweep``.
``maglev compare <experiment.yaml> --out <dir>``
    Run one experiment under several controller sets and tabulate them side by
    side with the seed's figures (seed 001 Table 6.1), with overlay figures.
``maglev sweep <sweep.yaml> --out <dir> [--scheduler tcp://HOST:PORT] [--workers N] [--graph]``
    One run per point of a grid or Monte Carlo sample of scenario, rig and controller-set values,
    on Dask (an embedded LocalCluster, or the cluster of ``--scheduler``); writes results.csv,
    results.parquet and figures; a rerun skips the finished points.
``maglev record --out <bag> [--topics T ...]``
    Record a running graph into a rosbag2 bag (MCAP) until Ctrl-C or SIGTERM.
``maglev bag recover <bag>``
    Rebuild a bag whose writer was killed (MCAP without summary, no metadata.yaml) from its
    complete messages; ``maglev report`` does it by itself.
``maglev report <run> [--compare <run> ...]``
    Recompute the metrics from the bag of a run, draw the figures, write report.md.
``maglev export <run> --format mat|csv|parquet --out PATH``
    The run's bag as one table per topic (time in s, SI units in the column names): a MATLAB
    file of structs, or a directory of CSV or Parquet files.
``maglev bench [--duration S] [--write BENCHMARKS.md]``
    Lockstep cost of the graph at 1 and 5 kHz against the no-ROS floor.
``maglev fault-campaign [--quick] [--write docs/reliability.md]``
    Every fault (a process killed or stopped, NaN, a sensor, the device) on the wall clock, one
    fresh graph each: named by the run, and the rig brought down on its pads.
``maglev soak [--minutes M] [--watchdog-ms MS] [--write docs/reliability.md]``
    The ball and the vehicle on the wall clock for M minutes each: memory, latency, late rate and
    the record's completeness minute by minute, and their slopes.
``maglev split-latency [--runs N] [--write BENCHMARKS.md]``
    Wall-clock latency of runs split across two network namespaces (root), beside one host.
``maglev timing-contract [--runs N] [--write BENCHMARKS.md]``
    Missed deadlines, latency, levitation and the lockstep twin of ``maglev run --realtime``.
``maglev lockstep-under-load [--runs N] [--busy N] [--write docs/reliability.md]``
    Lockstep runs beside busy loops in every mode: complete records, the same numbers as no-ROS.

Exit status: 0 when the run completed (stable or not: a diverging run is a
result), 1 when it failed (a stage went silent or crashed), 2 for bad input.
"""

import argparse
import importlib
import os
import signal
import sys

from maglev_bringup.compile.overrides import parse_assignment
from maglev_bringup.run.runs import run_mode, run_scenario
from maglev_common.validation import ConfigError


def command_run(args):
    """``maglev run``."""
    live_port = args.live_port if args.live else None
    try:
        if args.nodes != 'all':
            return _split_run(args)
        if args.device and not args.realtime:
            raise ConfigError('--device', 'is the serial port of a real device for a wall-clock run: add --realtime')
        if args.realtime:
            if args.no_ros:
                raise ConfigError('--realtime', 'runs the graph on the wall clock; it cannot be --no-ros')
            if args.device and not os.path.exists(args.device):
                raise ConfigError('--device', f'{args.device}: no such serial port')
            from maglev_bringup.run.hil import run_realtime
            failure = run_realtime(args.scenario, args.out, args.composed, not args.no_bag, args.domain_id,
                                   overrides=args.overrides, live_port=live_port, device=args.device,
                                   baud_rate=args.baud if args.device else None)['failure']
        else:
            failure = run_scenario(args.scenario, args.out, run_mode(args.no_ros, args.composed), not args.no_bag,
                                   args.domain_id, overrides=args.overrides, live_port=live_port).failure
    except ConfigError as error:
        what = 'invalid option' if error.field.startswith('--') else f'invalid scenario {args.scenario}'
        print(f'maglev run: {what}: {error}', file=sys.stderr)
        return 2
    if failure:
        return 1
    print(f"wrote {os.path.join(args.out, 'metrics.json')}")
    return 0


def _split_run(args):
    """``maglev run --nodes rig|control``: one side of a run split across two hosts."""
    from maglev_bringup.run.launcher import split_run_problem
    if args.no_ros:
        raise ConfigError('--nodes', 'splits the node graph; it cannot be --no-ros')
    if args.device:
        raise ConfigError('--device', 'a real device runs with its driver on this host: leave out --nodes')
    if args.live and args.nodes == 'rig':
        raise ConfigError('--live', 'is served by the side that records: use it with --nodes control')
    live_port = args.live_port if args.live else None
    problem = split_run_problem(args.domain_id)
    if problem:
        raise ConfigError('--nodes', problem)
    if args.realtime:
        from maglev_bringup.run.hil import run_realtime
        failure = run_realtime(args.scenario, args.out, args.composed, not args.no_bag, args.domain_id,
                               args.nodes, overrides=args.overrides, live_port=live_port)['failure']
        if failure:
            return 1
        if args.nodes == 'control':
            print(f"wrote {os.path.join(args.out, 'metrics.json')}")
        return 0
    if args.nodes == 'control':
        failure = run_scenario(args.scenario, args.out, run_mode(False, args.composed), not args.no_bag,
                               args.domain_id, nodes='control', overrides=args.overrides,
                               live_port=live_port).failure
        if failure:
            return 1
        print(f"wrote {os.path.join(args.out, 'metrics.json')}")
        return 0
    from maglev_bringup.compile.scenario import compile_scenario
    from maglev_bringup.run.graph import run_rig
    from maglev_bringup.run.launcher import local_nodes
    plan = compile_scenario(args.scenario, args.overrides)
    print(f'maglev run: {plan.scenario}, rig side ({", ".join(n.name for n in local_nodes(plan, "rig"))}); '
          'waiting for the control side')
    result = run_rig(plan, args.out, args.domain_id, args.composed)
    print(f'maglev run: rig side ended after {result.wall_time_s:.1f} s, plant exit status {result.plant_exit}')
    if result.failure:
        print(f'maglev run: FAILED: {result.failure}', file=sys.stderr)
        return 1
    return 0


def command_record(args):
    """``maglev record``: record a running graph until Ctrl-C (or SIGTERM)."""
    from rclpy.parameter import Parameter

    from maglev_bringup.nodes.recorder_node import RecorderNode
    from maglev_common.node import run_node

    overrides = [Parameter('output', value=args.out), Parameter('progress', value=True)]
    if args.topics:
        overrides.append(Parameter('topics', value=list(args.topics)))
    if args.domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain_id)
    print(f'maglev record: recording into {args.out}; Ctrl-C to stop', file=sys.stderr)
    return run_node(lambda: RecorderNode(parameter_overrides=overrides), ['maglev_record'])


def _assignment(text):
    """A ``--set PATH=VALUE`` argument as ``(path, value)``; argparse reports a bad one (exit status 2)."""
    try:
        return parse_assignment(text)
    except ConfigError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _set_option(parser):
    parser.add_argument('--set', dest='overrides', action='append', type=_assignment, default=[],
                        metavar='PATH=VALUE',
                        help='set a value of the scenario (control_rate_hz=5000, references.heave[0].value=4.5e-3), '
                             'its rig (rig.plant.mass=90.0) or its controller set '
                             '(controller_set.controllers.heave.inverse_rho=700); VALUE is YAML; repeatable')


def _run_options(parser):
    modes = parser.add_mutually_exclusive_group()
    modes.add_argument('--composed', action='store_true',
                       help='every node in one container process on one lean executor')
    modes.add_argument('--no-ros', action='store_true', help='run the closed loop in one process, no ROS')
    parser.add_argument('--no-bag', action='store_true', help='do not record <out>/bag')
    parser.add_argument('--domain-id', type=int, choices=range(0, 233), metavar='[0-232]',
                        help='DDS domain of the graph (default: $ROS_DOMAIN_ID or 0); concurrent runs '
                             'need different domains')
    _set_option(parser)


def command_bag_recover(args):
    """``maglev bag recover``."""
    from maglev_bringup.analysis.bag import bag_of, needs_recovery, recover
    bag = bag_of(args.bag)
    if not needs_recovery(bag):
        print(f'maglev bag recover: {bag} has its metadata.yaml (or no MCAP file): nothing to recover',
              file=sys.stderr)
        return 2
    recovery = recover(bag)
    print(f'maglev bag recover: {bag} rebuilt from {recovery.messages} complete messages on {recovery.topics} '
          f'topics{" (the file ended inside a record: what followed is lost)" if recovery.truncated else ""}; '
          f'the original is in {recovery.damaged}')
    return 0


def _command(module, function):
    """The sub-command ``function`` of ``maglev_bringup.<module>``, imported only when it runs (matplotlib,
    rosbags and the runner are not loaded for the others)."""
    def run(args):
        return getattr(importlib.import_module(f'maglev_bringup.{module}'), function)(args)
    return run


def _cluster_options(parser):
    """``--scheduler`` and ``--workers``: the Dask cluster of a sweep or a fit."""
    parser.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                        help='a running Dask scheduler (dask scheduler / dask worker); default: an embedded '
                             'LocalCluster')
    parser.add_argument('--workers', type=int, metavar='N', help='workers of the embedded cluster (default: cores)')


def build_parser():
    parser = argparse.ArgumentParser(prog='maglev', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    run = sub.add_parser('run', help='run a scenario and write metrics.json')
    run.add_argument('scenario', help='scenario YAML, e.g. config/scenarios/costa_heave_step.yaml')
    run.add_argument('--out', required=True, help='output directory')
    run.add_argument('--nodes', choices=('all', 'rig', 'control'), default='all',
                     help='which nodes run on this host: all (default); rig: the plant and sensor models (with '
                          '--realtime: the emulated device and serial_driver_node); '
                          'control: measurement, controllers, allocation, the recorder and metrics.json (the '
                          'other side on another host: needs --domain-id or ROS_DOMAIN_ID and ROS_STATIC_PEERS)')
    run.add_argument('--live', action='store_true',
                     help='serve every topic of the graph to Foxglove while it runs (foxglove.sdk.v1; '
                          'layouts in config/foxglove/); a slow viewer drops frames, the run drops nothing')
    run.add_argument('--live-port', type=int, default=8765, metavar='PORT', help='port of --live (default 8765)')
    run.add_argument('--realtime', action='store_true',
                     help='on the wall clock: the plant and sensor models run in the device emulator behind '
                          'serial_driver_node, holding the last command; writes the loop timing')
    run.add_argument('--device', metavar='PORT',
                     help='with --realtime: the serial port of a real device (a board running the firmware, '
                          'docs/firmware.md) in place of the emulator; no truth, so no levitation verdict')
    run.add_argument('--baud', type=int, default=2_000_000, metavar='BIT_S',
                     help='with --device: the port\'s baud rate (default 2000000, the firmware\'s USART1; a USB CDC '
                          'port ignores it)')
    _run_options(run)
    run.set_defaults(func=command_run)
    compare = sub.add_parser('compare', help='one experiment under several controller sets (Table 6.1)')
    compare.add_argument('experiment', help='experiment YAML, e.g. config/experiments/costa_table_6_1.yaml')
    compare.add_argument('--out', required=True, help='output directory (one run directory per set)')
    _run_options(compare)
    compare.set_defaults(func=_command('studies.compare', 'command_compare'))
    sweep = sub.add_parser('sweep', help='a grid or Monte Carlo sweep of a scenario on Dask')
    sweep.add_argument('sweep', help='sweep YAML, e.g. config/sweeps/costa_robustness_small.yaml')
    sweep.add_argument('--out', required=True, help='output directory (a rerun skips its finished points)')
    _cluster_options(sweep)
    sweep.add_argument('--graph', action='store_true',
                       help='run each point as the node graph (its own DDS domain) instead of --no-ros')
    _set_option(sweep)
    sweep.set_defaults(func=_command('studies.sweep', 'command_sweep'))
    identify = sub.add_parser('identify', help='fit a rig\'s parameters to a recorded run (simulation error, on Dask)')
    identify.add_argument('run', help='run directory with bag/ and scenario.yaml (lockstep, --realtime or --device), '
                                      'or a bag with --scenario')
    identify.add_argument('--params', required=True, metavar='PATH[=START][@LOW:HIGH],...',
                          help='rig values to fit, in the --set syntax (rig.plant.mass,rig.plant.magnet_kv[2],'
                               'rig.plant.stiffness[3]@0:2000); starts from the rig file the scenario names')
    identify.add_argument('--out', required=True, help='output directory')
    identify.add_argument('--replay', choices=('open_loop', 'closed_loop'), default='open_loop',
                          help='open_loop: the recorded commands drive the plant, sensor volts compared, in windows '
                               '(default); closed_loop: the scenario\'s controllers, measured DOFs and commands compared')
    identify.add_argument('--scenario', help='the scenario of a bare bag (default RUN/scenario.yaml)')
    identify.add_argument('--starts', type=int, default=3, metavar='N', help='starting points (default 3)')
    identify.add_argument('--window-s', type=float, default=0.05, metavar='S',
                          help='open_loop: the windows each started from a fitted state (default 0.05 s)')
    identify.add_argument('--hold-out', type=float, default=0.2, metavar='FRACTION',
                          help='the last fraction of the run left out of the fit and predicted (default 0.2)')
    identify.add_argument('--from-s', type=float, default=0.5, metavar='S',
                          help='fit from this instant on: the start-up\'s stop contacts left out (default 0.5 s)')
    identify.add_argument('--max-evaluations', type=int, metavar='N', help='residual evaluations per start')
    _cluster_options(identify)
    identify.set_defaults(func=_command('identify.run_fit', 'command_identify'))
    experiment = sub.add_parser('identify-experiment',
                                help='fit a rig\'s parameters to an experiment\'s RMS table (seed 001 Table 6.1), one '
                                     'controller set left out and predicted')
    experiment.add_argument('experiment', help='experiment YAML with seed.rms per run, e.g. '
                                               'config/experiments/costa_table_6_1.yaml')
    experiment.add_argument('--params', required=True, metavar='PATH[=START][@LOW:HIGH],...',
                            help='rig values to fit, as for identify')
    experiment.add_argument('--leave-out', required=True, metavar='LABEL',
                            help='the run (label) left out of the fit and predicted; \'\' leaves none out')
    experiment.add_argument('--out', required=True, help='output directory')
    experiment.add_argument('--rig', metavar='NAME', help='the rig to start from (default: the scenario\'s)')
    experiment.add_argument('--rig-name', metavar='NAME', help='name of the fitted rig file (default <rig>_fit)')
    experiment.add_argument('--starts', type=int, default=4, metavar='N', help='starting points (default 4)')
    experiment.add_argument('--step', type=float, default=0.02, metavar='FRACTION',
                            help='difference step, a fraction of each parameter\'s scale (default 0.02)')
    experiment.add_argument('--max-evaluations', type=int, metavar='N', help='residual evaluations per start')
    _cluster_options(experiment)
    experiment.set_defaults(func=_command('identify.experiment_fit', 'command_identify_experiment'))
    record = sub.add_parser('record', help='record a running graph into a rosbag2 bag until Ctrl-C')
    record.add_argument('--out', required=True, help='bag directory to create')
    record.add_argument('--topics', nargs='+', help='topics to record (default: all)')
    record.add_argument('--domain-id', type=int, choices=range(0, 233), metavar='[0-232]')
    record.set_defaults(func=command_record)
    bag = sub.add_parser('bag', help='bag tools')
    bag_tools = bag.add_subparsers(dest='bag_command', required=True)
    recover = bag_tools.add_parser('recover', help='rebuild a bag whose writer was killed (no metadata.yaml)')
    recover.add_argument('bag', help='bag directory, or a run directory holding bag/')
    recover.set_defaults(func=command_bag_recover)
    report = sub.add_parser('report', help='metrics, figures and report.md from the bags of runs')
    report.add_argument('run', help='run directory (with bag/ and scenario.yaml) or a bag')
    report.add_argument('--compare', nargs='+', metavar='RUN', help='more runs to overlay')
    report.add_argument('--scenario', help='scenario of the first run if it is a bare bag')
    report.add_argument('--out', help='report directory (default <run>/report)')
    report.set_defaults(func=_command('analysis.report', 'command_report'))
    export = sub.add_parser('export', help='a run\'s bag as one table per topic: MATLAB, CSV or Parquet')
    export.add_argument('run', help='run directory (with bag/ and scenario.yaml) or a bag')
    export.add_argument('--format', required=True, choices=('mat', 'csv', 'parquet'))
    export.add_argument('--out', required=True, help='the .mat file, or the directory of CSV or Parquet files')
    export.add_argument('--scenario', help='scenario of the run if it is a bare bag (it gives the units)')
    export.set_defaults(func=_command('analysis.export', 'command_export'))
    bench = sub.add_parser('bench', help='lockstep cost: graph against the no-ROS closed loop')
    bench.add_argument('--duration', type=float, default=1.0, help='simulated seconds per run')
    bench.add_argument('--write', metavar='FILE', help='also write the table to FILE (BENCHMARKS.md)')
    bench.add_argument('--end-to-end', action='store_true',
                       help='also time the shipped scenarios end to end (bag recorded) in all three modes')
    bench.add_argument('--realtime', action='store_true',
                       help='also time the wall-clock loop through the emulated device (bag recorded)')
    bench.set_defaults(func=_command('studies.bench', 'command_bench'))
    _study_parsers(sub)
    return parser


def _study_parsers(sub):
    """The studies on the wall clock and under load, each writing its section of a document."""
    faults = sub.add_parser('fault-campaign', help='every fault on the wall clock, and the rig brought down on '
                                                   'its pads')
    faults.add_argument('--rig', action='append', choices=('ball', 'vehicle'), help='rig (default: both)')
    faults.add_argument('--mode', choices=('composed', 'nodes', 'both'), default='both')
    faults.add_argument('--at', type=float, default=2.5, help='fault time after the first sample, s')
    faults.add_argument('--quick', action='store_true', help='a few faults only')
    faults.add_argument('--keep', metavar='DIR', help='keep every run\'s directory (logs, device.json) under DIR')
    faults.add_argument('--write', metavar='FILE', help='replace the section in FILE (docs/reliability.md)')
    faults.set_defaults(func=_command('studies.fault_campaign', 'command_fault_campaign'))
    soak = sub.add_parser('soak', help='long wall-clock runs: memory, latency and late rate over time, nothing lost')
    soak.add_argument('--minutes', type=float, default=30.0, help='wall-clock minutes per scenario (default 30)')
    soak.add_argument('--scenario', action='append', help='scenario file (default: the ball and the vehicle)')
    soak.add_argument('--watchdog-ms', type=float,
                      help='the driver\'s and the device\'s watchdogs, ms (default 30, as shipped)')
    soak.add_argument('--write', metavar='FILE', help='replace the section in FILE (docs/reliability.md)')
    soak.set_defaults(func=_command('studies.soak', 'command_soak'))
    split = sub.add_parser('split-latency', help='wall-clock latency of a run split across two hosts (root: '
                                                 'network namespaces), beside the same run on one host')
    split.add_argument('--runs', type=int, default=3, help='runs per scenario and host layout')
    split.add_argument('--write', metavar='FILE', help='replace the section in FILE (BENCHMARKS.md)')
    split.set_defaults(func=_command('studies.split_latency', 'command_split_latency'))
    timing = sub.add_parser('timing-contract', help='missed deadlines, latency, levitation and the lockstep twin '
                                                    'on the wall clock')
    timing.add_argument('--runs', type=int, default=5, help='runs per case')
    timing.add_argument('--write', metavar='FILE', help='replace the section in FILE (BENCHMARKS.md)')
    timing.set_defaults(func=_command('studies.timing_contract', 'command_timing_contract'))
    load = sub.add_parser('lockstep-under-load', help='lockstep runs beside busy loops: every sample recorded, '
                                                      'the same numbers in every mode')
    load.add_argument('--runs', type=int, default=5, help='runs per scenario and graph mode')
    load.add_argument('--busy', type=int, default=2, help='busy-loop processes beside the runs')
    load.add_argument('--scenario', action='append', help='scenario file (default: the two of the issue)')
    load.add_argument('--write', metavar='FILE', help='replace the section in FILE (docs/reliability.md)')
    load.set_defaults(func=_command('studies.lockstep_under_load', 'command_lockstep_under_load'))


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
    except ConfigError as error:   # what a command does not name itself (e.g. an optional package missing)
        print(f'maglev {args.command}: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('maglev: interrupted; node processes stopped', file=sys.stderr)
        return 130


if __name__ == '__main__':
    raise SystemExit(main())
