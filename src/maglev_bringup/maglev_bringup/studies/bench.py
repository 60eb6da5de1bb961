"""``maglev bench``: what one lockstep sample costs, graph against the no-ROS floor.

Runs ``costa_sensor_offset`` at 1 kHz and 5 kHz, first as the no-ROS closed
loop (the same Python models in one loop: the floor), then as the node graph
composed in one process and with one process per node, and prints samples per second, the real-time factor
and the ratio to the floor, then the cost of every callback in a composed run.  The graph figures time the
lockstep loop only, from its first closing (the runner holds sample 0 on every topic: every stage has
answered it, so the answer to sample 0 and the truth of sample 1 are on their way) to the arrival of the
last truth sample (process start-up and shut-down excluded): ``samples - 2`` control periods.

Beside each graph mode, the same process shape with no physics (:mod:`maglev_bringup.studies.shape_bench`: the
graph's nodes exchanging its messages in lockstep, computing nothing; ten processes, or the nine nodes and
the monitor in one) bounds what that mode can reach on the machine.

``--end-to-end`` adds what a user waits for: the shipped ``costa_sensor_offset`` (1 kHz, 6 s) and
``costa_heave_step`` (5 kHz, 5 s) through ``maglev run``'s own path (:func:`~maglev_bringup.run.runs.run_scenario`)
in all three modes with the bag recorded, timed from the command's start to metrics.json, with the
start-up (to the loop's first closing: sample 0 answered by every stage) beside it.

``--realtime`` adds the wall-clock table: ``costa_realtime`` (the vehicle) through the device emulator
and ``serial_driver_node`` (what ``maglev run --realtime`` does) at 250 Hz, 500 Hz (its own rate),
1 kHz and 5 kHz, composed and one process per node, bag recorded, with the late commands, the
sensor-to-command latency and whether the vehicle levitated over the whole run
(:func:`~maglev_bringup.analysis.wall_clock.realtime_stability`, and if not why).  A late command is one that did
not reach the device before the next sample was due (the device held the previous one), counted
from the first to the last command; the latency is that of every command that arrived.
"""

import datetime
import json
import os
import platform
import tempfile
import time

import yaml

from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.run.graph import run_graph
from maglev_bringup.share import config_dir
from maglev_bringup.simulate.closed_loop import ClosedLoop

from . import shape_bench

BENCH_SCENARIO = 'costa_sensor_offset'
#: The process shapes without physics (maglev_bringup.studies.shape_bench) and the graph rows each bounds.
BOUNDS = {'no physics, composed (bound)': ('graph, composed (one process)', True),
          'no physics, one process per node (bound)': ('graph, one process per node', False)}


def _shipped_spec(name, rate, duration):
    """The shipped scenario ``name`` as a mapping, at ``rate`` Hz for ``duration`` s."""
    with open(os.path.join(config_dir(), 'scenarios', f'{name}.yaml'), encoding='utf-8') as f:
        spec = yaml.safe_load(f)
    spec.update(control_rate_hz=float(rate), duration_s=float(duration))
    return spec


def _plan(rate, duration):
    spec = _shipped_spec(BENCH_SCENARIO, rate, duration)
    spec['disturbances']['gap_offset']['gap_4'][0]['time_s'] = min(2.0, duration / 2)
    spec['metrics'] = {'rms': {'time_s': min(2.0, duration / 2)}}
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        yaml.safe_dump(spec, f)
    try:
        return compile_scenario(f.name)
    finally:
        os.unlink(f.name)


def measure(rates=(1000.0, 5000.0), duration=1.0, out_dir=None):
    """Rows of ``(mode, rate, samples, loop seconds, samples/s, real-time factor)``; a graph row counts
    the ``samples - 2`` periods from the loop's first closing to its last truth sample."""
    rows = []
    # The no-physics shapes compute nothing, so their rate does not enter: measured once, shown at each rate.
    bounds = {label: shape_bench.measure('lean', composed) for label, (_, composed) in BOUNDS.items()}
    for rate in rates:
        plan = _plan(rate, duration)
        start = time.perf_counter()
        samples = len(ClosedLoop(plan).run().complete_samples())
        floor = time.perf_counter() - start
        rows.append(('no-ROS closed loop', rate, samples, floor))
        for mode, composed in (('graph, composed (one process)', True),
                               ('graph, one process per node', False)):
            with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
                result = run_graph(plan, tmp, composed=composed)
            if not result.completed or result.loop_wall_time_s <= 0.0:
                raise RuntimeError(f'{mode} at {rate:g} Hz failed: {result.failure or "fewer than two samples"}')
            rows.append((mode, rate, len(result.record.complete_samples()) - 2, result.loop_wall_time_s))
        for label, bound in bounds.items():
            rows.append((label, rate, shape_bench.SAMPLES - 1, (shape_bench.SAMPLES - 1) / bound))
    return [(mode, rate, n, wall, n / wall, n / rate / wall) for mode, rate, n, wall in rows]


