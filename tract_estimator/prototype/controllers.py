"""Traction controllers for the closed loop: the interface, the built-in three, and loading.

A controller is any object with ``torque_command_nm(inputs: ControlInput) -> float``
(:class:`TorqueController`). The loop calls it once per output period (100 Hz by default) with
the driver's request, the car's wheel speeds and gear, and the estimator's latest outputs
(:class:`EstimatorState`), and holds the returned torque until the next call. A controller is
built by a factory called with the ``controller.*`` parameters (:class:`ControllerSettings`):
the built-in classes, or a user's class named ``module.path:ClassName``.

Built-in controllers (``--controller``):

* ``none`` (:class:`PassThrough`): the driver's torque, untouched.
* ``cap`` (:class:`CapLimiter`): the driver's torque limited to the published cap, feed-forward.
* ``cap+slip`` (:class:`CapSlipController`): the cap, less a PI trim on the driven wheels' slip.
"""

from __future__ import annotations

import importlib
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

from tract_estimator.core.params import check_non_negative
from tract_estimator.core.slip import drive_slip
from tract_estimator.prototype.errors import ControllerLoadError, ControllerSettingsError
from tract_estimator.runtime import OutputRecord, WheelQuad

EstimatorState = OutputRecord
"""The estimator's outputs for one wheel-speed sample, as a controller sees them: the
:class:`~tract_estimator.runtime.outputs.OutputRecord` the node publishes (live, decoded from its
TorqueCap, TractionState and WheelLoads messages; in process, the Estimator's own record).
``torque_cap_nm`` is the largest transmission-input torque within the traction limit in the
engaged gear, ``estimator.fallback_torque_cap_nm`` while STALE and ``inf`` in neutral."""


@dataclass(frozen=True, slots=True)
class ControlInput:
    """Everything a controller is given at one control instant.

    Attributes:
        time_s: Time since the start of the run [s].
        period_s: Time until the next call; the command is held that long [s].
        driver_torque_nm: Transmission-input torque the driver asks for [N m].
        gear: Engaged gear (1..N, 0 neutral, -1 reverse).
        wheel_speeds_radps: Measured wheel speeds [rad/s], the ones the estimator was given.
        driven_wheels: Which wheels the engine drives, in wheel order.
        state: The estimator's outputs for these wheel speeds.
    """

    time_s: float
    period_s: float
    driver_torque_nm: float
    gear: int
    wheel_speeds_radps: WheelQuad
    driven_wheels: tuple[bool, bool, bool, bool]
    state: EstimatorState

    @property
    def driven_slip_ratio(self) -> float:
        """The largest estimated slip among the driven wheels, in the drive direction."""
        return drive_slip(self.state.slip_ratio, self.driven_wheels, self.gear)


@runtime_checkable
class TorqueController(Protocol):
    """What the closed loop drives: one torque command per control instant."""

    def torque_command_nm(self, inputs: ControlInput) -> float:
        """The transmission-input torque to ask of the engine until the next call [N m]."""
        ...


_KNOWN_SETTINGS = {
    'target_slip': 'Driven-wheel slip ratio the slip controller holds, in (0, 1]',
    'kp_nm': 'Proportional gain of the slip controller [N m per unit slip], >= 0',
    'ki_nm_per_s': 'Integral gain of the slip controller [N m per unit slip and second], >= 0',
}


