"""stepreach: step-to-step reachability of walking models.

Numeric, set-valued n-step controllable regions of walking models (stance dynamics integrated
by SUNDIALS CVODE in C), with the inverted-pendulum closed forms of "Two steps is enough" in
``stepreach.analytic`` for cross-checks. All quantities are non-dimensional (m = l = g = 1).
"""

from . import analytic
from ._stepreach_ffi import ffi as _ffi, lib as _lib
from .errors import InternalError, InvalidArgument, InvalidFile, SolverError, StepreachError
from .models import IP, LIP, FAILURE_NAMES, LegMass, Model, StepResult
from .regions import Regions, controls, regions
from .sweeps import open_sweep, sweep

__version__ = _ffi.string(_lib.sr_version()).decode()

__all__ = ["IP", "LIP", "LegMass", "Model", "Regions", "regions", "controls", "sweep", "open_sweep", "StepResult", "FAILURE_NAMES", "analytic", "StepreachError",
           "InvalidArgument", "InvalidFile", "SolverError", "InternalError", "__version__"]
