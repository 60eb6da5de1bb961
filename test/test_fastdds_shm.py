"""The Fast DDS shared-memory files a killed process left are found and removed; a live port's are not."""

import ctypes
import fcntl
import os
import time

import pytest

from maglev_bringup.run.fastdds_shm import reclaim, semaphore_taken, stale_files

OLD_S = 60.0


def _files(directory, *names, size=52400, age_s=OLD_S):
    for name in names:
        path = directory / name
        path.write_bytes(b'\0' * size)
        then = time.time() - age_s
        os.utime(path, (then, then))


def _taken(*names):
    return lambda name: name in names


def test_the_files_of_a_port_and_a_segment_nobody_holds_are_stale(tmp_path):
    _files(tmp_path, 'fastrtps_port7410', 'fastrtps_port7410_el', 'sem.fastrtps_port7410_mutex',
           'fastrtps_0123456789abcdef', 'fastrtps_0123456789abcdef_el')
    assert set(stale_files(str(tmp_path), is_taken=_taken())) == {
        'fastrtps_port7410', 'fastrtps_port7410_el', 'sem.fastrtps_port7410_mutex',
        'fastrtps_0123456789abcdef', 'fastrtps_0123456789abcdef_el'}


def test_a_port_whose_lock_a_live_process_holds_is_kept(tmp_path):
    _files(tmp_path, 'fastrtps_port7410', 'fastrtps_port7410_el', 'sem.fastrtps_port7410_mutex')
    with open(tmp_path / 'fastrtps_port7410_el', 'rb') as lock:
        fcntl.flock(lock, fcntl.LOCK_SH)        # as a participant that has the port open
        assert stale_files(str(tmp_path), is_taken=_taken('fastrtps_port7410_mutex')) == {}


def test_a_port_left_without_its_lock_file_is_stale_when_empty_or_its_semaphore_is_taken(tmp_path):
    _files(tmp_path, 'fastrtps_port7004', 'sem.fastrtps_port7004_mutex', size=0)      # killed creating it
    _files(tmp_path, 'fastrtps_port7003', 'sem.fastrtps_port7003_mutex')              # killed holding it
    _files(tmp_path, 'fastrtps_port7002', 'sem.fastrtps_port7002_mutex')              # ended cleanly
    _files(tmp_path, 'sem.fastrtps_port7001_mutex')                                  # killed before the port
    stale = stale_files(str(tmp_path), is_taken=_taken('fastrtps_port7003_mutex', 'fastrtps_port7001_mutex'))
    assert set(stale) == {'fastrtps_port7004', 'sem.fastrtps_port7004_mutex', 'fastrtps_port7003',
                          'sem.fastrtps_port7003_mutex', 'sem.fastrtps_port7001_mutex'}
    assert 'empty' in stale['fastrtps_port7004'] and 'taken' in stale['fastrtps_port7003']


def test_files_younger_than_the_age_may_be_a_port_being_created_and_are_kept(tmp_path):
    _files(tmp_path, 'fastrtps_port7004', 'sem.fastrtps_port7004_mutex', size=0, age_s=1.0)
    _files(tmp_path, 'fastrtps_port7410', 'fastrtps_port7410_el', age_s=1.0)
    assert stale_files(str(tmp_path), is_taken=_taken('fastrtps_port7004_mutex')) == {}


def test_reclaim_removes_the_stale_files_and_only_them(tmp_path):
    _files(tmp_path, 'fastrtps_port7004', 'sem.fastrtps_port7004_mutex', size=0)
    _files(tmp_path, 'fastrtps_port7002', 'sem.fastrtps_port7002_mutex', 'lttng-ust-wait-6')
    removed = reclaim(str(tmp_path), is_taken=_taken())
    assert set(removed) == {'fastrtps_port7004', 'sem.fastrtps_port7004_mutex'}
    assert sorted(os.listdir(tmp_path)) == ['fastrtps_port7002', 'lttng-ust-wait-6', 'sem.fastrtps_port7002_mutex']


@pytest.fixture
def semaphore():
    """A POSIX named semaphore of this test's own, at a value the test sets."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.sem_open.restype = ctypes.c_void_p
    libc.sem_open.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_uint, ctypes.c_uint]
    name = f'maglev_test_{os.getpid()}'
    opened = []

    def make(value):
        handle = libc.sem_open(f'/{name}'.encode(), os.O_CREAT | os.O_EXCL, 0o600, value)
        assert handle, f'sem_open failed: errno {ctypes.get_errno()}'
        opened.append(ctypes.c_void_p(handle))
        return name
    yield make
    for handle in opened:
        libc.sem_close(handle)
    libc.sem_unlink(f'/{name}'.encode())


@pytest.mark.parametrize('value, taken', [(0, True), (1, False)])
def test_a_semaphore_is_taken_only_while_its_value_stays_zero(semaphore, value, taken):
    assert semaphore_taken(semaphore(value)) is taken


def test_a_semaphore_that_does_not_exist_is_not_taken():
    assert not semaphore_taken(f'maglev_test_absent_{os.getpid()}')


def test_a_file_this_process_may_not_remove_is_left_and_not_reported(tmp_path, monkeypatch):
    _files(tmp_path, 'fastrtps_port7004', 'sem.fastrtps_port7004_mutex', size=0)
    real_unlink = os.unlink

    def unlink(path):
        if path.endswith('sem.fastrtps_port7004_mutex'):
            raise PermissionError(13, 'Operation not permitted', path)     # another user's, sticky /dev/shm
        real_unlink(path)
    monkeypatch.setattr(os, 'unlink', unlink)
    assert set(reclaim(str(tmp_path), is_taken=_taken())) == {'fastrtps_port7004'}
    assert os.listdir(tmp_path) == ['sem.fastrtps_port7004_mutex']


def test_the_udp_only_profiles_keep_the_default_profiles_writer_settings():
    """fastdds_udp_loopback.xml is fastdds_profiles.xml plus the UDP participant: its writer
    profile (the heartbeat period the shutdown relies on) must not drift from the default's."""
    import xml.etree.ElementTree as ElementTree

    from maglev_bringup.run.launcher import DDS_PROFILES, UDP_LOOPBACK_PROFILES
    from maglev_bringup.share import config_dir

    def writer(parts):
        root = ElementTree.parse(os.path.join(config_dir(), *parts)).getroot()
        found = [element for element in root if element.tag.endswith('data_writer')]
        assert len(found) == 1, parts
        return ElementTree.tostring(found[0])
    assert writer(UDP_LOOPBACK_PROFILES) == writer(DDS_PROFILES)
