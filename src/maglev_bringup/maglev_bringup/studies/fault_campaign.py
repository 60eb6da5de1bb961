"""Fault campaign on the wall clock: every fault named, and the rig brought down on its pads.

For the ball (``mota_ball_redesign``, 100 Hz) and the vehicle (``costa_realtime``, 500 Hz), through
the emulated device, one process per node and composed, each fault once (a fresh graph every
time), ``--at`` s after the first sample:

- each process (the driver, measurement, every controller, allocation; composed: the one
  container): SIGKILL, and SIGSTOP for 0.2, 0.5 and 2 s then SIGCONT;
- a controller publishing NaN (one process per node);
- a sensor stuck and a sensor dropped out (the scenario's ``sensor_faults``);
- the device disconnecting, and the device going silent mid-stream.

The first run of each rig and mode has no fault: the baseline (does the loop hold the rig here at all).
Per fault: the run's failure (it must name the node or the cause), the time from the fault to the
first tick from which the coil command stays at the safe level (``safe_volts``, the coils off)
in periods, whether the rig was levitating in the 0.5 s before the fault (if not, the row shows a
loop already lost, not the fault's effect), the lowest true magnet gap after the fault (against the rail stop), whether the rig
ended on its pads, and the largest gap rate of a magnet as it touched them.  ``--write
docs/reliability.md`` replaces its section there; ``--quick`` runs a few faults of each rig and mode::

    source ./env.sh && maglev fault-campaign --write docs/reliability.md

Every case runs in a process of its own (``python -m maglev_bringup.studies.fault_campaign --case RIG
COMPOSED INDEX --at S --out DIR``, which writes the case's row to ``DIR/row.pickle``), DDS over UDP on
the loopback interface only (:func:`maglev_bringup.run.launcher.udp_only`): a process killed while it
creates a Fast DDS shared-memory port leaves the port's semaphore taken, and later processes that open
it wait for ever.
"""

import argparse
import datetime
import os
import pickle
import subprocess
import sys
import tempfile

import yaml

from maglev_bringup.analysis.landing import landing
from maglev_bringup.analysis.wall_clock import realtime_stability
from maglev_bringup.compile.plan import SIMULATED_ROLES, Role
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.run.fault_injection import Fault
from maglev_bringup.run.hil import DRIVER, run_hil
from maglev_bringup.run.launcher import udp_only
from maglev_bringup.studies.bench import machine, write_section
from maglev_common.validation import ConfigError

RIGS = {'ball': 'config/scenarios/mota_ball_redesign.yaml', 'vehicle': 'config/scenarios/costa_realtime.yaml'}
STOPS_S = (0.2, 0.5, 2.0)
WATCH_S = 2.5           # the run goes on this long after the fault (the landing is in the log)
BEGIN, END = '<!-- fault campaign: begin -->', '<!-- fault campaign: end -->'
CASE_MODULE = 'maglev_bringup.studies.fault_campaign'     # run as a script, one case (main)


def faults(plan, composed, at_s):
    """``(label, run_hil options, scenario changes)`` of every fault of the campaign for ``plan``."""
    processes = ['container'] if composed else [DRIVER] + [n.name for n in plan.nodes
                                                           if n.role not in SIMULATED_ROLES]
    cases = [('no fault (the baseline)', {}, {})]
    for name in processes:
        cases.append((f'SIGKILL {name}', {'inject': Fault('kill', name, at_s)}, {}))
        for stop in STOPS_S:
            cases.append((f'SIGSTOP {name} {stop:g} s', {'inject': Fault('stop', name, at_s, stop)}, {}))
    if not composed:
        controller = plan.role(Role.CONTROLLER)[0].name
        cases.append((f'{controller} publishes NaN', {'inject': Fault('nan', controller, at_s)}, {}))
    channel = plan.role(Role.SENSOR)[0].parameters['channel_ids'][0]
    for kind in ('stuck', 'dropout'):
        cases.append((f'sensor {channel} {kind}', {}, {'sensor_faults': {channel: [{'time_s': at_s, 'kind': kind}]}}))
    cases.append(('device disconnects', {'faults': {'disconnect_after': at_s}}, {}))
    cases.append(('device goes silent', {'faults': {'silent_after': at_s}}, {}))
    return cases


