"""Running a wall-clock attempt again, only when the machine paused during the one that failed.

A wall-clock run through the emulated device fails by design when a process of its loop is late past
the 30 ms watchdogs of the driver and the device.  On a virtual machine the hypervisor can stop every
process at once, and nothing inside the machine prevents that.  The pause probe
(:mod:`maglev_bringup.run.pause_probe`: a process that only sleeps, under SCHED_FIFO, logging every
wake-up more than 10 ms late) runs beside each attempt and tells the two apart: a gap it saw was the
machine's, not the run's.

So a test that needs an attempt that held (a rig levitating) may try again only where the probe
recorded a machine pause while the failed attempt's loop ran.  An attempt that failed with no pause
recorded, or whose probe gave no log or ran without SCHED_FIFO (then the run's own load can delay
it), fails the test at once with the attempt's reason: that failure is the software's.
"""

import pytest

from maglev_bringup.run.pause_probe import PauseProbe

ATTEMPTS = 3


def device_window(log, end_s=None):
    """``(first, last)`` wall time (time.monotonic()) of a device log's stream, ``last`` at most ``end_s``;
    None if the log has no stream (then a pause anywhere in the attempt counts)."""
    wall = (log or {}).get('wall_s') or []
    if not wall:
        return None
    return wall[0], wall[-1] if end_s is None else min(wall[-1], end_s)


def until_held(attempt, judge, tmp_path, what, attempts=ATTEMPTS):
    """The result of the first of up to ``attempts`` calls ``attempt(n)`` (n = 0, 1, ...) that held.

    ``judge(result)`` is ``(held, reason, window)``: whether the attempt held, why not, and the
    ``(start_s, end_s)`` (time.monotonic()) in which a machine pause could have made it fail (its loop
    running; None: the whole attempt).  Each attempt runs beside a
    :class:`~maglev_bringup.run.pause_probe.PauseProbe` (its log in ``tmp_path``).  One that did not
    hold is tried again only if the probe, under SCHED_FIFO, recorded a pause in ``window``; otherwise
    the test fails at once, saying so.  ``what`` names what was wanted, in the failure messages.
    """
    paused = []
    for n in range(attempts):
        with PauseProbe(str(tmp_path / f'pauses{n}.json')) as probe:
            result = attempt(n)
        held, reason, window = judge(result)
        if held:
            if paused:
                print(f'{what}: held at attempt {n + 1}, after ' + '; '.join(paused))
            return result
        said = f'{what}: attempt {n + 1} of {attempts} failed: {reason}'
        if probe.log is None:
            pytest.fail(f'{said}; not retried: the pause probe gave no log ({probe.problem}), so nothing shows '
                        'that the machine paused')
        if not probe.log.fifo:
            pytest.fail(f'{said}; not retried: the pause probe ran without SCHED_FIFO, so its gaps may be the '
                        "run's own load, not the machine's pauses")
        pauses = probe.log.pauses if window is None else probe.log.overlapping(*window)
        where = 'the attempt' if window is None else 'its loop'
        if not pauses:
            pytest.fail(f'{said}; not retried: the pause probe recorded no machine pause over '
                        f'{probe.log.threshold_s * 1e3:.0f} ms during {where}, so the failure is the run\'s own')
        worst = max(pauses, key=lambda p: p.length_s)
        paused.append(f'attempt {n + 1} ({reason}), during which the machine paused {len(pauses)} time(s), '
                      f'the longest {worst.length_s * 1e3:.0f} ms')
    pytest.fail(f'{what}: none of {attempts} attempts held, each retried because the pause probe recorded the '
                'machine pausing during it: ' + '; '.join(paused))
