"""plant_node: the simulated EMS body, owner of /clock in lockstep.

Topics (relative names; ``maglev run`` starts every node in namespace ``/maglev``):

* publishes ``truth`` (maglev_msgs/PlantTruth) for sample ``k`` at
  ``t_k = k / control_rate_hz``, and ``/clock`` (rosgraph_msgs/Clock) at ``t_k`` every
  ``clock_period_s`` of simulated time (every sample at 1 kHz, every 5th at 5 kHz: each
  node with use_sim_time takes every /clock message, and the data carry their own stamps);
* subscribes ``coil_command`` (maglev_msgs/CoilCommand); the command of
  sample ``k`` is held over ``[t_k, t_k+1)``, then sample ``k + 1`` is published.
  A ``safe_state`` command (the allocation lost an input) is not an answer in
  lockstep: the plant keeps waiting and its timeout reports the silent stage;
* subscribes ``record_progress`` (maglev_msgs/RecordProgress) when ``record_window``
  is set: the plant goes past sample ``k`` only once the recorder holds every sample
  through ``max(0, k - record_window)`` on every topic it records (sample 0 is re-sent
  until it holds it: the start handshake), and ends only once it holds the last
  sample.  A recorder that falls behind therefore slows the loop down; it never loses
  a sample to a publisher's history.

The run ends after the coil command of the last sample (``duration_s``) has
arrived: every stage has then computed every sample.  Exit status: 0 finished,
3 a coil command did not come within ``command_timeout_s`` (wall time;
``startup_timeout_s`` for sample 0; ``maglev run`` then names the stage that went
silent), 4 the state overflowed (diverged: a result), 5 the state left the
physical range (a failure of the model, :class:`~maglev_plant.plant.UnphysicalState`),
6 the recorder did not keep up within ``command_timeout_s``.
"""

import math

from diagnostic_msgs.msg import DiagnosticStatus
from maglev_msgs.msg import CoilCommand, PlantTruth, RecordProgress
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

from maglev_common.messages import MessageBuilder, sample_stamp
from maglev_common.node import (CLOCK_QOS, SAMPLE_QOS, StageDiagnostics, StopNode, declare_parameters, run_node,
                                wall_time)
from maglev_common.topics import COIL_COMMAND, RECORD_PROGRESS, TRUTH

from .config import (BALL_PLANT_PARAMETERS, BEAM_PLANT_PARAMETERS, PLANT_PARAMETERS, PLATE_PLANT_PARAMETERS,
                     build_ball_plant, build_beam_plant, build_plant, build_plate_plant)
from .plant import UnphysicalState

EXIT_COMMAND_TIMEOUT = 3
EXIT_DIVERGED = 4
EXIT_UNPHYSICAL = 5
EXIT_RECORDER_TIMEOUT = 6
FRAME_ID = 'base_link_frd'  # body frame, x forward, y right, z down (seed 001's gap convention)
build_header = MessageBuilder(Header)
build_truth, build_clock = MessageBuilder(PlantTruth), MessageBuilder(ClockMsg)


