"""The fuzz suite's Hypothesis profiles, its answer bounds and its helpers, imported by its test modules.

``ci`` (the default, in ``make test``): derandomized, no example database, a time-boxed number of
examples per interface, so CI cannot flake. ``fuzz`` (``make fuzz``): randomized, at least 2000
examples per interface. WAM_FUZZ_PROFILE picks one; WAM_FUZZ_EXAMPLES overrides the count.
"""

import os

import numpy as np
from fuzz_report import PROFILE
from hypothesis import HealthCheck, settings

EXAMPLES = {'ci': 10, 'fuzz': 2000}
ANSWER_BOUND = 2.0  # s: every request is answered, served or refused, within this ...
PER_POINT = 5e-4  # ... plus this per trajectory point (the client library converts each before a node sees it)
if PROFILE not in EXAMPLES:
    raise ValueError(f'WAM_FUZZ_PROFILE must be one of {sorted(EXAMPLES)}, got {PROFILE!r}')
_common = dict(
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
    max_examples=int(os.environ.get('WAM_FUZZ_EXAMPLES', EXAMPLES[PROFILE])),
)
settings.register_profile('ci', derandomize=True, **_common)
settings.register_profile('fuzz', derandomize=False, **_common)
settings.load_profile(PROFILE)


SETTLED = (2e-4, 0.1)  # rad in s of sim time: an arm at rest moves less than this


def still(positions: dict, stamps: dict, wait_until) -> bool:
    """Whether every arm in ``positions`` moved less than SETTLED over its own stamps' window (sim time).

    ``positions`` and ``stamps`` are the dictionaries a joint_states callback updates. The window is the
    states' time, not the test's wall clock: a test that spins seldom (a loaded machine) sees no new
    state in a wall-clock window, and a moving arm would look still.
    """
    before = {arm: q.copy() for arm, q in positions.items()}
    since = {arm: stamps[arm] for arm in before}
    assert wait_until(lambda: all(stamps[a] >= since[a] + SETTLED[1] for a in since), 10.0), 'sim time stalled'
    return all(float(np.max(np.abs(positions[a] - before[a]))) < SETTLED[0] for a in before)


def examples(ci: int) -> settings:
    """Settings for an interface whose examples are slow (a move of the arms): ``ci`` of them in CI."""
    if PROFILE == 'ci' and 'WAM_FUZZ_EXAMPLES' not in os.environ:
        return settings(max_examples=ci)
    return settings()
