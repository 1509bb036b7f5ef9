"""``wam-recover FILE...``: recordings cut short (a recorder killed) made complete (docs/design.md §10.5).

Each file is rewritten in place into a complete MCAP holding every message of its intact chunks;
``--output`` writes one file elsewhere instead. Complete files and files a recorder is still
writing are left alone.
"""

from __future__ import annotations

import argparse
import sys
from typing import List, Optional

from wam_dmp_node.core.files.mcap_recovery import recover_recording


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        prog='wam-recover',
        description='Rewrite MCAP recordings cut short (no summary or footer, as a killed recorder leaves '
        'them) into complete files that any MCAP or rosbag2 reader opens.',
    )
    parser.add_argument('files', nargs='+', metavar='FILE', help='recordings to recover (in place)')
    parser.add_argument('-o', '--output', help='write the recovered recording here instead (one FILE only)')
    args = parser.parse_args(argv)
    if args.output and len(args.files) != 1:
        parser.error('--output takes exactly one FILE')
    failed = 0
    for path in args.files:
        try:
            print(recover_recording(path, args.output))
        except (ValueError, OSError) as err:
            print(f'wam-recover: {err}', file=sys.stderr)
            failed += 1
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
