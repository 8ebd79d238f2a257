"""Compile the hot path with mypyc, in place: ``python tools/build_native.py`` (make setup).

Builds the modules of :data:`tract_estimator.compiled.COMPILED_MODULES` into one mypyc group
(C sources and objects under ``build/native/``, the extension modules beside their ``.py``
files) and then writes ``tract_estimator/compiled.json`` with the SHA-256 of each source as it
was compiled. Extension modules of an earlier build are removed first, so a failed build
leaves the package pure Python, never half compiled. ``--remove`` only removes them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tract_estimator import compiled  # noqa: E402 -- after the repository is on the path

BUILD_DIR = ROOT / 'build' / 'native'
LOG = BUILD_DIR / 'build.log'


def remove_build() -> list[Path]:
    """Delete the manifest and every extension module under the package; the files removed."""
    removed = []
    manifest = compiled.PACKAGE_DIR / compiled.MANIFEST_NAME
    if manifest.exists():
        manifest.unlink()
        removed.append(manifest)
    for path in sorted(compiled.PACKAGE_DIR.rglob('*.so')):
        path.unlink()
        removed.append(path)
    return removed


def build() -> None:
    """Compile every module of the group in place, then record their digests."""
    # Imported here: --remove must work without the build tools.
    from mypyc.build import mypycify
    from setuptools import setup

    digests = {module: compiled.source_digest(module) for module in compiled.COMPILED_MODULES}
    paths = [str(compiled.source_path(module).relative_to(ROOT))
             for module in compiled.COMPILED_MODULES]
    os.chdir(ROOT)  # mypycify and build_ext --inplace work from the repository root
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    with LOG.open('w', encoding='utf-8') as log, redirect_stdout(log), redirect_stderr(log):
        extensions = mypycify(paths, group_name=compiled.GROUP_NAME, opt_level='3',
                              target_dir=str(BUILD_DIR / 'c'))
        setup(name='tract_estimator_compiled', ext_modules=extensions,
              script_args=['--quiet', 'build_ext', '--inplace',
                           '--build-temp', str(BUILD_DIR / 'temp'),
                           '--build-lib', str(BUILD_DIR / 'lib')])
    if any(compiled.source_digest(module) != digest for module, digest in digests.items()):
        raise SystemExit('tools/build_native.py: a source changed during the build; run it again')
    manifest = {'group': compiled.GROUP_NAME, 'modules': digests}
    (compiled.PACKAGE_DIR / compiled.MANIFEST_NAME).write_text(
        json.dumps(manifest, indent=2, sort_keys=True) + '\n', encoding='utf-8')


def main(argv: Sequence[str] | None = None) -> int:
    """Remove the previous build, then build (unless ``--remove``)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--remove', action='store_true',
                        help='only remove the extension modules and the manifest')
    options = parser.parse_args(argv)
    remove_build()
    if options.remove:
        return 0
    from setuptools.errors import BaseError, CCompilerError

    start = time.perf_counter()
    try:
        build()
    # mypyc reports type errors through SystemExit; setuptools has its own error types.
    except (SystemExit, OSError, BaseError, CCompilerError) as err:
        remove_build()
        tail = LOG.read_text(encoding='utf-8').splitlines()[-30:] if LOG.exists() else []
        print('\n'.join(tail), file=sys.stderr)
        print(f'tools/build_native.py: mypyc build failed ({err}); full log in {LOG}; '
              'the package is left pure Python', file=sys.stderr)
        return 1
    print(f'mypyc: {len(compiled.COMPILED_MODULES)} modules compiled in place in '
          f'{time.perf_counter() - start:.0f} s (log: {LOG.relative_to(ROOT)})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
