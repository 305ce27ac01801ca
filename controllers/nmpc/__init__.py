"""Berthing NMPC (moved into a package; the code is in :mod:`controllers.nmpc.controller`)."""

from controllers.nmpc.controller import *  # noqa: F403
from controllers.nmpc.controller import __all__  # noqa: F401
