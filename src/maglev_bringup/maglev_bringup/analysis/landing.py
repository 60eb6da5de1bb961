"""How a rig came down after a fault, from a device log's truth.

A wall-clock run's device log (:mod:`maglev_bringup.device.emulator`) holds, per tick ``k``, the wall
time ``wall_s[k]`` (CLOCK_MONOTONIC, s), the coil command in force ``volts[k]`` (V, one per coil),
every magnet's true gap ``magnet_gaps[k]`` (m; the beam: rad) and whether it is on a stop
``at_stop[k]``.  A magnet gap has two mechanical stops ``(rail, pads)``: the low one is the
magnet on its rail (the ball on the coil, the beam on its upper stop), the high one the rig at
rest on its pads (landed).  Gap rates are positive opening (the rig falling away from the rail).
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class Landing:
    """What the rig did from a fault on (SI units; ``None`` where it did not happen)."""

    levitating_before: bool  # every magnet off both stops over the ``before_s`` before the fault
    safe_after_s: float      # fault to the first tick from which every command stays at or below the safe level
    safe_after_periods: int
    lowest_gap: float        # the smallest true magnet gap from the fault on
    reached_rail: bool       # a magnet on its rail stop after the fault
    landed: bool             # every magnet on its pads by the end of the log
    touchdown_speed: float   # the largest gap rate of a magnet over the tick in which it reached its pads
    #                          (m/s; the beam: rad/s): the mean of that period, the truth being sampled


def landing(log, fault_wall_s, stops, safe_volts, tolerance_v=1e-3, before_s=0.5):
    """The :class:`Landing` of ``log`` after a fault at ``fault_wall_s``.

    Parameters
    ----------
    log : dict
        A device log (``wall_s``, ``time_s``, ``volts``, ``magnet_gaps``, ``at_stop``).
    fault_wall_s : float
        When the fault was injected, on the log's clock (s).
    stops : (rail, pads)
        The magnet gaps' mechanical stops.
    safe_volts : sequence of float
        The safe level, per coil (V): the command is safe from the first tick after which it
        never exceeds it (by more than ``tolerance_v``) again.
    before_s : float
        The window before the fault in which the rig must have been levitating (off its stops)
        for the fault to be the cause of what follows, s.

    Raises
    ------
    ValueError
        With no fault time (``None``: the fault was never injected), a log without ticks, or a
        fault after the log's last tick.
    """
    if fault_wall_s is None:
        raise ValueError('no fault time: the fault was never injected')
    wall = np.asarray(log.get('wall_s', []), dtype=float)
    if wall.size == 0:
        raise ValueError('the device log has no ticks (wall_s is empty or missing)')
    volts = np.asarray(log['volts'], dtype=float)
    gaps = np.asarray(log['magnet_gaps'], dtype=float)
    at_stop = np.asarray(log['at_stop'], dtype=bool)
    time_s = np.asarray(log['time_s'], dtype=float)
    first = int(np.searchsorted(wall, fault_wall_s))
    if first >= wall.size:
        raise ValueError(f'the fault at {fault_wall_s:.3f} s is after the log\'s last tick ({wall[-1]:.3f} s)')
    unsafe = np.flatnonzero(np.any(volts[first:] > np.asarray(safe_volts) + tolerance_v, axis=1))
    safe = first + (int(unsafe[-1]) + 1 if unsafe.size else 0)
    rail, pads = stops
    after = gaps[first:]
    on_rail = at_stop[first:] & (after <= rail + 0.5 * (pads - rail))
    on_pads = at_stop[first:] & ~on_rail
    speeds = []
    for magnet in range(gaps.shape[1]):
        touched = np.flatnonzero(on_pads[:, magnet])
        if touched.size and first + touched[0] >= 1:
            k = first + int(touched[0])
            speeds.append((gaps[k, magnet] - gaps[k - 1, magnet]) / (time_s[k] - time_s[k - 1]))
    window = at_stop[int(np.searchsorted(wall, fault_wall_s - before_s)):first]
    return Landing(levitating_before=bool(window.size) and not bool(window.any()), safe_after_s=float(wall[safe] - fault_wall_s) if safe < wall.size else None,
                   safe_after_periods=safe - first if safe < wall.size else None,
                   lowest_gap=float(after.min()), reached_rail=bool(on_rail.any()),
                   landed=bool(on_pads[-1].all()), touchdown_speed=float(max(speeds)) if speeds else None)
