"""The real drivers' interfaces as read from their sources (contracts/upstream_interfaces.yaml), for tests.

``served_by(driver_name)`` maps every name the cell's DriverSpec uses to the type the driver's
source gives it, in the cell's per-arm namespaces: what the sim bridge must serve, and the
adapter must use, on the wire.
"""

from pathlib import Path

import yaml

from wam_cell_description.driver_interface import DEFAULT_DRIVER_NAMESPACES, driver_spec

FACTS = yaml.safe_load((Path(__file__).parent / 'contracts' / 'upstream_interfaces.yaml').read_text())
SECTIONS = ('publishes', 'subscribes', 'services', 'actions')


def upstream_name(driver_name: str, name: str, arm: str) -> str:
    """A DriverSpec name as the driver's source writes it (Barrett's are absolute, remapped per arm)."""
    name = name.format(arm=arm)
    if FACTS['drivers'][driver_name]['names_are_absolute'] and not name.startswith('/'):
        return '/' + name
    return name


def upstream_type(driver_name: str, name: str) -> tuple[str, str] | None:
    """(section, type) of a name in the driver's source, or None when it has no such name."""
    facts = FACTS['drivers'][driver_name]
    for section in SECTIONS:
        if name in facts.get(section, {}):
            return section, facts[section][name]
    return None


def served_by(driver_name: str, arms=('left', 'right'), namespaces=DEFAULT_DRIVER_NAMESPACES) -> dict:
    """Map section -> {fully qualified name: upstream type} of every name the cell's spec of the driver uses."""
    spec = driver_spec(driver_name)
    names = [n for n in (spec.joint_states, spec.pose, spec.status, spec.command) if n is not None]
    names += [name for name, _ in spec.services.values()]
    if spec.trajectory_action is not None:
        names.append(spec.trajectory_action[0])
    out: dict = {section: {} for section in SECTIONS}
    for arm in arms:
        for name in names:
            found = upstream_type(driver_name, upstream_name(driver_name, name, arm))
            if found is None:
                raise KeyError(f'{driver_name}: {name!r} is not in the upstream facts')
            section, type_name = found
            out[section][spec.resolve(arm, name, namespaces)] = type_name
    return out
