"""Long wall-clock runs: resident memory, latency and late rate minute by minute, nothing lost.

:func:`soak` runs a scenario for ``duration_s`` of wall clock through the emulated device
(:func:`maglev_bringup.run.hil.run_hil`, the bag recorded), and every ``every_s`` samples the
resident memory of each process of the run (the runner, the graph's processes: composed, the
container, which holds the recorder; the device emulator) and the bag's size on disk.  After the run the device log gives, per
interval, the late-command rate and the latency p99.  :func:`slopes` fits a line to each series
(least squares, per minute), the figures that show drift.

The device emulator keeps its whole per-sample log in memory (it writes it when it stops), so its
memory grows by design, about 0.2 kB a sample; every other process should stay flat.

A :class:`~maglev_bringup.run.pause_probe.PauseProbe` runs beside the whole soak: the machine's own
pauses (every process stopped at once, as a virtual machine's hypervisor does), counted against
the watchdogs, and, if the run ended in a safe state, whether the machine paused just before it
(:attr:`Soak.safe_state_cause`).  ``watchdog_s`` sets the driver's and the device's watchdogs
(default 30 ms, as shipped): a soak measures drift and losses, and on a machine whose pauses
exceed the watchdogs it can be run with wider ones, which its table then states.

``maglev soak`` (:func:`command_soak`) runs the ball at 100 Hz and the vehicle at 500 Hz
(``costa_realtime``), composed, each for ``--minutes`` (default 30) with its bag, and tabulates
every run: the record's completeness (published = recorded on every topic), the late rate and
latency p99 of the first and last minute and their slopes, the bag, the machine's pauses against the
watchdogs, and every process's resident memory and its slope.  ``--watchdog-ms`` widens the driver's
and the device's watchdogs (default 30, as shipped) for a machine whose pauses exceed them, and the
table says so.  ``--write docs/reliability.md`` replaces its section there::

    source ./env.sh && maglev soak --write docs/reliability.md
"""

import datetime
import os
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import psutil
import yaml

from maglev_bringup.analysis.wall_clock import closed_loop_window, realtime_stability
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.device.device import WATCHDOG_S
from maglev_bringup.run.hil import run_hil
from maglev_bringup.run.pause_probe import PauseProbe
from maglev_bringup.studies.bench import machine, write_section

PAUSE_WINDOW_S = 0.5    # a machine pause ending this long before the first safe state is its cause
SCENARIOS = ('config/scenarios/mota_ball_redesign.yaml', 'config/scenarios/costa_realtime.yaml')
BEGIN, END = '<!-- soak: begin -->', '<!-- soak: end -->'
DEFAULT_WATCHDOG_MS = WATCHDOG_S * 1e3


@dataclass
class Soak:
    """What a :func:`soak` run measured."""

    scenario: str
    rate_hz: float
    duration_s: float
    minutes: list = field(default_factory=list)        # the sampling times, min from the first sample
    rss_mb: dict = field(default_factory=dict)         # {process: [MB at each sampling time]}
    bag_mb: list = field(default_factory=list)         # the bag's size at each sampling time
    late_rate: list = field(default_factory=list)      # per interval (the closed-loop window's ticks)
    latency_p99_ms: list = field(default_factory=list)
    failure: str = ''
    stable: bool = False
    stability: str = ''
    messages: dict = field(default_factory=dict)       # {topic: {published, recorded, ...}}
    lost: int = 0                                      # published - recorded, over every topic
    bag_bytes_per_message: float = float('nan')
    watchdog_s: float = WATCHDOG_S                     # the driver's and the device's watchdogs
    probe_fifo: bool = None                            # the pause probe ran under SCHED_FIFO (None: no probe log)
    probe_problem: str = ''                            # why there is no probe log, if there is none
    pauses: list = field(default_factory=list)         # the machine's pauses while the device streamed (Pause)
    safe_state_cause: str = ''                         # what the probe saw before the first safe state, if any


def _process_name(process):
    """A short name of a process of the run: its console script or node."""
    try:
        cmdline = process.cmdline()
    except psutil.Error:
        return None
    for part in cmdline:
        base = os.path.basename(part)
        if base in ('container', 'device_emulator') or base.endswith('_node'):
            return base
    return None


def _sample_memory(runner, names):
    """{name: RSS MB} of the runner and its children (by :func:`_process_name`)."""
    out = {'runner': runner.memory_info().rss / 1e6}
    for child in runner.children(recursive=True):
        name = _process_name(child)
        if name is not None:
            try:
                out[name] = out.get(name, 0.0) + child.memory_info().rss / 1e6
            except psutil.Error:
                pass
    names.update(out)
    return out


def _bag_size_mb(path):
    if not os.path.isdir(path):
        return 0.0
    return sum(os.path.getsize(os.path.join(path, f)) for f in os.listdir(path)) / 1e6


