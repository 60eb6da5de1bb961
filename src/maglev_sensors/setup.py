from setuptools import find_packages, setup

package_name = 'maglev_sensors'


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
    description='Simulated gap sensors, accelerometers and the measurement (state estimation) node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'gap_sensor_node = maglev_sensors.gap_sensor_node:main',
            'accelerometer_node = maglev_sensors.accelerometer_node:main',
            'measurement_node = maglev_sensors.measurement_node:main',
            'barrier_sensor_node = maglev_sensors.barrier_sensor_node:main',
            'hall_sensor_node = maglev_sensors.hall_sensor_node:main',
            'position_measurement_node = maglev_sensors.position_measurement_node:main',
        ],
    },
)
