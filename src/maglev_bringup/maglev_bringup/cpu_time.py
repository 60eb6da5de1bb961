"""CPU time of a process and its descendants, read from ``/proc`` (Linux).

``ros2 run`` starts the node as a child of its own process, so the CPU a node
spends is that of the process ``maglev run`` started and everything under it.
"""

import os

_TICK_S = 1.0 / os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 0.01


def _children(pid):
    try:
        tasks = os.listdir(f'/proc/{pid}/task')
    except OSError:
        return []
    out = []
    for tid in tasks:
        try:
            with open(f'/proc/{pid}/task/{tid}/children', encoding='ascii') as f:
                out += [int(child) for child in f.read().split()]
        except OSError:
            pass
    return out


def _own_cpu_s(pid):
    """User + system CPU seconds of ``pid`` itself (its threads), or 0 if it is gone."""
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as f:
            fields = f.read().rsplit(')', 1)[1].split()
    except (OSError, IndexError):
        return 0.0
    return (int(fields[11]) + int(fields[12])) * _TICK_S    # utime, stime (fields 14 and 15 of proc(5))


def process_tree_cpu_s(pid):
    """User + system CPU seconds spent so far by ``pid`` and its living descendants (0 if it is gone);
    a descendant that has exited is counted only once its parent has waited for it."""
    total, pending, seen = 0.0, [pid], set()
    while pending:
        current = pending.pop()
        if current in seen:
            continue
        seen.add(current)
        total += _own_cpu_s(current)
        pending += _children(current)
    return total
