"""A scenario run in every mode of `maglev run`, for the tests that hold the modes equal."""

import json
import os
import subprocess

MODES = (('no-ros', ['--no-ros']), ('graph', []), ('composed', ['--composed']))


def importable_by_the_nodes(monkeypatch, directory):
    """Put ``directory`` first on ``PYTHONPATH``, for the runner's node processes (a package of one's own)."""
    monkeypatch.setenv('PYTHONPATH', os.pathsep.join(filter(None, [directory, os.environ.get('PYTHONPATH')])))


def run_in_every_mode(scenario, out_dir, samples):
    """``{mode: metrics.json}`` of ``maglev run scenario`` without a bag, in ``--no-ros``, one process per
    node (``graph``) and ``--composed``, each into ``out_dir/<mode>``; every run must exit 0, be stable
    and hold ``samples`` samples."""
    metrics = {}
    for mode, flags in MODES:
        out = out_dir / mode
        done = subprocess.run(['maglev', 'run', scenario, '--out', str(out), '--no-bag', *flags],
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, f'{mode}: {done.stdout}\n{done.stderr}'
        metrics[mode] = json.loads((out / 'metrics.json').read_text())
        assert metrics[mode]['stable'] is True, (mode, metrics[mode].get('stability'))
        assert metrics[mode]['samples'] == samples, mode
    return metrics