@dataclass(frozen=True, slots=True)
class ControllerSettings:
    """The ``controller.*`` group of the parameter file (every key optional).

    Attributes:
        target_slip: Driven-wheel slip ratio that ``cap+slip`` holds when the cap alone lets
            a wheel spin. The default tire's force peaks near 0.18; 0.1 still passes ~95 % of
            the peak and stays on the stable side of the curve.
        kp_nm: Proportional gain [N m of trim per unit slip above the target].
        ki_nm_per_s: Integral gain [N m of trim per unit slip above the target, per second].
        options: Any other ``controller.*`` keys, for a user's controller (name without the
            ``controller.`` prefix -> value as the file gives it).
    """

    target_slip: float = 0.1
    kp_nm: float = 150.0
    ki_nm_per_s: float = 600.0
    options: Mapping[str, object] = field(default_factory=dict)

    def problems(self) -> list[str]:
        """Every invalid setting, one line each with its dotted name and allowed range."""
        found = []
        if not (math.isfinite(self.target_slip) and 0.0 < self.target_slip <= 1.0):
            found.append(f'controller.target_slip = {self.target_slip!r}: must lie in (0, 1]')
        for name in ('kp_nm', 'ki_nm_per_s'):
            check_non_negative(found, f'controller.{name}', getattr(self, name))
        return found

    @classmethod
    def from_flat(cls, flat: Mapping[str, object], *,
                  source: str | None = None) -> ControllerSettings:
        """The settings from dotted-name parameters (other groups are ignored).

        Raises:
            ControllerSettingsError: A known key has the wrong type or an invalid value.
        """
        problems: list[str] = []
        values: dict[str, float] = {}
        options: dict[str, object] = {}
        for name, value in flat.items():
            group, _, key = name.partition('.')
            if group != 'controller':
                continue
            if key not in _KNOWN_SETTINGS:
                options[key] = value
            elif isinstance(value, float):
                values[key] = value
            elif isinstance(value, int) and not isinstance(value, bool):
                problems.append(f'{name} = {value!r}: must be a floating-point number (write '
                                f'{value}.0: ROS parameters are typed)')
            else:
                problems.append(f'{name} = {value!r}: must be a floating-point number')
        if not problems:
            settings = cls(**values, options=options)
            problems = settings.problems()
        if problems:
            raise ControllerSettingsError(problems, source=source)
        return settings


ControllerFactory = Callable[[ControllerSettings], TorqueController]
"""Builds a fresh controller for one run from the ``controller.*`` parameters."""


class PassThrough:
    """``none``: the driver's torque straight through, whatever the estimator says."""

    def __init__(self, settings: ControllerSettings | None = None) -> None:
        """Nothing to set up; the settings are accepted for a uniform factory signature."""

    def torque_command_nm(self, inputs: ControlInput) -> float:
        """The driver's torque [N m]."""
        return inputs.driver_torque_nm


class CapLimiter:
    """``cap``: the driver's torque limited to the estimator's published cap (feed-forward).

    The published cap is obeyed whatever the status: while STALE it is the node's
    ``estimator.fallback_torque_cap_nm`` (0 by default, no torque), which is what the node asks
    a powertrain to do when it cannot vouch for its estimate; INVALID keeps the estimate's cap
    from the last accepted inputs; in neutral the cap is ``inf`` and the driver's torque passes.
    """

    def __init__(self, settings: ControllerSettings | None = None) -> None:
        """Nothing to set up; the settings are accepted for a uniform factory signature."""

    def torque_command_nm(self, inputs: ControlInput) -> float:
        """``min(driver torque, published cap)`` [N m]."""
        return min(inputs.driver_torque_nm, inputs.state.torque_cap_nm)


