"""tools/patch_wheel_cmake.py points the wheels' CMake exports at this interpreter."""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy

from tools.patch_wheel_cmake import WHEEL_PYTHON_PREFIX, patch_prefix

EXPORT = """set_target_properties(std_msgs::std_msgs__rosidl_generator_py PROPERTIES
  INTERFACE_INCLUDE_DIRECTORIES "{python};{numpy}"
)
"""
WHEEL_EXPORT = EXPORT.format(
    python='/opt/python/cp311-cp311/include/python3.11',
    numpy='/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include',
)


def test_rewrites_both_include_folders(tmp_path: Path) -> None:
    """The Python and numpy include folders of the wheel build become this interpreter's."""
    export = tmp_path / 'share' / 'std_msgs' / 'cmake' / 'export_py.cmake'
    export.parent.mkdir(parents=True)
    export.write_text(WHEEL_EXPORT, encoding='utf-8')

    assert patch_prefix(tmp_path) == [export]
    assert export.read_text(encoding='utf-8') == EXPORT.format(
        python=sysconfig.get_paths()['include'], numpy=numpy.get_include()
    )


def test_second_run_changes_nothing(tmp_path: Path) -> None:
    """Running the patch again leaves the files as they are."""
    export = tmp_path / 'share' / 'std_msgs' / 'cmake' / 'export_py.cmake'
    export.parent.mkdir(parents=True)
    export.write_text(WHEEL_EXPORT, encoding='utf-8')
    patch_prefix(tmp_path)
    patched = export.read_text(encoding='utf-8')

    assert patch_prefix(tmp_path) == []
    assert export.read_text(encoding='utf-8') == patched


def test_leaves_other_files_alone(tmp_path: Path) -> None:
    """Files outside share/*/cmake, or without the wheel prefix, are not touched."""
    index = tmp_path / 'share' / 'ament_index' / 'resource_index' / 'parent_prefix_path'
    index.mkdir(parents=True)
    (index / 'std_msgs').write_text(WHEEL_PYTHON_PREFIX, encoding='utf-8')
    plain = tmp_path / 'share' / 'rcl' / 'cmake' / 'rclConfig.cmake'
    plain.parent.mkdir(parents=True)
    plain.write_text('set(rcl_FOUND TRUE)\n', encoding='utf-8')

    assert patch_prefix(tmp_path) == []
    assert (index / 'std_msgs').read_text(encoding='utf-8') == WHEEL_PYTHON_PREFIX


def test_running_environment_is_patched() -> None:
    """No CMake export of the environment that runs the tests names the wheel build's paths."""
    unpatched = [
        path
        for path in Path(sys.prefix).glob('share/*/cmake/*.cmake')
        if f'{WHEEL_PYTHON_PREFIX}/' in path.read_text(encoding='utf-8')
    ]
    assert unpatched == []
