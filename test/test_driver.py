"""The lifecycle serial driver in process against the emulated device on a pty: its checks of the
device, its lifecycle, and its command watchdog's safe state."""

import os
import re
import subprocess
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import State
from lifecycle_msgs.srv import GetState
from maglev_msgs.msg import CoilCommand, SensorSample
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter

from maglev_bringup.device.device import HANDSHAKE_TICKS
from maglev_bringup.run.launcher import executable_path
from maglev_hardware.serial_driver_node import SerialDriverNode

BALL = 'config/scenarios/mota_ball_redesign.yaml'


@pytest.fixture
def ball_device(tmp_path):
    """The ball's device emulator on a pty, and rclpy initialised for an in-process driver node:
    yields the driver's parameter overrides for it (port, rate, channels, coils)."""
    link = str(tmp_path / 'daq')
    emulator = subprocess.Popen([executable_path('maglev_bringup', 'device_emulator'), '--scenario', BALL,
                                 '--link', link], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 20.0
        while not os.path.lexists(link) and time.monotonic() < deadline:
            time.sleep(0.05)
        rclpy.init()
        try:
            yield [Parameter('port', value=link), Parameter('control_rate_hz', value=100.0),
                   Parameter('channel_ids', value=['gap_1']), Parameter('channel_topics', value=['position_sensors/volts']),
                   Parameter('coils', value=1), Parameter('safe_volts', value=[0.0]),
                   Parameter('landing_volts', value=[0.0])]
        finally:
            rclpy.shutdown()
    finally:
        emulator.terminate()
        emulator.wait(timeout=10)


def _with(overrides, **values):
    replaced = {name: Parameter(name, value=value) for name, value in values.items()}
    return [replaced.pop(p.name, p) for p in overrides] + list(replaced.values())


class DriverObserver:
    """What a driver node shows from outside: its samples, its diagnostics, its lifecycle state."""

    def __init__(self, driver):
        self.node = rclpy.create_node('observer')
        self.samples, self.messages = [], []
        self.node.create_subscription(SensorSample, 'position_sensors/volts', lambda m: self.samples.append(m.sample),
                                      1000)
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.messages.extend(s.message for s in m.status), 100)
        self._state = self.node.create_client(GetState, f'{driver.get_name()}/get_state')
        self.executor = SingleThreadedExecutor()
        for node in (driver, self.node):
            self.executor.add_node(node)

    def spin_until(self, condition, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while not condition() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
        return condition()

    def state(self):
        assert self.spin_until(self._state.service_is_ready), 'no get_state service'
        future = self._state.call_async(GetState.Request())
        assert self.spin_until(future.done), 'get_state did not answer'
        return future.result().current_state.id

    def destroy(self):
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.mark.graph
def test_the_driver_refuses_a_device_that_does_not_match(ball_device):
    """configure checks the device's INFO against the parameters and fails naming the mismatch."""
    node = SerialDriverNode(parameter_overrides=_with(ball_device, channel_ids=['gap_1', 'gap_2'],
                                                      channel_topics=['position_sensors/volts'] * 2))
    observer = DriverObserver(node)
    assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert 'the device has 1 channels and 1 coils, the parameters expect 2 and 1' in node.diagnostics.message
    assert observer.state() == State.PRIMARY_STATE_UNCONFIGURED
    observer.destroy()
    node.destroy_node()


@pytest.mark.graph
def test_the_driver_streams_again_after_deactivate_and_activate(ball_device):
    """Lifecycle cycling against the emulated device: configure, activate (samples stream), deactivate
    (lands, STOP), activate again (a second session streams from where the device's clock is), cleanup."""
    node = SerialDriverNode(parameter_overrides=_with(ball_device, landing_ramp_s=0.1, landing_hold_s=0.1))
    observer = DriverObserver(node)
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    sessions = []
    for _ in range(2):
        observer.samples.clear()
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert observer.spin_until(lambda: len(observer.samples) > 20), 'no samples streamed'
        sessions.append((observer.samples[0], observer.samples[-1]))
        before = len(observer.messages)
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert observer.spin_until(lambda: 'landed, coils off' in observer.messages[before:]), observer.messages
    assert sessions[1][0] > sessions[0][1]   # the device's clock ran on between the sessions
    assert not [m for m in observer.messages if m.startswith('safe state')]
    assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
    assert observer.state() == State.PRIMARY_STATE_UNCONFIGURED
    observer.destroy()
    node.destroy_node()


def _first_safe_state(ball_device, answers):
    """The driver on the emulated ball, beside an ``allocation_node`` that answers each sample for which
    ``answers(sample)`` is true: the first safe-state message on the driver's /diagnostics."""
    node = SerialDriverNode(parameter_overrides=ball_device)
    observer = DriverObserver(node)
    allocation = rclpy.create_node('allocation_node')
    commands = allocation.create_publisher(CoilCommand, 'coil_command', 10)

    def answer(msg):
        if answers(msg.sample):
            commands.publish(CoilCommand(sample=msg.sample, volts=[0.0]))
    allocation.create_subscription(SensorSample, 'position_sensors/volts', answer, 10)
    observer.executor.add_node(allocation)
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert observer.spin_until(lambda: [m for m in observer.messages if m.startswith('safe state')]), \
            observer.messages
        return next(m for m in observer.messages if m.startswith('safe state'))
    finally:
        node.trigger_deactivate()
        observer.destroy()
        allocation.destroy_node()
        node.destroy_node()


@pytest.mark.graph
def test_the_command_watchdog_names_the_last_tick_commanded_and_who_publishes_the_commands(ball_device):
    """A graph that answers 100 samples and then falls silent: the driver latches its safe state, and the
    reason says which tick was commanded last, where the device was, and which node owes the commands."""
    answered = []

    def first_hundred(sample):
        if len(answered) < 100:     # (the watchdog arms after 25 answered in time)
            answered.append(sample)
            return True
        return False
    reason = _first_safe_state(ball_device, first_hundred)
    match = re.fullmatch(r'safe state: no coil command for 30 ms \(the last for tick (\d+), the device at tick '
                         r'(\d+), \d+ stale since; published by allocation_node\)', reason)
    assert match, reason
    last, device = map(int, match.groups())
    assert last in answered and device >= last + 2      # 30 ms at 100 Hz: 3 ticks, give or take one


@pytest.mark.graph
def test_a_loop_that_misses_a_third_of_its_deadlines_is_landed_naming_the_count(ball_device):
    """An allocation that answers two samples in three: no command stops for 30 ms, but a third of the
    ticks hold the previous command a period longer, above max_missed_fraction (20 %) of a 0.5 s window
    (50 ticks at 100 Hz): the driver latches its safe state and says how many it missed, and who owes them.
    (The start handshake's ticks are all answered: the device's clock starts once they are.)"""
    reason = _first_safe_state(ball_device, lambda sample: sample < HANDSHAKE_TICKS or sample % 3 != 0)
    match = re.fullmatch(r'safe state: the loop missed (\d+) of its last 50 deadlines \((\d+)%, at most 20%: no '
                         r'command for the tick before the next sample\) \(the last for tick \d+, the device at tick '
                         r'\d+, \d+ stale since; published by allocation_node\)', reason)
    assert match, reason
    missed, percent = map(int, match.groups())
    assert 11 <= missed <= 50 and percent == round(100 * missed / 50)   # just over 10, or a third: ~17
