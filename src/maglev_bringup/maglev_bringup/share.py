"""The package's share directory: ``config/`` (rigs, controllers, scenarios, experiments, sweeps, DDS
profiles, Foxglove layouts), as installed or in this source tree.  The bottom of maglev_bringup: the
compiler reads the rig and scenario files there, the runners the DDS profiles.
"""

import os

from maglev_common.validation import ConfigError


def config_dir():
    """The rigs, controllers and scenarios: ``MAGLEV_CONFIG_DIR``, else the installed
    ``share/maglev_bringup/config`` (found through the ament index), else this source tree's."""
    candidates = [os.environ.get('MAGLEV_CONFIG_DIR')]
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        candidates.append(os.path.join(get_package_share_directory('maglev_bringup'), 'config'))
    except (ImportError, PackageNotFoundError):
        pass
    candidates.append(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'config'))
    for candidate in candidates:
        if candidate and os.path.isdir(os.path.join(candidate, 'rigs')):
            return os.path.abspath(candidate)
    raise ConfigError('config', 'cannot find the config/ directory (no share/maglev_bringup/config in '
                                'AMENT_PREFIX_PATH); set MAGLEV_CONFIG_DIR')
