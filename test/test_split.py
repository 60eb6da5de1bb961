"""A run split across two hosts: the rig side (plant, sensor models) and the control side
(measurement, controllers, allocation, recorder) in two network namespaces joined by a veth pair,
over UDP only (the namespaces share /dev/shm), give the one-host run's results bit for bit."""

import json
import os
import shutil
import subprocess

import pytest

pytestmark = pytest.mark.graph

RIG_IP, CONTROL_IP = '10.201.7.1', '10.201.7.2'


def _ip(*args):
    return subprocess.run(['ip', *args], capture_output=True, text=True)


@pytest.fixture
def two_hosts():
    """Namespaces ``<rig>``, ``<control>`` joined by a veth pair; skipped where they cannot be made."""
    if os.geteuid() != 0 or shutil.which('ip') is None:
        pytest.skip('network namespaces need root and iproute2')
    tag = str(os.getpid() % 10000)
    rig, control = f'mgrig{tag}', f'mgctl{tag}'
    made = []
    try:
        for ns in (rig, control):
            done = _ip('netns', 'add', ns)
            if done.returncode:
                pytest.skip(f'cannot create a network namespace here: {done.stderr.strip()}')
            made.append(ns)
        steps = [('link', 'add', f'mgv{tag}a', 'type', 'veth', 'peer', 'name', f'mgv{tag}b'),
                 ('link', 'set', f'mgv{tag}a', 'netns', rig), ('link', 'set', f'mgv{tag}b', 'netns', control),
                 ('-n', rig, 'addr', 'add', f'{RIG_IP}/24', 'dev', f'mgv{tag}a'),
                 ('-n', control, 'addr', 'add', f'{CONTROL_IP}/24', 'dev', f'mgv{tag}b'),
                 ('-n', rig, 'link', 'set', f'mgv{tag}a', 'up'), ('-n', control, 'link', 'set', f'mgv{tag}b', 'up'),
                 ('-n', rig, 'link', 'set', 'lo', 'up'), ('-n', control, 'link', 'set', 'lo', 'up')]
        for step in steps:
            done = _ip(*step)
            if done.returncode:
                pytest.skip(f'cannot join the namespaces (ip {" ".join(step)}): {done.stderr.strip()}')
        yield rig, control
    finally:
        for ns in made:
            _ip('netns', 'delete', ns)


def _side_env(peer):
    env = dict(os.environ, ROS_DOMAIN_ID='77', ROS_STATIC_PEERS=peer, FASTDDS_BUILTIN_TRANSPORTS='UDPv4',
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return env


@pytest.mark.parametrize('composed', [False, True], ids=['one process per node', 'composed'])
def test_a_run_split_across_two_hosts_equals_the_one_host_run(two_hosts, scenario_file, tmp_path, composed):
    rig_ns, control_ns = two_hosts
    path = scenario_file('costa_sensor_offset', duration_s=0.6,
                         disturbances={'gap_offset': {'gap_4': [{'time_s': 0.3, 'value_m': -0.6e-3}]}},
                         metrics={'disturbance': {'signal': 'heave', 'time_s': 0.3}, 'rms': {'time_s': 0.3}})
    mode = ['--composed'] if composed else []
    one = subprocess.run(['maglev', 'run', path, '--out', str(tmp_path / 'one'), '--no-bag', *mode],
                         capture_output=True, text=True, timeout=300)
    assert one.returncode == 0, one.stdout + one.stderr
    rig = subprocess.Popen(['ip', 'netns', 'exec', rig_ns, 'maglev', 'run', path, '--out', str(tmp_path / 'rig'),
                            '--nodes', 'rig', *mode], env=_side_env(CONTROL_IP),
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        control = subprocess.run(['ip', 'netns', 'exec', control_ns, 'maglev', 'run', path, '--out',
                                  str(tmp_path / 'control'), '--nodes', 'control', *mode],
                                 env=_side_env(RIG_IP), capture_output=True, text=True, timeout=300)
        rig_output, _ = rig.communicate(timeout=120)
    finally:
        if rig.poll() is None:
            rig.kill()
    assert control.returncode == 0, control.stdout + control.stderr
    assert rig.returncode == 0, rig_output
    split = json.loads((tmp_path / 'control' / 'metrics.json').read_text())
    alone = json.loads((tmp_path / 'one' / 'metrics.json').read_text())
    assert split['nodes'] == 'control' and split['samples'] == alone['samples'] == 601
    assert split['signals'] == alone['signals']            # bit for bit: the same models on the same samples
    assert split['stable'] == alone['stable']
    # The control side recorded the rig side's topics too, and accounted for every message.
    assert {'/maglev/truth', '/maglev/gap_sensors/volts', '/maglev/accelerometers/volts'} <= set(split['messages'])


def test_a_split_run_names_what_it_needs_and_never_widens_discovery(scenario_file, tmp_path):
    path = scenario_file('costa_sensor_offset', duration_s=0.2)
    env = {k: v for k, v in os.environ.items() if k not in ('ROS_DOMAIN_ID', 'ROS_STATIC_PEERS')}
    done = subprocess.run(['maglev', 'run', path, '--out', str(tmp_path / 'a'), '--nodes', 'rig'], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and '--nodes: a run split across hosts needs an explicit DDS domain' in done.stderr
    done = subprocess.run(['maglev', 'run', path, '--out', str(tmp_path / 'b'), '--nodes', 'control',
                           '--domain-id', '9'], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and 'needs ROS_STATIC_PEERS naming the other host' in done.stderr
    done = subprocess.run(['maglev', 'run', path, '--out', str(tmp_path / 'c'), '--nodes', 'rig', '--no-ros'],
                          env=dict(env, ROS_DOMAIN_ID='9', ROS_STATIC_PEERS='10.0.0.2'), capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2 and 'cannot be --no-ros' in done.stderr
