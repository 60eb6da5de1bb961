"""Lockstep runs on a busy machine: every sample recorded, and the same numbers in every mode.

Runs each scenario ``--runs`` times composed and ``--runs`` times one process per node, with as
many busy-loop processes beside them as ``--busy`` (default 2, the cores of the reference
machine), plus once ``--no-ros``, all through ``maglev run`` with a bag, as a user would.  For
each run: whether it completed with a complete record (metrics.json ``failure`` empty, every
topic's ``recorded`` equal to its ``published``), the samples in the bag's truth, the wall time
and whether its metrics (``stable``, ``samples``, every signal's figures) are identical to the
no-ROS run's.  ``--write docs/reliability.md`` replaces its section there.  About 45 minutes
for the two default scenarios, five runs each::

    source ./env.sh && maglev lockstep-under-load --write docs/reliability.md
"""

import datetime
import json
import os
import subprocess
import sys
import tempfile

from maglev_bringup.studies.bench import machine, write_section

SCENARIOS = ('config/scenarios/costa_sensor_offset.yaml', 'config/scenarios/costa_heave_step.yaml')
MODES = {'composed': ['--composed'], 'one process per node': [], 'no-ros': ['--no-ros']}
BEGIN, END = '<!-- lockstep under load: begin -->', '<!-- lockstep under load: end -->'


def run(scenario, mode, out):
    """metrics.json of one ``maglev run`` (and its exit status)."""
    done = subprocess.run(['maglev', 'run', scenario, '--out', out, *MODES[mode]], capture_output=True, text=True)
    with open(os.path.join(out, 'metrics.json'), encoding='utf-8') as stream:
        return done.returncode, json.load(stream)


def verdict(code, metrics, reference):
    complete = code == 0 and not metrics['failure'] and all(
        entry['recorded'] == entry['published'] for entry in (metrics.get('messages') or {}).values())
    same = all(metrics[key] == reference[key] for key in ('stable', 'stability', 'samples', 'signals'))
    return complete, same


def measure(scenarios, runs, busy):
    rows = []
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(busy)]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for scenario in scenarios:
                name = os.path.splitext(os.path.basename(scenario))[0]
                _, reference = run(scenario, 'no-ros', os.path.join(tmp, f'{name}_no-ros'))
                rows.append((name, 'no-ros', 1, reference['samples'], reference['wall_time_s'], True, True))
                for mode in ('composed', 'one process per node'):
                    for i in range(runs):
                        code, metrics = run(scenario, mode, os.path.join(tmp, f'{name}_{mode}_{i}'))
                        complete, same = verdict(code, metrics, reference)
                        rows.append((name, mode, i + 1, metrics['samples'], metrics['wall_time_s'], complete, same))
                        print(rows[-1], metrics['failure'], flush=True)
    finally:
        for hog in hogs:
            hog.kill()
    return rows


def table(rows):
    lines = ['| scenario | mode | run | samples | wall [s] | record complete | metrics = no-ROS |',
             '|---|---|---|---|---|---|---|']
    for name, mode, i, samples, wall, complete, same in rows:
        lines.append(f'| {name} | {mode} | {i} | {samples} | {wall:.1f} | {"yes" if complete else "**no**"} | '
                     f'{"yes" if same else "**no**"} |')
    return '\n'.join(lines)


def command_lockstep_under_load(args):
    """``maglev lockstep-under-load``."""
    rows = measure(args.scenario or SCENARIOS, args.runs, args.busy)
    text = table(rows)
    print(text)
    if args.write:
        stamp = datetime.date.today().isoformat()
        write_section(args.write, f'## Lockstep runs under load ({stamp})\n\n`maglev lockstep-under-load '
                      f'--runs {args.runs} --busy {args.busy}` on {machine()}, {args.busy} busy-loop processes '
                      f'beside every run, each run with its bag.\n\n{text}\n', BEGIN, END)
    return 0
