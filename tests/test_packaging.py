"""The package metadata agrees with itself and the environment is this package's ament prefix."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory
from catkin_pkg.package import parse_package

import tract_estimator

ROOT = Path(__file__).resolve().parents[1]


def test_versions_agree() -> None:
    """package.xml, setup.py (as installed) and ``__version__`` give the same version."""
    manifest = parse_package(ROOT / 'package.xml')
    assert tract_estimator.__version__ == manifest.version
    assert importlib.metadata.version('tract_estimator') == manifest.version


@pytest.mark.parametrize(
    ('manifest', 'name', 'build_type'),
    [
        ('package.xml', 'tract_estimator', 'ament_python'),
        ('msg_defs/package.xml', 'tract_estimator_msgs', 'ament_cmake'),
    ],
)
def test_manifests_are_valid_format_3(manifest: str, name: str, build_type: str) -> None:
    """Both manifests pass catkin_pkg's validation, as colcon and rosdep read them."""
    package = parse_package(ROOT / manifest)
    package.validate()
    assert package.package_format == 3
    assert package.name == name
    assert package.get_build_type() == build_type


def test_node_package_depends_on_what_it_imports() -> None:
    """The ament_python package declares the ROS packages and Python libraries it uses."""
    package = parse_package(ROOT / 'package.xml')
    exec_depends = {dep.name for dep in package.exec_depends}
    assert exec_depends >= {
        'builtin_interfaces',
        'diagnostic_msgs',
        'python3-numpy',
        'python3-yaml',
        'rclpy',
        'rosgraph_msgs',
        'std_msgs',
        'tract_estimator_msgs',
    }


def test_environment_is_an_ament_prefix_of_both_packages() -> None:
    """ament_index finds both packages, with this checkout's manifests."""
    share = Path(get_package_share_directory('tract_estimator'))
    assert (share / 'package.xml').read_bytes() == (ROOT / 'package.xml').read_bytes()
    msgs_share = Path(get_package_share_directory('tract_estimator_msgs'))
    msgs_manifest = (ROOT / 'msg_defs' / 'package.xml').read_bytes()
    assert (msgs_share / 'package.xml').read_bytes() == msgs_manifest
