"""Fast DDS shared-memory files that a killed process left behind, and their removal.

Every ROS 2 process on a host with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (this project's
default) talks to the others through Fast DDS's shared-memory transport, whose state lives in files
of ``/dev/shm``:

- a *port* (a participant's receive queue): ``fastrtps_port<N>``, its lock file
  ``fastrtps_port<N>_el`` (or ``_sl``), held with ``flock`` by every live process that has the port
  open, and its named semaphore ``sem.fastrtps_port<N>_mutex``, held while a process opens or
  creates the port;
- a *segment* (a participant's sample memory): ``fastrtps_<16 hex digits>`` and its lock file
  ``fastrtps_<16 hex digits>_el``.

Senders open (and create, if it does not exist yet) the ports of the participants they announce
themselves to, periodically.  A process killed (SIGKILL, the OOM killer) while it creates a port
leaves the port's semaphore taken and the port without its lock file: a semaphore is not released
by the kernel when its holder dies, so from then on every process of the host, in every DDS domain,
that opens that port waits for it for ever (a run never discovers its nodes, or hangs in a DDS
call).  ``fastdds shm clean`` (Fast DDS's own tool) removes the files whose lock file nobody holds;
it does not see a port that never got its lock file.

:func:`reclaim` removes both: the files whose lock file no live process holds (what ``fastdds shm
clean`` removes), and the ports without a lock file that cannot be opened (their semaphore taken
throughout :data:`TAKEN_FOR_S`, or their file empty), with their semaphore.  A file younger than
``min_age_s`` is never touched: a live process creates a port's three files within milliseconds,
so such files may be a port being created now.  Other ports without a lock file are what
participants that ended cleanly leave; Fast DDS opens them again, so they stay.  A taken semaphore
whose port has a held lock file (a process killed while it opened a port others still use) cannot
be told from a busy one and is left alone.
"""

import ctypes
import fcntl
import os
import re
import time

SHM_DIRECTORY = '/dev/shm'
MIN_AGE_S = 10.0
#: A port's semaphore is held while a process opens or creates the port (microseconds): one taken
#: this long (s), looked at every :data:`_LOOK_EVERY_S`, belongs to a process that died holding it.
TAKEN_FOR_S = 0.2
_LOOK_EVERY_S = 0.02

_LOCK = re.compile(r'^(?P<stem>fastrtps_(port\d{1,5}|[0-9a-z]{16}))_(el|sl)$')
_PORT = re.compile(r'^fastrtps_port\d{1,5}$')
_PORT_MUTEX = re.compile(r'^sem\.(?P<stem>fastrtps_port\d{1,5})_mutex$')


def _held(path):
    """True if a live process holds ``path`` with ``flock`` (shared or exclusive)."""
    try:
        with open(path, 'rb') as stream:
            fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return False    # gone meanwhile: nobody holds it
    return False


def _semaphore(stem):
    """The name of the semaphore of the port ``stem``; its file is ``sem.<name>``."""
    return f'{stem}_mutex'


def semaphore_taken(name, taken_for_s=TAKEN_FOR_S):
    """True if the POSIX named semaphore ``name`` (``/dev/shm/sem.<name>``) stays at 0 for
    ``taken_for_s`` (s); read with ``sem_getvalue``, never taken by this process."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.sem_open.restype = ctypes.c_void_p
    libc.sem_open.argtypes = [ctypes.c_char_p, ctypes.c_int]
    semaphore = libc.sem_open(f'/{name}'.encode(), 0)
    if not semaphore:
        return False
    semaphore = ctypes.c_void_p(semaphore)
    try:
        value = ctypes.c_int()
        end = time.monotonic() + taken_for_s
        while True:
            if libc.sem_getvalue(semaphore, ctypes.byref(value)) != 0 or value.value > 0:
                return False
            if time.monotonic() >= end:
                return True
            time.sleep(_LOOK_EVERY_S)
    finally:
        libc.sem_close(semaphore)


def stale_files(directory=SHM_DIRECTORY, min_age_s=MIN_AGE_S, now=None, is_taken=semaphore_taken):
    """``{file name: why it is stale}`` of the Fast DDS files in ``directory`` that no live process uses.

    Parameters
    ----------
    directory : str
        Where Fast DDS keeps its shared memory (``/dev/shm`` on Linux).
    min_age_s : float
        Files modified less than this long ago (s) are left out, whatever their state.
    now : float, optional
        The wall time (``time.time()``, s) to age the files against.
    is_taken : callable
        ``is_taken(name)``: whether the named semaphore ``name`` is held by a dead process
        (:func:`semaphore_taken`: the host's POSIX semaphores, which live in ``/dev/shm``).
    """
    now = time.time() if now is None else now
    try:
        names = set(os.listdir(directory))
    except FileNotFoundError:
        return {}

    def old(name):
        try:
            return now - os.stat(os.path.join(directory, name)).st_mtime >= min_age_s
        except FileNotFoundError:
            return False

    stale = {}
    locked_stems = set()
    for name in sorted(names):
        match = _LOCK.match(name)
        if not match:
            continue
        stem = match.group('stem')
        locked_stems.add(stem)
        if old(name) and not _held(os.path.join(directory, name)):
            why = f'its lock file {name} is held by no process'
            for member in (name, stem, f'sem.{_semaphore(stem)}'):
                if member in names:
                    stale[member] = why
    for name in sorted(names):
        if name in stale or name in locked_stems or not old(name):
            continue
        mutex = _PORT_MUTEX.match(name)
        if _PORT.match(name):
            try:
                empty = os.stat(os.path.join(directory, name)).st_size == 0
            except FileNotFoundError:
                continue
            semaphore_file = f'sem.{_semaphore(name)}'
            if empty or (semaphore_file in names and is_taken(_semaphore(name))):
                why = (f'a port without a lock file, {"empty" if empty else "its semaphore taken"}: '
                       'its creator died setting it up')
                stale[name] = why
                if semaphore_file in names:
                    stale[semaphore_file] = why
        elif mutex and mutex.group('stem') not in names and is_taken(_semaphore(mutex.group('stem'))):
            stale[name] = 'a taken port semaphore without its port: its creator died creating the port'
    return stale


def reclaim(directory=SHM_DIRECTORY, min_age_s=MIN_AGE_S, is_taken=semaphore_taken):
    """Remove :func:`stale_files` of ``directory``; returns ``{file name: why}`` of those removed.

    A file this process may not remove (another user's, in a sticky ``/dev/shm``) is left where it is.
    """
    removed = {}
    for name, why in stale_files(directory, min_age_s, is_taken=is_taken).items():
        try:
            os.unlink(os.path.join(directory, name))
        except (FileNotFoundError, PermissionError):
            continue
        removed[name] = why
    return removed
