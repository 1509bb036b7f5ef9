"""Splitting a rollout batch among many workers and putting it back together (docs/scaling.md).

The bookkeeping of the sim backend over N rollout workers (wam_dmp_node.ros.backends.SimBackend),
without ROS. Each rollout is a pure function of its command (the workers restore their world per
rollout, wam_sim_bridge.core.rollouts), so which worker runs it changes when it comes back, never
what comes back: the split only has to be fast, and the assembly exact.

- ``WorkerPool`` keeps each worker's measured throughput (simulated seconds per wall second,
  smoothed over batches), splits the pending rollouts of a batch in proportion to it, and gives a
  share its two wall-clock deadlines: late (its rollouts go to free workers too) and failed.
- ``BatchAssembly`` records which workers hold which rollouts; a worker that fails gives its
  rollouts back to be re-sent, and a result is taken once, for a rollout its worker still holds
  and nobody has done, in the batch's order: none lost, none counted twice.
- ``rollout_servers`` lists the servers to use: the configured ones, then those discovered by type.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np


class WorkerPool:
    """Measured throughput per worker, the split of a batch and each share's deadline."""

    def __init__(
        self,
        first_timeout: float,
        first_wall_per_second: float,
        straggler_factor: float = 3.0,
        straggler_slack: float = 5.0,
        smoothing: float = 0.5,
    ) -> None:
        """A share's deadline, in wall seconds for ``simulated`` seconds of rollouts.

        ``first_timeout + first_wall_per_second x simulated`` for a worker not yet measured,
        ``straggler_slack + straggler_factor x simulated / rate`` for one that is.
        """
        if not (first_timeout > 0 and first_wall_per_second > 0 and straggler_factor >= 1 and straggler_slack > 0):
            raise ValueError('timeouts must be positive and straggler_factor >= 1')
        if not 0 < smoothing <= 1:
            raise ValueError(f'smoothing must be in (0, 1], got {smoothing}')
        self.first_timeout, self.first_wall_per_second = float(first_timeout), float(first_wall_per_second)
        self.straggler_factor, self.straggler_slack = float(straggler_factor), float(straggler_slack)
        self.smoothing = float(smoothing)
        self.rates: dict[str, float] = {}  # worker -> simulated seconds per wall second

    def record(self, worker: str, simulated: float, wall: float) -> None:
        """A share of ``simulated`` seconds came back from ``worker`` after ``wall`` seconds."""
        if not (simulated > 0 and wall > 0 and np.isfinite(simulated) and np.isfinite(wall)):
            return  # nothing to learn from an empty or unmeasurable share
        rate = simulated / wall
        old = self.rates.get(worker)
        self.rates[worker] = rate if old is None else (1 - self.smoothing) * old + self.smoothing * rate

    def forget(self, worker: str) -> None:
        """Drop a worker's rate (it timed out): its next share is sized as a newcomer's, with a newcomer's deadline."""
        self.rates.pop(worker, None)

    def weights(self, workers: Sequence[str]) -> np.ndarray:
        """Each worker's rate; one not yet measured counts as the mean of those that are (1 if none is)."""
        known = [self.rates[w] for w in workers if w in self.rates]
        default = float(np.mean(known)) if known else 1.0
        return np.array([self.rates.get(w, default) for w in workers], dtype=float)

    def split(self, indices: Sequence[int], workers: Sequence[str]) -> dict[str, np.ndarray]:
        """Contiguous runs of ``indices`` (in their order) per worker, sized in proportion to the rates.

        Rollouts of one batch have one length, so a share's cost is its count. Counts are the
        largest-remainder rounding of the proportional quotas (ties to the earlier worker); a worker
        whose count is zero is left out.
        """
        if len(set(workers)) != len(workers):
            raise ValueError(f'workers must be distinct, got {list(workers)}')
        indices = np.asarray(indices, dtype=int)
        if not len(workers):
            raise ValueError('no worker to split among')
        w = self.weights(workers)
        quotas = len(indices) * w / w.sum()
        counts = np.floor(quotas).astype(int)
        left = len(indices) - int(counts.sum())
        order = np.lexsort((np.arange(len(workers)), -(quotas - counts)))  # largest fraction, then worker order
        counts[order[:left]] += 1
        bounds = np.concatenate([[0], np.cumsum(counts)])
        return {worker: indices[bounds[i] : bounds[i + 1]] for i, worker in enumerate(workers) if counts[i] > 0}

    def deadlines(self, worker: str, simulated: float) -> tuple[float, float]:
        """Wall seconds after which ``worker``'s share of ``simulated`` seconds is late, and after which it failed.

        Late: ``straggler_slack + straggler_factor x`` the time its rate (or, not yet measured, the
        mean rate of the others) predicts; then its rollouts are also sent to workers that are free.
        Failed: ``first_timeout + first_wall_per_second x simulated``, the bound of one worker alone.
        """
        failed = self.first_timeout + self.first_wall_per_second * simulated
        rate = self.rates.get(worker)
        if rate is None and self.rates:
            rate = float(np.mean(list(self.rates.values())))
        late = failed if rate is None else min(failed, self.straggler_slack + self.straggler_factor * simulated / rate)
        return late, failed


