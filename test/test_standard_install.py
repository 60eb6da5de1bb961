"""The workspace on a standard ROS 2 install: built by a colcon that is not the venv's, run from a
venv that holds only the dependencies the package.xml files declare.

A standard install has ROS (rclpy, the message packages, colcon) under /opt/ros/jazzy for the
system interpreter, and the user's Python dependencies in a venv of their own.  Here a second
interpreter (``/usr/bin/python3`` when there is one) stands in for the system's: one venv of it
(``underlay``) holds the ROS 2 wheels and colcon, as /opt/ros/jazzy would, and builds a copy of
the workspace in the usual ``ws/src/<repo>`` layout; another (``user``) holds the Python packages
that the package.xml rosdep keys name, and nothing else.  The installed ``maglev`` and the node
executables (what ``ros2 run`` starts) must then run from a shell that sourced only the
underlay's environment, the user venv and ``install/setup.bash``: a console script stamped with
the interpreter colcon ran under (the underlay's, which has no python-control) would fail here.
"""

import ast
import glob
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

import pytest
import yaml

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIOS = os.path.join(REPO, 'config', 'scenarios')

#: pip package of each rosdep key the package.xml files may name (rosdistro's rosdep/python.yaml).
ROSDEP_PIP = {'python3-numpy': 'numpy', 'python3-scipy': 'scipy', 'python3-yaml': 'PyYAML',
              'python3-matplotlib': 'matplotlib', 'python3-psutil': 'psutil', 'python3-serial': 'pyserial',
              'python3-pandas': 'pandas', 'python3-numba': 'numba', 'python-control-pip': 'control',
              'python3-rosbags-pip': 'rosbags'}


def _system_interpreter():
    for candidate in ('/usr/bin/python3', getattr(sys, '_base_executable', '')):
        if candidate and os.path.exists(candidate) and os.path.realpath(candidate) != os.path.realpath(sys.executable):
            return candidate
    pytest.fail('no second Python interpreter (/usr/bin/python3) to stand in for the system one')


def declared_dependencies():
    """``(pip packages, ROS packages)`` the workspace's package.xml files declare at run time."""
    pip, ros, own = set(), set(), set()
    for path in glob.glob(os.path.join(REPO, 'src', '*', 'package.xml')):
        root = ElementTree.parse(path).getroot()
        own.add(root.findtext('name'))
        for tag in ('exec_depend', 'depend'):
            for element in root.iter(tag):
                key = element.text.strip()
                if key.startswith('python'):
                    assert key in ROSDEP_PIP, f'{path}: rosdep key {key} has no pip package in ROSDEP_PIP'
                    pip.add(ROSDEP_PIP[key])
                else:
                    ros.add(key)
    return sorted(pip), sorted(ros - own)


def _ros_wheels():
    """The ROS 2 wheels, ament/rosidl build side and colcon: requirements.txt without its Python stack."""
    with open(os.path.join(REPO, 'requirements.txt'), encoding='utf-8') as stream:
        lines = [re.sub(r'\s*#.*', '', line).strip() for line in stream]
    return [line for line in lines if line and not line.startswith('-')]


def _run(command, log, **kwargs):
    done = subprocess.run(command, capture_output=True, text=True, **kwargs)
    assert done.returncode == 0, f'{log}: {command}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}'
    return done


@pytest.fixture(scope='module')
def standard_install(tmp_path_factory):
    """Build the workspace as a standard install would; returns ``(shell prelude, workspace)``."""
    root = tmp_path_factory.mktemp('standard_install')
    system = _system_interpreter()
    underlay, user, ws = root / 'underlay', root / 'user', root / 'ws'
    constraints = ['-c', os.path.join(REPO, 'requirements-python.txt')]
    pip_packages, _ = declared_dependencies()
    for venv, packages in ((underlay, _ros_wheels() + ['numpy']), (user, pip_packages)):
        _run([system, '-m', 'venv', str(venv)], 'venv')
        _run([str(venv / 'bin' / 'python'), '-m', 'pip', 'install', '-q', *packages, *constraints], 'pip install')
    _run([str(underlay / 'bin' / 'python'), os.path.join(REPO, 'scripts', 'fix_wheel_cmake.py'), str(underlay)],
         'CMake fix')
    repo = ws / 'src' / 'maglev'
    repo.mkdir(parents=True)
    shutil.copytree(os.path.join(REPO, 'src'), repo / 'src', ignore=shutil.ignore_patterns('__pycache__'))
    shutil.copytree(os.path.join(REPO, 'firmware'), repo / 'firmware', ignore=shutil.ignore_patterns('build'))
    os.symlink(os.readlink(os.path.join(REPO, 'config')), repo / 'config')
    python = str(underlay / 'bin' / 'python')
    _run([str(underlay / 'bin' / 'colcon'), 'build', '--cmake-args', '-DBUILD_TESTING=OFF',
          f'-DPython3_EXECUTABLE={python}'], 'colcon build', cwd=ws,
         env={'HOME': os.environ['HOME'], 'PATH': f'{underlay}/bin:/usr/bin:/bin',
              'AMENT_PREFIX_PATH': str(underlay), 'CMAKE_PREFIX_PATH': str(underlay)})
    site = underlay / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' / 'site-packages'
    libraries = ':'.join([str(underlay / 'lib')] + sorted(glob.glob(str(site / 'ros_*.libs'))))
    # What /opt/ros/jazzy/setup.bash sets for the system interpreter, then the user's venv and the workspace.
    prelude = (f'export PYTHONPATH={site} AMENT_PREFIX_PATH={underlay} LD_LIBRARY_PATH={libraries}; '
               f'source {user}/bin/activate; source {ws}/install/setup.bash; '
               f'export AMENT_PREFIX_PATH=$AMENT_PREFIX_PATH:{underlay} RMW_IMPLEMENTATION=rmw_fastrtps_cpp '
               f'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}; ')
    return prelude, ws, underlay


