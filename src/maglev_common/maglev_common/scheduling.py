"""Real-time scheduling of a node process: ``SCHED_FIFO`` where the system permits it.

A control loop on a general-purpose machine shares its cores with whatever else runs.  Under
Linux's default policy a node's wake-up waits for the time slice of a busy neighbour (a
recorder, a compiler); under ``SCHED_FIFO`` it preempts every normal process at once, as
ros2_control's controller manager runs its loop.  ``MAGLEV_RT_PRIORITY=N`` (1-99) in a node
process's environment puts the process under ``SCHED_FIFO`` at priority ``N`` before rclpy
starts, so that every thread it creates (the DDS receive threads, a driver's serial reader)
inherits it; ``maglev run --realtime --rt-priority N`` sets it for the graph's processes and the
emulated device, not for the runner that records and judges.

The nodes block while they wait (the lean executor's wait set, the driver's serial read), so a
priority does not let them take a core they do not use; the kernel's real-time throttling
(``/proc/sys/kernel/sched_rt_runtime_us``) keeps 5 % of every second for the rest in any case.
Setting it needs ``CAP_SYS_NICE`` or an ``rtprio`` limit (``ulimit -r``, ``/etc/security/limits.conf``);
without either the process runs under the default policy and says so once on stderr.
"""

import os
import sys

from .validation import ConfigError

ENV = 'MAGLEV_RT_PRIORITY'
PRIORITY_RANGE = (1, 99)


def priority_from_environment(environ=None):
    """The ``SCHED_FIFO`` priority asked for by :data:`ENV` (None if unset or empty).

    Raises
    ------
    ConfigError
        Naming the variable and the allowed range, for a value that is not an integer in it.
    """
    value = (os.environ if environ is None else environ).get(ENV, '').strip()
    if not value:
        return None
    low, high = PRIORITY_RANGE
    try:
        priority = int(value)
    except ValueError:
        priority = None
    if priority is None or not low <= priority <= high:
        raise ConfigError(ENV, f'must be an integer in [{low}, {high}] (a SCHED_FIFO priority), got {value!r}')
    return priority


def use_fifo_priority(priority):
    """Put this process (its calling thread, and every thread it creates from now on) under
    ``SCHED_FIFO`` at ``priority``; ``''`` if done, else why not (the process keeps its policy)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return (f'SCHED_FIFO priority {priority} not permitted: it needs CAP_SYS_NICE or an rtprio limit '
                f'(ulimit -r); running under the default policy')
    except (OSError, AttributeError) as error:     # no SCHED_FIFO on this system
        return f'SCHED_FIFO priority {priority} unavailable ({error}); running under the default policy'
    return ''


def use_default_policy():
    """Put this process back under the default policy (``SCHED_OTHER``): for work that is not the
    loop's, such as writing a long log once the loop has ended."""
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def schedule_from_environment(name):
    """Apply :data:`ENV` to this process (``name``: what it is, for the message on stderr); returns
    the priority in force (None: the default policy)."""
    priority = priority_from_environment()
    if priority is None:
        return None
    problem = use_fifo_priority(priority)
    if problem:
        print(f'[{name}] {problem}', file=sys.stderr, flush=True)
        return None
    return priority
