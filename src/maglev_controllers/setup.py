from setuptools import find_packages, setup

package_name = 'maglev_controllers'


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='maglev',
    maintainer_email='maglev@example.com',
    description='Per-DOF controllers and coil allocation of the maglev stack.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'rlq_node = maglev_controllers.rlq_node:main',
            'hinf_node = maglev_controllers.hinf_node:main',
            'state_feedback_node = maglev_controllers.state_feedback_node:main',
            'pid_node = maglev_controllers.pid_node:main',
            'lead_node = maglev_controllers.lead_node:main',
            'allocation_node = maglev_controllers.allocation_node:main',
        ],
        # The controller types a controller set names (type: <name>); another package adds its own
        # to this group (docs/extending.md).
        'maglev.controller_types': [
            'rlq = maglev_controllers.config:RLQ_TYPE',
            'hinf = maglev_controllers.config:HINF_TYPE',
            'state_feedback = maglev_controllers.config:STATE_FEEDBACK_TYPE',
            'pid = maglev_controllers.config:PID_TYPE',
            'lead = maglev_controllers.config:LEAD_TYPE',
        ],
    },
)
