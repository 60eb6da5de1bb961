"""``maglev run --realtime --device PORT`` against the firmware's image booted in QEMU (docs/firmware.md,
"Check it"): the vehicle's graph with serial_driver_node on the board's port and no emulator.

QEMU's A/D values are the emulated board's, so the vehicle's measurement reads a dead gap sensor and
latches its safe state: the run fails naming it, with the driver's counts of a stream that ran.  An
image of another rate is refused at configure, naming both rates."""

import json
import os
import subprocess

import pytest
from test_firmware_qemu import FIRMWARE, Board, toolchain_missing

from maglev_bringup.run.launcher import executable_path

pytestmark = [pytest.mark.firmware, pytest.mark.realtime]

VEHICLE = 'config/scenarios/costa_realtime.yaml'    # 8 channels, 4 coils at 500 Hz: the board's counts
VEHICLE_RATE_HZ = 500


@pytest.fixture(scope='module')
def vehicle_image():
    """The image at the vehicle scenario's 500 Hz (build/stm32f4-500hz)."""
    missing = toolchain_missing()
    if missing:
        pytest.skip(missing)
    run = subprocess.run(['make', '-C', FIRMWARE, 'stm32', f'RATE_HZ={VEHICLE_RATE_HZ}',
                          f'STM32_BUILD=build/stm32f4-{VEHICLE_RATE_HZ}hz'],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    return os.path.join(FIRMWARE, 'build', f'stm32f4-{VEHICLE_RATE_HZ}hz', 'maglev_daq.elf')


def _run_on(board, out):
    """``maglev run`` of the vehicle for 2 s on the board's pty: (exit status, metrics, output)."""
    done = subprocess.run([executable_path('maglev_bringup', 'maglev'), 'run', VEHICLE, '--realtime', '--no-bag',
                           '--device', board.pty, '--set', 'duration_s=2.0', '--out', str(out)],
                          capture_output=True, text=True, timeout=240)
    with open(out / 'metrics.json', encoding='utf-8') as stream:
        return done.returncode, json.load(stream), done.stdout + done.stderr


def test_the_vehicle_graph_runs_on_the_board_and_fails_naming_what_its_sensors_read(vehicle_image, tmp_path):
    board = Board(vehicle_image, open_port=False)
    try:
        status, metrics, output = _run_on(board, tmp_path / 'run')
    finally:
        board.close()
    assert status == 1, output
    assert metrics['device'] == board.pty and metrics['stable'] is None and 'no truth' in metrics['stability']
    assert metrics['timing']['samples'] >= 10, metrics['timing']     # the driver configured, activated, streamed
    assert metrics['link'].get('crc_errors', 0) == 0 and metrics['link'].get('frames', 0) > 0, metrics['link']
    assert 'measurement_node: safe state: sensor fault' in metrics['failure'] and 'gap_1 dead' in metrics['failure']


def test_an_image_of_another_rate_is_refused_at_configure_naming_both(tmp_path):
    missing = toolchain_missing()
    if missing:
        pytest.skip(missing)
    run = subprocess.run(['make', '-C', FIRMWARE, 'stm32'], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    board = Board(os.path.join(FIRMWARE, 'build', 'stm32f4', 'maglev_daq.elf'), open_port=False)   # 1 kHz
    try:
        status, metrics, output = _run_on(board, tmp_path / 'run')
    finally:
        board.close()
    assert status == 1 and 'the driver refused transition' in metrics['failure'], output
    with open(tmp_path / 'run' / 'logs' / 'serial_driver_node.log', encoding='utf-8') as stream:
        assert 'the device streams at 1000 Hz, control_rate_hz is 500' in stream.read()
