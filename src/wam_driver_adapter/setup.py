from setuptools import find_packages, setup

package_name = 'wam_driver_adapter'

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
    description="The cell's per-arm interface served over a real WAM driver.",
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'driver_adapter = wam_driver_adapter.adapter_node:main',
        ],
    },
)
