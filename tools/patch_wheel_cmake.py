"""Point the CMake exports of the ROS 2 wheels at this interpreter's headers.

The ROS 2 message wheels are built in a manylinux container, and their exported CMake
targets (``share/<pkg>/cmake/*.cmake``) name that container's Python and numpy include
folders, ``/opt/python/cp311-cp311/...``. CMake refuses to configure a package that
links such a target when the folder does not exist, so building ``msg_defs/`` against the
wheels fails until those paths name the include folders of the running interpreter.

Run it with the virtual environment's interpreter; running it again changes nothing.

Example::

    .venv/bin/python tools/patch_wheel_cmake.py .venv
"""

from __future__ import annotations

import argparse
import sys
import sysconfig
from pathlib import Path

import numpy

WHEEL_PYTHON_PREFIX = '/opt/python/cp311-cp311'
WHEEL_PYTHON_INCLUDE = f'{WHEEL_PYTHON_PREFIX}/include/python3.11'
WHEEL_NUMPY_INCLUDE = f'{WHEEL_PYTHON_PREFIX}/lib/python3.11/site-packages/numpy/_core/include'


def patch_prefix(prefix: Path) -> list[Path]:
    """Rewrite the wheel build paths in every CMake file under ``prefix/share/*/cmake``.

    Args:
        prefix: Installation prefix of the virtual environment (the folder holding
            ``share/``).

    Returns:
        The files that were changed, empty when everything was already patched.
    """
    replacements = (
        (WHEEL_NUMPY_INCLUDE, numpy.get_include()),
        (WHEEL_PYTHON_INCLUDE, sysconfig.get_paths()['include']),
    )
    changed = []
    for path in sorted(prefix.glob('share/*/cmake/*.cmake')):
        text = path.read_text(encoding='utf-8')
        if WHEEL_PYTHON_PREFIX not in text:
            continue
        patched = text
        for old, new in replacements:
            patched = patched.replace(old, new)
        if patched != text:
            path.write_text(patched, encoding='utf-8')
            changed.append(path)
    return changed


def main(argv: list[str] | None = None) -> int:
    """Patch the prefix named on the command line and report how many files changed.

    Args:
        argv: Command-line arguments without the program name; ``sys.argv[1:]`` when None.

    Returns:
        The process exit status, 0 on success.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('prefix', type=Path, help='virtual environment prefix, e.g. .venv')
    args = parser.parse_args(argv)
    changed = patch_prefix(args.prefix)
    print(f'patch_wheel_cmake: {len(changed)} CMake file(s) patched under {args.prefix}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
