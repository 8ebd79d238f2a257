"""Configuration: ROS parameter files read into the core's parameters and the runtime settings.

One file serves the node and every ``tract`` command: :mod:`params_file` reads it and builds
:class:`~tract_estimator.core.params.TractionParams`, :mod:`parameter_schema` lists every
vehicle, drivetrain and road parameter, and :mod:`estimator_settings` the ``estimator.*`` ones.
"""

from __future__ import annotations

from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.params_file import load_params, params_from_flat, read_parameter_file

__all__ = ['ParameterFileError', 'load_params', 'params_from_flat', 'read_parameter_file']