class BatchAssembly:
    """The rollouts of one batch: which workers hold which, and the results taken so far, in order.

    A rollout may be held by several workers at once (a late worker's rollouts sent to a free one
    too); the first result taken counts, and any later one for it is not taken.
    """

    def __init__(self, size: int) -> None:
        if size < 0:
            raise ValueError(f'a batch has >= 0 rollouts, got {size}')
        self.results: list[Any] = [None] * size
        self._done = np.zeros(size, dtype=bool)
        self._holders: list[set[str]] = [set() for _ in range(size)]

    @property
    def done(self) -> bool:
        return bool(self._done.all())

    @property
    def pending(self) -> list[int]:
        """Rollouts neither done nor held by any worker, in the batch's order."""
        return [i for i in range(len(self.results)) if not self._done[i] and not self._holders[i]]

    def open(self, worker: str) -> list[int]:
        """Rollouts ``worker`` holds that are not done yet, in order."""
        return [i for i in range(len(self.results)) if not self._done[i] and worker in self._holders[i]]

    def assign(self, worker: str, indices: Sequence[int]) -> None:
        """Hand rollouts that are not done to ``worker``; ValueError for one that is done or it holds already."""
        wrong = [int(i) for i in indices if self._done[int(i)] or worker in self._holders[int(i)]]
        if wrong:
            raise ValueError(f'rollouts {wrong} are done or held by {worker} already')
        for i in indices:
            self._holders[int(i)].add(worker)

    def complete(self, worker: str, indices: Sequence[int], results: Sequence[Any]) -> list[int]:
        """Take ``worker``'s results for those of ``indices`` it holds and are not done; returns the ones taken.

        A worker that was given up on (``fail``) holds nothing, and a rollout done by another is
        not taken again: no rollout is counted twice.
        """
        if len(indices) != len(results):
            raise ValueError(f'{len(results)} results for {len(indices)} rollouts')
        taken = []
        for i, result in zip(indices, results):
            i = int(i)
            if worker in self._holders[i]:
                self._holders[i].discard(worker)
                if not self._done[i]:
                    self.results[i], self._done[i] = result, True
                    taken.append(i)
        return taken

    def fail(self, worker: str) -> list[int]:
        """Give up on ``worker``: it holds nothing any more; returns the rollouts that became pending by it."""
        back = []
        for i, holders in enumerate(self._holders):
            if worker in holders:
                holders.discard(worker)
                if not holders and not self._done[i]:
                    back.append(i)
        return back


ROLLOUT_SERVICE_TYPE = 'wam_learning_msgs/srv/ExecuteRollouts'


def rollout_servers(configured: Sequence[str], graph: Sequence[tuple[str, Sequence[str]]], discover: bool) -> list[str]:
    """The configured services, then, with ``discover``, every other ExecuteRollouts server of ``graph``.

    ``graph`` is the (name, types) list a node reports; discovered names come sorted, so every
    learner on the graph sees the workers in one order.
    """
    names = list(dict.fromkeys(configured))
    if discover:
        found = sorted(name for name, types in graph if ROLLOUT_SERVICE_TYPE in types and name not in names)
        names += found
    return names