def _shell(prelude, command, cwd):
    return subprocess.run(['bash', '-c', prelude + command], capture_output=True, text=True, cwd=cwd,
                          env={'HOME': os.environ['HOME'], 'PATH': '/usr/bin:/bin'}, timeout=300)


#: rosdep key of each third-party module the packages import (ROS packages are their own key).
MODULE_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'matplotlib': 'python3-matplotlib', 'psutil': 'python3-psutil', 'serial': 'python3-serial',
               'pandas': 'python3-pandas', 'numba': 'python3-numba', 'control': 'python-control-pip',
               'rosbags': 'python3-rosbags-pip'}
#: Imported only inside the one optional feature that needs them; no rosdep key exists (package.xml says so).
OPTIONAL_MODULES = {'mcap', 'dask', 'distributed', 'pyarrow'}


def test_every_import_of_a_package_is_declared_in_its_package_xml():
    own = {os.path.basename(p) for p in glob.glob(os.path.join(REPO, 'src', 'maglev_*'))}
    missing = []
    for package_xml in sorted(glob.glob(os.path.join(REPO, 'src', '*', 'package.xml'))):
        root = ElementTree.parse(package_xml).getroot()
        declared = {e.text.strip() for tag in ('exec_depend', 'depend') for e in root.iter(tag)}
        package = root.findtext('name')
        for path in glob.glob(os.path.join(os.path.dirname(package_xml), package, '**', '*.py'), recursive=True):
            with open(path, encoding='utf-8') as stream:
                tree = ast.parse(stream.read())
            for node in ast.walk(tree):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                         [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
                for module in {n.split('.')[0] for n in names}:
                    if module in sys.stdlib_module_names or module in OPTIONAL_MODULES or module == package:
                        continue
                    key = MODULE_KEYS.get(module, module)
                    if key not in declared and (module in own or module in MODULE_KEYS or module.endswith(
                            ('_msgs', '_interfaces')) or module in ('rclpy', 'ament_index_python')):
                        missing.append(f'{package}: imports {module} ({os.path.relpath(path, REPO)}), '
                                       f'package.xml does not declare {key}')
                    elif key not in declared:
                        missing.append(f'{package}: imports {module}, which has no known rosdep key')
    assert not missing, '\n'.join(sorted(set(missing)))


@pytest.mark.install
def test_the_installed_layout_is_a_standard_one(standard_install):
    _, ws, underlay = standard_install
    script = ws / 'install' / 'maglev_controllers' / 'lib' / 'maglev_controllers' / 'rlq_node'
    assert script.read_text().splitlines()[0] == '#!/usr/bin/env python3'
    assert (ws / 'install' / 'maglev_bringup' / 'share' / 'maglev_bringup' / 'config' / 'rigs' /
            'costa_vehicle.yaml').is_file()
    assert not (ws / 'config').exists()   # nothing installed outside the packages
    # The firmware's core for the host (the device emulator's) is a package of the workspace, found by the index.
    prelude = standard_install[0]
    found = _shell(prelude, "python3 -c 'from maglev_bringup.device import firmware as f; f.library(); "
                            "print(f.library_path())'", ws)
    assert found.returncode == 0, found.stderr[-2000:]
    assert found.stdout.strip() == str(ws / 'install' / 'maglev_firmware' / 'lib' / 'libmaglev_daq.so')
    # The premise: the interpreter colcon ran under cannot import the user's dependencies.
    assert subprocess.run([str(underlay / 'bin' / 'python'), '-c', 'import control'],
                          capture_output=True).returncode != 0


@pytest.mark.install
def test_maglev_and_the_nodes_run_from_the_standard_install(standard_install, tmp_path):
    prelude, ws, _ = standard_install
    with open(os.path.join(SCENARIOS, 'costa_sensor_offset.yaml'), encoding='utf-8') as stream:
        scenario = yaml.safe_load(stream)
    scenario.update(duration_s=0.3)
    for key in ('metrics', 'disturbances'):
        scenario.pop(key)
    path = tmp_path / 'short.yaml'
    path.write_text(yaml.safe_dump(scenario))
    maglev = ws / 'install' / 'maglev_bringup' / 'lib' / 'maglev_bringup' / 'maglev'
    for mode in ('--no-ros', ''):   # the graph: one process per node, rlq_node among them, and the bag
        out = tmp_path / ('no_ros' if mode else 'graph')
        done = _shell(prelude, f'{maglev} run {path} {mode} --out {out}', tmp_path)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
        assert 'stable: True' in done.stdout
    assert (tmp_path / 'graph' / 'bag' / 'metadata.yaml').is_file()
    assert (tmp_path / 'graph' / 'logs' / 'heave_rlq.log').is_file()


def test_a_missing_optional_package_is_refused_by_name(monkeypatch):
    from maglev_common.validation import ConfigError, require_module
    monkeypatch.setitem(sys.modules, 'pyarrow', None)   # an import of it now fails
    with pytest.raises(ConfigError, match=r'^export.format: needs the Python package pyarrow'):
        require_module('pyarrow', 'export.format')
