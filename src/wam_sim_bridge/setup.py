import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'wam_sim_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'launch'), glob('launch/*_launch.py')),
        (os.path.join('share', package_name, 'config'), glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='WAM learning cell maintainers',
    maintainer_email='maintainers@wam-learning-cell.org',
    description='Two Barrett WAM arms in PyBullet behind the WAM driver topics, with fast batch rollouts and a '
    'virtual teacher.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sim_bridge = wam_sim_bridge.sim_bridge_node:main',
            'rollout_worker = wam_sim_bridge.rollout_worker_node:main',
            'virtual_teacher = wam_sim_bridge.virtual_teacher_node:main',
        ],
    },
)