def _per_interval(log, landing_s, every_s):
    """(late rate, latency p99 ms) per ``every_s`` of the device's stream, over the closed-loop window."""
    first, last = closed_loop_window(log, landing_s)
    wall = np.asarray(log['wall_s'][first:last + 1], dtype=float)
    late = np.asarray(log['late'][first - 1:last], dtype=bool)
    latency = np.asarray(log['latency_s'], dtype=float)
    bins = ((wall - wall[0]) // every_s).astype(int)
    rates, p99 = [], []
    # The latencies are of the commands that arrived, in order; those of the window are spread over
    # its intervals in proportion (a command per tick, late ones included).
    edges = np.searchsorted(bins, np.arange(bins[-1] + 2))
    scale = latency.size / max(bins.size, 1)
    for a, b in zip(edges[:-1], edges[1:]):
        rates.append(float(late[a:b].mean()) if b > a else float('nan'))
        chunk = latency[int(a * scale):int(b * scale)]
        p99.append(float(np.percentile(chunk, 99) * 1e3) if chunk.size else float('nan'))
    return rates, p99


def soak(scenario, duration_s, out_dir, every_s=60.0, composed=True, watchdog_s=None):
    """Run ``scenario`` (path) for ``duration_s`` s of wall clock, the watchdogs at ``watchdog_s`` (s; None:
    the shipped 30 ms); returns a :class:`Soak`."""
    with open(scenario, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    data['duration_s'] = float(duration_s)
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, 'scenario.yaml')
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(data, stream)
    plan = compile_scenario(path)
    result = Soak(scenario=plan.scenario, rate_hz=plan.control_rate_hz, duration_s=float(duration_s),
                  watchdog_s=WATCHDOG_S if watchdog_s is None else float(watchdog_s))
    bag_path = os.path.join(out_dir, 'bag')
    runner, names, samples, done = psutil.Process(), {}, [], threading.Event()

    def sampler():
        start = time.monotonic()
        while not done.wait(timeout=max(0.0, start + len(samples) * every_s - time.monotonic())):
            samples.append((time.monotonic() - start, _sample_memory(runner, names), _bag_size_mb(bag_path)))
    thread = threading.Thread(target=sampler, name='soak_sampler', daemon=True)
    thread.start()
    try:
        with PauseProbe(os.path.join(out_dir, 'pauses.json')) as probe:
            run = run_hil(path, out_dir, composed=composed, bag_path=bag_path, watchdog_s=watchdog_s)
    finally:
        done.set()
        thread.join()
    result.minutes = [t / 60.0 for t, _, _ in samples]
    result.rss_mb = {name: [s.get(name, float('nan')) for _, s, _ in samples] for name in names}
    result.bag_mb = [b for _, _, b in samples]
    result.failure, result.messages = run.failure, run.messages
    result.lost = sum((m['published'] or 0) - m['recorded'] for m in run.messages.values())
    recorded = sum(m['recorded'] for m in run.messages.values())
    if recorded:
        result.bag_bytes_per_message = _bag_size_mb(bag_path) * 1e6 / recorded
    if run.log.get('wall_s'):
        result.stable, result.stability = realtime_stability(plan, run.log, run.landing_s, run.safe_states)
        result.late_rate, result.latency_p99_ms = _per_interval(run.log, run.landing_s, every_s)
    if not result.stable and not result.failure:     # as `maglev run --realtime` reports it
        result.failure = f'not levitating: {result.stability or "no device log"}'
    _machine_pauses(result, probe, run)
    return result


def _machine_pauses(result, probe, run):
    """The probe's pauses over the device's stream into ``result``, and what it saw before the first safe state."""
    if probe.log is None:
        result.probe_problem = probe.problem
        return
    result.probe_fifo = probe.log.fifo
    wall = run.log.get('wall_s') or [float('inf')]
    result.pauses = probe.log.overlapping(wall[0], wall[-1])
    safe_at = run.first_safe_state_s
    if safe_at is None:
        return
    before = probe.log.overlapping(safe_at - PAUSE_WINDOW_S, safe_at)
    if before:
        worst = max(before, key=lambda p: p.length_s)
        result.safe_state_cause = (f'the machine paused for {worst.length_s * 1e3:.0f} ms, '
                                   f'{(safe_at - worst.end_s) * 1e3:.0f} ms before the safe state was reported')
    else:
        result.safe_state_cause = (f'no machine pause over {probe.log.threshold_s * 1e3:.0f} ms in the '
                                   f'{PAUSE_WINDOW_S:g} s before it: the run\'s own')


def slopes(result, start_up=1):
    """Least-squares slope per minute of every series of ``result``, skipping its first ``start_up``
    samples of the memory and bag series (start-up): ``{series: slope}`` (MB/min, rate/min, ms/min)."""
    def fit(x, y):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        keep = np.isfinite(y)
        return float(np.polyfit(x[keep], y[keep], 1)[0]) if keep.sum() >= 2 else float('nan')
    minutes = result.minutes[start_up:]
    out = {f'rss {name}': fit(minutes, values[start_up:]) for name, values in result.rss_mb.items()}
    out['bag'] = fit(minutes, result.bag_mb[start_up:])
    intervals = np.arange(len(result.late_rate)) * (result.minutes[1] - result.minutes[0] if len(result.minutes) > 1
                                                    else 1.0)
    out['late rate'] = fit(intervals, result.late_rate)
    out['latency p99'] = fit(intervals, result.latency_p99_ms)
    return out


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
             f'`maglev soak --minutes {minutes:g}{flag}` on {machine()}, load average {load:.1f} at the '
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


def command_soak(args):
    """``maglev soak``."""
    watchdog_ms = DEFAULT_WATCHDOG_MS if args.watchdog_ms is None else args.watchdog_ms
    if not 0.1 <= watchdog_ms <= 60_000:
        print(f'maglev soak: --watchdog-ms must be within [0.1, 60000] ms, got {watchdog_ms:g}', file=sys.stderr)
        return 2
    load = os.getloadavg()[0]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, scenario in enumerate(args.scenario or SCENARIOS):
            results.append(soak(scenario, args.minutes * 60.0, os.path.join(tmp, str(i)),
                                watchdog_s=watchdog_ms * 1e-3))
            r = results[-1]
            print(r.scenario, r.failure, r.stable, r.safe_state_cause, pauses_cell(r), slopes(r), flush=True)
    text = section(results, args.minutes, load, watchdog_ms)
    print(text)
    if args.write:
        write_section(args.write, text, BEGIN, END)
    return 0
