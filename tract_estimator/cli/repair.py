"""``tract repair``: rewrite a damaged or unfinished MCAP file with a summary and indexes."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.repair import REPAIRED_SUFFIX, repair_bag
from tract_estimator.cli.exit_codes import ExitCode


def register(subparsers: Any) -> None:
    """Add the ``repair`` subcommand."""
    parser = subparsers.add_parser(
        'repair', help='rewrite a damaged or unfinished MCAP file with a summary',
        description='Read BAG (one .mcap file) record by record, as a recording cut short or a '
                    'file with a damaged summary can still be read, and write every complete '
                    'record into a new file with chunks, message indexes and a summary: '
                    'schemas, channels, messages (times, sequence numbers and bytes '
                    'unchanged), metadata and attachments. Chunks that fail their CRC are '
                    'left out, and so is an incomplete record at the end. BAG itself is not '
                    f'changed unless --in-place is given. OUT defaults to BAG with '
                    f'{REPAIRED_SUFFIX}.')
    parser.add_argument('bag', type=Path, metavar='BAG', help='the .mcap file to repair')
    target = parser.add_mutually_exclusive_group()
    target.add_argument('--out', type=Path, metavar='OUT.mcap',
                        help=f'where to write (default: BAG with {REPAIRED_SUFFIX})')
    target.add_argument('--in-place', action='store_true',
                        help='replace BAG with the repaired file (written to a temporary file '
                             'first, then renamed over BAG)')
    parser.set_defaults(handler=run)


def run(arguments: argparse.Namespace) -> int:
    """Repair the bag; 0 on success, 2 when it cannot be read or the output written."""
    try:
        summary = repair_bag(arguments.bag, arguments.out, in_place=arguments.in_place)
    except BagError as err:
        print(f'tract repair: {err}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    print(summary.format_text())
    return ExitCode.OK
