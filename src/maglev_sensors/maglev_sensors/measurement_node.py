"""measurement_node: raw sensor volts to the DOF state (seed 001 sec. 2.3-2.5, 3.4).

Subscribes ``gap_sensors/volts`` and ``accelerometers/volts``
(maglev_msgs/SensorSample), waits until both have sample ``k``, and publishes

* ``dof_state`` (maglev_msgs/DofState): heave (m), roll, pitch, torsion (rad)
  and their rates, the controllers' input;
* ``gap_state`` (maglev_msgs/DofState): the measured corner gaps gap_1..gap_4
  (m, with any scheduled offset) and corner velocities, the allocation's
  input (and the SISO controllers' one).

If one input lags the other by more than ``input_timeout_s`` (wall time) the
node reports the missing input on /diagnostics.

A dead or frozen sensor channel (:mod:`maglev_sensors.channel_health`) latches the
node's safe state: it reports the channel at ERROR on /diagnostics and publishes no
more state, so the controllers stop and the driver lands the rig on its command
watchdog (fail silent: a state computed from a dead sensor would steer the loop).
"""

from diagnostic_msgs.msg import DiagnosticStatus
from maglev_msgs.msg import DofState, SensorSample
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from maglev_common.messages import MessageBuilder
from maglev_common.node import SAMPLE_QOS, SampleAssembler, SampleCache, StageDiagnostics, declare_parameters, run_node
from maglev_common.timebase import stamp_seconds
from maglev_common.topics import ACCELEROMETER_VOLTS, DOF_STATE, GAP_SENSOR_VOLTS, GAP_STATE
from maglev_common.validation import ConfigError

from .config import MEASUREMENT_PARAMETERS, build_measurement
from .sensor_node import sensor_sample_problem

_INPUTS = (GAP_SENSOR_VOLTS, ACCELEROMETER_VOLTS)
build_dof_state = MessageBuilder(DofState)


class MeasurementNode(Node):
    """Thin ROS wrapper of :class:`maglev_sensors.measurement.MeasurementProcessor`."""

    def __init__(self, **node_options):
        super().__init__('measurement_node', **node_options)
        self.values = declare_parameters(self, MEASUREMENT_PARAMETERS)
        self.processor = build_measurement(self.values)
        self._expected = {_INPUTS[0]: list(self.values['gap_channel_ids']),
                          _INPUTS[1]: list(self.values['accel_channel_ids'])}
        self._dof_names = list(self.values['dof_names'])
        self._gap_names = list(self.values['gap_channel_ids'])
        self._inputs = SampleAssembler(_INPUTS)
        self._dof_pub = self.create_publisher(DofState, DOF_STATE, SAMPLE_QOS)
        self._gap_pub = self.create_publisher(DofState, GAP_STATE, SAMPLE_QOS)
        for topic in _INPUTS:
            self.create_subscription(SensorSample, topic,
                                     lambda msg, topic=topic: self._on_sample(topic, msg), SAMPLE_QOS)
        self.diagnostics = StageDiagnostics(self)
        self._cache = SampleCache(self.diagnostics)
        self.create_timer(0.1, self._check_inputs, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_sample(self, topic, msg):
        if self._cache.replay(msg.sample):
            return
        problem = sensor_sample_problem(topic, msg, self._expected[topic])
        if problem:
            self._reject(msg.sample, problem)
            return
        inputs = self._inputs.add(msg.sample, topic, msg)
        if inputs is None:
            return
        gaps, accels = inputs[_INPUTS[0]], inputs[_INPUTS[1]]
        t = stamp_seconds(gaps.header.stamp.sec, gaps.header.stamp.nanosec)
        try:
            state = self.processor.update(t, gaps.volts, accels.volts)
        except ConfigError as error:
            self._reject(msg.sample, str(error))
            return
        if state.fault:
            if self.diagnostics.level != DiagnosticStatus.ERROR:
                self.get_logger().error(f'sensor fault at sample {msg.sample}: {state.fault}')
            self.diagnostics.set(DiagnosticStatus.ERROR, f'safe state: sensor fault, state no longer '
                                 f'published: {state.fault}', last_sample=self._cache.sample)
            return
        dof = build_dof_state(header=gaps.header, sample=msg.sample, names=self._dof_names,
                              position=state.dof_position, velocity=state.dof_velocity)
        corners = build_dof_state(header=gaps.header, sample=msg.sample, names=self._gap_names,
                                  position=state.gap_position, velocity=state.gap_velocity)
        self._cache.publish(msg.sample, (self._dof_pub, dof), (self._gap_pub, corners))
        message = 'averaging accelerometer reference' if state.calibrating else 'running'
        self.diagnostics.running(msg.sample, message)

    def _reject(self, sample, reason):
        self.diagnostics.reject(self.get_logger(), sample, reason, self._cache.sample)

    def _check_inputs(self):
        pending = self._inputs.pending()
        if pending and pending[2] > self.values['input_timeout_s']:
            sample, missing, age = pending
            self.diagnostics.set(DiagnosticStatus.ERROR,
                                 f'lost input {", ".join(missing)}: sample {sample} incomplete for {age:.2f} s',
                                 last_sample=self._cache.sample)


def main(args=None):
    """Console script ``measurement_node``."""
    return run_node(MeasurementNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
