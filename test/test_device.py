"""The emulated device's loop in lockstep (maglev_bringup.analysis.device_twin): its codes, converters
and arrival-time hold levitate the vehicle, and what each actuation leaves to the graph's latency."""

import numpy as np

from maglev_bringup.analysis.device_twin import device_twin
from maglev_bringup.compile.scenario import compile_scenario

VEHICLE = 'config/scenarios/costa_realtime.yaml'


def _device_loop(plan, fraction):
    """The device's true sensor gaps over the plan's duration, its loop stepped in lockstep
    (:func:`~maglev_bringup.analysis.device_twin.device_twin`) with every D/A command arriving ``fraction`` of a
    period after its sample."""
    return device_twin(plan, round(plan.duration_s * plan.control_rate_hz), fraction)['true_sensor_gaps']


def test_the_device_path_levitates_the_vehicle_and_a_half_period_of_latency_does_not():
    """Codes, converters and the arrival-time hold are right (the vehicle levitates with prompt commands);
    the seed-001 loop at 125 Hz does not survive commands that arrive half a period late (docs/hardware.md)."""
    plan = compile_scenario(VEHICLE, [('actuation', 'on_arrival')])
    plan.control_rate_hz = 125.0
    for node in plan.nodes:
        if 'control_rate_hz' in node.parameters:
            node.parameters['control_rate_hz'] = 125.0
    prompt = _device_loop(plan, 0.0)
    assert np.all((prompt > 4.0e-3) & (prompt < 6.5e-3))
    assert np.allclose(prompt[-1], 5.5e-3, atol=0.4e-3)
    assert np.min(_device_loop(plan, 0.5)) < 0.5e-3           # lost: on the rail


def test_on_arrival_the_vehicle_at_250_hz_holds_commands_1_6_ms_into_the_period_and_is_lost_at_2_4_ms():
    """What ``on_arrival`` actuation leaves to the graph's latency: the continuous design at 250 Hz, every
    command arriving the same time after its sample: 1.6 ms (0.4 period) levitates, 2.4 ms (0.6 period)
    puts a corner on the rail.  A graph one process per node answers 1.6-3.1 ms into the period (p50)."""
    plan = compile_scenario(VEHICLE, [('actuation', 'on_arrival'), ('control_rate_hz', 250.0)])
    held = _device_loop(plan, 0.4)
    assert np.all((held > 4.0e-3) & (held < 6.5e-3))
    assert np.min(_device_loop(plan, 0.6)) < 0.5e-3           # lost: on the rail


def test_next_tick_the_device_path_does_not_depend_on_when_in_the_period_commands_arrive():
    """The timing contract: with ``next_tick`` the command of tick k acts from tick k + 1, so commands
    arriving at once or 0.9 of a period late give the same record, bit for bit, and it levitates
    (``costa_realtime``, 500 Hz); the lockstep twin is that loop (maglev_bringup.analysis.device_twin)."""
    plan = compile_scenario(VEHICLE)
    assert plan.actuation == 'next_tick' and plan.control_rate_hz == 500.0
    at_once, late_in_period = _device_loop(plan, 0.0), _device_loop(plan, 0.9)
    np.testing.assert_array_equal(at_once, late_in_period)
    assert np.all((at_once > 4.0e-3) & (at_once < 6.5e-3))
    assert np.allclose(at_once[-1], 5.5e-3, atol=0.4e-3)
    twin = device_twin(plan, 200, fraction=0.5)
    np.testing.assert_array_equal(twin['sensor_volts'], device_twin(plan, 200)['sensor_volts'])
