"""The device emulator's log survives a long run: it is written whole or not at all, the emulator is
given the time it needs to write it, a damaged log is a named failure, not a traceback, and keeping
it gives the garbage collector nothing to traverse."""

import gc
import json
import os
import signal
import subprocess
import sys

from maglev_bringup.run import launcher
from maglev_bringup.device.emulator import TickSeries, log_record
from maglev_bringup.run.hil import read_device_log
from maglev_bringup.run.launcher import executable_path, stop_processes

# A process that takes 1.5 s to end after SIGINT and ignores SIGTERM (as the emulator does while it
# writes its log).
SLOW_TO_STOP = '''
import signal, sys, time
stopping = []
signal.signal(signal.SIGINT, lambda s, f: stopping.append(time.monotonic()))
signal.signal(signal.SIGTERM, lambda s, f: None)
print('ready', flush=True)
while not stopping:
    time.sleep(0.01)
time.sleep(1.5)
sys.exit(0)
'''


def _slow_process():
    process = subprocess.Popen([sys.executable, '-c', SLOW_TO_STOP], stdout=subprocess.PIPE, text=True,
                               start_new_session=True)
    assert process.stdout.readline().strip() == 'ready'
    return process


def test_a_process_is_given_its_own_grace_time_before_it_is_killed(monkeypatch):
    monkeypatch.setattr(launcher, 'STOP_GRACE_S', 0.3)
    hurried, patient = _slow_process(), _slow_process()
    stop_processes({'hurried': hurried})
    stop_processes({'patient': patient}, grace_s={'patient': 3.0})
    assert hurried.returncode == -signal.SIGKILL    # 0.3 s after SIGINT, 0.3 s after SIGTERM: killed
    assert patient.returncode == 0                  # ended by itself, its work done


def test_a_damaged_or_missing_device_log_is_named(tmp_path):
    path = tmp_path / 'device.json'
    assert read_device_log(str(path)) == ({}, 'the emulator wrote no log')
    path.write_text(json.dumps({'time_s': [0.0, 0.004], 'late': [False]})[:-9])   # cut short
    log, problem = read_device_log(str(path))
    assert log == {} and problem.startswith(f"the emulator's log {path} is not valid JSON (")
    path.write_text(json.dumps({'time_s': [0.0, 0.004]}))
    assert read_device_log(str(path)) == ({'time_s': [0.0, 0.004]}, '')


def test_the_emulator_writes_its_log_whole_when_stopped(tmp_path):
    out, link = tmp_path / 'device.json', tmp_path / 'daq'
    process = subprocess.Popen([executable_path('maglev_bringup', 'device_emulator'),
                                '--scenario', 'config/scenarios/mota_ball_redesign.yaml', '--link', str(link),
                                '--out', str(out)], stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().startswith('device_emulator:')
    assert os.path.lexists(link)
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=30) == 0
    log, problem = read_device_log(str(out))
    assert problem == '' and 'link' in log and 'time_s' in log
    assert sorted(os.listdir(tmp_path)) == ['device.json']   # no partial file, the link removed


def test_the_device_log_gives_the_garbage_collector_no_object_per_tick():
    """A list a tick made a 30-minute run's full collections long enough to stall the device past the
    driver's watchdog; the series keep flat arrays, and read back as the lists device.json holds."""
    gaps, late, stops = TickSeries(vector=True), TickSeries(boolean=True), TickSeries(vector=True, boolean=True)
    gc.collect()
    before = len(gc.get_objects())
    for k in range(20000):
        gaps.append([k * 1e-6, 0.005, 0.0051, 0.0049])
        late.append(k % 3 == 0)
        stops.append([False, k % 2 == 1])
    assert len(gc.get_objects()) - before < 50
    assert len(gaps) == len(late) == len(stops) == 20000
    record = log_record({'true_gaps': gaps, 'late': late, 'at_stop': stops, 'watchdog_at_s': 1.5})
    assert record['true_gaps'][2] == [2e-6, 0.005, 0.0051, 0.0049]
    assert record['late'][:4] == [True, False, False, True] and record['at_stop'][1] == [False, True]
    assert record['watchdog_at_s'] == 1.5 and json.loads(json.dumps(record)) == record
    assert len(TickSeries(vector=True)) == 0 and TickSeries(vector=True).tolist() == []