class PlantNode(Node):
    """Thin ROS wrapper of :class:`maglev_plant.plant.Plant` (lockstep): the EMS body by default.

    Parameters
    ----------
    node_name, parameters, build
        Default node name, parameter specs and ``build(values) -> Plant`` of the
        plant model (:class:`BallPlantNode` passes the ball's).
    """

    def __init__(self, node_name='plant_node', parameters=PLANT_PARAMETERS, build=build_plant, **node_options):
        super().__init__(node_name, **node_options)
        self.values = declare_parameters(self, parameters)
        self.plant = build(self.values)
        self.exit_status = 0
        self.k = 0
        duration = self.values['duration_s']
        self._last = round(duration * self.plant.rate) if duration else None
        self._window = self.values['record_window']
        self._recorded = -1          # the recorder's complete_through
        self._held = None            # (volts, since) of a command held back for the recorder
        self._ending = None          # (status, message) once the run is over, waiting for the recorder
        self._dof_names = list(self.plant.body.p.dof_names)
        self._clock_every = max(1, round(self.values['clock_period_s'] * self.plant.rate))
        self._clock_msg = None
        self._clock_pub = self.create_publisher(ClockMsg, '/clock', CLOCK_QOS)
        self._truth_pub = self.create_publisher(PlantTruth, TRUTH, SAMPLE_QOS)
        self.create_subscription(CoilCommand, COIL_COMMAND, self._on_command, SAMPLE_QOS)
        if self._window:
            self.create_subscription(RecordProgress, RECORD_PROGRESS, self._on_progress, 10)
        self.diagnostics = StageDiagnostics(self)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(min(0.05, self.values['resend_period_s'], self.values['handshake_period_s']),
                          self._on_watchdog, clock=steady)
        self._started = False
        self._waiting_since = wall_time()
        self._start_when_ready()

    def _start_when_ready(self):
        if self._truth_pub.get_subscription_count() >= self.values['wait_for_subscribers']:
            self._started = True
            self._publish_sample()

    def _publish_sample(self):
        sample = self.plant.sample(self.k)
        stamp = sample_stamp(self.k, self.plant.rate)
        self._truth_msg = build_truth(
            header=build_header(stamp=stamp, frame_id=FRAME_ID), sample=self.k, dof_names=self._dof_names,
            dof_position=sample.position, dof_velocity=sample.velocity, magnet_gaps=sample.magnet_gaps,
            sensor_gaps=sample.sensor_gaps, sensor_accelerations=sample.sensor_accelerations,
            coil_volts=self.plant.body.coil_volts, magnet_forces=sample.magnet_forces,
            coil_currents=sample.coil_currents, at_stop=list(sample.at_stop), added_mass=self.plant.body.added_mass)
        self._clock_msg = build_clock(clock=stamp) if self.k % self._clock_every == 0 else None
        self._send(repeat=False)
        self._waiting_since = self._sent_at

    def _send(self, repeat):
        """Publish the current sample's /clock (if it has one) and truth; count them."""
        if self._clock_msg is not None:
            self._clock_pub.publish(self._clock_msg)
            self.diagnostics.count(self._clock_pub, 'republished' if repeat else 'published')
        self._truth_pub.publish(self._truth_msg)
        self.diagnostics.count(self._truth_pub, 'republished' if repeat else 'published')
        self._sent_at = wall_time()

    def _recorder_has(self):
        """True when the recorder lets the plant go past sample ``k`` (always without a recorder)."""
        if not self._window:
            return True
        final = self._last is not None and self.k >= self._last
        return self._recorded >= (self.k if final else max(0, self.k - self._window))

    def _on_progress(self, msg):
        self._recorded = max(self._recorded, msg.complete_through)
        if self._ending is not None:
            if self._recorder_has():
                self._finish(*self._ending)
        elif self._held is not None and self._recorder_has():
            volts, _ = self._held
            self._held = None
            self._apply(volts)

    def _on_command(self, msg):
        if self._ending is not None or self._held is not None or msg.sample != self.k:
            return  # a repeat of an answered sample, or one already held for the recorder
        if msg.safe_state:
            # In lockstep the allocation's fallback is not an answer: keep waiting, so
            # the timeout names the stage that went silent (hardware applies it).
            self.diagnostics.set(DiagnosticStatus.WARN, f'safe-state command for sample {msg.sample}: '
                                 'an input of the allocation was lost', last_sample=self.k)
            return
        volts = list(msg.volts)
        if len(volts) != len(self.plant.body.coil_volts) or not all(map(math.isfinite, volts)):
            self.get_logger().error(
                f'coil_command.volts for sample {msg.sample} must be {len(self.plant.body.coil_volts)} '
                f'finite values, got {volts}; waiting for a valid command')
            self.diagnostics.set(DiagnosticStatus.ERROR, 'invalid coil command', last_sample=self.k)
            return
        if self._last is not None and self.k >= self._last:
            self._end(0, f'finished at t = {self.plant.time(self.k):.6g} s, {self.k} samples')
        elif self._recorder_has():
            self._apply(volts)
        else:
            self._held = (volts, wall_time())

    def _apply(self, volts):
        """Hold ``volts`` over the current period and publish the next sample."""
        try:
            self.plant.advance(volts)
        except UnphysicalState as error:
            self._end(EXIT_UNPHYSICAL, f'sample {self.k + 1}: {error}')
            return
        if not self.plant.body.is_finite():
            self._end(EXIT_DIVERGED, f'state is no longer finite at sample {self.k + 1}')
            return
        self.k += 1
        self.diagnostics.running(self.k)
        self._publish_sample()

    def _end(self, status, message):
        """The run is over at the current sample: finish once the recorder holds it."""
        self._ending = (status, message)
        self._waiting_since = wall_time()
        if not self._window or self._recorded >= self.k:
            self._finish(status, message)

    def _finish(self, status, message):
        self.exit_status = status
        level = DiagnosticStatus.OK if status == 0 else DiagnosticStatus.ERROR
        self.diagnostics.set(level, message, last_sample=self.k)
        (self.get_logger().info if status == 0 else self.get_logger().error)(message)
        raise StopNode()

    def _on_watchdog(self):
        now = wall_time()
        if not self._started:
            self._start_when_ready()
            return
        limit = self.values['startup_timeout_s' if self.k == 0 else 'command_timeout_s']
        resend = self.values['handshake_period_s' if self.k == 0 else 'resend_period_s']
        if self._ending is not None or self._held is not None:
            since = self._waiting_since if self._held is None else self._held[1]
            if now - since > limit:
                self._finish(EXIT_RECORDER_TIMEOUT, f'the recorder holds every topic only through sample '
                             f'{self._recorded} and the plant is at sample {self.k}: it did not keep up '
                             f'within {limit:g} s')
            elif self.k == 0 and now - self._sent_at > resend:
                self._send(repeat=True)   # the start handshake: until the recorder holds sample 0
        elif now - self._waiting_since > limit:
            self._finish(EXIT_COMMAND_TIMEOUT,
                         f'no coil command for sample {self.k} within {limit:g} s (lockstep stalled)')
        elif now - self._sent_at > resend:
            self._send(repeat=True)


