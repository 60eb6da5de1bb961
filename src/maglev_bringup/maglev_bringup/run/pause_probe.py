"""Machine pauses: a process that only sleeps, and the gaps between its wake-ups.

A wall-clock run's watchdogs (30 ms in the driver and the device) treat a late process as a
fault, which it is on a rig.  On a virtual machine every process can also stop at once: the
hypervisor schedules the machine's virtual CPUs, and no priority inside the machine prevents
it.  :class:`PauseProbe` runs ``python -m maglev_bringup.run.pause_probe`` beside a run: a loop
that sleeps :data:`PERIOD_S` and logs every wake-up more than :data:`THRESHOLD_S` late, under
``SCHED_FIFO`` where the machine permits it (then no process of the run can hold it back, only
the machine).  A stall that the probe saw too was the machine's; one it did not see was the
run's own.

Times are ``time.monotonic()`` (CLOCK_MONOTONIC, comparable across the processes of one machine).
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from typing import NamedTuple

PERIOD_S = 0.002        # the probe's sleep, s
THRESHOLD_S = 0.010     # a wake-up this much later than its sleep is logged, s
FIFO_PRIORITY = 60      # above the rest of the machine's processes, below the kernel's own threads (99)


class Pause(NamedTuple):
    """A gap between two wake-ups of the probe."""

    end_s: float        # time.monotonic() of the wake-up that ended it
    length_s: float     # the gap, less the sleep asked for

    @property
    def start_s(self):
        return self.end_s - self.length_s


class PauseLog(NamedTuple):
    """What a probe saw: whether it ran under SCHED_FIFO, its wake-ups, the threshold (s) and the pauses."""

    fifo: bool
    wakeups: int
    threshold_s: float
    pauses: list

    def over(self, seconds):
        """The pauses longer than ``seconds``."""
        return [p for p in self.pauses if p.length_s > seconds]

    def overlapping(self, start_s, end_s):
        """The pauses that overlap [``start_s``, ``end_s``] (time.monotonic())."""
        return [p for p in self.pauses if p.end_s >= start_s and p.start_s <= end_s]


def probe(period_s=PERIOD_S, threshold_s=THRESHOLD_S, running=lambda: True):
    """Sleep ``period_s`` at a time while ``running()``; returns ``(wake-ups, [Pause])``."""
    pauses, wakeups = [], 0
    last = time.monotonic()
    while running():
        time.sleep(period_s)
        now = time.monotonic()
        late = now - last - period_s
        if late > threshold_s:
            pauses.append(Pause(now, late))
        last = now
        wakeups += 1
    return wakeups, pauses


def _make_fifo():
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
        return True
    except (AttributeError, OSError):    # not Linux, or not permitted (no CAP_SYS_NICE, RLIMIT_RTPRIO 0)
        return False


def main(argv=None):
    """``python -m maglev_bringup.run.pause_probe --out FILE``: probe until SIGTERM or SIGINT, then write
    ``{"fifo", "wakeups", "threshold_s", "pauses": [[end_s, length_s], ...]}`` to FILE."""
    parser = argparse.ArgumentParser(prog='pause_probe', description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', required=True, help='JSON file written when the probe is stopped')
    parser.add_argument('--period-s', type=float, default=PERIOD_S)
    parser.add_argument('--threshold-s', type=float, default=THRESHOLD_S)
    args = parser.parse_args(argv)
    stopped = []
    for number in (signal.SIGTERM, signal.SIGINT):
        signal.signal(number, lambda signum, frame: stopped.append(signum))
    fifo = _make_fifo()
    wakeups, pauses = probe(args.period_s, args.threshold_s, lambda: not stopped)
    partial = args.out + '.partial'
    with open(partial, 'w', encoding='utf-8') as stream:
        json.dump({'fifo': fifo, 'wakeups': wakeups, 'threshold_s': args.threshold_s,
                   'pauses': [list(p) for p in pauses]}, stream)
    os.replace(partial, args.out)
    return 0


class PauseProbe:
    """The probe as a process beside a run: ``with PauseProbe(path) as probe: ...``; then ``probe.log``
    (a :class:`PauseLog`), or None and ``probe.problem`` saying why (the run's own results stand)."""

    def __init__(self, path):
        self.path = path
        self.log = None
        self.problem = ''
        self._process = None

    def __enter__(self):
        self._process = subprocess.Popen([sys.executable, '-m', 'maglev_bringup.run.pause_probe', '--out', self.path],
                                         stdin=subprocess.DEVNULL)
        return self

    def __exit__(self, *exc):
        self._process.terminate()
        try:
            self._process.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        if self._process.returncode != 0 or not os.path.exists(self.path):
            self.problem = f'pause_probe exited with status {self._process.returncode}, no log'
            return False
        with open(self.path, encoding='utf-8') as stream:
            data = json.load(stream)
        self.log = PauseLog(data['fifo'], data['wakeups'], data['threshold_s'], [Pause(*p) for p in data['pauses']])
        return False


if __name__ == '__main__':
    raise SystemExit(main())
