import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'wam_dmp_node'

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
    description='DMPs, REPS with coordination-matrix reduction and bimanual symmetry, kinesthetic recording and '
    'MCAP replay for two WAM arms.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'dmp = wam_dmp_node.nodes.dmp_node:main',
            'learner = wam_dmp_node.nodes.learner_node:main',
            'recorder = wam_dmp_node.nodes.recorder_node:main',
            'replay = wam_dmp_node.nodes.replay_node:main',
            'wam-learn = wam_dmp_node.cli.learn_cli:main',
            'wam-convert-thesis = wam_dmp_node.cli.convert_cli:main',
            'wam-recover = wam_dmp_node.cli.recover_cli:main',
            'wam-plot = wam_dmp_node.cli.plot_cli:main',
        ],
    },
)
