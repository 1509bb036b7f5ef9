"""Message types of a recording: names, ``ros2msg`` definition texts and RIHS01 type hashes.

Read from the installed interface files without rclpy (docs/design.md §10.1).
"""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path
from typing import List, Optional, Sequence

from ament_index_python import get_search_paths

DELIMITER = '=' * 80

ROS_DISTRO = 'jazzy'

JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'

PRIMITIVE_TYPES = frozenset(
    {
        'bool',
        'byte',
        'char',
        'float32',
        'float64',
        'int8',
        'uint8',
        'int16',
        'uint16',
        'int32',
        'uint32',
        'int64',
        'uint64',
        'string',
        'wstring',
    }
)

# rmw's "infinite" duration as the middleware reports it (RMW_DURATION_INFINITE).

_TYPE_RE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(?:(msg)/)?([A-Za-z][A-Za-z0-9_]*)$')


def canonical_type_name(type_name: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type`` (rosbag2's schema name)."""
    match = _TYPE_RE.match(type_name.strip())
    if not match:
        raise ValueError(f"not a ROS 2 message type name: {type_name!r} (expected 'pkg/msg/Type')")
    return f'{match.group(1)}/msg/{match.group(3)}'


def ament_prefixes(prefixes: Optional[Sequence[os.PathLike | str]] = None) -> List[Path]:
    """Install prefixes searched for ``share/<pkg>/msg``: the ament index's, then sys.prefix.

    The PyPI ROS wheels install into the virtual environment, which is itself an ament prefix
    (docs/design.md §2.1), so sys.prefix is searched last and the core works without a sourced
    workspace.
    """
    if prefixes is not None:
        return [Path(p) for p in prefixes]
    try:
        found = [Path(p) for p in get_search_paths()]
    except EnvironmentError:  # AMENT_PREFIX_PATH unset
        found = []
    found.append(Path(sys.prefix))
    return found


def find_interface_file(
    type_name: str, suffix: str = '.msg', prefixes: Optional[Sequence[os.PathLike | str]] = None
) -> Path:
    """Locate ``share/<pkg>/msg/<Type><suffix>`` for a message type on the install prefixes."""
    pkg, _, name = canonical_type_name(type_name).split('/')
    searched = ament_prefixes(prefixes)
    for prefix in searched:
        candidate = prefix / 'share' / pkg / 'msg' / f'{name}{suffix}'
        if candidate.is_file():
            return candidate
    raise ValueError(
        f'no definition file for {type_name} ({name}{suffix}) under share/{pkg}/msg '
        f'of {", ".join(str(p) for p in searched)}'
    )


def _dependencies(package: str, text: str) -> List[str]:
    """Non-primitive field types of a .msg text as ``pkg/Type``, sorted (rosbag2's std::set)."""
    deps = set()
    for raw_line in text.splitlines():
        line = raw_line.split('#', 1)[0].strip()
        if not line:
            continue
        field_type = line.split()[0]
        base = re.split(r'[\[<]', field_type, maxsplit=1)[0]
        if base in PRIMITIVE_TYPES:
            continue
        if '/' in base:
            parts = base.split('/')
            deps.add(f'{parts[0]}/{parts[-1]}')
        else:
            deps.add(f'{package}/{base}')
    return sorted(deps)


def message_definition(type_name: str, prefixes: Optional[Sequence[os.PathLike | str]] = None) -> str:
    """Full ``ros2msg`` definition text as rosbag2 builds it (docs/design.md §10).

    The type's .msg text comes first; every dependency follows once, depth first in sorted
    order, after a newline, a line of 80 ``=`` and a ``MSG: pkg/Type`` line.
    """
    seen = set()

    def expand(name: str) -> str:
        pkg = name.split('/')[0]
        text = find_interface_file(name, '.msg', prefixes).read_text()
        out = text
        for dep in _dependencies(pkg, text):
            if dep not in seen:
                seen.add(dep)
                out += f'\n{DELIMITER}\nMSG: {dep}\n' + expand(dep)
        return out

    return expand(canonical_type_name(type_name))


def type_description_hash(type_name: str, prefixes: Optional[Sequence[os.PathLike | str]] = None) -> str:
    """RIHS01 type hash of a message type from its installed ``.json`` description, or ''."""
    canonical = canonical_type_name(type_name)
    try:
        path = find_interface_file(canonical, '.json', prefixes)
    except ValueError:
        return ''
    for entry in json.loads(path.read_text()).get('type_hashes', []):
        if entry.get('type_name') == canonical:
            return str(entry.get('hash_string', ''))
    return ''
