import glob
import os

from setuptools import find_packages, setup

package_name = 'maglev_bringup'


def _config_data_files():
    """This package's config/ tree (rigs, controllers, scenarios, ...) into share/<pkg>/config/.

    Paths are relative to this setup.py, which colcon runs from this directory; the
    repository's top-level ``config`` is a link to this tree.
    """
    entries = {}
    for path in sorted(glob.glob(os.path.join('config', '**', '*'), recursive=True)):
        if os.path.isfile(path):
            dest = os.path.join('share', package_name, os.path.dirname(path))
            entries.setdefault(dest, []).append(path)
    return sorted(entries.items())


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ] + _config_data_files(),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='maglev',
    maintainer_email='maglev@example.com',
    description='Scenario runner and the maglev command line interface.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'maglev = maglev_bringup.cli:main',
            'container = maglev_bringup.nodes.container:main',
            'recorder_node = maglev_bringup.nodes.recorder_node:main',
            'device_emulator = maglev_bringup.device.emulator:main',
        ],
        # The rig kinds a rig file names (kind: <name>); another package adds its own to this group
        # (docs/extending.md).
        'maglev.rig_kinds': [
            'ems_vehicle = maglev_bringup.compile.rigs.ems_vehicle:RIG_KIND',
            'levitated_ball = maglev_bringup.compile.rigs.levitated_ball:RIG_KIND',
            'pivoted_beam = maglev_bringup.compile.rigs.pivoted_beam:RIG_KIND',
            'triangular_plate = maglev_bringup.compile.rigs.triangular_plate:RIG_KIND',
        ],
    },
)
