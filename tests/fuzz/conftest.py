"""The fuzz suite's fixtures (its profiles: fuzz_settings; its report: fuzz_report).

The settings live in a module of their own name: a test module's ``from conftest import`` takes whichever
conftest pytest loaded last, another folder's when one invocation names several.
"""

import fuzz_report
import pytest


@pytest.fixture(scope='session')
def fuzz_counts():
    """count(interface, accepted) records one answered request for the summary."""
    return fuzz_report.count
