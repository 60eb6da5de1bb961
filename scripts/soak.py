"""Long runs on the wall clock: memory, latency and late rate over time, nothing lost.

The ball at 100 Hz and the vehicle at 500 Hz (costa_realtime) through the emulated device, composed, each for
``--minutes`` (default 30) with its bag (:func:`maglev_bringup.studies.soak.soak`): resident memory of
every process, the bag's size, the late-command rate and the latency p99 sampled every minute,
the slope of each, and the record's completeness (published = recorded on every topic).
A probe beside each run counts the machine's own pauses (:mod:`maglev_bringup.run.pause_probe`) against
the watchdogs; ``--watchdog-ms`` widens the driver's and the device's watchdogs (default 30, as
shipped) for a machine whose pauses exceed them, and the table says so.  ``--write
docs/reliability.md`` replaces its section there::

    source ./env.sh && python scripts/soak.py --write docs/reliability.md
"""

import argparse
import datetime
import os
import tempfile

from maglev_bringup.device.device import WATCHDOG_S
from maglev_bringup.studies.bench import machine, write_section
from maglev_bringup.studies.soak import slopes, soak

SCENARIOS = ('config/scenarios/mota_ball_redesign.yaml', 'config/scenarios/costa_realtime.yaml')
BEGIN, END = '<!-- soak: begin -->', '<!-- soak: end -->'
DEFAULT_WATCHDOG_MS = WATCHDOG_S * 1e3


def pauses_cell(r):
    """The machine's pauses over the watchdogs: how many, the longest, and the probe's scheduling."""
    if r.probe_fifo is None:
        return f'no probe log ({r.probe_problem})'
    longest = max((p.length_s for p in r.pauses), default=0.0)
    policy = 'SCHED_FIFO' if r.probe_fifo else 'default policy'
    limits = sorted({DEFAULT_WATCHDOG_MS * 1e-3, r.watchdog_s})
    counts = ', '.join(f'{sum(p.length_s > limit for p in r.pauses)} over {limit * 1e3:g} ms' for limit in limits)
    return f'{counts}, longest {longest * 1e3:.0f} ms ({policy})'


def section(results, minutes, load, watchdog_ms):
    flag = '' if watchdog_ms == DEFAULT_WATCHDOG_MS else f' --watchdog-ms {watchdog_ms:g}'
    lines = [f'## Long runs ({datetime.date.today().isoformat()})', '',
             f'`python scripts/soak.py --minutes {minutes:g}{flag}` on {machine()}, load average {load:.1f} at the '
             'start; composed, through the emulated device, bag recorded, the driver\'s and the device\'s watchdogs '
             f'at {watchdog_ms:g} ms; slopes are least-squares fits per minute after the first minute. The machine\'s '
             'pauses are the gaps of a sleeping probe beside the run (`maglev_bringup.run.pause_probe`).', '',
             '| scenario | rate [Hz] | minutes | record | lost | levitating | late (first / last minute) | '
             'p99 [ms] (first / last) | late slope [/min] | p99 slope [ms/min] | bag [MB] | bag B/msg | '
             'machine pauses |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    def ends(series, form):
        return f'{form.format(series[0])} / {form.format(series[-1])}' if series else '-'
    for r in results:
        s = slopes(r)
        cause = f' ({r.safe_state_cause})' if r.safe_state_cause else ''
        lines.append(f"| {r.scenario} | {r.rate_hz:g} | {r.duration_s / 60:g} | "
                     f"{'complete' if not r.failure else r.failure[:240] + cause} | {r.lost} | "
                     f"{'yes' if r.stable else '**no**: ' + r.stability[:240]} | "
                     f"{ends(r.late_rate, '{:.2%}')} | {ends(r.latency_p99_ms, '{:.2f}')} | {s['late rate']:.2e} | "
                     f"{s['latency p99']:.3f} | {r.bag_mb[-1] if r.bag_mb else float('nan'):.1f} | "
                     f"{r.bag_bytes_per_message:.0f} | {pauses_cell(r)} |")
    lines += ['', '| scenario | process | RSS first [MB] | RSS last [MB] | slope [MB/min] |', '|---|---|---|---|---|']
    for r in results:
        s = slopes(r)
        for name, values in sorted(r.rss_mb.items()):
            lines.append(f'| {r.scenario} | {name} | {values[0]:.0f} | {values[-1]:.0f} | {s["rss " + name]:.2f} |')
    return '\n'.join(lines) + '\n'


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--minutes', type=float, default=30.0)
    parser.add_argument('--scenario', action='append', help='scenario file (default: the ball and the vehicle)')
    parser.add_argument('--watchdog-ms', type=float, default=DEFAULT_WATCHDOG_MS,
                        help=f'the driver\'s and the device\'s watchdogs, ms (default {DEFAULT_WATCHDOG_MS:g}, as shipped)')
    parser.add_argument('--write', metavar='FILE', help='replace the section in FILE (docs/reliability.md)')
    args = parser.parse_args()
    if not 0.1 <= args.watchdog_ms <= 60_000:
        parser.error(f'--watchdog-ms must be within [0.1, 60000] ms, got {args.watchdog_ms:g}')
    load = os.getloadavg()[0]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, scenario in enumerate(args.scenario or SCENARIOS):
            results.append(soak(scenario, args.minutes * 60.0, os.path.join(tmp, str(i)),
                                watchdog_s=args.watchdog_ms * 1e-3))
            r = results[-1]
            print(r.scenario, r.failure, r.stable, r.safe_state_cause, pauses_cell(r), slopes(r), flush=True)
    text = section(results, args.minutes, load, args.watchdog_ms)
    print(text)
    if args.write:
        write_section(args.write, text, BEGIN, END)


if __name__ == '__main__':
    main()
