"""One style for every Python file: ruff's formatter and linter with the project's ruff.toml.

The checks of ROS packages' test_flake8.py / test_pep257.py (pycodestyle, pyflakes, quotes,
import order, pep257 docstrings), run by one pinned tool over src/, tests/, benchmarks/, scripts/.
"""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PATHS = ('src', 'tests', 'benchmarks', 'scripts')


def _ruff(*args: str) -> subprocess.CompletedProcess:
    ruff = shutil.which('ruff', path=str(Path(sys.executable).parent)) or shutil.which('ruff')
    if ruff is None:
        pytest.fail('ruff is not installed: make setup installs the pinned requirements')
    return subprocess.run([ruff, *args, *PATHS], cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_lint():
    result = _ruff('check', '--no-cache', '--output-format', 'concise')
    assert result.returncode == 0, result.stdout + result.stderr


def test_format():
    result = _ruff('format', '--check', '--no-cache')
    assert result.returncode == 0, result.stdout + result.stderr
