from setuptools import find_packages, setup

package_name = 'maglev_hardware'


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
    description='Serial DAQ driver (lifecycle node) and its protocol for the maglev graph.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'serial_driver_node = maglev_hardware.serial_driver_node:main',
        ],
    },
)
