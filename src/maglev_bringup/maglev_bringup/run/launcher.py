"""Starting and stopping the node processes of a plan: the layer every runner shares.

Each node gets a standard ROS 2 params file (:func:`write_node_params`, with the values the run adds:
:func:`node_parameters`) and its command line (:func:`launch_commands`: its installed executable,
``ros2 run`` style, or the container holding it alone when it has none; :func:`executable_command`);
:func:`start_process` runs a command in a session of its own that dies with the runner;
:func:`stop_processes` ends processes with SIGINT, then SIGTERM, then SIGKILL.
"""

import ctypes
import importlib.metadata
import os
import signal
import subprocess
import sys
import time

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from maglev_bringup.compile.handover import handed_over
from maglev_bringup.compile.plan import SIMULATED_ROLES, Role
from maglev_bringup.share import config_dir
from maglev_common.executor import spin_until
from maglev_common.topics import NAMESPACE, qualified

from . import fastdds_shm

STOP_GRACE_S = 5.0
#: Samples the plant may run ahead of the monitor (below the publishers' history depth of 1000).
RECORD_WINDOW = 250
#: Which nodes a run starts on this host: every node, the rig's (plant and sensor models) or the
#: control side's (measurement, controllers, allocation, with the runner and its recorder).
NODE_SETS = ('all', 'rig', 'control')
PR_SET_PDEATHSIG = 1
#: Fast DDS defaults of the node processes (config/dds: reliable writers' heartbeat period).
DDS_PROFILES = ('dds', 'fastdds_profiles.xml')
#: The same with DDS over UDP on the loopback interface only, no shared memory (:func:`udp_only`).
UDP_LOOPBACK_PROFILES = ('dds', 'fastdds_udp_loopback.xml')


def executable_path(package, executable):
    """Installed console script ``<prefix>/lib/<package>/<executable>`` (where ros2 run looks)."""
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise RuntimeError(f'package {package!r} is not built or not sourced: run ./setup.sh and '
                           f'source ./env.sh') from None
    return os.path.join(prefix, 'lib', package, executable)


