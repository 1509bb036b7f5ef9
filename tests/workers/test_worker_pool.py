"""The split of a batch among workers and its reassembly (core.learning.worker_pool, docs/scaling.md), without ROS."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wam_dmp_node.core.learning.worker_pool import (
    ROLLOUT_SERVICE_TYPE,
    BatchAssembly,
    WorkerPool,
    rollout_servers,
)


def _pool(**kwargs) -> WorkerPool:
    return WorkerPool(first_timeout=60.0, first_wall_per_second=10.0, **kwargs)


def test_a_split_follows_the_measured_rates_in_contiguous_runs():
    pool = _pool(smoothing=1.0)
    pool.record('a', 30.0, 1.0)  # 30 simulated seconds per wall second
    pool.record('b', 10.0, 1.0)
    shares = pool.split(range(12), ['a', 'b'])
    assert [list(x) for x in shares.values()] == [list(range(9)), [9, 10, 11]]


def test_largest_remainders_go_to_the_earlier_worker_and_empty_shares_are_left_out():
    pool = _pool()
    assert {w: list(i) for w, i in pool.split([4, 5, 6, 7, 8], ['a', 'b', 'c']).items()} == {
        'a': [4, 5],
        'b': [6, 7],
        'c': [8],
    }
    assert list(pool.split([3], ['a', 'b', 'c'])) == ['a']
    with pytest.raises(ValueError, match='distinct'):
        pool.split([1, 2], ['a', 'a'])
    with pytest.raises(ValueError, match='no worker'):
        pool.split([1, 2], [])


def test_a_newcomer_counts_as_the_mean_of_the_measured_workers():
    pool = _pool(smoothing=1.0)
    pool.record('a', 20.0, 1.0)
    pool.record('b', 40.0, 1.0)
    np.testing.assert_allclose(pool.weights(['a', 'b', 'new']), [20.0, 40.0, 30.0])
    pool.record('a', 0.0, 1.0)  # an empty share teaches nothing
    pool.record('a', 1.0, float('nan'))
    assert pool.rates['a'] == 20.0
    pool.forget('a')
    np.testing.assert_allclose(pool.weights(['a', 'b']), [40.0, 40.0])


def test_rates_are_smoothed_over_batches():
    pool = _pool(smoothing=0.5)
    pool.record('a', 10.0, 1.0)
    pool.record('a', 30.0, 1.0)
    assert pool.rates['a'] == pytest.approx(20.0)


def test_deadlines_of_a_newcomer_and_of_a_measured_worker():
    pool = _pool(straggler_factor=3.0, straggler_slack=2.0, smoothing=1.0)
    assert pool.deadlines('a', 4.0) == (100.0, 100.0)  # nobody measured: one worker's bound
    pool.record('a', 20.0, 1.0)
    assert pool.deadlines('a', 4.0) == (pytest.approx(2.0 + 3.0 * 4.0 / 20.0), 100.0)
    assert pool.deadlines('b', 4.0)[0] == pytest.approx(2.6)  # a newcomer: the others' mean rate
    with pytest.raises(ValueError):
        WorkerPool(0.0, 10.0)
    with pytest.raises(ValueError):
        WorkerPool(1.0, 10.0, straggler_factor=0.5)


@settings(max_examples=200, derandomize=True, database=None)
@given(
    rates=st.lists(st.floats(0.01, 1000.0), min_size=1, max_size=40),
    k=st.integers(0, 300),
    offset=st.integers(0, 5),
)
def test_every_rollout_is_in_exactly_one_share_in_order(rates, k, offset):
    pool = _pool(smoothing=1.0)
    workers = [f'w{i}' for i in range(len(rates))]
    for w, r in zip(workers, rates):
        pool.record(w, r, 1.0)
    indices = list(range(offset, offset + k))
    shares = pool.split(indices, workers)
    assert [i for share in shares.values() for i in share] == indices
    quotas = k * np.array(rates) / np.sum(rates)
    counts = np.array([len(shares.get(w, [])) for w in workers])
    assert np.all(np.abs(counts - quotas) < 1.0 + 1e-9)


def test_the_assembly_takes_each_result_once_in_the_batch_order():
    batch = BatchAssembly(6)
    batch.assign('a', [0, 1, 2])
    batch.assign('b', [3, 4, 5])
    assert batch.pending == [] and not batch.done
    assert batch.complete('b', [3, 4, 5], ['r3', 'r4', 'r5']) == [3, 4, 5]
    assert batch.fail('a') == [0, 1, 2]  # a died: its rollouts are pending again
    assert batch.pending == [0, 1, 2]
    assert batch.complete('a', [0, 1, 2], ['late0', 'late1', 'late2']) == []  # given up on: not counted
    batch.assign('b', [0, 1, 2])
    assert batch.complete('b', [0, 1, 2], ['r0', 'r1', 'r2']) == [0, 1, 2]
    assert batch.done and batch.results == ['r0', 'r1', 'r2', 'r3', 'r4', 'r5']


def test_a_late_workers_rollouts_sent_twice_are_counted_once():
    batch = BatchAssembly(4)
    batch.assign('slow', [0, 1])
    batch.assign('fast', [2, 3])
    batch.complete('fast', [2, 3], ['f2', 'f3'])
    batch.assign('fast', batch.open('slow'))  # slow is late: its rollouts go to fast as well
    assert batch.complete('slow', [0, 1], ['s0', 's1']) == [0, 1]  # the first answer counts
    assert batch.complete('fast', [0, 1], ['f0', 'f1']) == []
    assert batch.results == ['s0', 's1', 'f2', 'f3']
    assert batch.fail('fast') == []  # nothing of it left pending


def test_the_assembly_refuses_what_does_not_fit():
    batch = BatchAssembly(3)
    batch.assign('a', [0])
    with pytest.raises(ValueError, match='held by a'):
        batch.assign('a', [0])
    batch.complete('a', [0], ['r0'])
    with pytest.raises(ValueError, match='done'):
        batch.assign('b', [0])
    with pytest.raises(ValueError, match='results for'):
        batch.complete('a', [1, 2], ['x'])
    with pytest.raises(ValueError):
        BatchAssembly(-1)


def test_servers_listed_first_then_discovered_ones_sorted():
    graph = [
        ('/w_b/execute_rollouts', [ROLLOUT_SERVICE_TYPE]),
        ('/learner/get_status', ['wam_learning_msgs/srv/GetEpisodeStatus']),
        ('/w_a/execute_rollouts', [ROLLOUT_SERVICE_TYPE]),
        ('/sim_bridge/execute_rollouts', [ROLLOUT_SERVICE_TYPE]),
    ]
    listed = ['/sim_bridge/execute_rollouts', '/elsewhere/execute_rollouts']
    assert rollout_servers(listed, graph, discover=False) == listed
    assert rollout_servers(listed, graph, discover=True) == [
        *listed,
        '/w_a/execute_rollouts',
        '/w_b/execute_rollouts',
    ]
    assert rollout_servers([], graph, discover=True)[0] == '/sim_bridge/execute_rollouts'
