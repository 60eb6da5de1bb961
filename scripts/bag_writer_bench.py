"""What a bag write costs: rosbags' rosbag2 MCAP writer (the one ``maglev run`` uses) against the mcap
package's own writer, on the messages of a vehicle run.

The messages are the serialised ``maglev_msgs`` of ``costa_sensor_offset`` (one sample of each topic,
written ``--samples`` times with increasing stamps), so the sizes and the mix are a run's.  Each
writer gets the same byte strings; the time is the write loop and the close, per message::

    source ./env.sh && python scripts/bag_writer_bench.py --samples 5000
"""

import argparse
import os
import tempfile
import time

from maglev_msgs.msg import CoilCommand, DofEffort, DofState, PlantTruth, SensorSample
from mcap.writer import CompressionType, Writer as McapWriter
from rclpy.serialization import serialize_message

from maglev_bringup.analysis.bag import BagWriter


def run_messages():
    """``[(topic, msgtype, cdr)]`` of one vehicle sample: truth, the sensors, the states, four efforts, the command."""
    four = [0.005, 0.0051, 0.0049, 0.005]
    truth = PlantTruth(sample=7, dof_names=['heave', 'roll', 'pitch', 'torsion'], dof_position=four,
                       dof_velocity=[0.0] * 4, magnet_gaps=four, sensor_gaps=four, sensor_accelerations=[0.0] * 4,
                       coil_volts=[20.0] * 4, magnet_forces=[240.0] * 4, coil_currents=[10.0] * 4,
                       at_stop=[False] * 4, added_mass=0.0)
    messages = [('/maglev/truth', 'maglev_msgs/msg/PlantTruth', truth)]
    for topic in ('gap_sensors/volts', 'accelerometers/volts'):
        messages.append((f'/maglev/{topic}', 'maglev_msgs/msg/SensorSample',
                         SensorSample(sample=7, channel_ids=['gap_1', 'gap_2', 'gap_3', 'gap_4'], volts=[2.5] * 4)))
    for topic, names in (('dof_state', ['heave', 'roll', 'pitch', 'torsion']),
                         ('gap_state', ['gap_1', 'gap_2', 'gap_3', 'gap_4'])):
        messages.append((f'/maglev/{topic}', 'maglev_msgs/msg/DofState',
                         DofState(sample=7, names=names, position=four, velocity=[0.0] * 4)))
    for dof in ('heave', 'roll', 'pitch', 'torsion'):
        messages.append((f'/maglev/{dof}/effort', 'maglev_msgs/msg/DofEffort',
                         DofEffort(sample=7, dof=dof, effort=1.0, reference=0.005, error=0.0)))
    messages.append(('/maglev/coil_command', 'maglev_msgs/msg/CoilCommand', CoilCommand(sample=7, volts=[20.0] * 4)))
    return [(topic, msgtype, serialize_message(msg)) for topic, msgtype, msg in messages]


def time_rosbags(directory, messages, samples):
    bag = BagWriter(os.path.join(directory, 'rosbags'))
    for topic, msgtype, _ in messages:
        bag.add_topic(topic, msgtype)
    start = time.perf_counter()
    for k in range(samples):
        for topic, _, data in messages:
            bag.write(topic, k * 1_000_000, data)
    bag.close()
    return time.perf_counter() - start


def time_mcap(directory, messages, samples):
    with open(os.path.join(directory, 'mcap.mcap'), 'wb') as stream:
        writer = McapWriter(stream, compression=CompressionType.NONE)
        writer.start(profile='ros2', library='bag_writer_bench')
        schema = writer.register_schema(name='raw', encoding='ros2msg', data=b'')
        channels = {topic: writer.register_channel(topic=topic, message_encoding='cdr', schema_id=schema)
                    for topic, _, _ in messages}
        start = time.perf_counter()
        for k in range(samples):
            for topic, _, data in messages:
                writer.add_message(channels[topic], log_time=k * 1_000_000, data=data, publish_time=k * 1_000_000)
        writer.finish()
        return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--samples', type=int, default=5000)
    args = parser.parse_args()
    messages = run_messages()
    count = args.samples * len(messages)
    size = sum(len(d) for _, _, d in messages) / len(messages)
    print(f'{len(messages)} topics, {size:.0f} bytes a message on average, {count} messages')
    with tempfile.TemporaryDirectory() as directory:
        for name, bench in (('rosbags (rosbag2 MCAP, metadata.yaml)', time_rosbags),
                            ('mcap package (uncompressed chunks)', time_mcap)):
            seconds = bench(directory, messages, args.samples)
            print(f'{name}: {seconds * 1e6 / count:.2f} us a message')


if __name__ == '__main__':
    main()