class CapSlipController:
    """``cap+slip``: the cap, less a PI trim that holds the driven-wheel slip at a target.

    ``T = min(T_driver, T_cap) - clamp(k_p e + I, 0, min(T_driver, T_cap))`` with the slip
    error ``e = s - s_target``, ``s`` the largest estimated slip of the driven wheels, and
    ``I`` integrating ``k_i e``. The trim only ever removes torque: it cannot raise the command
    above the cap or the driver's request, nor push it below zero. Anti-windup by clamping the
    integrator to the same range ``[0, min(T_driver, T_cap)]``: while slip stays below the
    target the integrator drains to zero instead of banking torque the cap would discard, and
    while a wheel spins at zero command it stops growing, so the trim recovers as soon as the
    wheel grips. The cap carries the feed-forward; the trim corrects a cap that is too high
    (friction overestimated) and operation past the tire's force peak.
    """

    def __init__(self, settings: ControllerSettings | None = None) -> None:
        """Start with an empty integrator."""
        self.settings = settings or ControllerSettings()
        self.integral_nm = 0.0

    def torque_command_nm(self, inputs: ControlInput) -> float:
        """The capped torque less the slip trim [N m]."""
        settings = self.settings
        base = min(inputs.driver_torque_nm, inputs.state.torque_cap_nm)
        if not base > 0.0:  # no drive torque (or braking): nothing to trim
            self.integral_nm = 0.0
            return base
        error = inputs.driven_slip_ratio - settings.target_slip
        ceiling = base if math.isfinite(base) else inputs.driver_torque_nm
        self.integral_nm += settings.ki_nm_per_s * error * inputs.period_s
        self.integral_nm = min(max(self.integral_nm, 0.0), ceiling)
        trim = min(max(settings.kp_nm * error + self.integral_nm, 0.0), ceiling)
        return base - trim


BUILTIN_CONTROLLERS: dict[str, ControllerFactory] = {
    'none': PassThrough,
    'cap': CapLimiter,
    'cap+slip': CapSlipController,
}
"""The built-in controllers by ``--controller`` name, in the order comparisons list them."""


def load_controller(spec: str, *, search_path: str | Path | None = '.') -> ControllerFactory:
    """The factory a ``--controller`` value names: a built-in name or ``module.path:Name``.

    ``module.path`` is imported with ``search_path`` (default: the current directory, so that
    ``examples.slip_limiter:SlipLimiter`` works from the repository root) put first on
    ``sys.path`` if it is not there yet; None leaves ``sys.path`` alone. ``Name`` is a class
    or function that takes a :class:`ControllerSettings` and returns a controller.

    Raises:
        ControllerLoadError: Unknown name, module that does not import, missing attribute, or
            something that is not callable.
    """
    if spec in BUILTIN_CONTROLLERS:
        return BUILTIN_CONTROLLERS[spec]
    known = ', '.join(BUILTIN_CONTROLLERS)
    module_name, colon, attribute = spec.partition(':')
    if not colon or not module_name or not attribute:
        raise ControllerLoadError(f'unknown controller {spec!r}: use {known}, or '
                                  'module.path:ClassName for your own')
    if search_path is not None:
        folder = str(Path(search_path).resolve())
        if folder not in sys.path:
            sys.path.insert(0, folder)
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        where = f' (searched {search_path} first)' if search_path is not None else ''
        raise ControllerLoadError(f'controller {spec!r}: cannot import {module_name!r}{where}: '
                                  f'{err}') from err
    factory = module
    for part in attribute.split('.'):
        try:
            factory = getattr(factory, part)
        except AttributeError as err:
            public = sorted(name for name in vars(module) if not name.startswith('_'))
            raise ControllerLoadError(f'controller {spec!r}: module {module_name!r} has no '
                                      f'{attribute!r} (it has: {", ".join(public)})') from err
    if not callable(factory):
        raise ControllerLoadError(f'controller {spec!r}: {attribute!r} is not a class or '
                                  'function')
    return _checked(spec, factory)


def _checked(spec: str, factory: Callable[[ControllerSettings], object]) -> ControllerFactory:
    """``factory`` wrapped so that what it builds is checked to be a controller."""
    def build(settings: ControllerSettings) -> TorqueController:
        try:
            controller = factory(settings)
        except TypeError as err:
            raise ControllerLoadError(f'controller {spec!r}: cannot build it with the '
                                      f'controller settings as its one argument: {err}') from err
        if not isinstance(controller, TorqueController):
            raise ControllerLoadError(f'controller {spec!r}: {type(controller).__name__} has no '
                                      'method torque_command_nm(inputs) -> float')
        return controller
    return build
