"""rcm_kernel: the compiled planning kernel of rcm_planner (C++17, nanobind).

The reference semantics live in rcm_planner.core; rcm_planner.core.native adapts its objects to
this module. Every call that does real work releases the GIL; a Checker is immutable."""

from ._native import *  # noqa: F401,F403
from ._native import __doc__  # noqa: F401
