"""Shared fixtures: repository paths and scenario helpers."""

import os
import shutil

import pytest
import yaml

# A DDS domain of this test session's own: graph tests never talk to another run's nodes.
os.environ['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 100)

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIOS = os.path.join(REPO, 'config', 'scenarios')
# The tests name the repository's files from its root (config/scenarios/...), whatever directory
# pytest was started in.
os.chdir(REPO)


def pytest_collection_modifyitems(items):
    """A test that is not ``graph``, ``realtime``, ``timing``, ``distributed`` or ``install`` is ``unit`` (pytest.ini)."""
    for item in items:
        if not any(item.get_closest_marker(m) for m in ('graph', 'realtime', 'timing', 'distributed', 'install')):
            item.add_marker(pytest.mark.unit)


_skipped_firmware = []


def pytest_runtest_logreport(report):
    """Keep the ``firmware`` tests that were skipped (a machine without the toolchain skips them)."""
    if report.skipped and 'firmware' in report.keywords:
        _skipped_firmware.append(report.nodeid)


def pytest_sessionfinish(session, exitstatus):
    """With ``MAGLEV_REQUIRE_FIRMWARE=1`` (CI: .ci/run) a skipped ``firmware`` test fails the run, named."""
    if os.environ.get('MAGLEV_REQUIRE_FIRMWARE') == '1' and _skipped_firmware:
        print(f'\nMAGLEV_REQUIRE_FIRMWARE=1: {len(_skipped_firmware)} firmware tests were skipped '
              f'(./setup.sh --firmware installs what they need): ' + ', '.join(_skipped_firmware))
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture
def scenario_file(tmp_path):
    """Write a variant of a shipped scenario; returns its path."""
    def make(base, **changes):
        with open(os.path.join(SCENARIOS, f'{base}.yaml'), encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
        for key, value in changes.items():
            if value is None:
                data.pop(key, None)
            else:
                data[key] = value
        path = tmp_path / f'{base}_variant.yaml'
        path.write_text(yaml.safe_dump(data))
        return str(path)
    return make


@pytest.fixture
def private_config(tmp_path, monkeypatch):
    """A copy of config/ that the scenario compiler reads instead of the repository's."""
    config = tmp_path / 'config'
    shutil.copytree(os.path.join(REPO, 'config'), config)
    monkeypatch.setenv('MAGLEV_CONFIG_DIR', str(config))
    return config


@pytest.fixture
def busy_machine():
    """As many busy-loop processes as the machine has cores, for the duration of a test: the graph
    must give the same results, with nothing lost, on a machine that is busy."""
    import subprocess
    import sys
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(os.cpu_count() or 1)]
    try:
        yield len(hogs)
    finally:
        for hog in hogs:
            hog.kill()
        for hog in hogs:
            hog.wait()
