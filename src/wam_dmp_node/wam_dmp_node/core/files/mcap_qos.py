"""The ``offered_qos_profiles`` metadata of a recorded channel, in rosbag2's YAML (docs/design.md §10.1)."""

from __future__ import annotations

from typing import Any, Dict, List, Mapping, Sequence

import yaml

INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}

DEFAULT_QOS_PROFILE: Dict[str, Any] = {
    'history': 'keep_last',
    'depth': 10,
    'reliability': 'reliable',
    'durability': 'volatile',
    'deadline': dict(INFINITE_DURATION),
    'lifespan': dict(INFINITE_DURATION),
    'liveliness': 'automatic',
    'liveliness_lease_duration': dict(INFINITE_DURATION),
    'avoid_ros_namespace_conventions': False,
}


def qos_profiles_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """Serialize QoS profiles as rosbag2 (metadata version 9) writes ``offered_qos_profiles``.

    Each profile is a mapping with the keys of ``DEFAULT_QOS_PROFILE``; missing keys take the
    default, durations are ``{'sec', 'nsec'}`` mappings.
    """
    out = []
    for profile in profiles:
        unknown = set(profile) - set(DEFAULT_QOS_PROFILE)
        if unknown:
            raise ValueError(f'unknown QoS policy keys: {sorted(unknown)}')
        merged = {**DEFAULT_QOS_PROFILE, **profile}
        for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
            merged[key] = {'sec': int(merged[key]['sec']), 'nsec': int(merged[key]['nsec'])}
        merged['depth'] = int(merged['depth'])
        merged['avoid_ros_namespace_conventions'] = bool(merged['avoid_ros_namespace_conventions'])
        out.append(merged)
    return yaml.safe_dump(out, sort_keys=False, default_flow_style=False) if out else ''


def parse_qos_profiles(text: str) -> List[Dict[str, Any]]:
    """Inverse of ``qos_profiles_yaml``; an empty string gives no profiles."""
    if not text.strip():
        return []
    data = yaml.safe_load(text)
    if not isinstance(data, list):
        raise ValueError('offered_qos_profiles is not a YAML sequence')
    return [{**DEFAULT_QOS_PROFILE, **entry} for entry in data]
