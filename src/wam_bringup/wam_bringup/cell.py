"""The `cell` launcher: starts the graph of a profile as processes, without `ros2 launch`.

    cell sim                                  # the simulated cell
    cell barrett_wam_node --set learner.dry_run=true
    cell --list

Each node runs as `install/<pkg>/lib/<pkg>/<exe> --ros-args ...`, exactly what
`ros2 run` starts, in cell's own process group (so a signal to the group reaches every
node); SIGINT/SIGTERM stop them all (SIGINT, then SIGKILL after a bounded wait) and
`cell` exits 0. A node that dies is reported; the others keep running.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Mapping, Sequence

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from wam_bringup.profiles import NodeSpec, Profile, available_profiles, load_profile, parse_override

STOP_TIMEOUT = 10.0


def find_executable(package: str, executable: str) -> Path:
    """Where `ros2 run package executable` finds it: <prefix>/lib/<package>/<executable>."""
    try:
        path = Path(get_package_prefix(package)) / 'lib' / package / executable
    except PackageNotFoundError:
        path = None
    if path is not None and path.is_file() and os.access(path, os.X_OK):
        return path
    raise FileNotFoundError(
        f'executable {executable!r} of package {package!r} not found on AMENT_PREFIX_PATH '
        '(source ros_ws/install/setup.bash)'
    )


def node_command(spec: NodeSpec, params_dir: Path) -> list[str]:
    """The command line of one node: parameters through a params file, name, namespace, remaps."""
    cmd = [str(find_executable(spec.package, spec.executable)), '--ros-args', '-r', f'__node:={spec.name}']
    if spec.namespace:
        cmd += ['-r', f'__ns:={spec.namespace}']
    if spec.parameters:
        params_file = params_dir / f'{spec.name}.yaml'
        params_file.write_text(yaml.safe_dump({spec.name: {'ros__parameters': spec.parameters}}))
        cmd += ['--params-file', str(params_file)]
    for source, target in spec.remappings.items():
        cmd += ['-r', f'{source}:={target}']
    return cmd


class Cell:
    """The processes of one profile; also used by the demo and the tests."""

    def __init__(self, profile: Profile, log_dir: Path | None = None, only: Sequence[str] = ()) -> None:
        self.profile = profile
        self.specs = [s for s in profile.nodes if not only or s.name in only]
        missing = set(only) - {s.name for s in self.specs}
        if missing:
            raise ValueError(f'profile {profile.name} has no nodes {sorted(missing)}')
        self.params_dir = Path(tempfile.mkdtemp(prefix=f'cell-{profile.name}-'))
        self.log_dir = log_dir
        self.processes: dict[str, subprocess.Popen] = {}

    def start(self, env: Mapping[str, str] | None = None) -> None:
        for spec in self.specs:
            cmd = node_command(spec, self.params_dir)
            out = None
            if self.log_dir is not None:
                self.log_dir.mkdir(parents=True, exist_ok=True)
                out = open(self.log_dir / f'{spec.name}.log', 'w')
            self.processes[spec.name] = subprocess.Popen(
                cmd,
                stdout=out,
                stderr=subprocess.STDOUT if out else None,
                env=dict(os.environ, PYTHONUNBUFFERED='1', **(env or {})),
            )
            print(
                f'cell: started {spec.name} ({spec.package}/{spec.executable}), pid {self.processes[spec.name].pid}',
                flush=True,
            )

    def dead(self) -> dict[str, int]:
        """Nodes that have exited, with their exit codes."""
        return {name: p.returncode for name, p in self.processes.items() if p.poll() is not None}

    def stop(self, timeout: float = STOP_TIMEOUT) -> dict[str, int | None]:
        """SIGINT every node, wait up to timeout, SIGKILL what is left; exit codes (None = killed)."""
        for proc in self.processes.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        codes: dict[str, int | None] = {}
        for name, proc in self.processes.items():
            try:
                codes[name] = proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)
                codes[name] = None
        shutil.rmtree(self.params_dir, ignore_errors=True)
        return codes


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='cell', description='Start a cell graph from a profile.')
    parser.add_argument('profile', nargs='?', default='sim', help='profile name or YAML path (default: sim)')
    parser.add_argument(
        '--set', action='append', default=[], metavar='NODE.PARAM=VALUE', help='override a node parameter (repeatable)'
    )
    parser.add_argument('--only', action='append', default=[], metavar='NODE', help='start only these nodes')
    parser.add_argument('--log-dir', type=Path, help="write each node's output to <log-dir>/<node>.log")
    parser.add_argument('--list', action='store_true', help='list the profiles and exit')
    parser.add_argument('--print', action='store_true', help='print the node commands and exit')
    args = parser.parse_args(argv)
    if args.list:
        print('\n'.join(available_profiles()))
        return 0
    try:
        profile = load_profile(args.profile, dict(parse_override(s) for s in args.set))
        cell = Cell(profile, args.log_dir, args.only)
        if args.print:
            for spec in cell.specs:
                print(' '.join(node_command(spec, cell.params_dir)))
            shutil.rmtree(cell.params_dir, ignore_errors=True)
            return 0
    except (ValueError, FileNotFoundError) as error:
        print(f'cell: {error}', file=sys.stderr)
        return 2
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    print(f'cell: profile {profile.name}: {profile.description}', flush=True)
    try:
        cell.start()
    except FileNotFoundError as error:
        print(f'cell: {error}', file=sys.stderr)
        cell.stop()
        return 2
    reported: set[str] = set()
    while not stop.wait(0.5):
        for name, code in cell.dead().items():
            if name not in reported:
                reported.add(name)
                print(f'cell: {name} exited with code {code}', flush=True)
    codes = cell.stop()
    print(
        'cell: stopped ' + ', '.join(f'{n} ({c if c is not None else "killed"})' for n, c in codes.items()), flush=True
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