def callback_costs(rate=1000.0, duration=1.0, out_dir=None):
    """Per-callback cost of a composed run: rows ``(node <- topic, calls, us per call, us per sample)``."""
    plan = _plan(rate, duration)
    with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
        profile_dir = os.path.join(tmp, 'profile')
        os.makedirs(profile_dir)
        previous = os.environ.get('MAGLEV_PROFILE_DIR')
        os.environ['MAGLEV_PROFILE_DIR'] = profile_dir
        try:
            result = run_graph(plan, tmp, composed=True)
        finally:
            if previous is None:
                del os.environ['MAGLEV_PROFILE_DIR']
            else:
                os.environ['MAGLEV_PROFILE_DIR'] = previous
        totals = {}
        for name in os.listdir(profile_dir):
            with open(os.path.join(profile_dir, name), encoding='utf-8') as f:
                for key, (calls, seconds) in json.load(f).items():
                    entry = totals.setdefault(key, [0, 0.0])
                    entry[0] += calls
                    entry[1] += seconds
    samples = max(len(result.record.complete_samples()) - 2, 1)
    rows = [(key, calls, 1e6 * seconds / max(calls, 1), 1e6 * seconds / samples)
            for key, (calls, seconds) in totals.items()]
    rows.sort(key=lambda row: -row[3])
    loop_us = 1e6 * result.loop_wall_time_s / samples
    return rows, loop_us


def format_costs(rows, loop_us):
    """Markdown table of :func:`callback_costs`."""
    lines = ['| callback (node <- topic) | calls | us per call | us per sample |', '|---|---|---|---|']
    lines += [f'| {key} | {calls} | {per_call:.1f} | {per_sample:.1f} |' for key, calls, per_call, per_sample in rows]
    inside = sum(row[3] for row in rows)
    lines.append(f'| **all callbacks** | | | **{inside:.0f}** |')
    lines.append(f'| wait, take and serialisation outside the callbacks | | | {loop_us - inside:.0f} |')
    lines.append(f'| **one lockstep sample (loop wall time)** | | | **{loop_us:.0f}** |')
    return '\n'.join(lines)


def format_table(rows):
    """Markdown table with the ratio of each graph row to the floor at the same rate, and to the process
    shape without physics it runs in (:data:`BOUNDS`)."""
    floor = {rate: per_s for mode, rate, _, _, per_s, _ in rows if mode.startswith('no-ROS')}
    bound = {(BOUNDS[mode][0], rate): per_s for mode, rate, _, _, per_s, _ in rows if mode in BOUNDS}
    lines = ['| mode | rate | samples | loop wall [s] | samples/s | real-time factor | cost vs floor | '
             'cost vs bound |', '|---|---|---|---|---|---|---|---|']
    for mode, rate, n, wall, per_s, rtf in rows:
        versus = f'{bound[mode, rate] / per_s:.2f}x' if (mode, rate) in bound else ''
        lines.append(f'| {mode} | {rate / 1000:g} kHz | {n} | {wall:.2f} | {per_s:,.0f} | {rtf:.3f} | '
                     f'{"" if mode in BOUNDS else f"{floor[rate] / per_s:.1f}x"} | {versus} |')
    return '\n'.join(lines)


