"""Loop timing on the wall clock: late commands and sensor-to-command latency of the hardware path.

Runs ``config/scenarios/costa_realtime.yaml`` (the seed-001 vehicle) through the device
emulator and ``serial_driver_node`` (``maglev_hardware.hil``, what ``maglev run --realtime``
does) at 200 Hz, 250 Hz (its own rate), 1 kHz and 5 kHz, composed and one process per node, for a
few seconds each, without a bag, and prints one markdown row per case (with whether the vehicle was
levitating over the whole closed-loop window, ``maglev_hardware.hil.realtime_stability``, and if not
why); ``--write BENCHMARKS.md`` replaces its section there.
A late command is one that did not reach the device before the next sample was due (the device
held the previous one); counted from the first to the last command in time (the loop closed).  The
latency is that of every command that arrived, late ones included.  About 2 minutes::

    source ./env.sh && python scripts/realtime_bench.py --write BENCHMARKS.md
"""

import argparse
import datetime
import os
import tempfile

import yaml

from maglev_bringup.bench import machine, write_section
from maglev_bringup.scenario import compile_scenario
from maglev_hardware.hil import realtime_stability, run_hil, summary

SCENARIO = 'config/scenarios/costa_realtime.yaml'
RATES_HZ = (200.0, 250.0, 1000.0, 5000.0)   # 250 Hz: the scenario's own rate
BEGIN, END = '<!-- realtime bench: begin -->', '<!-- realtime bench: end -->'


def measure(duration):
    """``[(rate, mode, timing summary, verdict)]``: the verdict is 'yes' or 'no: <why>'."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for rate in RATES_HZ:
            with open(SCENARIO, encoding='utf-8') as stream:
                spec = yaml.safe_load(stream)
            spec.update(control_rate_hz=rate, duration_s=duration)
            path = os.path.join(tmp, f'realtime_{rate:g}.yaml')
            with open(path, 'w', encoding='utf-8') as stream:
                yaml.safe_dump(spec, stream)
            for composed in (True, False):
                result = run_hil(path, os.path.join(tmp, f'{rate:g}_{composed}'), composed=composed)
                mode = 'composed' if composed else 'one process per node'
                stable, reason = realtime_stability(compile_scenario(path), result.log, result.landing_s,
                                                    result.safe_states)
                verdict = f'no: {result.failure}' if result.failure else 'yes' if stable else f'no: {reason}'
                rows.append((rate, mode, summary(result.log, result.landing_s), verdict))
                print(rows[-1], flush=True)
    return rows


def table(rows):
    lines = ['| rate | mode | samples | late commands | late rate | latency p50 [ms] | p99 [ms] | max [ms] '
             '| levitating |', '|---|---|---|---|---|---|---|---|---|']
    for rate, mode, s, verdict in rows:
        lines.append(f'| {rate / 1000:g} kHz | {mode} | {s["samples"]} | {s["late_commands"]} | '
                     f'{s["late_rate"]:.1%} | {s["latency_p50_s"] * 1e3:.2f} | {s["latency_p99_s"] * 1e3:.2f} | '
                     f'{s["latency_max_s"] * 1e3:.2f} | {verdict} |')
    return '\n'.join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=3.0, help='wall-clock seconds per case')
    parser.add_argument('--write', metavar='FILE', help='replace the section in FILE (BENCHMARKS.md)')
    args = parser.parse_args()
    rows = measure(args.duration)
    text = table(rows)
    print(text)
    if args.write:
        stamp = datetime.date.today().isoformat()
        write_section(args.write, f'## Wall-clock loop timing ({stamp})\n\n`python scripts/realtime_bench.py '
                      f'--duration {args.duration:g}` on {machine()}: `{SCENARIO}` through the device emulator '
                      f'and serial_driver_node (the path of `maglev run --realtime`).\n\n{text}\n', BEGIN, END)


if __name__ == '__main__':
    main()
