from setuptools import find_packages, setup

package_name = 'wam_cell_description'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='WAM learning cell maintainers',
    maintainer_email='maintainers@wam-learning-cell.org',
    description='The two-WAM cell: kinematics, limits, geometry and mirror map, URDF, trajectory '
    'validation, and the ROS helpers every node of the cell shares.',
    license='Apache-2.0',
    tests_require=['pytest'],
)
