"""The layout of docs/design.md §2, the installed workspace, the pinned venv and the Docker recipe."""

import importlib.metadata
import pathlib
import re
import sys
import sysconfig

ROOT = pathlib.Path(__file__).resolve().parents[2]
INSTALL = ROOT / 'ros_ws' / 'install'
PACKAGES = (
    'wam_learning_msgs',
    'wam_msgs',
    'wam_srvs',
    'control_msgs',
    'controller_manager_msgs',
    'tf2_msgs',
    'wam_cell_description',
    'wam_dmp_node',
    'wam_sim_bridge',
    'wam_driver_adapter',
    'wam_bringup',
)
EXECUTABLES = {
    'wam_dmp_node': ('learner', 'dmp', 'recorder', 'replay', 'wam-recover', 'wam-plot'),
    'wam_sim_bridge': ('sim_bridge', 'virtual_teacher', 'rollout_worker'),
    'wam_driver_adapter': ('driver_adapter',),
    'wam_bringup': ('cell',),
}


def test_layout_of_the_repository():
    for path in (
        'README.md',
        'Makefile',
        'scripts/setup.sh',
        'ros_ws',
        'docker/Dockerfile',
        'tests',
        'benchmarks',
        '.ci/run',
        *(f'src/{p}/package.xml' for p in PACKAGES),
    ):
        assert (ROOT / path).exists(), path
    ignored = (ROOT / '.gitignore').read_text().split()
    for path in ('ros_ws/build/', 'ros_ws/install/', 'ros_ws/log/', '.venv/'):
        assert path in ignored


def test_executables_where_ros2_run_finds_them():
    for package, names in EXECUTABLES.items():
        for name in names:
            path = INSTALL / package / 'lib' / package / name
            assert path.is_file() and path.stat().st_mode & 0o111, path


def test_ament_index_lists_every_package():
    for package in PACKAGES:
        assert (INSTALL / package / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).exists()
        assert (INSTALL / package / 'share' / package / 'package.xml').exists()
    from ament_index_python.packages import get_packages_with_prefixes

    assert set(PACKAGES) <= set(get_packages_with_prefixes())


def test_interfaces_installed_and_start_episode_fields():
    share = INSTALL / 'wam_learning_msgs' / 'share' / 'wam_learning_msgs'
    assert (share / 'srv' / 'StartEpisode.srv').exists()
    from wam_learning_msgs.srv import StartEpisode

    assert StartEpisode.Request.get_fields_and_field_types() == {
        'task': 'string',
        'demo_file': 'string',
        'algorithm': 'string',
        'reduction': 'string',
        'latent_dims': 'uint32',
        'num_updates': 'uint32',
        'rollouts_per_update': 'uint32',
        'epsilon': 'double',
        'backend': 'string',
        'seed': 'uint32',
        'regime': 'string',
        'resume_from': 'string',
    }
    assert StartEpisode.Response.get_fields_and_field_types() == {
        'accepted': 'boolean',
        'episode_id': 'string',
        'message': 'string',
    }


def _ros_wheel_metadata_dirs() -> set:
    """Metadata folders that ros-* wheels ship inside themselves (e.g. rclpy's egg-info)."""
    owned = set()
    for dist in importlib.metadata.distributions():
        if dist.metadata['Name'].lower().startswith('ros-'):
            for file in dist.files or []:
                if file.name in ('METADATA', 'PKG-INFO'):
                    owned.add(file.parent.name)
    return owned


def test_venv_holds_only_pinned_versions():
    assert sys.prefix == str(ROOT / '.venv'), 'run the tests on the workspace venv'
    pins = {}
    for line in (ROOT / 'requirements.txt').read_text().splitlines():
        line = line.split('#')[0].strip()
        if line:
            name, version = line.split('==')
            pins[re.sub(r'[-_.]+', '-', name).lower()] = version
    assert any(name.startswith('ros-jazzy-rclpy') for name in pins) and pins['ros-jazzy-rclpy'] == '7.1.6'
    # A test that needs reruns tests the machine: no rerun or repeat plugin in the suite's environment.
    assert not {'pytest-rerunfailures', 'flaky', 'pytest-repeat'} & set(pins)
    embedded = _ros_wheel_metadata_dirs()
    site_packages = sysconfig.get_paths()['purelib']
    for dist in importlib.metadata.distributions(path=[site_packages]):
        name = re.sub(r'[-_.]+', '-', dist.metadata['Name']).lower()
        if name in ('pip', 'setuptools', 'wheel') or getattr(dist, '_path', pathlib.Path()).name in embedded:
            continue
        assert pins.get(name) == dist.version, f'{name}=={dist.version} is not pinned in requirements.txt'


def test_dockerfile_copies_only_existing_paths():
    dockerfile = (ROOT / 'docker' / 'Dockerfile').read_text()
    assert re.search(r'^FROM ros:jazzy-ros-base', dockerfile, re.M)
    copies = re.findall(r'^COPY\s+(?:--\S+\s+)*(.+)\s+\S+$', dockerfile, re.M)
    assert copies
    for sources in copies:
        for source in sources.split():
            assert (ROOT / source).exists(), f'Dockerfile copies {source}, which does not exist'


def test_compose_services_run_existing_executables():
    import yaml

    compose = yaml.safe_load((ROOT / 'docker' / 'compose.yaml').read_text())
    assert {'sim', 'learner', 'recorder'} <= set(compose['services'])
    for name, service in compose['services'].items():
        build = service['build']
        assert (ROOT / 'docker' / build['context'] / build['dockerfile']).is_file(), name
        command = service['command']
        assert command[:2] == ['ros2', 'run'], name
        package, executable = command[2], command[3]
        assert (INSTALL / package / 'lib' / package / executable).is_file(), f'{name}: {package} {executable}'
