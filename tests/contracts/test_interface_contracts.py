"""The drivers' interfaces defined in this workspace match the upstream facts (upstream_interfaces.yaml).

The facts were read from each driver's source at the commit they name; the interface packages
(src/wam_msgs, wam_srvs, control_msgs, controller_manager_msgs) must carry exactly those fields,
so that DDS matches them on the wire with the drivers' own builds.
"""

from pathlib import Path

import pytest
import yaml

from wam_cell_description.ros.conversions import interface_class

FACTS = yaml.safe_load((Path(__file__).with_name('upstream_interfaces.yaml')).read_text())
PARTS = {'srv': ('Request', 'Response'), 'action': ('Goal', 'Result', 'Feedback')}


def fields_of(type_name: str) -> dict:
    kind = type_name.split('/')[1]
    cls = interface_class(type_name)
    if kind == 'msg':
        return dict(cls.get_fields_and_field_types())
    return {part.lower(): dict(getattr(cls, part).get_fields_and_field_types()) for part in PARTS[kind]}


@pytest.mark.parametrize('type_name', sorted(FACTS['types']))
def test_fields_match_the_upstream_definition(type_name):
    fact = FACTS['types'][type_name]
    assert fields_of(type_name) == fact['fields'], f'{type_name} differs from {fact["repository"]} @ {fact["commit"]}'


@pytest.mark.parametrize('driver', sorted(FACTS['drivers']))
def test_every_interface_a_driver_uses_is_defined(driver):
    facts = FACTS['drivers'][driver]
    used = {
        t for section in ('publishes', 'subscribes', 'services', 'actions') for t in facts.get(section, {}).values()
    }
    for type_name in sorted(used):
        interface_class(type_name)  # ImportError / AttributeError name the missing one


def test_the_union_package_holds_both_drivers_messages():
    """One wam_msgs holds Barrett's RTJointPositions and WAM-ROS2's RTJointPos, each as upstream."""
    barrett = FACTS['types']['wam_msgs/msg/RTJointPositions']
    wam_ros2 = FACTS['types']['wam_msgs/msg/RTJointPos']
    assert barrett['driver'] == 'barrett_wam_node' and wam_ros2['driver'] == 'wam_ros2'
    assert fields_of('wam_msgs/msg/RTJointPositions')['joint_states'] == 'sequence<double>'
    assert fields_of('wam_msgs/msg/RTJointPos')['joints'] == 'sequence<float>'


@pytest.mark.parametrize('driver', sorted(FACTS['drivers']))
def test_the_cells_driver_spec_is_the_upstream_driver(driver):
    """Every name, type, joint name, rate and timeout of the cell's DriverSpec is the driver's own."""
    from driver_facts import served_by, upstream_name

    from wam_cell_description.driver_interface import driver_spec

    facts, spec = FACTS['drivers'][driver], driver_spec(driver)
    served = served_by(driver)  # KeyError: a name the driver does not have
    assert all(served[s] for s in ('publishes', 'subscribes'))
    named = [('subscribes', spec.command, spec.command_type)] + [('services', n, t) for n, t in spec.services.values()]
    if spec.trajectory_action is not None:
        named.append(('actions', *spec.trajectory_action))
    for section, name, type_name in named:
        upstream = upstream_name(driver, name, 'left')
        assert facts[section][upstream] == type_name, f'{driver}: {upstream}'
    # A driver whose source has an action has it in the spec (the adapter uses it).
    assert bool(facts.get('actions')) == (spec.trajectory_action is not None)
    names = facts['joint_names']
    for arm in ('left', 'right'):
        expected = names[arm] if isinstance(names, dict) else names
        assert list(spec.arm_joint_names(arm)) == expected
    assert spec.rate_hz == facts['rate_hz']
    assert spec.command_timeout == facts['command_timeout_s']
    assert spec.first_command_executed == facts.get('first_command_is_executed', True)
