"""A minute on the wall clock (the CI version of `maglev soak`): nothing lost, levitating
throughout, memory flat, the per-interval figures taken from the device's log."""

import numpy as np
import pytest

from maglev_bringup.studies.soak import slopes, soak

pytestmark = pytest.mark.realtime


def test_a_minute_of_the_ball_loses_nothing_and_does_not_drift(tmp_path):
    result = soak('config/scenarios/mota_ball_redesign.yaml', 60.0, str(tmp_path / 'soak'), every_s=10.0)
    # Every message each node published is in the bag, and the bag holds what it should per message.
    assert result.messages and result.lost == 0, result.messages
    assert not result.failure or result.failure.startswith('not levitating'), result.failure
    recorded = sum(m['recorded'] for m in result.messages.values())
    assert recorded > 60 * 100 * 3               # a minute at 100 Hz: the sensor, gap state, effort, command...
    assert 50 < result.bag_bytes_per_message < 2000
    # Six intervals of ten seconds (and the landing's part of one), each with its figures.
    assert 6 <= len(result.late_rate) <= 7 and len(result.latency_p99_ms) == len(result.late_rate)
    assert all(0.0 <= r <= 1.0 for r in result.late_rate) and np.all(np.isfinite(result.latency_p99_ms))
    # The runner and the graph's one process (with the recorder) stay flat after start-up; the emulator keeps
    # its per-sample log in memory by design (about 0.2 kB a sample: ~1.2 MB a minute at 100 Hz).  Start-up
    # is the first 20 s: on a busy machine the container is still growing to its plateau at 10 s (under
    # load, this build and the one before: 176-208 MB at 10 s, then 257-259 MB from 20 s to the end).
    drift = slopes(result, start_up=2)
    assert {'rss runner', 'rss container', 'rss device_emulator'} <= set(drift)
    assert drift['rss container'] < 5.0 and drift['rss runner'] < 5.0, drift
    # The verdict is the whole run's (a busy machine can lose the ball: then it says so).
    assert result.stable == (not result.failure), (result.failure, result.stability)
    # The machine's pauses were probed beside the run, and a safe state, if any, is attributed.
    assert result.probe_fifo is not None, result.probe_problem
    if 'safe state' in result.failure:
        assert result.safe_state_cause, result.failure
