"""The machine-pause probe: a process stopped for a while is a pause of that length at that time, in
its log; the log's queries select by length and by time."""

import os
import signal
import time

import pytest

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
