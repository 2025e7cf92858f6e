"""stepreach: step-to-step reachability of walking models.

Numeric, set-valued n-step controllable regions of walking models (stance dynamics integrated
by SUNDIALS CVODE in C), with the inverted-pendulum closed forms of "Two steps is enough" in
``stepreach.analytic`` for cross-checks. All quantities are non-dimensional (m = l = g = 1).

``compute_regions(model, target, ...)`` computes the regions (a :class:`Regions`): the module
``stepreach.compute`` holds the computation, ``stepreach.results`` the result classes,
``stepreach.fileformat`` their files, ``stepreach.options`` the options' defaults and ranges,
and ``stepreach.intervals`` the set arithmetic (lengths, unions) of the interval arrays results
hold.
"""

import functools as _functools

from . import analytic, intervals
from ._stepreach_ffi import ffi as _ffi, lib as _lib
from .deprecation import deprecated as _deprecated_name
from .errors import InvalidArgument, InvalidFile, SolverError, InternalError, StepreachError
from .models import IP, LIP, FAILURE_NAMES, LegMass, Model, StepResult
from .compute import compute_regions, controls
from .results import Convergence, Regions, Steps
from .sweeps import open_sweep, sweep
from .certificates import Brackets, verify

__version__ = _ffi.string(_lib.sr_version()).decode()


@_functools.wraps(compute_regions, assigned=("__module__", "__annotations__"))
def regions(model, target, *args, **kwargs) -> Regions:
    """Deprecated name of :func:`compute_regions` (same arguments, same result); it warns
    with a DeprecationWarning and will be removed in the next version."""
    _deprecated_name("stepreach.regions()", "stepreach.compute_regions()")
    return compute_regions(model, target, *args, **kwargs)


__all__ = [
    "IP",
    "LIP",
    "LegMass",
    "Model",
    "Regions",
    "Convergence",
    "Steps",
    "compute_regions",
    "controls",
    "sweep",
    "open_sweep",
    "verify",
    "Brackets",
    "StepResult",
    "FAILURE_NAMES",
    "analytic",
    "intervals",
    "StepreachError",
    "InvalidArgument",
    "InvalidFile",
    "SolverError",
    "InternalError",
    "__version__",
]
