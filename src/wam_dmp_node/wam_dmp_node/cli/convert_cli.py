"""``wam-convert-thesis in.txt out.mcap``: the thesis's FullData.txt to MCAP, and back (docs/design.md §10).

When the input ends in ``.mcap`` the conversion runs the other way (MCAP -> FullData.txt).
"""

from __future__ import annotations

import argparse
import sys
from typing import List, Optional

from wam_dmp_node.core.files.thesis_text import ARMS, convert_mcap_to_text, convert_text_to_mcap


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        prog='wam-convert-thesis',
        description='Convert the thesis demonstration format (FullData.txt: time, q1, q2, qd1, '
        'qd2, qdd1, qdd2) to an MCAP file in rosbag2 layout, or an MCAP back to it.',
    )
    parser.add_argument('input', help='FullData.txt (or a .mcap to convert back)')
    parser.add_argument('output', help='output .mcap (or .txt); never overwritten')
    parser.add_argument(
        '--arms',
        nargs=2,
        default=list(ARMS),
        metavar=('ARM1', 'ARM2'),
        help='namespaces of arm 1 and arm 2 (default: left right)',
    )
    parser.add_argument(
        '--start-time', type=float, default=0.0, help='seconds since the epoch added to the time column (default 0)'
    )
    parser.add_argument('--compression', choices=['none', 'zstd', 'lz4'], default='zstd')
    args = parser.parse_args(argv)
    start_ns = int(round(args.start_time * 1e9))
    try:
        if args.input.endswith('.mcap'):
            data = convert_mcap_to_text(args.input, args.output, arms=args.arms, start_time_ns=start_ns)
            print(f'wrote {data.t.size} samples to {args.output}')
        else:
            counts = convert_text_to_mcap(
                args.input, args.output, arms=args.arms, start_time_ns=start_ns, compression=args.compression
            )
            total = sum(counts.values())
            print(f'wrote {total} messages to {args.output}: ' + ', '.join(f'{k} {v}' for k, v in counts.items()))
    except ValueError as err:
        print(f'wam-convert-thesis: {err}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
