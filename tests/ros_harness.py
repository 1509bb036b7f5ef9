"""Test harness for the ROS side: executables as processes, bounded waits.

Every process started through ProcessGroup is stopped by it (SIGINT, then
SIGKILL after a bounded wait), so a failing test leaves nothing running.
"""

import os
import pathlib
import signal
import subprocess
import time
from typing import Callable, Optional

ROOT = pathlib.Path(__file__).resolve().parents[1]


def executable(package: str, name: str) -> pathlib.Path:
    """Where `ros2 run package name` finds the executable (the bringup's lookup)."""
    from wam_bringup.cell import find_executable

    return find_executable(package, name)


def wait_until(
    predicate: Callable[[], bool], timeout: float, poll: Optional[Callable[[], None]] = None, period: float = 0.05
) -> bool:
    """Poll predicate until true or timeout (s); poll() runs between checks (e.g. spin_once)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if poll is not None:
            poll()
        else:
            time.sleep(period)
    return predicate()


def resting_spin(executor, rest: float = 0.004) -> Callable[[], None]:
    """A poll that spins once, then rests ``rest`` s: for a test that watches 500 Hz topics newest-only.

    Spun without rest, such a test takes every message (a callback each) and on two cores takes much
    of the machine from the cell it tests; its newest-only readers need no more than this.
    """

    def spin() -> None:
        executor.spin_once(timeout_sec=0.05)
        time.sleep(rest)

    return spin


class ProcessGroup:
    """Processes started by one test, each logging to its own file."""

    def __init__(self, log_dir: pathlib.Path) -> None:
        self.log_dir = log_dir
        self.processes: list[tuple[subprocess.Popen, pathlib.Path]] = []

    def start(
        self, package: str, name: str, *args: str, ros_args: tuple = (), env: Optional[dict] = None
    ) -> subprocess.Popen:
        cmd = [str(executable(package, name)), *args]
        if ros_args:
            cmd += ['--ros-args', *ros_args]
        return self.start_command(cmd, label=f'{package}_{name}', env=env)

    def start_command(self, cmd: list, label: str, env: Optional[dict] = None, stdin: bool = False) -> subprocess.Popen:
        """Start cmd logging to a file; with stdin, its standard input is a pipe (``proc.stdin``)."""
        log_path = self.log_dir / f'{label}_{len(self.processes)}.log'
        log = open(log_path, 'w')
        full_env = dict(os.environ, PYTHONUNBUFFERED='1', **(env or {}))
        proc = subprocess.Popen(
            cmd,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=full_env,
            start_new_session=True,
            stdin=subprocess.PIPE if stdin else None,
        )
        self.processes.append((proc, log_path))
        return proc

    def log(self, proc: subprocess.Popen) -> str:
        for candidate, path in self.processes:
            if candidate is proc:
                return path.read_text()
        raise KeyError('process not started by this group')

    def stop(self, proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 10.0) -> Optional[int]:
        """Send sig, wait up to timeout; return the exit code or None if it had to be killed."""
        if proc.poll() is None:
            proc.send_signal(sig)
            try:
                return proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=5)
                return None
        return proc.returncode

    def stop_all(self) -> None:
        for proc, _ in reversed(self.processes):
            self.stop(proc, timeout=5.0)
