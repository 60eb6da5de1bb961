"""maglev bench writes only its own part of BENCHMARKS.md."""

from maglev_bringup.studies.bench import BEGIN, END, format_table, write_section


def test_write_section_replaces_only_the_generated_block(tmp_path):
    path = tmp_path / 'BENCHMARKS.md'
    write_section(str(path), 'first\n')
    text = path.read_text()
    assert BEGIN in text and 'first' in text
    path.write_text(text + '\n## Analysis kept by hand\n')
    write_section(str(path), 'second\n')
    text = path.read_text()
    assert 'second' in text and 'first' not in text and '## Analysis kept by hand' in text
    assert text.count(BEGIN) == 1 and text.count(END) == 1


def test_table_shows_the_ratio_to_the_floor_and_to_the_no_physics_bound():
    rows = [('no-ROS closed loop', 1000.0, 1000, 0.5, 2000.0, 2.0),
            ('graph, composed (one process)', 1000.0, 1000, 2.5, 400.0, 0.4),
            ('graph, one process per node', 1000.0, 1000, 10.0, 100.0, 0.1),
            ('no physics, one process per node (bound)', 1000.0, 1999, 6.662, 300.0, 0.3)]
    table = format_table(rows)
    assert '| graph, composed (one process) | 1 kHz | 1000 | 2.50 | 400 | 0.400 | 5.0x |  |' in table
    assert '| graph, one process per node | 1 kHz | 1000 | 10.00 | 100 | 0.100 | 20.0x | 3.00x |' in table
    assert '| no physics, one process per node (bound) | 1 kHz | 1999 | 6.66 | 300 | 0.300 |  |  |' in table


def test_process_tree_cpu_counts_a_busy_grandchild_and_nothing_once_it_is_gone():
    import os
    import signal
    import subprocess
    import sys
    import time

    from maglev_bringup.run.cpu_time import process_tree

    def process_tree_cpu_s(pid):
        return sum(cpu for _, cpu in process_tree(pid).values())
    busy = 'import time\nend = time.process_time() + 0.6\nwhile time.process_time() < end: pass\ntime.sleep(30)'
    # A shell that starts the busy interpreter as its child, as `ros2 run` starts a node.
    parent = subprocess.Popen(['/bin/sh', '-c', f'"{sys.executable}" -c "{busy}"; true'], start_new_session=True)
    try:
        deadline = time.monotonic() + 20.0
        while process_tree_cpu_s(parent.pid) < 0.55 and time.monotonic() < deadline:
            time.sleep(0.05)
        spent = process_tree_cpu_s(parent.pid)
        assert 0.55 <= spent < 5.0, spent
    finally:
        os.killpg(parent.pid, signal.SIGKILL)
        parent.wait()
    assert process_tree_cpu_s(parent.pid) == 0.0


def test_the_targets_table_says_met_only_where_the_figure_meets_it():
    from maglev_bringup.studies.bench import format_targets
    rows = [('graph, composed (one process)', 1000.0, 1000, 0.1, 10_000.0, 10.0),
            ('graph, composed (one process)', 5000.0, 1000, 0.5, 2_000.0, 0.4),
            ('no physics, composed (bound)', 1000.0, 1999, 0.1, 12_000.0, 12.0)]
    e2e = [('costa_heave_step', 'composed', 5000.0, 25001, 4.0, 0.3, 1.25),
           ('costa_sensor_offset', 'composed', 1000.0, 6001, 2.5, 0.3, 2.4),
           ('costa_sensor_offset', 'one process per node', 1000.0, 6001, 20.0, 4.2, 0.3)]
    rt = [(1000.0, 'composed', {'late_rate': 0.005, 'latency_p99_s': 0.0009, 'cpu': {'graph': 0.45}}, 'yes')]
    table = format_targets(rows, e2e, rt, readme_s=14.0).splitlines()
    met = {line.split(' | ')[0].lstrip('| '): line.rsplit(' | ', 1)[1].rstrip(' |') for line in table[2:]}
    assert list(met.values()) == ['yes', 'no', 'yes', 'yes', 'no', 'no', 'yes', 'yes', 'yes']
    assert '1.20x (100 us a sample against 83 us)' in table[2]
