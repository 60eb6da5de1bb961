"""The machine-pause probe: a process stopped for a while is a pause of that length at that time, in
its log; the log's queries select by length and by time; a wall-clock attempt that failed is tried
again only where the probe saw the machine pause during it (test/pauses.py)."""

import os
import signal
import time

import pytest

import pauses
from maglev_bringup.run.pause_probe import THRESHOLD_S, Pause, PauseLog, PauseProbe


# The length of a real 0.3 s SIGSTOP, measured on the wall clock: a machine pause can lengthen it.
@pytest.mark.timing
def test_a_probe_stopped_for_0_3_s_logs_a_pause_of_0_3_s_at_that_time(tmp_path):
    with PauseProbe(str(tmp_path / 'pauses.json')) as probe:
        time.sleep(0.5)                 # started and sleeping
        stopped = time.monotonic()
        os.kill(probe._process.pid, signal.SIGSTOP)
        time.sleep(0.3)
        os.kill(probe._process.pid, signal.SIGCONT)
        resumed = time.monotonic()
        time.sleep(0.2)
    log = probe.log
    assert log is not None, probe.problem
    assert log.wakeups > 100 and log.threshold_s == THRESHOLD_S
    long = log.over(0.25)
    assert len(long) == 1, log.pauses
    assert 0.28 < long[0].length_s < 0.5
    assert stopped - 0.05 <= long[0].start_s and long[0].end_s <= resumed + 0.05
    assert long[0] in log.overlapping(stopped, resumed)


def test_pauses_are_selected_by_length_and_by_the_time_they_overlap():
    log = PauseLog(True, 1000, 0.01, [Pause(10.0, 0.02), Pause(20.0, 0.05), Pause(30.0, 0.5)])
    assert log.over(0.03) == [Pause(20.0, 0.05), Pause(30.0, 0.5)]
    assert Pause(30.0, 0.5).start_s == 29.5
    assert log.overlapping(29.0, 29.6) == [Pause(30.0, 0.5)]     # it began within the window
    assert log.overlapping(19.96, 19.97) == [Pause(20.0, 0.05)]  # the window within it
    assert log.overlapping(20.01, 29.4) == []


class _FakeProbe:
    """A PauseProbe that hands out the logs of ``logs`` in turn (None: no log)."""

    logs = []

    def __init__(self, path):
        self.log, self.problem = None, ''

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.log = _FakeProbe.logs.pop(0)
        self.problem = '' if self.log else 'pause_probe exited with status 1, no log'
        return False


@pytest.fixture
def probe_logs(monkeypatch):
    monkeypatch.setattr(pauses, 'PauseProbe', _FakeProbe)
    return _FakeProbe.logs


def _attempts(outcomes):
    """attempt(n) and judge(result) over ``outcomes``: (held, reason, window) of each attempt; the attempts made."""
    made = []
    return made, (lambda n: made.append(n) or outcomes[n]), (lambda outcome: outcome)


def test_an_attempt_that_failed_with_no_machine_pause_fails_at_once_saying_so(probe_logs, tmp_path):
    probe_logs[:] = [PauseLog(True, 1000, 0.01, [Pause(5.0, 0.2)])]     # a pause, but before the loop
    made, attempt, judge = _attempts([(False, 'magnet 1 touched a stop', (10.0, 20.0)), (True, '', None)])
    with pytest.raises(pytest.fail.Exception, match=r'levitating: attempt 1 of 3 failed: magnet 1 touched a stop; '
                       r'not retried: the pause probe recorded no machine pause over 10 ms during its loop'):
        pauses.until_held(attempt, judge, tmp_path, 'levitating')
    assert made == [0]


def test_an_attempt_is_retried_only_after_one_the_machine_paused_in(probe_logs, tmp_path):
    probe_logs[:] = [PauseLog(True, 1000, 0.01, [Pause(15.0, 0.08)]), PauseLog(True, 1000, 0.01, [])]
    made, attempt, judge = _attempts([(False, 'a safe state', (10.0, 20.0)), (True, '', (30.0, 40.0))])
    assert pauses.until_held(attempt, judge, tmp_path, 'levitating') == (True, '', (30.0, 40.0))
    assert made == [0, 1]


def test_attempts_that_all_failed_in_machine_pauses_fail_naming_each(probe_logs, tmp_path):
    probe_logs[:] = [PauseLog(True, 1000, 0.01, [Pause(15.0, 0.08)]) for _ in range(3)]
    made, attempt, judge = _attempts([(False, f'lost {n}', None) for n in range(3)])
    with pytest.raises(pytest.fail.Exception, match=r'none of 3 attempts held, each retried because the pause '
                       r'probe recorded the machine pausing during it: attempt 1 \(lost 0\), during which the '
                       r'machine paused 1 time\(s\), the longest 80 ms; attempt 2'):
        pauses.until_held(attempt, judge, tmp_path, 'levitating')
    assert made == [0, 1, 2]


@pytest.mark.parametrize('log, says', [
    (None, 'the pause probe gave no log (pause_probe exited with status 1, no log)'),
    (PauseLog(False, 1000, 0.01, [Pause(15.0, 0.08)]), 'the pause probe ran without SCHED_FIFO'),
], ids=['no log', 'no SCHED_FIFO'])
def test_no_retry_without_a_probe_that_can_tell_the_machine_s_pauses(probe_logs, tmp_path, log, says):
    probe_logs[:] = [log]
    made, attempt, judge = _attempts([(False, 'lost', None), (True, '', None)])
    with pytest.raises(pytest.fail.Exception) as failed:
        pauses.until_held(attempt, judge, tmp_path, 'levitating')
    assert says in str(failed.value) and made == [0]


def test_the_window_of_a_device_log_is_its_stream_up_to_an_end():
    log = {'wall_s': [100.0, 100.01, 105.0]}
    assert pauses.device_window(log) == (100.0, 105.0)
    assert pauses.device_window(log, end_s=102.0) == (100.0, 102.0)
    assert pauses.device_window({}) is None and pauses.device_window(None) is None
