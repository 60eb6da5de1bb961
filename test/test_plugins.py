"""Controller types and rig kinds by entry point (maglev_common.plugins; docs/extending.md).

``test/maglev_pd_plugin`` is a package of its own, outside ``src/``: a PD law, its node (a
``DofControllerNode``), its console script and its ``ControllerType`` registered in the
entry-point group ``maglev.controller_types``.  Installed into a temporary prefix and put on
``PYTHONPATH``, it runs in every mode with ``type: pd`` in a controller set; nothing of the
repository names it.  The registry's errors are checked on distributions made here.
"""

import glob
import importlib.util
import os
import shutil
import subprocess
import sys
import textwrap

import pytest
import yaml
from modes import importable_by_the_nodes, run_in_every_mode

from maglev_common.validation import ConfigError

HERE = os.path.dirname(os.path.abspath(__file__))
PLUGIN = os.path.join(HERE, 'maglev_pd_plugin')

CONTROLLERS = {'name': 'pd_ball', 'dofs': ['heave'], 'controllers': {'heave': {'type': 'pd'}},
               'allocation': {'type': 'direct', 'max_volts': 12.0, 'safe_volts': [0.0]}}
SCENARIO = {'name': 'pd_ball_step', 'rig': 'mota_ball', 'controllers': 'pd_ball', 'duration_s': 3.0,
            'control_rate_hz': 100.0, 'initial': {'heave': 0.012},
            'references': {'heave': [{'time_s': 1.0, 'value': 0.013}]},
            'metrics': {'reference_step': {'signal': 'heave', 'time_s': 1.0}}}


