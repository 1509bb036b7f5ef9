"""A worker's default name (core.naming) and the purity of a rollout (core.rollouts), without ROS processes.

docs/scaling.md: replicas of one container need distinct, valid namespaces, and a rollout must
be a pure function of its command, so any split of a batch among workers returns the same.
"""

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from ros_harness import ROOT

from wam_cell_description import kinematics as kin
from wam_sim_bridge.core.naming import WORKERS_NAMESPACE, worker_namespace
from wam_sim_bridge.core.rollouts import ArmCommand, RolloutEngine

HOSTNAMES = ['3f2a9c1b7d4e', 'wam-worker-1', 'docker-worker-12', 'Lab.PC.local', '', '_', '0', 'ü', 'x' * 200]


@settings(max_examples=300, derandomize=True, database=None)
@given(hostname=st.one_of(st.sampled_from(HOSTNAMES), st.text(max_size=80)), pid=st.integers(0, 2**22))
def test_a_default_namespace_is_valid_for_any_hostname(hostname, pid):
    from rclpy.validate_namespace import validate_namespace

    name = worker_namespace(hostname, pid)
    validate_namespace(name)  # raises for an invalid one
    assert name.startswith(WORKERS_NAMESPACE + '/w_') and name.endswith(f'_{pid}')


def test_default_namespaces_keep_hosts_and_processes_apart():
    names = {worker_namespace(h, pid) for h in HOSTNAMES + ['a.b', 'a-b', 'a_b', 'x' * 201] for pid in (1, 7)}
    assert len(names) == 2 * (len(HOSTNAMES) + 4)
    with pytest.raises(ValueError):
        worker_namespace('host', -1)


def test_compose_scales_workers_that_name_themselves():
    """`docker compose up --scale worker=N`: one service, no fixed name, and a learner that discovers them."""
    services = yaml.safe_load((ROOT / 'docker' / 'compose.yaml').read_text())['services']
    worker = services['worker']
    assert worker['command'][:4] == ['ros2', 'run', 'wam_sim_bridge', 'rollout_worker']
    assert 'container_name' not in worker and 'hostname' not in worker  # replicas would share it
    assert not any('__ns' in str(arg) for arg in worker['command'])  # each replica takes its hostname's
    assert 'sim_discovery:=true' in services['learner']['command']


def _batch(rng: np.random.Generator) -> list[dict]:
    t = np.linspace(0.0, 0.5, 51)
    s = t / t[-1]
    s = s**3 * (10 - 15 * s + 6 * s**2)
    out = []
    for i in range(6):
        left = np.array([1.2, 0.5, 0.2, 1.5, 0.1, 0.2, 0.1]) + np.outer(s, rng.uniform(-0.2, 0.2, 7))
        rollout = {'left': ArmCommand(kin.JOINT_NAMES, t, left)}
        if i % 2:  # half of them both arms, the others the left arm with the right one held
            rollout['right'] = ArmCommand(kin.JOINT_NAMES, t, kin.mirror_joint_map(left))
        out.append(rollout)
    return out


def test_a_rollout_does_not_depend_on_the_batch_or_its_order():
    batch = _batch(np.random.default_rng(3))
    engine, other = RolloutEngine(), RolloutEngine()
    try:
        reference = engine.run(batch, 0.01)
        order = np.random.default_rng(4).permutation(len(batch))
        other.run(batch[:2], 0.01)  # another history before
        permuted = other.run([batch[i] for i in order], 0.01)
        alone = [other.run([rollout], 0.01)[0] for rollout in batch[::-1]][::-1]
    finally:
        engine.close()
        other.close()
    # The left arm alone, the right one held elsewhere: the commanded arm's result is the same.
    held = RolloutEngine()
    try:
        elsewhere = held.run([batch[0]], 0.01, {'right': kin.HOME_IN_LIMITS + 0.3})[0]
    finally:
        held.close()
    np.testing.assert_array_equal(elsewhere.positions['left'], reference[0].positions['left'])
    for got in (dict(zip(order, permuted)), dict(enumerate(alone))):
        for i, result in got.items():
            assert result.valid
            for arm in ('left', 'right'):
                # Bit for bit: the world is restored per rollout, so nothing of an earlier one is left.
                np.testing.assert_array_equal(result.positions[arm], reference[i].positions[arm])
                np.testing.assert_array_equal(result.velocities[arm], reference[i].velocities[arm])
