"""Two hosts on one machine: network namespaces joined by a veth pair, for split runs.

``maglev run --nodes rig|control`` runs the two sides of a scenario on two computers.  On one
Linux machine (as root, with iproute2) :func:`two_hosts` makes two network namespaces, each with
its end of a veth pair (a /24 between :data:`RIG_IP` and :data:`CONTROL_IP`) and its loopback, and
:func:`side_command`/:func:`side_environment` run a side inside one: DDS then crosses a real
network interface, UDP only (the namespaces share /dev/shm, so Fast DDS's shared-memory transport
would bypass the link).  The kernel's veth adds no delay of its own (no netem here); what it
gives is what a run measures.
"""

import contextlib
import os
import shutil
import subprocess

RIG_IP, CONTROL_IP = '10.201.7.1', '10.201.7.2'
SPLIT_DOMAIN_ID = '77'


class NoNamespaces(RuntimeError):
    """Network namespaces cannot be made here (the message says why)."""


def _ip(*args):
    done = subprocess.run(['ip', *args], capture_output=True, text=True)
    if done.returncode:
        raise NoNamespaces(f'ip {" ".join(args)}: {done.stderr.strip()}')


@contextlib.contextmanager
def two_hosts(tag=None):
    """Make the namespaces ``(rig, control)``, yield their names, delete them on exit.

    ``tag`` (default: from the process id) keeps the names of concurrent users apart.
    Raises :class:`NoNamespaces` where they cannot be made (not root, no iproute2, no veth).
    """
    if os.geteuid() != 0 or shutil.which('ip') is None:
        raise NoNamespaces('network namespaces need root and iproute2')
    tag = str(os.getpid() % 10000 if tag is None else tag)
    rig, control = f'mgrig{tag}', f'mgctl{tag}'
    a, b = f'mgv{tag}a', f'mgv{tag}b'
    made = []
    try:
        for ns in (rig, control):
            _ip('netns', 'add', ns)
            made.append(ns)
        for step in (('link', 'add', a, 'type', 'veth', 'peer', 'name', b),
                     ('link', 'set', a, 'netns', rig), ('link', 'set', b, 'netns', control),
                     ('-n', rig, 'addr', 'add', f'{RIG_IP}/24', 'dev', a),
                     ('-n', control, 'addr', 'add', f'{CONTROL_IP}/24', 'dev', b),
                     ('-n', rig, 'link', 'set', a, 'up'), ('-n', control, 'link', 'set', b, 'up'),
                     ('-n', rig, 'link', 'set', 'lo', 'up'), ('-n', control, 'link', 'set', 'lo', 'up')):
            _ip(*step)
        yield rig, control
    finally:
        for ns in made:
            subprocess.run(['ip', 'netns', 'delete', ns], capture_output=True)


def side_environment(peer_ip, environ=None):
    """The environment of one side: the split run's explicit domain, the other side as a static peer,
    DDS over UDP only.

    The discovery range is ``SUBNET``: with ``LOCALHOST`` rmw_fastrtps adds its shared-memory
    transport whatever ``FASTDDS_BUILTIN_TRANSPORTS`` says, and the two namespaces share
    ``/dev/shm``, so the samples would not cross the link between them.
    """
    return dict(os.environ if environ is None else environ, ROS_DOMAIN_ID=SPLIT_DOMAIN_ID,
                ROS_STATIC_PEERS=peer_ip, FASTDDS_BUILTIN_TRANSPORTS='UDPv4',
                ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET')


def side_command(namespace, command):
    """``command`` (a list) run inside the network namespace ``namespace``."""
    return ['ip', 'netns', 'exec', namespace, *command]


def run_split(namespaces, scenario, out_dir, options=(), timeout_s=300):
    """Run both sides of ``scenario`` with ``maglev run`` (the rig side first, in the background)
    into ``out_dir/rig`` and ``out_dir/control``; returns ``((rig code, output), (control code,
    output))``."""
    rig_ns, control_ns = namespaces
    rig = subprocess.Popen(side_command(rig_ns, ['maglev', 'run', scenario, '--out', os.path.join(out_dir, 'rig'),
                                                 '--nodes', 'rig', *options]),
                           env=side_environment(CONTROL_IP), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    try:
        control = subprocess.run(side_command(control_ns, ['maglev', 'run', scenario, '--out',
                                                            os.path.join(out_dir, 'control'), '--nodes', 'control',
                                                            *options]),
                                 env=side_environment(RIG_IP), capture_output=True, text=True, timeout=timeout_s)
        rig_output, _ = rig.communicate(timeout=120)
    finally:
        if rig.poll() is None:
            rig.kill()
            rig.wait()
    return (rig.returncode, rig_output), (control.returncode, control.stdout + control.stderr)