def machine():
    """One line describing this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as f:
            cpu = next(line.split(':', 1)[1].strip() for line in f if line.startswith('model name'))
    except (OSError, StopIteration):
        pass
    return f'{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}'


BEGIN, END = '<!-- maglev bench: begin -->', '<!-- maglev bench: end -->'


def write_section(path, section, begin=BEGIN, end=END):
    """Replace the generated part of ``path`` between the markers ``begin`` and ``end``, keeping the
    rest (the part is appended if the file has no such markers)."""
    text = ''
    if os.path.exists(path):
        with open(path, encoding='utf-8') as f:
            text = f.read()
    block = f'{begin}\n{section}{end}'
    if begin in text and end in text:
        text = text[:text.index(begin)] + block + text[text.index(end) + len(end):]
    else:
        text = (text.rstrip('\n') + '\n\n' if text else '# Benchmarks\n\n') + block + '\n'
    with open(path, 'w', encoding='utf-8') as f:
        f.write(text)


END_TO_END = ('costa_sensor_offset', 'costa_heave_step')
MODES = (('no-ROS', 'no-ros'), ('composed', 'composed'), ('one process per node', 'graph'))


def end_to_end(out_dir=None):
    """Rows ``(scenario, mode, rate, samples, wall s, start-up s, real-time factor)`` of whole runs."""
    from maglev_bringup.run.runs import run_scenario
    rows = []
    for name in END_TO_END:
        path = os.path.join(config_dir(), 'scenarios', f'{name}.yaml')
        for label, mode in MODES:
            with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
                outcome = run_scenario(path, tmp, mode, bag=True)
                metrics, failure = outcome.metrics, outcome.failure
            if failure:
                raise RuntimeError(f'{name} {label} failed: {failure}')
            rows.append((name, label, metrics['control_rate_hz'], metrics['samples'], metrics['wall_time_s'],
                         metrics.get('startup_s'), metrics['real_time_factor']))
    return rows


def format_end_to_end(rows):
    """Markdown table of :func:`end_to_end`."""
    lines = ['| scenario | mode | rate | samples | wall [s] | start-up to the loop closing [s] | real-time factor |',
             '|---|---|---|---|---|---|---|']
    for name, mode, rate, samples, wall, startup, rtf in rows:
        lines.append(f'| {name} | {mode} | {rate / 1000:g} kHz | {samples} | {wall:.1f} | '
                     f'{"-" if startup is None else f"{startup:.1f}"} | {rtf:.3f} |')
    return '\n'.join(lines)


#: The README's main job, run as a user runs it (one process per node, bag recorded).
README_JOB = ('maglev', 'run', 'config/scenarios/costa_sensor_offset.yaml')


def readme_job(out_dir=None):
    """Wall seconds of the README's main job as a command (imports, designs, the run, metrics and figures),
    from the repository's root."""
    import subprocess
    root = os.path.dirname(config_dir())
    with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
        start = time.perf_counter()
        done = subprocess.run([*README_JOB, '--out', os.path.join(tmp, 'run')], cwd=root,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f'{" ".join(README_JOB)} failed: {done.stderr.strip().splitlines()[-1:]}')
    return wall


def format_targets(rows, e2e=(), rt=(), readme_s=None):
    """Markdown table of the speed targets (issue 31) against this run's figures (``''`` cells: not run)."""
    by_mode = {(mode, rate): (per_s, rtf) for mode, rate, _, _, per_s, rtf in rows}
    shape = by_mode.get(('no physics, composed (bound)', 1000.0), (float('nan'),))[0]
    lines = ['| target | measured | met |', '|---|---|---|']

    def add(target, measured, met):
        lines.append(f'| {target} | {measured} | {"yes" if met else "no"} |')
    for rate in (1000.0, 5000.0):
        graph = by_mode.get(('graph, composed (one process)', rate), (float('nan'),))[0]
        add(f'composed lockstep within 1.3x of the composed shape with no physics, loop only, {rate / 1000:g} kHz',
            f'{shape / graph:.2f}x ({1e6 / graph:.0f} us a sample against {1e6 / shape:.0f} us)', shape / graph <= 1.3)
    add('the composed shape with no physics >= 10,000 samples/s', f'{shape:,.0f} samples/s', shape >= 10_000)
    whole = {(name, mode): (wall, startup, rtf) for name, mode, _, _, wall, startup, rtf in e2e}
    for name, rate, goal in (('costa_heave_step', 5000.0, 1.0), ('costa_sensor_offset', 1000.0, 3.0)):
        if (name, 'composed') in whole:
            wall, _, rtf = whole[name, 'composed']
            add(f'`{name}` composed, end to end with the bag, >= {goal:g}x real time at {rate / 1000:g} kHz',
                f'{rtf:.2f}x ({wall:.1f} s)', rtf >= goal)
    timing = {(rate, mode): (s, verdict) for rate, mode, s, verdict in rt}
    if (1000.0, 'composed') in timing:
        s, verdict = timing[1000.0, 'composed']
        cpu = (s.get('cpu') or {}).get('graph', float('nan'))
        add('wall clock: the container <= 0.4 ms of CPU a sample (composed, 1 kHz, bag)', f'{cpu:.2f} ms', cpu <= 0.4)
        add('wall clock composed at 1 kHz: < 1 % missed deadlines, p99 < 1 ms, levitating',
            f'{s["late_rate"]:.1%} missed, p99 {s["latency_p99_s"] * 1e3:.2f} ms, levitating: {verdict}',
            s['late_rate'] < 0.01 and s['latency_p99_s'] < 1e-3 and verdict == 'yes')
    starts = [startup for (name, mode), (_, startup, _) in whole.items() if mode == 'one process per node']
    if starts:
        add('one process per node: start-up to the loop\'s first closing <= 5 s',
            ', '.join(f'{x:.1f} s' for x in starts), max(starts) <= 5.0)
    if readme_s is not None:
        add(f'the README\'s main job (`{" ".join(README_JOB)}`) <= 15 s end to end', f'{readme_s:.1f} s',
            readme_s <= 15.0)
    return '\n'.join(lines)


