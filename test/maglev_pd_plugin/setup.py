"""A controller type from outside the repository: a PD law, its node and its registration.

Installed by test/test_plugins.py with ``pip install --no-deps --no-build-isolation --prefix``
into a temporary directory; docs/extending.md walks through it.
"""

from setuptools import find_packages, setup

setup(
    name='maglev_pd_plugin',
    version='0.1.0',
    packages=find_packages(),
    description='A PD controller type for the maglev stack, registered by entry point.',
    license='Apache-2.0',
    entry_points={
        # The node's executable: the runner starts it in a process of its own (maglev run).
        'console_scripts': ['pd_node = maglev_pd_plugin.pd_node:main'],
        # The controller type: a controller set selects it with ``type: pd``.
        'maglev.controller_types': ['pd = maglev_pd_plugin.pd:PD_TYPE'],
    },
)
