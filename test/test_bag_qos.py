"""Bags that replay: every topic lists the QoS its publishers offer (offered_qos_profiles)."""

import os

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

from maglev_bringup.analysis.bag import BagWriter, needs_recovery, offered_qos, recover
from maglev_common.node import CLOCK_QOS, DIAGNOSTICS_QOS, SAMPLE_QOS

INFINITE = {'sec': 9223372036, 'nsec': 854775807}
UNSET = {'sec': 0, 'nsec': 0}


def _profiles(bag):
    """``{topic: offered_qos_profiles}`` of a bag's metadata.yaml."""
    with open(os.path.join(bag, 'metadata.yaml'), encoding='utf-8') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    return {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
            for t in info['topics_with_message_count']}


def _policies(profile):
    return {k: profile[k] for k in ('history', 'depth', 'reliability', 'durability')}


def _bag_with_two_topics(path):
    """A bag of one message on a sample topic and one on /diagnostics."""
    writer = BagWriter(str(path))
    types = writer.store.types
    header = types['std_msgs/msg/Header'](stamp=types['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id='')
    for topic, msgtype, qos, message in (
            ('/maglev/gap_state', 'maglev_msgs/msg/DofState', SAMPLE_QOS,
             types['maglev_msgs/msg/DofState'](header=header, sample=0, names=['gap_1'], position=np.array([5e-3]),
                                               velocity=np.array([0.0]))),
            ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', DIAGNOSTICS_QOS,
             types['diagnostic_msgs/msg/DiagnosticArray'](header=header, status=[]))):
        writer.add_topic(topic, msgtype, [offered_qos(qos)])
        writer.write(topic, 1, writer.store.serialize_cdr(message, msgtype))
    writer.close()


def test_the_metadata_lists_each_topics_offered_profiles(tmp_path):
    _bag_with_two_topics(tmp_path / 'bag')
    profiles = _profiles(tmp_path / 'bag')
    (truth,) = profiles['/maglev/gap_state']
    assert _policies(truth) == {'history': 'keep_last', 'depth': 1000, 'reliability': 'reliable',
                                'durability': 'volatile'}
    assert truth['deadline'] == truth['lifespan'] == truth['liveliness_lease_duration'] == UNSET
    assert truth['liveliness'] == 'system_default' and truth['avoid_ros_namespace_conventions'] is False
    (diagnostics,) = profiles['/diagnostics']
    assert _policies(diagnostics) == {'history': 'keep_last', 'depth': 10, 'reliability': 'reliable',
                                      'durability': 'volatile'}
    # The MCAP channels carry them too (rosbag2's MCAP storage reads them from there).
    with open(tmp_path / 'bag' / 'bag.mcap', 'rb') as stream:
        channels = {c.topic: yaml.safe_load(c.metadata['offered_qos_profiles'])
                    for c in make_reader(stream).get_summary().channels.values()}
    assert _policies(channels['/maglev/gap_state'][0]) == _policies(truth)


def test_an_infinite_duration_is_written_as_rosbag2_writes_it():
    from rclpy.duration import Duration, Infinite
    from rclpy.qos import QoSProfile
    profile = offered_qos(QoSProfile(depth=5, deadline=Infinite, lifespan=Duration(seconds=1, nanoseconds=5)))
    assert tuple(profile.deadline) == (INFINITE['sec'], INFINITE['nsec'])
    assert tuple(profile.lifespan) == (1, 5)


def test_a_recovered_bag_keeps_the_profiles(tmp_path):
    bag = tmp_path / 'bag'
    _bag_with_two_topics(bag)
    written = _profiles(bag)
    os.remove(bag / 'metadata.yaml')     # as a killed writer leaves it (no metadata.yaml)
    assert needs_recovery(str(bag))
    recover(str(bag))
    assert _profiles(bag) == written


@pytest.mark.graph
def test_a_runs_bag_lists_the_profiles_its_stages_publish_with(tmp_path):
    """The runner's recorder and node statuses register every topic with the profile its publishers are created with."""
    import rclpy

    from maglev_bringup.compile.scenario import compile_scenario
    from maglev_bringup.nodes.monitor import LockstepRecord, NodeStatuses
    plan = compile_scenario('config/scenarios/costa_sensor_offset.yaml')
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('monitor_probe', context=context)
    bag = BagWriter(str(tmp_path / 'bag'))
    try:
        LockstepRecord(node, plan, bag=bag)
        NodeStatuses(node, bag=bag)
    finally:
        bag.close()
        node.destroy_node()
        rclpy.shutdown(context=context)
    profiles = _profiles(tmp_path / 'bag')
    expected = {'/clock': CLOCK_QOS, '/diagnostics': DIAGNOSTICS_QOS}
    assert set(profiles) == {'/clock', '/diagnostics', '/maglev/truth', '/maglev/dof_state', '/maglev/gap_state',
                             '/maglev/coil_command', '/maglev/gap_sensors/volts', '/maglev/accelerometers/volts',
                             *(f'/maglev/{dof}/effort' for dof in plan.controlled)}
    for topic, listed in profiles.items():
        qos = expected.get(topic, SAMPLE_QOS)
        assert [_policies(p) for p in listed] == [{'history': 'keep_last', 'depth': qos.depth,
                                                   'reliability': 'reliable', 'durability': 'volatile'}], topic
