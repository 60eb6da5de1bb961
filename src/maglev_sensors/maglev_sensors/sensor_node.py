"""Shared body of the sensor-model nodes: plant truth in, one SensorSample out.

A sensor-model node subscribes ``truth`` (maglev_msgs/PlantTruth), applies its
model to one field of it and publishes the raw volts on ``<topic>``
(maglev_msgs/SensorSample), the hardware boundary: a real DAQ driver publishes
the same topic.
"""

import math

from maglev_msgs.msg import PlantTruth, SensorSample
from rclpy.node import Node

from maglev_common.messages import MessageBuilder
from maglev_common.node import SAMPLE_QOS, SampleCache, StageDiagnostics, declare_parameters
from maglev_common.timebase import stamp_seconds
from maglev_common.topics import TRUTH
from maglev_common.validation import ConfigError

build_sensor_sample = MessageBuilder(SensorSample)


def sensor_sample_problem(topic, msg, channel_ids):
    """'' if the SensorSample ``msg`` carries finite volts for exactly ``channel_ids``, else what is wrong."""
    if list(msg.channel_ids) != list(channel_ids) or len(msg.volts) != len(msg.channel_ids) \
            or not all(map(math.isfinite, msg.volts)):
        return f'{topic}: expected finite volts for channels {list(channel_ids)}, got {list(msg.channel_ids)} = ' \
               f'{list(msg.volts)}'
    return ''


class SensorModelNode(Node):
    """Publishes ``model.measure(getattr(truth, truth_field))`` for every truth sample.

    Parameters
    ----------
    name : str
        Default node name.
    specs : list of ParameterSpec
    build : callable
        Builds the sensor model from the validated parameter values.
    truth_field : str
        PlantTruth field the sensors see (e.g. ``sensor_gaps``).
    topic : str
        Output topic (relative).
    extra_field : str, optional
        A second PlantTruth field passed to ``measure`` (the Hall sensor's coil currents).
    """

    def __init__(self, name, specs, build, truth_field, topic, extra_field=None, **node_options):
        super().__init__(name, **node_options)
        values = declare_parameters(self, specs)
        self.model = build(values)
        self._channel_ids = list(values['channel_ids'])
        self._field = truth_field
        self._extra = extra_field
        self._publisher = self.create_publisher(SensorSample, topic, SAMPLE_QOS)
        self.create_subscription(PlantTruth, TRUTH, self._on_truth, SAMPLE_QOS)
        self.diagnostics = StageDiagnostics(self)
        self._cache = SampleCache(self.diagnostics)

    def _on_truth(self, truth):
        if self._cache.replay(truth.sample):
            return
        try:
            t = stamp_seconds(truth.header.stamp.sec, truth.header.stamp.nanosec)
            extra = () if self._extra is None else (getattr(truth, self._extra),)
            volts = self.model.measure(getattr(truth, self._field), t, *extra)
        except ConfigError as error:
            self.diagnostics.reject(self.get_logger(), truth.sample, str(error), self._cache.sample)
            return
        out = build_sensor_sample(header=truth.header, sample=truth.sample,
                                  channel_ids=self._channel_ids, volts=volts)
        self._cache.publish(truth.sample, (self._publisher, out))
        self.diagnostics.running(truth.sample)
