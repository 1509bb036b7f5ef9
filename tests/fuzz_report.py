"""The fuzz suite's tally of answered requests per interface, summed over the suite's worker processes.

The fuzz tests count into it (the ``fuzz_counts`` fixture, tests/fuzz/conftest.py); tests/conftest.py
hands each parallel worker's tally to the controlling process, which prints the summary.
"""

import collections
import os

PROFILE = os.environ.get('WAM_FUZZ_PROFILE', 'ci')

# interface -> outcome ('accepted' / 'refused') -> count.
COUNTS: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
LOST: list[str] = []  # the parallel workers that died before handing their tally over


def count(interface: str, accepted: bool) -> None:
    """Record one answered request."""
    COUNTS[interface]['accepted' if accepted else 'refused'] += 1


def tally() -> dict[str, dict[str, int]]:
    """This process's counts, as plain data another process can take."""
    return {interface: dict(counts) for interface, counts in COUNTS.items()}


def merge(counts: dict[str, dict[str, int]]) -> None:
    """Add another process's tally."""
    for interface, outcomes in counts.items():
        COUNTS[interface].update(outcomes)


def write_summary(terminalreporter) -> None:
    """One line per interface: how many requests were sent, accepted and refused."""
    if not COUNTS and not LOST:
        return
    terminalreporter.section(f'fuzzed requests (profile {PROFILE})')
    if LOST:
        terminalreporter.write_line(f'not counted: the requests of {", ".join(LOST)}, which died')
    for interface, counts in sorted(COUNTS.items()):
        total = sum(counts.values())
        terminalreporter.write_line(
            f'{interface:32s} {total:6d} requests: {counts["accepted"]:6d} accepted, {counts["refused"]:6d} refused'
        )
