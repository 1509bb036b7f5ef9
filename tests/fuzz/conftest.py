"""The fuzz suite's report of accepted / refused requests per interface (its profiles: fuzz_settings).

The settings live in a module of their own name: a test module's ``from conftest import`` takes whichever
conftest pytest loaded last, another folder's when one invocation names several.
"""

import collections

import pytest
from fuzz_settings import PROFILE

# interface -> outcome ('accepted' / 'refused') -> count.
_COUNTS: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)


@pytest.fixture(scope='session')
def fuzz_counts():
    """count(interface, accepted) records one answered request for the summary."""

    def count(interface: str, accepted: bool) -> None:
        _COUNTS[interface]['accepted' if accepted else 'refused'] += 1

    return count


def pytest_terminal_summary(terminalreporter):
    """One line per interface: how many requests were sent, accepted and refused."""
    if not _COUNTS:
        return
    terminalreporter.section(f'fuzzed requests (profile {PROFILE})')
    for interface, counts in sorted(_COUNTS.items()):
        total = sum(counts.values())
        terminalreporter.write_line(
            f'{interface:32s} {total:6d} requests: {counts["accepted"]:6d} accepted, {counts["refused"]:6d} refused'
        )