def console_script(distribution, executable):
    """The ``console_scripts`` entry point ``executable`` of the installed distribution ``distribution``
    (found by ``importlib.metadata`` on ``sys.path``), or ``None``."""
    try:
        dist = importlib.metadata.distribution(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None
    return next((e for e in dist.entry_points if e.group == 'console_scripts' and e.name == executable), None)


def executable_command(package, executable):
    """The command that starts the executable ``executable`` of ``package``.

    A package built by colcon (in the ament index): its console script
    ``<prefix>/lib/<package>/<executable>``, where ``ros2 run`` looks.  Otherwise a distribution
    called ``package`` installed with pip or setuptools (a plug-in's, ``site-packages`` in the
    environment or on ``PYTHONPATH``): its console script's entry point, run by this interpreter as
    the script pip writes would run it, wherever that script went.
    """
    try:
        return [executable_path(package, executable)]
    except RuntimeError:
        entry = console_script(package, executable)
        if entry is None:
            raise RuntimeError(f'{package!r} is neither a package built by colcon (run ./setup.sh and source '
                               f'./env.sh) nor an installed distribution with the console script '
                               f'{executable!r} (pip install it, or put its site-packages on PYTHONPATH)') from None
    code = ('import sys; from importlib.metadata import EntryPoint; '
            f'sys.exit(EntryPoint({entry.name!r}, {entry.value!r}, "console_scripts").load()())')
    return [sys.executable, '-c', code]


def run_environment(domain_id=None):
    """The environment of a run's node processes, this host made ready for them.

    This process's environment, with ``ROS_DOMAIN_ID`` = ``domain_id`` (if given) and the project's
    Fast DDS profiles file unless one is named already.  First the Fast DDS shared-memory files that
    killed processes left in ``/dev/shm`` are removed (:mod:`~maglev_bringup.run.fastdds_shm`: a port
    left half created stops discovery on the whole host), and what was removed is said on stderr.
    """
    removed = fastdds_shm.reclaim()
    if removed:
        print(f'maglev: removed {len(removed)} Fast DDS shared-memory files of killed processes from '
              f'{fastdds_shm.SHM_DIRECTORY}: {"; ".join(f"{k} ({v})" for k, v in sorted(removed.items()))}',
              file=sys.stderr)
    env = dict(os.environ)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    if not env.get('FASTRTPS_DEFAULT_PROFILES_FILE') and not env.get('FASTDDS_DEFAULT_PROFILES_FILE'):
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = os.path.join(config_dir(), *DDS_PROFILES)
    return env


def udp_only():
    """The environment variables that put a process's DDS on UDP over the loopback interface only.

    With ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (env.sh's default) rmw_fastrtps sets the
    transports itself, shared memory among them, and ``FASTDDS_BUILTIN_TRANSPORTS`` is ignored.
    Runs that kill a node on purpose (the fault campaign) use these instead: the range is left to
    the middleware (``SYSTEM_DEFAULT``) and the profiles file gives UDP on 127.0.0.1 only, so a
    process killed while it creates a shared-memory port cannot leave one (see
    :mod:`~maglev_bringup.run.fastdds_shm`).  ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` is for a process
    whose Fast DDS read its profiles before these were set (a test session's runner): it is read at
    each participant's creation.
    """
    return {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT', 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4',
            'FASTRTPS_DEFAULT_PROFILES_FILE': os.path.join(config_dir(), *UDP_LOOPBACK_PROFILES)}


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
        yaml.safe_dump({qualified(node_name): {'ros__parameters': values}}, stream,
                       sort_keys=True)


def stage_topic(launch):
    """The absolute output topic of a :class:`~maglev_bringup.compile.plan.NodeLaunch`."""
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
    return [*executable_command(launch.package, launch.executable), '--ros-args', '-r', f'__node:={launch.name}',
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


def local_nodes(plan, nodes):
    """The plan's nodes that run on this host for the node set ``nodes`` (:data:`NODE_SETS`)."""
    if nodes == 'all':
        return list(plan.nodes)
    rig = [n for n in plan.nodes if n.role in SIMULATED_ROLES]
    return rig if nodes == 'rig' else [n for n in plan.nodes if n not in rig]


def node_parameters(plan, launch):
    """The parameter values a run gives ``launch``: the plan's, with the design the node would make at
    start-up made here (:mod:`~maglev_bringup.compile.handover`), and for the plant its lockstep with the
    run's recorder (the sensor models and the monitor to wait for, the record window)."""
    parameters = handed_over(launch)
    if launch.role is Role.PLANT:
        parameters['wait_for_subscribers'] = len(plan.sensor_topics) + 1   # sensor models + the monitor
        parameters['record_window'] = RECORD_WINDOW
    return parameters


def write_node_params(plan, launches, out_dir):
    """Write each node's params file to ``out_dir/params/<node>.yaml``; returns
    ``[(launch, params file)]`` and the directory for the logs (``out_dir/logs``, made)."""
    params_dir, logs_dir = os.path.join(out_dir, 'params'), os.path.join(out_dir, 'logs')
    os.makedirs(params_dir, exist_ok=True)
    os.makedirs(logs_dir, exist_ok=True)
    written = []
    for launch in launches:
        params_file = os.path.join(params_dir, f'{launch.name}.yaml')
        write_params_file(params_file, launch.name, node_parameters(plan, launch))
        written.append((launch, params_file))
    return written, logs_dir


def launch_commands(plan, launches, out_dir, composed):
    """The commands that start ``launches`` (by process name) and the directory for their logs
    (:func:`write_node_params`): one command per node, or with ``composed`` one ``container``
    command holding them all."""
    written, logs_dir = write_node_params(plan, launches, out_dir)
    if composed:
        return {'container': container_command([container_spec(*w) for w in written])}, logs_dir
    return {launch.name: node_command(launch, params_file) for launch, params_file in written}, logs_dir