def install(package, prefix, work):
    """Install the package at ``package`` into ``prefix`` as a user would (its own setup.py, no
    dependencies); returns its site-packages directory.  pip needs ``wheel`` to build from a source
    tree; without it, setuptools' own install (what colcon's ament_python build runs) does the same."""
    source = os.path.join(work, os.path.basename(package))
    shutil.copytree(package, source)   # the build leaves build/ and *.egg-info in the tree it builds
    if importlib.util.find_spec('wheel') is not None:
        command = [sys.executable, '-m', 'pip', 'install', '--no-deps', '--no-build-isolation', '--prefix', prefix,
                   source]
    else:
        command = [sys.executable, 'setup.py', 'install', '--single-version-externally-managed', '--prefix', prefix,
                   '--record', os.path.join(work, 'installed.txt')]
    done = subprocess.run(command, cwd=source, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    site, = glob.glob(os.path.join(prefix, 'lib', 'python*', 'site-packages'))
    return site


@pytest.fixture
def pd_plugin(private_config, tmp_path, monkeypatch):
    """The PD plug-in installed in tmp_path (on PYTHONPATH for the runner and its nodes) and a scenario
    whose controller set, in a private config/, selects ``type: pd``."""
    site = install(PLUGIN, str(tmp_path / 'prefix'), str(tmp_path))
    importable_by_the_nodes(monkeypatch, site)
    (private_config / 'controllers' / 'pd_ball.yaml').write_text(yaml.safe_dump(CONTROLLERS))
    path = tmp_path / 'pd_ball_step.yaml'
    path.write_text(yaml.safe_dump(SCENARIO))
    return str(path)


@pytest.mark.graph
def test_a_controller_type_of_another_package_runs_in_every_mode_with_the_same_result(pd_plugin, tmp_path):
    metrics = run_in_every_mode(pd_plugin, tmp_path, samples=301)
    heave = metrics['no-ros']['signals']['heave']
    assert abs(heave['final'] - 0.013) < 2e-4, heave              # the feedforward holds the new gap
    assert heave['reference_step']['overshoot_pct'] < 10.0, heave  # poles -80, -20 +- 20j rad/s
    for mode in ('graph', 'composed'):
        assert metrics[mode]['signals'] == metrics['no-ros']['signals'], mode
    # In the graph the controller ran in a process of its own, the plug-in's console script.
    assert 'PD kp 99.69' in (tmp_path / 'graph' / 'logs' / 'heave_pd.log').read_text()


# ---------------------------------------------------------------- the registry's errors


def distribution(root, name, entry_points, modules=None):
    """A distribution ``name`` 0.1 installed in the directory ``root`` (its dist-info, named as installers
    name it, and modules)."""
    info = root / f'{name.replace("-", "_")}-0.1.dist-info'
    info.mkdir(parents=True)
    (info / 'METADATA').write_text(f'Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n')
    (info / 'entry_points.txt').write_text(textwrap.dedent(entry_points))
    for module, text in (modules or {}).items():
        (root / f'{module}.py').write_text(textwrap.dedent(text))
    return root


@pytest.fixture
def registries():
    """The registries read afresh for the test, and again after it (what it installed is gone)."""
    from maglev_bringup.compile.rigs import rig_kinds
    from maglev_controllers.config import controller_types
    controller_types.cache_clear()
    rig_kinds.cache_clear()
    yield controller_types
    controller_types.cache_clear()
    rig_kinds.cache_clear()


def test_the_built_in_types_and_kinds_are_the_entry_points_of_their_packages(registries):
    from maglev_bringup.compile.rigs import ems_vehicle, rig_kind, rig_kinds
    from maglev_controllers import config
    types = registries()
    assert set(types) == {'rlq', 'hinf', 'state_feedback', 'pid', 'lead'}
    assert types['rlq'] == config.RLQ_TYPE._replace(package='maglev_controllers')
    assert {t.package for t in types.values()} == {'maglev_controllers'}
    assert set(rig_kinds()) == {'ems_vehicle', 'levitated_ball', 'pivoted_beam', 'triangular_plate'}
    assert rig_kind('ems_vehicle') is ems_vehicle.RIG_KIND


def test_an_unknown_type_or_kind_lists_the_registered_ones(registries):
    from maglev_bringup.compile.rigs import rig_kind
    from maglev_controllers.config import controller_type
    with pytest.raises(ConfigError) as error:
        controller_type('lqg', 'controllers.controllers.heave.type')
    assert str(error.value) == ("controllers.controllers.heave.type: 'lqg' is not a registered controller type "
                                "(entry points maglev.controller_types: hinf, lead, pid, rlq, state_feedback)")
    with pytest.raises(ConfigError, match=r"^rig\.kind: 'spring' is not a registered rig kind \(entry points "
                                          r"maglev\.rig_kinds: ems_vehicle, levitated_ball, pivoted_beam, "
                                          r"triangular_plate\); a kind of your own"):
        rig_kind('spring')


def test_an_entry_that_does_not_load_or_is_not_a_type_names_it_and_its_distribution(registries, tmp_path,
                                                                                    monkeypatch):
    from maglev_bringup.compile.rigs import rig_kind
    broken = distribution(tmp_path / 'broken', 'maglev-broken', """
        [maglev.controller_types]
        broken = maglev_broken_nowhere:TYPE
        [maglev.rig_kinds]
        spring = maglev_broken_nowhere:RIG_KIND
        """)
    monkeypatch.syspath_prepend(str(broken))
    with pytest.raises(ConfigError) as error:
        registries()
    assert error.value.field == 'maglev.controller_types.broken'
    assert error.value.message.startswith("the entry point 'maglev_broken_nowhere:TYPE' of maglev-broken 0.1 "
                                          "cannot be loaded: ModuleNotFoundError: No module named "
                                          "'maglev_broken_nowhere'"), error.value.message
    with pytest.raises(ConfigError, match=r"^rig\.kind: maglev\.rig_kinds\.spring: the entry point "
                                          r"'maglev_broken_nowhere:RIG_KIND' of maglev-broken 0\.1 cannot be loaded"):
        rig_kind('spring')

    registries.cache_clear()
    monkeypatch.syspath_prepend(str(distribution(tmp_path / 'wrong', 'maglev-wrong', """
        [maglev.controller_types]
        wrong = maglev_wrong_types:NOT_A_TYPE
        """, {'maglev_wrong_types': "NOT_A_TYPE = ('pd_node', 'maglev_wrong_types:PdNode')\n"})))
    with pytest.raises(ConfigError) as error:
        registries()
    assert str(error.value) == ("maglev.controller_types.wrong: the entry point 'maglev_wrong_types:NOT_A_TYPE' of "
                                "maglev-wrong 0.1 is a builtins.tuple, not a maglev_controllers.config.ControllerType")


def test_a_name_two_distributions_register_is_refused_naming_both(registries, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(distribution(tmp_path / 'twice', 'maglev-twice', """
        [maglev.controller_types]
        rlq = maglev_twice:RLQ
        """)))
    with pytest.raises(ConfigError) as error:
        registries()
    assert error.value.field == 'maglev.controller_types.rlq'
    assert 'is registered twice' in error.value.message and 'maglev-twice 0.1' in error.value.message
    assert "'maglev_controllers.config:RLQ_TYPE' by maglev" in error.value.message, error.value.message


def test_a_node_of_an_installed_distribution_runs_as_its_console_script(tmp_path, monkeypatch):
    from maglev_bringup.run.launcher import executable_command
    root = distribution(tmp_path / 'node', 'maglev-toy-node', """
        [console_scripts]
        toy_node = maglev_toy_node:main
        """, {'maglev_toy_node': """
        import sys
        def main():
            print('toy node', sys.argv[1:])
            return 3
        """})
    monkeypatch.syspath_prepend(str(root))
    command = executable_command('maglev_toy_node', 'toy_node')
    done = subprocess.run(command + ['--ros-args', '-r', '__node:=x'], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, PYTHONPATH=str(root)))
    assert (done.returncode, done.stdout) == (3, "toy node ['--ros-args', '-r', '__node:=x']\n"), done.stderr
    assert executable_command('maglev_controllers', 'rlq_node')[0].endswith('/lib/maglev_controllers/rlq_node')
    with pytest.raises(RuntimeError, match="'maglev_toy_node' is neither a package built by colcon .* nor an "
                                           "installed distribution with the console script 'other_node'"):
        executable_command('maglev_toy_node', 'other_node')
