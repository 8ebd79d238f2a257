"""ROS 2 parameter files: read, select the node's section, and build TractionParams.

A file is the one ``--ros-args --params-file`` takes::

    /**:                       # or tract_estimator:, or /vehicle/tract_estimator:
      ros__parameters:
        vehicle:
          mass_kg: 1500.0

The same file serves the node and every ``tract`` command, and it is read the way rcl reads it
for the node (:mod:`tract_estimator.config.rcl_yaml`): the same encodings, the same type for every
scalar (``1.79169e3`` is a double, ``1500`` an integer), the same refusals.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import cast

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.parameter_schema import (
    PHYSICS_GROUPS,
    PHYSICS_PARAMETERS,
    missing_problems,
    unknown_problem,
    value_problem,
)
from tract_estimator.config.rcl_yaml import PARAMS_KEY, RclYamlError, parse
from tract_estimator.core.errors import ParameterError
from tract_estimator.core.params import (
    AxleType,
    Differential,
    DrivetrainParams,
    Layout,
    RoadParams,
    TractionParams,
    VehicleParams,
)

DEFAULT_NODE_NAME = 'tract_estimator'


def _flatten(tree: Mapping[str, object], prefix: str = '') -> dict[str, object]:
    flat: dict[str, object] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f'{name}.'))
        else:
            flat[name] = value
    return flat


def _sections(tree: Mapping[str, object],
              path: str = '') -> list[tuple[str, Mapping[str, object]]]:
    """Every ``ros__parameters`` block with the node path it is filed under."""
    found: list[tuple[str, Mapping[str, object]]] = []
    for key, value in tree.items():
        if not isinstance(value, Mapping):
            continue
        if key.startswith(PARAMS_KEY):  # as rcl compares it
            found.append((path or '/', value))
            continue
        segment = str(key).strip('/')
        found.extend(_sections(value, f'{path}/{segment}' if segment else path))
    return found


def _matches(section: str, node_name: str, namespace: str | None) -> bool:
    """Whether a section applies to the node, as rcl's parameter-file rules decide."""
    if section in ('/**', '/*'):
        return True
    parts = section.strip('/').split('/')
    if parts[-1] not in (node_name, '*', '**'):
        return False
    if namespace is None:
        return True
    wanted = [part for part in namespace.strip('/').split('/') if part]
    given = parts[:-1]
    return given == wanted or given[:1] == ['**']


def read_parameter_file(path: str | Path, *, node_name: str = DEFAULT_NODE_NAME,
                        namespace: str | None = None) -> dict[str, object]:
    """The flat, dotted-name parameters that a ROS parameter file gives one node.

    Sections apply in file order, so a node-specific block after ``/**`` overrides it.
    ``namespace`` None accepts a block for ``node_name`` under any namespace.
    """
    file_path = Path(path)
    try:
        data = file_path.read_bytes()
    except OSError as err:
        raise ParameterFileError([f'cannot read the file: {err.strerror or err}'],
                                 source=str(file_path)) from err
    return parameters_from_bytes(data, source=str(file_path), node_name=node_name,
                                 namespace=namespace)


def parameters_from_bytes(data: bytes, *, source: str, node_name: str = DEFAULT_NODE_NAME,
                          namespace: str | None = None) -> dict[str, object]:
    """:func:`read_parameter_file` for a file's bytes; ``source`` names it in errors."""
    try:
        document = parse(data)
    except RclYamlError as err:
        raise ParameterFileError([str(err)], source=source) from err
    selected = [block for section, block in _sections(document)
                if _matches(section, node_name, namespace)]
    if not selected:
        raise ParameterFileError(
            [f'no ros__parameters block for node {node_name!r} (use /** or {node_name}:)'],
            source=source)
    flat: dict[str, object] = {}
    for block in selected:
        flat.update(_flatten(block))
    return flat


