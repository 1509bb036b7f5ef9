"""Profiles, the cell launcher and the launch files describe one and the same graph."""

import importlib.util
import sys
import types
from pathlib import Path

import pytest

from wam_bringup.cell import Cell, find_executable, node_command
from wam_bringup.profiles import available_profiles, load_profile, parse_override, share_dir

PROFILES = ('sim', 'barrett_wam_node', 'wam_ros2', 'geodude_ros2_control', 'real_ros2_control')


def test_installed_profiles():
    assert set(PROFILES) <= set(available_profiles())
    assert (share_dir() / 'launch' / 'sim_cell.launch.py').is_file()
    assert (share_dir() / 'launch' / 'real_cell.launch.py').is_file()


@pytest.mark.parametrize('name', PROFILES)
def test_profile_names_only_existing_executables(name):
    profile = load_profile(name)
    assert {'dmp', 'learner', 'recorder'} <= {s.name for s in profile.nodes}
    for spec in profile.nodes:
        assert find_executable(spec.package, spec.executable).is_file()


def test_overrides_and_bad_profiles(tmp_path):
    profile = load_profile(
        'sim', dict([parse_override('learner.output_dir=/tmp/x'), parse_override('sim_bridge.publish_rate=250.0')])
    )
    assert profile.node('learner').parameters['output_dir'] == '/tmp/x'
    assert profile.node('sim_bridge').parameters['publish_rate'] == 250.0
    with pytest.raises(ValueError, match='unknown profile'):
        load_profile('moon_base')
    with pytest.raises(ValueError, match='override'):
        load_profile('sim', {'nobody.x': 1})
    bad = tmp_path / 'bad.yaml'
    bad.write_text('nodes: {x: {package: wam_dmp_node}}\n')
    with pytest.raises(ValueError, match='executable missing'):
        load_profile(str(bad))


class _Recorder:
    """Stands in for a launch action class: records how the launch file constructs it."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _fake_launch_modules(monkeypatch):
    """The launch and launch_ros packages are not on PyPI; record what the launch files build instead."""
    modules = {
        name: types.ModuleType(name)
        for name in ('launch', 'launch.actions', 'launch.substitutions', 'launch_ros', 'launch_ros.actions')
    }
    modules['launch'].LaunchDescription = lambda actions: list(actions)
    for name in ('DeclareLaunchArgument', 'OpaqueFunction'):
        setattr(modules['launch.actions'], name, type(name, (_Recorder,), {}))
    modules['launch.substitutions'].LaunchConfiguration = lambda name: types.SimpleNamespace(
        perform=lambda context: context[name]
    )
    modules['launch_ros.actions'].Node = type('Node', (_Recorder,), {})
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)


@pytest.mark.parametrize(
    'launch_file,default', [('sim_cell.launch.py', 'sim'), ('real_cell.launch.py', 'barrett_wam_node')]
)
def test_launch_files_describe_the_cell_graph(monkeypatch, tmp_path, launch_file, default):
    _fake_launch_modules(monkeypatch)
    path = share_dir() / 'launch' / launch_file
    spec = importlib.util.spec_from_file_location(path.stem.replace('.', '_'), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    argument, opaque = module.generate_launch_description()
    assert argument.args[0] == 'profile' and argument.kwargs['default_value'] == default
    for profile_name in PROFILES:
        nodes = opaque.kwargs['function']({'profile': profile_name})
        profile = load_profile(profile_name)
        assert [n.kwargs['name'] for n in nodes] == [s.name for s in profile.nodes]
        cell = Cell(profile)
        for node, spec in zip(nodes, profile.nodes):
            kw = node.kwargs
            assert (kw['package'], kw['executable']) == (spec.package, spec.executable)
            assert kw['parameters'] == ([spec.parameters] if spec.parameters else [])
            assert dict(kw['remappings']) == spec.remappings
            command = node_command(spec, cell.params_dir)
            assert Path(command[0]) == find_executable(kw['package'], kw['executable'])
            assert f'__node:={kw["name"]}' in command
        cell.stop()
