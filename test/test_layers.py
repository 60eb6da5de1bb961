"""The packages' layering (.importlinter): lower layers never import higher ones, no module cycles."""

import glob
import os
import shutil
import subprocess

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_the_import_contracts_hold_in_the_sources():
    # The sources under src/, not the install space (which may still hold files removed since).
    packages = sorted(glob.glob(os.path.join(REPO, 'src', 'maglev_*')))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(packages + [os.environ.get('PYTHONPATH', '')]))
    done = subprocess.run([shutil.which('lint-imports') or 'lint-imports', '--config',
                           os.path.join(REPO, '.importlinter'), '--no-cache'],
                          capture_output=True, text=True, timeout=120, cwd=REPO, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'Contracts: 5 kept, 0 broken.' in done.stdout, done.stdout
