"""Wall-clock latency of a run split across two hosts, beside the same run on one host.

Two network namespaces joined by a veth pair (:mod:`maglev_bringup.studies.two_hosts`, root only) stand
in for the computer wired to the DAQ (the device emulator and ``serial_driver_node``) and the
control computer (measurement, controllers, allocation, the recorder): each sample crosses the
link twice (the sensor sample out, the coil command back).  For each scenario, ``--runs`` runs
of ``maglev run --realtime --composed`` on one host and as ``--nodes rig`` + ``--nodes control``,
each with its bag; the table gives the device's figures (late commands over the closed-loop
window, sensor-to-command latency p50/p99/max) and the verdict.  ``--write BENCHMARKS.md``
replaces its section there::

    source ./env.sh && maglev split-latency --write BENCHMARKS.md
"""

import datetime
import json
import os
import subprocess
import tempfile

from maglev_bringup.studies.bench import machine, write_section
from maglev_bringup.studies.two_hosts import run_split, two_hosts

SCENARIOS = ('config/scenarios/mota_ball_redesign.yaml', 'config/scenarios/costa_realtime.yaml')
BEGIN, END = '<!-- split latency: begin -->', '<!-- split latency: end -->'


def one_host(scenario, out):
    subprocess.run(['maglev', 'run', scenario, '--out', out, '--realtime', '--composed'], capture_output=True)
    with open(os.path.join(out, 'metrics.json'), encoding='utf-8') as stream:
        return json.load(stream)


def split(namespaces, scenario, out):
    run_split(namespaces, scenario, out, ['--realtime', '--composed'])
    with open(os.path.join(out, 'control', 'metrics.json'), encoding='utf-8') as stream:
        return json.load(stream)


def measure(runs):
    rows = []
    with tempfile.TemporaryDirectory() as tmp, two_hosts() as namespaces:
        for scenario in SCENARIOS:
            name = os.path.splitext(os.path.basename(scenario))[0]
            for i in range(runs):
                for mode, run in (('one host', lambda out: one_host(scenario, out)),
                                  ('two hosts (veth)', lambda out: split(namespaces, scenario, out))):
                    metrics = run(os.path.join(tmp, f'{name}_{mode[:3]}_{i}'))
                    rows.append((name, metrics['control_rate_hz'], mode, i + 1, metrics))
                    t = metrics['timing']
                    print(name, mode, i + 1, f"late {t['late_rate']:.2%} p99 {t['latency_p99_s'] * 1e3:.2f} ms",
                          metrics['stable'], metrics['failure'], flush=True)
    return rows


def table(rows):
    lines = ['| scenario | rate [Hz] | hosts | run | samples | late | latency p50 [ms] | p99 [ms] | max [ms] | '
             'levitating | record complete |', '|---|---|---|---|---|---|---|---|---|---|---|']
    for name, rate, mode, i, m in rows:
        t = m['timing']
        complete = not m['failure'] or m['failure'].startswith('not levitating')
        lines.append(f"| {name} | {rate:g} | {mode} | {i} | {t['samples']} | {t['late_rate']:.1%} | "
                     f"{t['latency_p50_s'] * 1e3:.2f} | {t['latency_p99_s'] * 1e3:.2f} | "
                     f"{t['latency_max_s'] * 1e3:.1f} | {'yes' if m['stable'] else '**no**'} | "
                     f"{'yes' if complete else '**no**: ' + m['failure']} |")
    return '\n'.join(lines)


def command_split_latency(args):
    """``maglev split-latency``."""
    load = os.getloadavg()[0]
    rows = measure(args.runs)
    section = (f'### Wall clock across two hosts ({datetime.date.today().isoformat()})\n\n'
               f'`maglev split-latency --runs {args.runs}` on {machine()}: composed, bag recorded, '
               'the two hosts two network namespaces joined by a veth pair (DDS over UDP); load average '
               f'{load:.1f} at the start.\n\n'
               f'{table(rows)}\n')
    print(section)
    if args.write:
        write_section(args.write, section, BEGIN, END)
    return 0