REALTIME_SCENARIO = 'costa_realtime'
REALTIME_RATES_HZ = (250.0, 500.0, 1000.0, 5000.0)


def realtime(duration=3.0, out_dir=None):
    """Rows ``(rate, mode, timing summary, verdict)`` of the wall-clock runs (bag recorded); the verdict is
    'yes' or 'no: <why>'."""
    from maglev_bringup.analysis.wall_clock import realtime_stability, summary
    from maglev_bringup.run.hil import cpu_per_period_ms, run_hil
    rows = []
    with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
        for rate in REALTIME_RATES_HZ:
            path = os.path.join(tmp, f'realtime_{rate:g}.yaml')
            with open(path, 'w', encoding='utf-8') as f:
                yaml.safe_dump(_shipped_spec(REALTIME_SCENARIO, rate, duration), f)
            for composed in (True, False):
                run_dir = os.path.join(tmp, f'{rate:g}_{composed}')
                result = run_hil(path, run_dir, composed=composed, bag_path=os.path.join(run_dir, 'bag'))
                stable, reason = realtime_stability(compile_scenario(path), result.log, result.landing_s,
                                                    result.safe_states)
                verdict = f'no: {result.failure}' if result.failure else 'yes' if stable else f'no: {reason}'
                timing = dict(summary(result.log, result.landing_s), cpu=cpu_per_period_ms(result, rate))
                rows.append((rate, 'composed' if composed else 'one process per node', timing, verdict))
    return rows


def format_realtime(rows):
    """Markdown table of :func:`realtime`."""
    lines = ['| rate | mode | samples | missed deadlines | missed rate | latency p50 [ms] | p99 [ms] | max [ms] '
             '| CPU a period: graph, emulator, bag writer [ms] | levitating |', '|---|---|---|---|---|---|---|---|---|---|']
    for rate, mode, s, verdict in rows:
        late = f'{s["late_rate"]:.1%}' if s['samples'] else '-'   # no closed-loop sample: no rate
        cpu = s.get('cpu') or {}
        cpu = ', '.join(f'{cpu[k]:.2f}' if k in cpu else '-' for k in ('graph', 'device_emulator', 'bag writer'))
        lines.append(f'| {rate / 1000:g} kHz | {mode} | {s["samples"]} | {s["late_commands"]} | '
                     f'{late} | {s["latency_p50_s"] * 1e3:.2f} | {s["latency_p99_s"] * 1e3:.2f} | '
                     f'{s["latency_max_s"] * 1e3:.2f} | {cpu} | {verdict} |')
    return '\n'.join(lines)


def command_bench(args):
    """``maglev bench``."""
    rows = measure(duration=args.duration)
    table = format_table(rows)
    stamp = datetime.date.today().isoformat()
    print(f'{BENCH_SCENARIO}, {args.duration:g} s simulated per run; {stamp}; {machine()}')
    print(table)
    costs = format_costs(*callback_costs(duration=args.duration))
    print(costs)
    whole, e2e, rt, readme_s = '', (), (), None
    if args.end_to_end:
        e2e = end_to_end()
        readme_s = readme_job()
        whole = format_end_to_end(e2e)
        print(whole)
        whole = (f'\n### End to end (`--end-to-end`)\n\nThe shipped scenarios as `maglev run` runs them, bag '
                 f'recorded, from the run\'s start to metrics.json (what a user waits for); the README\'s main '
                 f'job as a command, from its start to its exit (the imports and designs included): '
                 f'{readme_s:.1f} s.\n\n{whole}\n')
    if args.realtime:
        rt = realtime()
        timing = format_realtime(rt)
        print(timing)
        whole += (f'\n### Wall clock (`--realtime`)\n\n`{REALTIME_SCENARIO}` through the device emulator and '
                  f'serial_driver_node (the path of `maglev run --realtime`), 3 s of wall clock per case, bag '
                  f'recorded.\n\n{timing}\n')
    if args.write:
        flag = (' --end-to-end' if args.end_to_end else '') + (' --realtime' if args.realtime else '')
        section = (f'## Lockstep cost ({stamp})\n\n`maglev bench --duration {args.duration:g}{flag}` on '
                   f'{machine()}.\n\n{table}\n\n### Where a sample goes (composed, 1 kHz)\n\n'
                   f'Subscription callbacks timed by the lean executor (`MAGLEV_PROFILE_DIR`); every node '
                   f'also takes /clock because it runs with use_sim_time.\n\n{costs}\n{whole}')
        targets = format_targets(rows, e2e, rt, readme_s)
        section += f'\n### Targets (issue 31) against this run\n\n{targets}\n'
        write_section(args.write, section)
        print(targets)
        print(f'wrote {args.write}')
    return 0