def params_from_flat(flat: Mapping[str, object], *, source: str | None = None,
                     require_all: bool = True) -> TractionParams:
    """Build validated TractionParams from dotted-name parameters.

    Keys outside the groups ``vehicle``, ``drivetrain`` and ``road`` are ignored (they belong to
    the node or another tool); inside them, an unknown key is an error. With ``require_all``
    every required parameter must be present; otherwise missing ones take their defaults.
    Raises ParameterError (ParameterFileError when ``source`` is given) listing every problem.
    """
    specs = {spec.name: spec for spec in PHYSICS_PARAMETERS}
    problems = [unknown_problem(name, PHYSICS_PARAMETERS) for name in flat
                if name.split('.', 1)[0] in PHYSICS_GROUPS and name not in specs]
    if require_all:
        problems.extend(missing_problems(flat, PHYSICS_PARAMETERS))
    values: dict[str, object] = {}
    for name, spec in specs.items():
        value = flat.get(name, spec.default)
        # Ranges are the core's to check, with the relations between parameters.
        problem = value_problem(replace(spec, range=None), value)
        if problem:
            problems.append(problem)
        values[name] = spec.default if problem else value
    try:
        params = _build(values)
    except ParameterError as err:
        problems.extend(err.problems)
    if problems:
        error_type = ParameterFileError if source else ParameterError
        raise error_type(problems, source=source)
    return params


def _float(values: Mapping[str, object], name: str) -> float:
    # Types were checked against the schema before this is called.
    return float(cast(float, values[name]))


def _floats(values: Mapping[str, object], name: str) -> tuple[float, ...]:
    return tuple(float(item) for item in cast(list[float], values[name]))


def _build(values: Mapping[str, object]) -> TractionParams:
    def vehicle(name: str) -> float:
        return _float(values, f'vehicle.{name}')

    def drivetrain(name: str) -> float:
        return _float(values, f'drivetrain.{name}')

    def road(name: str) -> float:
        return _float(values, f'road.{name}')

    return TractionParams(
        vehicle=VehicleParams(
            mass_kg=vehicle('mass_kg'),
            wheelbase_m=vehicle('wheelbase_m'),
            cg_to_front_axle_m=vehicle('cg_to_front_axle_m'),
            cg_height_m=vehicle('cg_height_m'),
            track_front_m=vehicle('track_front_m'),
            track_rear_m=vehicle('track_rear_m'),
            tire_radius_m=vehicle('tire_radius_m'),
            roll_stiffness_front_nm_per_rad=vehicle('roll_stiffness_front_nm_per_rad'),
            roll_stiffness_rear_nm_per_rad=vehicle('roll_stiffness_rear_nm_per_rad'),
            wheel_inertia_kgm2=vehicle('wheel_inertia_kgm2'),
            drag_area_m2=vehicle('drag_area_m2'),
            pitch_frequency_hz=vehicle('pitch_frequency_hz'),
            pitch_damping_ratio=vehicle('pitch_damping_ratio'),
        ),
        drivetrain=DrivetrainParams(
            layout=Layout(str(values['drivetrain.layout'])),
            front_axle=AxleType(str(values['drivetrain.front_axle'])),
            rear_axle=AxleType(str(values['drivetrain.rear_axle'])),
            front_differential=Differential(str(values['drivetrain.front_differential'])),
            rear_differential=Differential(str(values['drivetrain.rear_differential'])),
            torque_bias_ratio=drivetrain('torque_bias_ratio'),
            front_torque_fraction=drivetrain('front_torque_fraction'),
            gear_ratios=_floats(values, 'drivetrain.gear_ratios'),
            gear_efficiencies=_floats(values, 'drivetrain.gear_efficiencies'),
            reverse_ratio=drivetrain('reverse_ratio'),
            reverse_efficiency=drivetrain('reverse_efficiency'),
            final_drive_ratio=drivetrain('final_drive_ratio'),
            engine_inertia_kgm2=drivetrain('engine_inertia_kgm2'),
            driveshaft_inertia_kgm2=drivetrain('driveshaft_inertia_kgm2'),
        ),
        road=RoadParams(
            friction_coefficient=road('friction_coefficient'),
            grade_percent=road('grade_percent'),
            rolling_resistance_coefficient=road('rolling_resistance_coefficient'),
            air_density_kgpm3=road('air_density_kgpm3'),
        ),
    )


def load_params(path: str | Path, *, node_name: str = DEFAULT_NODE_NAME,
                namespace: str | None = None) -> TractionParams:
    """Read a ROS parameter file and return validated TractionParams.

    Raises ParameterFileError naming the file and listing every problem.
    """
    flat = read_parameter_file(path, node_name=node_name, namespace=namespace)
    return params_from_flat(flat, source=str(path))

