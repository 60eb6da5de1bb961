"""Starting and stopping the node processes of a plan: the layer the graph and HIL runners share.

Each node gets a standard ROS 2 params file and its command line (its installed
executable, ``ros2 run`` style, or the container holding it alone when it has
none); :func:`start_process` runs a command in a session of its own that dies with the
runner; :func:`stop_processes` ends processes with SIGINT, then SIGTERM, then SIGKILL.
"""

import ctypes
import os
import signal
import subprocess
import sys
import time

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from maglev_common.executor import spin_until

from .scenario import config_dir

NAMESPACE = '/maglev'
STOP_GRACE_S = 5.0
PR_SET_PDEATHSIG = 1
#: Fast DDS defaults of the node processes (config/dds: reliable writers' heartbeat period).
DDS_PROFILES = ('dds', 'fastdds_profiles.xml')


def executable_path(package, executable):
    """Installed console script ``<prefix>/lib/<package>/<executable>`` (where ros2 run looks)."""
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise RuntimeError(f'package {package!r} is not built or not sourced: run ./setup.sh and '
                           f'source ./env.sh') from None
    return os.path.join(prefix, 'lib', package, executable)


def node_environment(domain_id=None):
    """The environment of the node processes: this one's, with ``ROS_DOMAIN_ID`` = ``domain_id`` (if
    given) and the project's Fast DDS profiles file unless one is named already."""
    env = dict(os.environ)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    if not env.get('FASTRTPS_DEFAULT_PROFILES_FILE') and not env.get('FASTDDS_DEFAULT_PROFILES_FILE'):
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = os.path.join(config_dir(), *DDS_PROFILES)
    return env


def split_run_problem(domain_id, environ=None):
    """'' if a run split across two hosts has what it needs, else what is missing.

    Coil commands then cross a network with no DDS security (the Fast DDS of the ROS wheels
    has no security plugins), so nothing is assumed: the DDS domain must be explicit
    (``--domain-id`` or ``ROS_DOMAIN_ID``) and the other host named (``ROS_STATIC_PEERS``);
    discovery is never widened by default (docs/hardware.md, "Two hosts").
    """
    environ = os.environ if environ is None else environ
    if domain_id is None and not environ.get('ROS_DOMAIN_ID'):
        return ('a run split across hosts needs an explicit DDS domain: --domain-id N or ROS_DOMAIN_ID '
                '(the same on both hosts)')
    if not environ.get('ROS_STATIC_PEERS'):
        return ('a run split across hosts needs ROS_STATIC_PEERS naming the other host (e.g. 192.168.1.20); '
                'discovery is not widened by default')
    return ''


def write_params_file(path, node_name, parameters):
    """Write a standard ROS 2 params file for ``/maglev/<node_name>``.

    Empty lists are left out: ROS params files cannot carry an empty sequence,
    and the nodes default those parameters to empty.
    """
    values = {k: v for k, v in parameters.items() if not (isinstance(v, list) and not v)}
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump({f'{NAMESPACE}/{node_name}': {'ros__parameters': values}}, stream,
                       sort_keys=True)


def stage_topic(launch):
    """The absolute output topic of a :class:`~maglev_bringup.plan.NodeLaunch`."""
    return f'{NAMESPACE}/{launch.topic}'


def container_spec(launch, params_file):
    """The container's ``--node`` argument for ``launch``."""
    return f'{launch.plugin}:{launch.name}:{params_file}'


def container_command(specs):
    """The container holding the nodes of ``specs`` (see :func:`container_spec`)."""
    command = [executable_path('maglev_bringup', 'container'), '--namespace', NAMESPACE]
    for spec in specs:
        command += ['--node', spec]
    return command


def node_command(launch, params_file):
    """The command line of ``launch`` in a process of its own, with its params file and sim time."""
    if launch.executable is None:
        return container_command([container_spec(launch, params_file)])
    return [executable_path(launch.package, launch.executable), '--ros-args', '-r', f'__node:={launch.name}',
            '-r', f'__ns:={NAMESPACE}', '--params-file', params_file, '-p', 'use_sim_time:=true']


def _die_with_parent():
    """In the child: get SIGTERM when the runner dies, however it dies (Linux prctl)."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def start_process(command, log, env):
    """Start ``command`` in a session of its own, output to ``log``, ended when the runner dies."""
    return subprocess.Popen(command, stdout=log, env=env, stderr=subprocess.STDOUT, start_new_session=True,
                            preexec_fn=_die_with_parent)


def stop_processes(processes, executor=None, grace_s=None):
    """SIGINT every running process of ``processes`` ({name: Popen}), then SIGTERM, then SIGKILL, each
    after the process's grace time (``grace_s`` {name: s}, else :data:`STOP_GRACE_S`); meanwhile
    ``executor`` is spun, so the nodes' final statuses and flushed messages are taken."""
    grace_s = grace_s or {}
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        running = {name: p for name, p in processes.items() if p.poll() is None}
        if not running:
            return
        for process in running.values():
            try:
                os.killpg(process.pid, sig)
            except ProcessLookupError:
                pass
        signalled = time.monotonic()
        deadlines = {name: signalled + grace_s.get(name, STOP_GRACE_S) for name in running}

        def ended():
            now = time.monotonic()
            return all(p.poll() is not None or now > deadlines[name] for name, p in running.items())
        if executor is not None and executor.context.ok():
            spin_until(executor, ended)
        while not ended():
            time.sleep(0.02)
    if any(p.poll() is None for p in processes.values()):
        print('warning: some node processes did not stop', file=sys.stderr)
