"""Bounds every request is checked against before anything is allocated (docs/design.md §11, "Request bounds").

A node declares each limit as a parameter (:class:`wam_cell_description.ros.parameters.RequestLimits`);
a refusal names what was too big, the limit and the parameter that sets it. The checks here are
plain Python, so the core modules and the tests use them without ROS.
"""

from __future__ import annotations

import math
import os
import stat
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Sequence

from .kinematics import JOINT_LOWER, JOINT_NAMES, JOINT_UPPER, VELOCITY_LIMITS


class RequestRefused(ValueError):
    """A request outside the node's limits; the message says which limit and how to raise it."""


class Busy(RequestRefused):
    """Another request of the same kind is still being served."""


def at_most(what: str, value: int | float, limit: int | float, parameter: str) -> None:
    """Refuse ``value`` above ``limit`` (``what`` names the quantity, ``parameter`` the limit's parameter)."""
    if value > limit:
        raise RequestRefused(f'{what}: {_number(value)} is over the limit of {_number(limit)} (parameter {parameter})')


def _number(x: int | float) -> str:
    """An integer in full (a count of 16 777 217 bytes is not 1.67772e+07), any other number in %g."""
    return str(x) if isinstance(x, int) else f'{x:g}'


def finite(what: str, values: Sequence[float] | float) -> None:
    """Refuse NaN or infinite values."""
    items = [values] if isinstance(values, (int, float)) else values
    if not all(math.isfinite(float(v)) for v in items):
        raise RequestRefused(f'{what} must be finite')


def in_range(what: str, value: float, low: float, high: float) -> None:
    """Refuse a value outside [low, high] (NaN included)."""
    if not low <= value <= high:
        raise RequestRefused(f'{what} must be in [{low:g}, {high:g}], got {value!r}')


def joint_values_within(
    what: str, names: Sequence[str], values: Sequence[float], max_abs: float, parameter: str, velocity: bool = False
) -> None:
    """Refuse joint positions (or velocities) a WAM could not take.

    A joint named like the arm's (wam_j1..wam_j7) is held to its joint (velocity) limit, any other
    joint to ±``max_abs`` (the parameter ``parameter``); NaN and inf are refused.
    """
    for name, value in zip(names, values):
        value = float(value)
        if not math.isfinite(value):
            raise RequestRefused(f'{what} of {name} must be finite, got {value}')
        if name in JOINT_NAMES:
            j = JOINT_NAMES.index(name)
            low, high = (-VELOCITY_LIMITS[j], VELOCITY_LIMITS[j]) if velocity else (JOINT_LOWER[j], JOINT_UPPER[j])
            if not low <= value <= high:
                kind = 'velocity limits' if velocity else 'joint limits'
                raise RequestRefused(f"{what} of {name} is {value:g}, outside the arm's {kind} [{low:g}, {high:g}]")
        elif abs(value) > max_abs:
            raise RequestRefused(f'{what} of {name} is {value:g}, beyond ±{max_abs:g} (parameter {parameter})')


def short_string(what: str, text: str, limit: int, parameter: str) -> str:
    """Refuse a string longer than ``limit`` characters or holding a NUL; return it."""
    at_most(f'{what} length', len(text), limit, parameter)
    if '\x00' in text:
        raise RequestRefused(f'{what} contains a NUL character')
    return text


def readable_file(path_text: str, max_bytes: int, parameter: str, what: str = 'file') -> Path:
    """An existing regular file (a symlink to one is fine) of at most ``max_bytes``.

    Folders, devices, FIFOs and sockets are refused before anything opens them: reading a FIFO or
    ``/dev/zero`` would block or never end.
    """
    path = Path(path_text).expanduser()
    try:
        info = path.stat()
    except (OSError, ValueError) as error:
        raise RequestRefused(f'{what} {path_text!r} cannot be read: {error}') from None
    if stat.S_ISDIR(info.st_mode):
        raise RequestRefused(f'{what} {path_text!r} is a folder, not a file')
    if not stat.S_ISREG(info.st_mode):
        raise RequestRefused(f'{what} {path_text!r} is not a regular file (a device, FIFO or socket)')
    if not os.access(path, os.R_OK):
        raise RequestRefused(f'{what} {path_text!r} is not readable')
    at_most(f'{what} {path_text!r} size (bytes)', info.st_size, max_bytes, parameter)
    return path


def new_file(path_text: str) -> Path:
    """A path a new file can be written at: nothing there yet, not even a dangling symlink."""
    path = Path(path_text).expanduser()
    try:
        if path.is_symlink() or path.exists():
            raise RequestRefused(f'{path} already exists; refusing to overwrite')
        parent = path.parent
        while not parent.exists():
            parent = parent.parent
    except (OSError, ValueError) as error:
        raise RequestRefused(f'cannot write {path_text!r}: {error}') from None
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise RequestRefused(f'cannot write {path_text!r}: {parent} is not a writable folder')
    return path


class OneAtATime:
    """Serves one request at a time and refuses the others as busy, instead of queueing them.

    A request that waited behind a long one would look to its client like a node that stopped
    answering; a quick "busy" tells it to come back.
    """

    def __init__(self, what: str) -> None:
        self.what = what
        self._lock = threading.Lock()

    @contextmanager
    def claim(self) -> Iterator[None]:
        """Hold the slot for the block, or raise Busy right away."""
        if not self._lock.acquire(blocking=False):
            raise Busy(f'busy: another {self.what} request is being served; send it again when that one is answered')
        try:
            yield
        finally:
            self._lock.release()
