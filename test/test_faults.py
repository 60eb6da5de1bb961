"""A subset of the wall-clock fault campaign (`maglev fault-campaign`) in CI: each fault is named
by the run, the coils are at the safe level within a few periods, and the ball comes down on its
support without touching the coil."""

import pauses
import pytest

from maglev_bringup.analysis.landing import landing
from maglev_bringup.analysis.wall_clock import realtime_stability
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.run.fault_injection import Fault
from maglev_bringup.run.hil import run_hil
from maglev_bringup.run.launcher import udp_only

pytestmark = pytest.mark.realtime

BALL = 'config/scenarios/mota_ball_redesign.yaml'
AT_S = 2.0
WATCHDOG_PERIODS = 3 + 2       # 30 ms at 100 Hz, and the tick the fault falls in and the next


@pytest.fixture(autouse=True)
def udp_only_dds(monkeypatch):
    """DDS over UDP only, as `maglev fault-campaign` runs: a process killed while it creates a Fast
    DDS shared-memory port (a sender creates the port of a reader it has not reached yet) leaves the
    port's semaphore taken, on which every later opener of that port waits for ever."""
    for name, value in udp_only().items():
        monkeypatch.setenv(name, value)


@pytest.mark.parametrize('fault, named', [
    (Fault('kill', 'heave_state_feedback', AT_S), ['heave_state_feedback exited with status -9']),
    (Fault('stop', 'allocation_node', AT_S, 0.5), ['no coil command for 30 ms', 'published by allocation_node',
                                                   'with allocation_node: not scheduled for']),
    (Fault('stop', 'serial_driver_node', AT_S, 0.5), ['serial_driver_node stalled']),
    (Fault('nan', 'heave_state_feedback', AT_S), ['no coil command for 30 ms',
                                                  'with allocation_node: heave is not finite: [nan]']),
], ids=['SIGKILL controller', 'SIGSTOP allocation 0.5 s', 'SIGSTOP driver 0.5 s', 'controller NaN'])
def test_a_fault_is_named_and_the_ball_lands_clear_of_its_coil(tmp_path, fault, named):
    plan = compile_scenario(BALL)
    safe = plan.allocation().parameters['safe_volts']
    # What a fault does can only be judged on a ball that was levitating when it came.  A machine
    # pause (a hypervisor stopping every process) before the fault trips the 30 ms watchdogs and lands
    # the ball: a run lost before its fault is tried again only if the pause probe saw the machine
    # pause between the loop's start and the fault, up to three runs (test/pauses.py); one lost with
    # no machine pause fails the test at once, saying so.
    def attempt(n):
        result = run_hil(BALL, str(tmp_path / f'run{n}'), duration=AT_S + 2.0, inject=fault, after_landing_s=1.0)
        assert result.fault_at_s is not None, f'the fault was never injected: {result.failure}'
        return result, landing(result.log, result.fault_at_s, plan.gap_stops, safe)

    def judge(run):
        result, figures = run
        return (figures.levitating_before, f'the ball was not levitating before the fault ({result.failure})',
                pauses.device_window(result.log, end_s=result.fault_at_s))
    result, figures = pauses.until_held(attempt, judge, tmp_path, 'the ball levitating when the fault came')
    assert figures.levitating_before
    stable, reason = realtime_stability(plan, result.log, result.landing_s, result.safe_states)
    assert not stable
    said = result.failure + ' ' + reason
    assert all(words in said for words in named), said
    assert figures.safe_after_periods is not None and figures.safe_after_periods <= WATCHDOG_PERIODS, figures
    assert not figures.reached_rail and figures.lowest_gap > plan.gap_stops[0] + 5e-3, figures
    assert figures.landed, figures
