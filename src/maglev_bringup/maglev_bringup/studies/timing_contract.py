"""The timing contract on the wall clock: missed deadlines, latency, levitation and the lockstep twin.

For each case (a rig's scenario, a rate, composed or one process per node), ``--runs`` runs of
``maglev run --realtime`` with the bag recorded, one after another: per run the missed deadlines
over the closed-loop window, the sensor-to-command latency, the whole-window verdict and, with
``actuation: next_tick``, how the record compares with its lockstep twin through the device
(metrics.json ``twin``: equal, or the sample at which it parts and the first missed deadline).
``--write BENCHMARKS.md`` replaces its section there::

    source ./env.sh && maglev timing-contract --runs 5 --write BENCHMARKS.md
"""

import datetime
import json
import os
import subprocess
import tempfile

from maglev_bringup.studies.bench import machine, write_section

#: (scenario, --set overrides, composed)
CASES = (
    ('costa_realtime', [], True),
    ('costa_realtime', [], False),
    ('costa_realtime', ['control_rate_hz=400'], False),
    ('costa_realtime', ['control_rate_hz=1000'], True),
    ('costa_realtime', ['control_rate_hz=1000'], False),
    ('mota_ball_redesign', [], True),
    ('mota_ball_redesign', [], False),
    ('dasilva_plate_decoupled', [], True),
    ('dasilva_plate_decoupled', [], False),
)
BEGIN, END = '<!-- timing contract: begin -->', '<!-- timing contract: end -->'


def run_once(scenario, overrides, composed, out):
    """metrics.json of one ``maglev run --realtime`` (``failure`` set by the run if it failed)."""
    command = ['maglev', 'run', f'config/scenarios/{scenario}.yaml', '--out', out, '--realtime']
    command += ['--composed'] if composed else []
    for override in overrides:
        command += ['--set', override]
    subprocess.run(command, capture_output=True, check=False)
    with open(os.path.join(out, 'metrics.json'), encoding='utf-8') as stream:
        return json.load(stream)


def measure(runs, cases=CASES):
    """Rows ``(scenario, rate, actuation, mode, run, metrics)``."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for c, (scenario, overrides, composed) in enumerate(cases):
            mode = 'composed' if composed else 'one process per node'
            for i in range(runs):
                metrics = run_once(scenario, overrides, composed, os.path.join(tmp, f'{c}_{i}'))
                rows.append((scenario, metrics['control_rate_hz'], metrics.get('actuation'), mode, i + 1, metrics))
                t = metrics['timing']
                print(scenario, metrics['control_rate_hz'], mode, i + 1, f"missed {t['missed_rate']:.2%}",
                      metrics['stable'], (metrics.get('twin') or {}).get('summary', ''), metrics['failure'],
                      flush=True)
    return rows


def _twin(metrics):
    twin = metrics.get('twin')
    if not twin:
        return '-'
    if twin['equal']:
        return f"equal ({twin['samples']} samples)"
    missed = twin['first_missed_deadline']
    return f"parts at {twin['parted_at']} (first miss {'none' if missed is None else missed})"


def table(rows):
    """Markdown: one line per run."""
    lines = ['| scenario | rate [Hz] | actuation | mode | run | samples | missed deadlines | latency p50 [ms] | '
             'p99 [ms] | levitating (whole window) | lockstep twin |', '|---|---|---|---|---|---|---|---|---|---|---|']
    for scenario, rate, actuation, mode, i, m in rows:
        t = m['timing']
        missed = f"{t['late_commands']} ({t['missed_rate']:.1%})" if t['samples'] else '-'
        verdict = 'yes' if m['stable'] else f"**no**: {m['failure'] or m['stability']}"
        lines.append(f"| {scenario} | {rate:g} | {actuation} | {mode} | {i} | {t['samples']} | {missed} | "
                     f"{t['latency_p50_s'] * 1e3:.2f} | {t['latency_p99_s'] * 1e3:.2f} | {verdict} | {_twin(m)} |")
    return '\n'.join(lines)


def _holds_contract(metrics):
    """The record is its lockstep twin's until the first missed deadline (then parts two samples on)."""
    twin = metrics.get('twin')
    if not twin:
        return None
    missed = twin['first_missed_deadline']
    return twin['equal'] if missed is None else twin['equal'] or twin['parted_at'] == missed + 2


def summary(rows):
    """Markdown: per case, the runs levitating, their missed-deadline rates (min-max) and how many kept to
    the lockstep twin (equal throughout, or until two samples after the first missed deadline)."""
    cases = {}
    for scenario, rate, actuation, mode, _, m in rows:
        cases.setdefault((scenario, rate, actuation, mode), []).append(m)
    lines = ['| scenario | rate [Hz] | actuation | mode | levitating | missed deadlines of the levitating runs, '
             'min-max | twin: equal until the first miss + 2 | twin: equal throughout |',
             '|---|---|---|---|---|---|---|---|']
    for (scenario, rate, actuation, mode), runs in cases.items():
        held = [m for m in runs if m['stable']]
        rates = [m['timing']['missed_rate'] for m in held]
        spread = f'{min(rates):.1%}-{max(rates):.1%}' if rates else '-'
        kept = [_holds_contract(m) for m in held]
        contract = '-' if actuation != 'next_tick' or not held else f'{sum(bool(k) for k in kept)} of {len(held)}'
        equal = '-' if actuation != 'next_tick' or not held else \
            f'{sum(bool((m.get("twin") or {}).get("equal")) for m in held)} of {len(held)}'
        lines.append(f'| {scenario} | {rate:g} | {actuation} | {mode} | {len(held)} of {len(runs)} | {spread} | '
                     f'{contract} | {equal} |')
    return '\n'.join(lines)


def command_timing_contract(args):
    """``maglev timing-contract``."""
    load = os.getloadavg()[0]
    rows = measure(args.runs)
    section = (f'### The timing contract on the wall clock ({datetime.date.today().isoformat()})\n\n'
               f'`maglev timing-contract --runs {args.runs}` on {machine()}: `maglev run --realtime`, '
               f'bag recorded, runs one after another; load average {load:.1f} at the start.\n\n'
               f'{summary(rows)}\n\nEvery run:\n\n{table(rows)}\n')
    print(section)
    if args.write:
        write_section(args.write, section, BEGIN, END)
    return 0
