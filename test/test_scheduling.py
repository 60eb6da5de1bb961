"""Real-time scheduling of the node processes (MAGLEV_RT_PRIORITY): asked for, applied where
permitted, refused with the variable and its range named."""

import os
import subprocess
import sys

import pytest

from maglev_bringup.launcher import executable_path
from maglev_common.scheduling import ENV, priority_from_environment
from maglev_common.validation import ConfigError

pytestmark = pytest.mark.unit

#: A process that applies the variable as a node process does and says what policy it then runs under.
PROBE = ('import os; from maglev_common.scheduling import schedule_from_environment as s; '
         'p = s("probe"); print(p, os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)')


@pytest.mark.parametrize('value, priority', [('', None), (' ', None), ('50', 50), ('1', 1), ('99', 99)])
def test_the_priority_asked_for(value, priority):
    assert priority_from_environment({ENV: value}) == priority
    assert priority_from_environment({}) is None


@pytest.mark.parametrize('value', ['0', '100', '-5', 'high', '5.5'])
def test_a_priority_out_of_range_is_refused_naming_the_variable_and_the_range(value):
    with pytest.raises(ConfigError, match=rf'{ENV}: must be an integer in \[1, 99\].*{value!r}'):
        priority_from_environment({ENV: value})


def _probe(value):
    done = subprocess.run([sys.executable, '-c', PROBE], env=dict(os.environ, **{ENV: value}),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return done.stdout.split(), done.stderr


@pytest.mark.skipif(os.sched_getscheduler(0) != os.SCHED_OTHER,
                    reason='the test process is not under the default policy')
def test_a_process_asking_for_a_priority_runs_under_sched_fifo_or_says_why_not():
    (priority, policy, level), stderr = _probe('7')
    if stderr:      # not permitted here (no CAP_SYS_NICE, no rtprio limit): named, and the default policy kept
        assert 'SCHED_FIFO priority 7 not permitted' in stderr and (priority, int(policy)) == ('None', os.SCHED_OTHER)
    else:
        assert (priority, int(policy), level) == ('7', os.SCHED_FIFO, '7')
    (priority, policy, _), stderr = _probe('')
    assert (priority, int(policy), stderr) == ('None', os.SCHED_OTHER, '')


def test_a_node_started_with_a_bad_priority_exits_naming_it():
    done = subprocess.run([executable_path('maglev_controllers', 'rlq_node')], env=dict(os.environ, **{ENV: '120'}),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert f'invalid environment {ENV}: must be an integer in [1, 99]' in done.stderr
