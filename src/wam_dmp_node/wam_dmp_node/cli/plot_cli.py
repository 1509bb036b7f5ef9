"""``wam-plot FILE``: pictures of a recording or a learned motion (docs/design.md §13).

Writes ``<name>_frames.png`` (a strip of stick figures of both arms) and ``<name>_joints.png``
(every joint over time) next to the file or into ``--out-dir``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional

from wam_dmp_node.core.plots.motion_plot import plot_recording


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        prog='wam-plot',
        description='Stick-figure frames of both arms and joint plots (PNG) of a recording or learned_motion.mcap.',
    )
    parser.add_argument('file', help='an MCAP recording (joint states of the arms) or a learned_motion.mcap')
    parser.add_argument('--out-dir', help="folder of the pictures (default: the file's folder)")
    parser.add_argument('--name', help="the pictures' name prefix (default: the file's stem)")
    parser.add_argument('--frames', type=int, default=6, help='stick figures in the strip (1..24, default 6)')
    args = parser.parse_args(argv)
    out_dir = Path(args.out_dir) if args.out_dir else Path(args.file).resolve().parent
    try:
        for picture in plot_recording(args.file, out_dir, args.name, args.frames):
            print(picture)
    except (ValueError, OSError) as err:
        print(f'wam-plot: {err}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
