"""A run split across two hosts: the rig side (plant, sensor models) and the control side
(measurement, controllers, allocation, recorder) in two network namespaces joined by a veth pair,
over UDP only (the namespaces share /dev/shm), give the one-host run's results bit for bit."""

import json
import os
import subprocess

import pytest

import pauses
from maglev_bringup.studies.two_hosts import NoNamespaces, run_split, two_hosts

pytestmark = pytest.mark.graph


@pytest.fixture
def namespaces():
    """Two network namespaces joined by a veth pair; skipped where they cannot be made."""
    try:
        with two_hosts() as made:
            yield made
    except NoNamespaces as error:
        pytest.skip(f'cannot make two hosts here: {error}')


@pytest.mark.parametrize('composed', [False, True], ids=['one process per node', 'composed'])
def test_a_run_split_across_two_hosts_equals_the_one_host_run(namespaces, scenario_file, tmp_path, composed):
    path = scenario_file('costa_sensor_offset', duration_s=0.6,
                         disturbances={'gap_offset': {'gap_4': [{'time_s': 0.3, 'value_m': -0.6e-3}]}},
                         metrics={'disturbance': {'signal': 'heave', 'time_s': 0.3}, 'rms': {'time_s': 0.3}})
    mode = ['--composed'] if composed else []
    one = subprocess.run(['maglev', 'run', path, '--out', str(tmp_path / 'one'), '--no-bag', *mode],
                         capture_output=True, text=True, timeout=300)
    assert one.returncode == 0, one.stdout + one.stderr
    (rig_code, rig_output), (control_code, control_output) = run_split(namespaces, path, str(tmp_path), mode)
    assert control_code == 0, control_output
    assert rig_code == 0, rig_output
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


@pytest.mark.realtime
def test_a_wall_clock_run_split_across_two_hosts_levitates_and_records_everything(namespaces, tmp_path):
    """The driver and the device on the rig host, the controllers and the lifecycle manager on the
    other: the device's log crosses to the control side, which judges the run by it; the ball must
    levitate.  A stall of the machine (a hypervisor stopping every process) trips the 30 ms watchdogs
    and lands the ball early: an attempt that did not levitate is run again only if the pause probe
    saw the machine pause while its loop ran (test/pauses.py), else the test fails with its reason."""
    scenario = os.path.join('config', 'scenarios', 'mota_ball_redesign.yaml')

    def attempt(n):
        out = tmp_path / f'run{n}'
        rig, control = run_split(namespaces, scenario, str(out), ['--realtime', '--composed'])
        path = out / 'control' / 'metrics.json'
        metrics = json.loads(path.read_text()) if path.exists() else None
        return out, rig, control, metrics

    def judge(run):
        out, (rig_code, rig_output), (control_code, control_output), metrics = run
        if metrics is None:
            return False, f'the control side wrote no metrics.json (exit {control_code}): {control_output[-2000:]}', None
        rig_log = out / 'rig' / 'device.json'
        window = pauses.device_window(json.loads(rig_log.read_text())) if rig_log.exists() else None
        return bool(metrics.get('stable')), metrics.get('failure') or metrics.get('stability'), window
    # Retried only after an attempt during whose loop the pause probe saw the machine pause (a fair
    # retry: the watchdogs did their job); an attempt lost with no machine pause fails here at once.
    out, (rig_code, rig_output), (control_code, control_output), metrics = pauses.until_held(
        attempt, judge, tmp_path, 'the split wall-clock run levitating')
    assert metrics['stable']
    assert rig_code == 0, rig_output
    assert control_code == 0, control_output       # the exit status follows the verdict
    assert metrics['nodes'] == 'control' and metrics['mode'] == 'realtime, composed, control side'
    # The device's log is the rig host's, the same on both sides; the latency figures come from it.
    rig_log = json.loads((out / 'rig' / 'device.json').read_text())
    assert json.loads((out / 'control' / 'device.json').read_text()) == rig_log
    assert 'landing_wall_s' in rig_log
    assert metrics['timing']['samples'] > 600
    # Every message of every node, the driver's across the link included, is in the control side's bag.
    assert metrics['messages']['/maglev/position_sensors/volts']['recorded'] > 600
    assert all(m['recorded'] == m['published'] for m in metrics['messages'].values()), metrics['messages']
