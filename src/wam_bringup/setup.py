import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'wam_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'launch'), glob('launch/*.launch.py')),
        (os.path.join('share', package_name, 'config'), glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='WAM learning cell maintainers',
    maintainer_email='maintainers@wam-learning-cell.org',
    description='Launch files, profiles for the simulated and the real two-WAM cell, and a launcher that needs '
    'no ros2 launch.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'cell = wam_bringup.cell:main',
        ],
    },
)