def scenario_variant(path, changes, out):
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    data.update(changes)
    variant = os.path.join(out, 'scenario.yaml')
    with open(variant, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(data, stream)
    return variant


def fault_time(result, at_s):
    """When the fault acted, on the device log's clock: the injector's time, else (device and sensor
    faults, and the baseline's figures from the same instant) ``at_s`` into the device's stream."""
    if result.fault_at_s is not None:
        return result.fault_at_s
    return result.log['wall_s'][0] + at_s


def run_case(rig, composed, index, at_s, out):
    """Run case ``index`` of ``rig``'s campaign into ``out``; its row (rig, composed, label, failure,
    :class:`~maglev_bringup.analysis.landing.Landing` or None)."""
    plan = compile_scenario(RIGS[rig])
    label, options, changes = faults(plan, composed, at_s)[index]
    os.makedirs(out, exist_ok=True)
    scenario = scenario_variant(RIGS[rig], changes, out)
    try:
        result = run_hil(scenario, out, duration=at_s + WATCH_S, composed=composed, after_landing_s=1.0, **options)
    except ConfigError as error:      # a fault this rig's scenarios cannot state
        return rig, composed, label, f'not available: {error}', None
    if not result.log.get('wall_s'):
        return rig, composed, label, result.failure or 'no device log', None
    # What `maglev run --realtime` would report: the run's failure, else the verdict.
    stable, reason = realtime_stability(plan, result.log, result.landing_s, result.safe_states)
    failure = result.failure or ('' if stable else f'not levitating: {reason}')
    figures = landing(result.log, fault_time(result, at_s), plan.gap_stops,
                      plan.allocation().parameters['safe_volts'])
    return rig, composed, label, failure, figures


def measure(rigs, modes, at_s, quick, keep=None):
    """Every case in a process of its own (:func:`main`): a fault that takes the runner down with it
    is that case's row, not the end of the campaign."""
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        tmp = keep or scratch
        for rig in rigs:
            plan = compile_scenario(RIGS[rig])
            for composed in modes:
                cases = faults(plan, composed, at_s)
                indices = list(range(len(cases)))
                indices = indices[:4] + indices[-2:] if quick else indices
                for i in indices:
                    out = os.path.join(tmp, f'{rig}_{int(composed)}_{i}')
                    row_file = os.path.join(out, 'row.pickle')
                    done = subprocess.run([sys.executable, '-m', CASE_MODULE, '--case', rig, str(int(composed)),
                                           str(i), '--at', str(at_s), '--out', out], capture_output=True, text=True)
                    if done.returncode == 0 and os.path.exists(row_file):
                        with open(row_file, 'rb') as stream:
                            rows.append(pickle.load(stream))
                    else:
                        rows.append((rig, composed, cases[i][0],
                                     f'the runner died with status {done.returncode}: {done.stderr.strip()[-200:]}',
                                     None))
                    print(rows[-1], flush=True)
    return rows, {rig: compile_scenario(RIGS[rig]) for rig in rigs}


def _cell(text, width=240):
    text = (text or '').replace('|', '/').replace('\n', ' ')
    return text if len(text) <= width else text[:width - 3] + '...'


def table(rows, plans):
    lines = ['| rig | mode | fault | levitating before it | failure (as the run names it) | safe after [periods] | '
             'lowest gap [mm] | rail | on pads | touchdown [m/s] |', '|---|---|---|---|---|---|---|---|---|---|']
    for rig, composed, label, failure, f in rows:
        mode = 'composed' if composed else 'one process per node'
        if f is None:
            lines.append(f'| {rig} | {mode} | {label} | | {_cell(failure)} | | | | | |')
            continue
        rail = plans[rig].gap_stops[0]
        lines.append(f'| {rig} | {mode} | {label} | {"yes" if f.levitating_before else "**no**"} | '
                     f'{_cell(failure) or "**none**"} | '
                     f'{f.safe_after_periods if f.safe_after_periods is not None else "**never**"} | '
                     f'{f.lowest_gap * 1e3:.2f} (rail {rail * 1e3:g}) | {"**yes**" if f.reached_rail else "no"} | '
                     f'{"yes" if f.landed else "**no**"} | '
                     f'{f"{f.touchdown_speed:.3f}" if f.touchdown_speed is not None else ""} |')
    return '\n'.join(lines)


def command_fault_campaign(args):
    """``maglev fault-campaign``."""
    os.environ.update(udp_only())     # the cases' processes inherit it
    modes = {'composed': (True,), 'nodes': (False,), 'both': (False, True)}[args.mode]
    load = os.getloadavg()[0]
    rows, plans = measure(args.rig or sorted(RIGS), modes, args.at, args.quick, args.keep)
    section = (f'## Fault campaign ({datetime.date.today().isoformat()})\n\n'
               f'`maglev fault-campaign` on {machine()}, load average {load:.1f} at the start; each '
               f'fault {args.at:g} s after the first sample, the run watched for {WATCH_S:g} s after it, then '
               'the driver asked to land.\n\n' + table(rows, plans) + '\n')
    print(section)
    if args.write:
        write_section(args.write, section, BEGIN, END)
    return 0


def main(argv=None):
    """One case of the campaign in this process (what :func:`measure` runs): its row into ``OUT/row.pickle``."""
    parser = argparse.ArgumentParser(prog='python -m maglev_bringup.studies.fault_campaign',
                                     description='one case of maglev fault-campaign')
    parser.add_argument('--case', nargs=3, required=True, metavar=('RIG', 'COMPOSED', 'INDEX'),
                        help=f'rig ({", ".join(sorted(RIGS))}), 1 composed or 0 one process per node, the '
                             'index of the fault')
    parser.add_argument('--at', type=float, default=2.5, help='fault time after the first sample, s')
    parser.add_argument('--out', required=True, help='the case\'s run directory')
    args = parser.parse_args(argv)
    os.environ.update(udp_only())
    rig, composed, index = args.case
    if rig not in RIGS:
        parser.error(f'--case: no rig {rig!r} (choose from {", ".join(sorted(RIGS))})')
    row = run_case(rig, composed == '1', int(index), args.at, args.out)
    with open(os.path.join(args.out, 'row.pickle'), 'wb') as stream:
        pickle.dump(row, stream)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
