"""The bag written by a process of its own (maglev_bringup.analysis.bag.BagWriterProcess)."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from maglev_bringup.analysis.bag import BagWriterProcess, WriterError, read_messages
from maglev_common.node import SAMPLE_QOS


def _gap_state(sample):
    from maglev_msgs.msg import DofState
    from rclpy.serialization import serialize_message
    msg = DofState(sample=sample, names=['gap_1'], position=[sample * 1e-6], velocity=[0.0])
    return serialize_message(msg)


def test_every_message_handed_over_is_in_the_bag_in_order(tmp_path):
    from maglev_bringup.analysis.bag import offered_qos
    writer = BagWriterProcess(str(tmp_path / 'bag'), batch=7)
    writer.add_topic('/maglev/gap_state', 'maglev_msgs/msg/DofState', [offered_qos(SAMPLE_QOS)])
    for sample in range(100):
        writer.write('/maglev/gap_state', 1000 + sample, _gap_state(sample))
    writer.close()
    writer.close()   # idempotent
    read = [(stamp, msg.sample) for _, _, stamp, msg in read_messages(str(tmp_path / 'bag'))]
    assert read == [(1000 + s, s) for s in range(100)] and writer.count == 100


def test_a_runner_killed_without_its_writer_still_leaves_a_closed_bag(tmp_path):
    """kill -9 of the process that hands the messages over: the writer reads to the end of its input and
    closes the bag (metadata.yaml), with every message handed over before the kill."""
    bag = tmp_path / 'bag'
    runner = textwrap.dedent(f'''
        import os, signal, sys
        sys.path[:0] = {sys.path!r}
        from test_bag_writer import _gap_state
        from maglev_bringup.analysis.bag import BagWriterProcess
        writer = BagWriterProcess({str(bag)!r}, batch=10)
        writer.add_topic('/maglev/gap_state', 'maglev_msgs/msg/DofState')
        for sample in range(55):
            writer.write('/maglev/gap_state', sample, _gap_state(sample))
        print(writer._child.pid, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    ''')
    done = subprocess.run([sys.executable, '-c', runner], capture_output=True, text=True, timeout=60,
                          cwd=os.path.dirname(__file__))
    assert done.returncode == -signal.SIGKILL, done.stderr
    child = int(done.stdout.split()[0])
    for _ in range(600):     # the orphaned writer closes the bag and exits
        if not os.path.exists(f'/proc/{child}'):
            break
        time.sleep(0.05)
    assert (bag / 'metadata.yaml').exists()
    # Every batch handed over before the kill, in order; the last few messages were still in the runner.
    samples = [msg.sample for _, _, _, msg in read_messages(str(bag))]
    assert samples == list(range(len(samples))) and 55 - 10 <= len(samples) < 55


def test_a_writer_that_failed_is_named_by_the_next_write(tmp_path):
    writer = BagWriterProcess(str(tmp_path / 'bag'), batch=1)
    writer.add_topic('/maglev/gap_state', 'maglev_msgs/msg/NoSuchType')
    with pytest.raises(WriterError, match='bag writer of .*bag'):
        for sample in range(1000):    # the child fails on the unknown type and its pipe closes
            writer.write('/maglev/gap_state', sample, _gap_state(sample))


def test_the_writer_is_told_apart_in_a_process_tree(tmp_path):
    from maglev_bringup.analysis.bag import is_bag_writer
    from maglev_bringup.run.cpu_time import process_tree
    writer = BagWriterProcess(str(tmp_path / 'bag'))
    try:
        deadline = time.monotonic() + 10.0
        while True:   # (until the child has exec'd: before, its command line is this process's)
            tree = process_tree(os.getpid())
            writers = [pid for pid, (argv, _) in tree.items() if is_bag_writer(argv)]
            if writers or time.monotonic() > deadline:
                break
            time.sleep(0.01)
        assert writer._child.pid in writers
        assert not is_bag_writer(tree[os.getpid()][0])
    finally:
        writer.close()
