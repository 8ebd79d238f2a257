"""I/O on top of the core: ROS parameter files today, bags beside them."""

from __future__ import annotations

from tract_estimator.io.errors import ParameterFileError
from tract_estimator.io.params_file import load_params, params_from_flat, read_parameter_file

__all__ = ['ParameterFileError', 'load_params', 'params_from_flat', 'read_parameter_file']
