from setuptools import find_packages, setup

package_name = 'maglev_plant'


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
    description='Simulated maglev plant (rigid body, magnets, stops) as a ROS 2 node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'plant_node = maglev_plant.plant_node:main',
            'ball_plant_node = maglev_plant.plant_node:ball_main',
            'beam_plant_node = maglev_plant.plant_node:beam_main',
            'plate_plant_node = maglev_plant.plant_node:plate_main',
        ],
    },
)
