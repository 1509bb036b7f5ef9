"""The `cell` launcher: starts a whole graph from a profile without `ros2 launch`."""
import signal
import sys
import threading


def main(argv=None) -> int:
    if '--help' in (argv if argv is not None else sys.argv[1:]):
        print('usage: cell [--profile NAME]  (profiles: see share/wam_bringup/config)')
        return 0
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    print('cell: no profile started yet', flush=True)
    stop.wait()
    return 0


if __name__ == '__main__':
    sys.exit(main())