class BallPlantNode(PlantNode):
    """The levitated ball of seed 002 (:mod:`maglev_plant.ball`) in the same lockstep wrapper."""

    def __init__(self, **node_options):
        super().__init__('ball_plant_node', BALL_PLANT_PARAMETERS, build_ball_plant, **node_options)


class BeamPlantNode(PlantNode):
    """The pivoted beam of seed 000 (:mod:`maglev_plant.beam`) in the same lockstep wrapper."""

    def __init__(self, **node_options):
        super().__init__('beam_plant_node', BEAM_PLANT_PARAMETERS, build_beam_plant, **node_options)


class PlatePlantNode(PlantNode):
    """The triangular plate of seed 003 (:mod:`maglev_plant.plate`) in the same lockstep wrapper."""

    def __init__(self, **node_options):
        super().__init__('plate_plant_node', PLATE_PLANT_PARAMETERS, build_plate_plant, **node_options)


def main(args=None):
    """Console script ``plant_node``."""
    return run_node(PlantNode, args)


def beam_main(args=None):
    """Console script ``beam_plant_node``."""
    return run_node(BeamPlantNode, args)


def ball_main(args=None):
    """Console script ``ball_plant_node``."""
    return run_node(BallPlantNode, args)


def plate_main(args=None):
    """Console script ``plate_plant_node``."""
    return run_node(PlatePlantNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
