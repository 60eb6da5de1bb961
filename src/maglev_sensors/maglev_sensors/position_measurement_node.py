"""position_measurement_node: volts of position-only sensors to gaps and coordinates.

Subscribes ``input_topic`` (maglev_msgs/SensorSample) and publishes, per sample,
``gap_state`` (maglev_msgs/DofState: the gaps named by ``channel_ids``) and
``dof_state`` (the coordinates ``dof_names``, ``q = pinv(S) s``); rates are
backward differences (see :mod:`maglev_sensors.position_measurement`).
"""

from maglev_msgs.msg import DofState, SensorSample
from rclpy.node import Node

from maglev_common.messages import MessageBuilder
from maglev_common.node import SAMPLE_QOS, SampleCache, StageDiagnostics, declare_parameters, run_node
from maglev_common.topics import DOF_STATE, GAP_STATE

from .config import POSITION_MEASUREMENT_PARAMETERS, build_position_measurement
from .sensor_node import sensor_sample_problem

build_dof_state = MessageBuilder(DofState)


class PositionMeasurementNode(Node):
    """Thin ROS wrapper of :class:`maglev_sensors.position_measurement.PositionMeasurement`."""

    def __init__(self, **node_options):
        super().__init__('position_measurement_node', **node_options)
        self.values = declare_parameters(self, POSITION_MEASUREMENT_PARAMETERS)
        self.processor = build_position_measurement(self.values)
        self._channels = list(self.values['channel_ids'])
        self._dof_names = list(self.values['dof_names'])
        self._topic = self.values['input_topic']
        self._dof_pub = self.create_publisher(DofState, DOF_STATE, SAMPLE_QOS)
        self._gap_pub = self.create_publisher(DofState, GAP_STATE, SAMPLE_QOS)
        self.create_subscription(SensorSample, self._topic, self._on_sample, SAMPLE_QOS)
        self.diagnostics = StageDiagnostics(self)
        self._cache = SampleCache(self.diagnostics)

    def _on_sample(self, msg):
        if self._cache.replay(msg.sample):
            return
        problem = sensor_sample_problem(self._topic, msg, self._channels)
        if problem:
            self.diagnostics.reject(self.get_logger(), msg.sample, problem, self._cache.sample)
            return
        state = self.processor.update(list(msg.volts))
        dof = build_dof_state(header=msg.header, sample=msg.sample, names=self._dof_names,
                              position=state.dof_position, velocity=state.dof_velocity)
        gaps = build_dof_state(header=msg.header, sample=msg.sample, names=self._channels,
                               position=state.gap_position, velocity=state.gap_velocity)
        self._cache.publish(msg.sample, (self._dof_pub, dof), (self._gap_pub, gaps))
        self.diagnostics.running(msg.sample)


def main(args=None):
    """Console script ``position_measurement_node``."""
    return run_node(PositionMeasurementNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
