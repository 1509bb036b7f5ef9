"""Profiles: the single description of a cell graph (nodes, parameters, remappings).

A profile is a YAML file in share/wam_bringup/config/ (or any path). Both the launch
files and the `cell` launcher read it through `load_profile`, so they start the same
graph. Layout:

    description: one line
    nodes:
      <node name>:
        package: wam_dmp_node
        executable: learner
        namespace: ''                 # optional
        parameters: {key: value}      # optional
        remappings: {from: to}        # optional
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

PACKAGE = 'wam_bringup'


@dataclass(frozen=True)
class NodeSpec:
    """One node of a profile."""

    name: str
    package: str
    executable: str
    namespace: str = ''
    parameters: dict[str, Any] = field(default_factory=dict)
    remappings: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Profile:
    name: str
    description: str
    nodes: tuple[NodeSpec, ...]

    def node(self, name: str) -> NodeSpec:
        for spec in self.nodes:
            if spec.name == name:
                return spec
        raise KeyError(f'profile {self.name} has no node {name!r}')


def share_dir() -> Path:
    """share/wam_bringup of the installed package (the source tree when not installed)."""
    try:
        return Path(get_package_share_directory(PACKAGE))
    except PackageNotFoundError:
        return Path(__file__).resolve().parents[1]


def profile_path(profile: str) -> Path:
    """A profile name (sim, barrett_wam_node, ...) or a path to a YAML file."""
    path = Path(profile)
    if path.suffix in ('.yaml', '.yml') and path.is_file():
        return path
    candidate = share_dir() / 'config' / f'{profile}.yaml'
    if not candidate.is_file():
        raise ValueError(f'unknown profile {profile!r}; known: {", ".join(available_profiles())}')
    return candidate


def available_profiles() -> list[str]:
    return sorted(p.stem for p in (share_dir() / 'config').glob('*.yaml'))


def _spec(name: str, entry: Mapping[str, Any]) -> NodeSpec:
    unknown = set(entry) - {'package', 'executable', 'namespace', 'parameters', 'remappings'}
    if unknown:
        raise ValueError(f'node {name}: unknown keys {sorted(unknown)}')
    for key in ('package', 'executable'):
        if not isinstance(entry.get(key), str) or not entry[key]:
            raise ValueError(f'node {name}: {key} missing')
    return NodeSpec(
        name=name,
        package=entry['package'],
        executable=entry['executable'],
        namespace=entry.get('namespace', '') or '',
        parameters=dict(entry.get('parameters') or {}),
        remappings={str(k): str(v) for k, v in (entry.get('remappings') or {}).items()},
    )


def load_profile(profile: str, overrides: Mapping[str, Any] | None = None) -> Profile:
    """Read a profile; overrides are {'node.parameter': value} set on top of it."""
    path = profile_path(profile)
    data = yaml.safe_load(path.read_text()) or {}
    nodes = data.get('nodes')
    if not isinstance(nodes, Mapping) or not nodes:
        raise ValueError(f'{path}: no nodes')
    specs = {name: _spec(name, entry or {}) for name, entry in nodes.items()}
    for key, value in (overrides or {}).items():
        node, _, parameter = key.partition('.')
        if node not in specs or not parameter:
            raise ValueError(f'override {key!r}: expected <node>.<parameter> with a node of {list(specs)}')
        specs[node].parameters[parameter] = value
    return Profile(name=path.stem, description=str(data.get('description', '')), nodes=tuple(specs.values()))


def parse_override(text: str) -> tuple[str, Any]:
    """'learner.output_dir=/tmp/x' -> ('learner.output_dir', '/tmp/x'); the value is read as YAML."""
    key, sep, value = text.partition('=')
    if not sep or not key:
        raise ValueError(f'override {text!r}: expected <node>.<parameter>=<value>')
    return key, yaml.safe_load(value)
