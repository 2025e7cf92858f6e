"""The names this module held, now in modules of one concern each: the result types in
:mod:`stepreach.results` (:class:`Regions`, :class:`Convergence`, :class:`Steps`), their file
format in :mod:`stepreach.fileformat` (``FORMAT``, :func:`output_format`) and the
computation in :mod:`stepreach.compute` (:func:`compute_regions`, :func:`controls`,
:class:`RegionRun`, :func:`wait_runs`, :func:`state_arg`). Importing them from here keeps
working.
"""

from .compute import MAX_CONTROL_STATES, RegionRun, compute_regions, controls, state_arg, wait_runs
from .fileformat import FORMAT, output_format
from .results import Convergence, Regions, Steps


def _make_convergence(names, steps):
    """Unpickles a Convergence pickled when it was defined here."""
    return Convergence.of(names, **steps)


__all__ = [
    "Convergence",
    "Regions",
    "Steps",
    "compute_regions",
    "controls",
    "FORMAT",
    "output_format",
    "MAX_CONTROL_STATES",
    "RegionRun",
    "wait_runs",
    "state_arg",
]
