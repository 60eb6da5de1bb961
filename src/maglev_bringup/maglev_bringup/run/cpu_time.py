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


def _argv(pid):
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            return [part.decode(errors='replace') for part in f.read().split(b'\0') if part]
    except OSError:
        return []


def process_tree(pid):
    """``{pid: (argv, cpu_s)}`` of ``pid`` and its living descendants: each one's command line and the
    user + system CPU seconds it has spent so far (a descendant that has exited is counted in its
    parent's only once the parent has waited for it, and not here)."""
    out, pending = {}, [pid]
    while pending:
        current = pending.pop()
        if current in out:
            continue
        out[current] = (_argv(current), _own_cpu_s(current))
        pending += _children(current)
    return {p: entry for p, entry in out.items() if entry[0] or p == pid}
