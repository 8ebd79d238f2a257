"""Examples to copy from: a user's traction controller for ``tract prototype``.

The folder is a package so that ``--controller examples.slip_limiter:SlipLimiter`` imports it
from the repository root (``tract prototype`` puts the current directory, or
``--controller-path DIR``, first on ``sys.path``).
"""
