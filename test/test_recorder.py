"""The recorder writes a standard rosbag2 bag and closes it cleanly when stopped mid-stream."""

import os
import re
import signal
import subprocess
import time

import pytest
import rclpy
from maglev_msgs.msg import DofState

from maglev_bringup.analysis.bag import open_output_bag, read_messages
from maglev_bringup.run.launcher import executable_path, udp_only
from maglev_common.node import SAMPLE_QOS
from maglev_common.validation import ConfigError

pytestmark = pytest.mark.graph


@pytest.mark.parametrize('stop', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_recording_stopped_mid_run_reads_back_every_message(tmp_path, stop):
    bag = tmp_path / 'bag'
    recorder = subprocess.Popen([executable_path('maglev_bringup', 'recorder_node'), '--ros-args',
                                 '-p', f'output:={bag}', '-p', 'discovery_period_s:=0.1'],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('publisher', context=context)
    publisher = node.create_publisher(DofState, '/maglev/gap_state', SAMPLE_QOS)
    try:
        deadline = time.monotonic() + 30
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert publisher.get_subscription_count() > 0, 'recorder did not subscribe'
        for k in range(400):   # the stop arrives while this is still publishing
            publisher.publish(DofState(sample=k, names=['gap_1'], position=[k * 1e-6], velocity=[0.0]))
            time.sleep(0.002)
            if k == 250:
                recorder.send_signal(stop)
        output, _ = recorder.communicate(timeout=30)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        if recorder.poll() is None:
            recorder.kill()
    assert recorder.returncode == 0, output
    closed = re.search(r'closed .* with (\d+) messages', output)
    assert closed, output
    assert (bag / 'metadata.yaml').exists()
    messages = list(read_messages(str(bag)))
    assert len(messages) == int(closed.group(1)) >= 200
    # Every topic discovered is recorded: the publisher's, and the recorder's own /diagnostics
    # once its first once-a-second status has gone out (timing-dependent, so allowed, not required).
    assert {topic for topic, *_ in messages} <= {'/maglev/gap_state', '/diagnostics'}
    gap_states = [(msgtype, m) for topic, msgtype, _, m in messages if topic == '/maglev/gap_state']
    assert len(gap_states) >= 200
    assert {msgtype for msgtype, _ in gap_states} == {'maglev_msgs/msg/DofState'}
    samples = [m.sample for _, m in gap_states]
    # Reliable, in order, nothing dropped between the first and the last message received.
    assert samples == list(range(samples[0], samples[0] + len(samples)))
    assert gap_states[10][1].position[0] == pytest.approx(samples[10] * 1e-6)
    # The topic lists the profile its publisher offers, as discovery reports it (no history: ros2 bag
    # record writes the same), so that ros2 bag play publishes reliable and volatile again.
    import yaml
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    (offered,) = next(t['topic_metadata']['offered_qos_profiles'] for t in info['topics_with_message_count']
                      if t['topic_metadata']['name'] == '/maglev/gap_state')
    assert (offered['reliability'], offered['durability'], offered['history'], offered['depth']) == \
        ('reliable', 'volatile', 'unknown', 0)


@pytest.mark.unit
@pytest.mark.parametrize('path, says', [('', 'is required'), ('{tmp}', 'exists already'),
                                        ('/proc/bag', 'No such file')])
def test_a_bag_output_that_cannot_be_created_is_the_parameters_error(tmp_path, path, says):
    with pytest.raises(ConfigError, match=f'graph_recorder.output.*{says}'):
        open_output_bag('graph_recorder.output', path.format(tmp=tmp_path))


def test_an_existing_bag_directory_is_refused(tmp_path):
    done = subprocess.run([executable_path('maglev_bringup', 'recorder_node'), '--ros-args',
                           '-p', f'output:={tmp_path}'], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert 'recorder_node.output' in done.stderr and 'exists already' in done.stderr


def test_a_run_killed_mid_run_leaves_a_bag_that_report_recovers(scenario_file, tmp_path):
    """kill -9 of `maglev run` and everything it started, its bag writer among them: the bag has no
    metadata.yaml; `maglev report` rebuilds it from the complete messages (the damaged original kept
    beside it) and reports the record as incomplete, without a traceback; `maglev bag recover` then
    finds nothing to do.  (The runner alone killed leaves a closed bag: test_bag_writer.py.)"""
    path = scenario_file('costa_sensor_offset', duration_s=4.0)
    out = tmp_path / 'run'
    # UDP only: a process killed while it creates a Fast DDS shared-memory port leaves the port's
    # semaphore taken, and later participants on the machine that open the port wait for ever.
    runner = subprocess.Popen(['maglev', 'run', path, '--out', str(out)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, env=dict(os.environ, **udp_only()), start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:   # until the bag holds a few hundred samples
            files = list((out / 'bag').glob('*.mcap')) if (out / 'bag').is_dir() else []
            if files and files[0].stat().st_size > 2_000_000:
                break
            time.sleep(0.1)
        assert files and files[0].stat().st_size > 2_000_000, 'the run wrote no bag'
    finally:
        os.killpg(runner.pid, signal.SIGKILL)
        runner.wait()
    assert not (out / 'bag' / 'metadata.yaml').exists()
    report = subprocess.run(['maglev', 'report', str(out)], capture_output=True, text=True, timeout=300)
    assert 'Traceback' not in report.stderr, report.stderr
    assert report.returncode == 1 and 'incomplete record' in report.stderr, report.stdout + report.stderr
    assert 'rebuilt from its' in report.stderr
    assert (out / 'bag' / 'metadata.yaml').exists() and (out / 'bag.damaged').is_dir()
    samples = sorted({m.sample for _, _, _, m in read_messages(str(out / 'bag'), ['/maglev/truth'])})
    assert len(samples) > 100 and samples == list(range(len(samples)))
    again = subprocess.run(['maglev', 'bag', 'recover', str(out)], capture_output=True, text=True, timeout=60)
    assert again.returncode == 2 and 'nothing to recover' in again.stderr
