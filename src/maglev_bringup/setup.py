import glob
import os

from setuptools import find_packages, setup

package_name = 'maglev_bringup'


def _config_data_files():
    """Install the repository's config/ tree into share/<pkg>/config/.

    Paths are relative to this setup.py (colcon runs it from this directory).
    A missing config/ directory simply installs nothing.
    """
    here = os.path.dirname(os.path.abspath(__file__))
    config_rel = os.path.join('..', '..', 'config')
    entries = {}
    pattern = os.path.join(here, config_rel, '**', '*')
    for path in sorted(glob.glob(pattern, recursive=True)):
        if not os.path.isfile(path):
            continue
        rel_to_config = os.path.relpath(path, os.path.join(here, config_rel))
        dest = os.path.join('share', package_name, 'config',
                            os.path.dirname(rel_to_config)).rstrip(os.sep)
        entries.setdefault(dest, []).append(
            os.path.join(config_rel, rel_to_config))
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
            'container = maglev_bringup.container:main',
            'recorder_node = maglev_bringup.recorder_node:main',
            'device_emulator = maglev_bringup.emulator:main',
        ],
    },
)
