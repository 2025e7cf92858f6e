"""The default tolerance of the stepreach.testing assertions, and the record of the checks they
made (which the pytest plugin prints at the end of a session)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import InvalidArgument

#: the tolerance the assertions use when none is given (non-dimensional, m = l = g = 1)
DEFAULT_TOL = 1e-8

_tol = DEFAULT_TOL
_recorders: list = []  # a stack: the newest recorder (a nested pytest session's) gets the records


def check_tol(name: str, tol) -> float:
    """``tol`` as a float > 0 and finite, or InvalidArgument naming ``name``."""
    try:
        v = math.nan if isinstance(tol, (bool, str, bytes)) else float(tol)
    except (TypeError, ValueError):
        v = math.nan
    if not (v > 0.0 and math.isfinite(v)):
        raise InvalidArgument(f"{name} must be a number > 0 and finite, got {tol!r}")
    return v


def default_tol() -> float:
    """The tolerance the assertions use when they are given none: :data:`DEFAULT_TOL`, or the
    value set by :func:`set_default_tol` (the pytest option ``--stepreach-tol`` sets it)."""
    return _tol


def set_default_tol(tol) -> float:
    """Make ``tol`` (> 0) the default tolerance of the assertions; returns the previous one."""
    global _tol
    v = check_tol("tol", tol)
    prev, _tol = _tol, v
    return prev


@dataclass(frozen=True)
class CheckRecord:
    """One check an assertion (or a ``*_differences`` function) made.

    ``kind`` is "step_map" or "regions"; ``subject`` the model (its repr); ``against`` the
    user's step map (its qualified name) or "claimed regions"; ``points`` the points (or region
    ends) looked at, ``compared`` how many of them were compared, ``worst`` the largest
    absolute difference among them (nan if none), ``failed`` how many were off."""

    kind: str
    subject: str
    against: str
    points: int
    compared: int
    worst: float
    failed: int


class Recorder(list):
    """The :class:`CheckRecord` of every check made while it is recording (a list)."""


def start_recording() -> Recorder:
    """A new :class:`Recorder` that receives the checks made from now on, until
    :func:`stop_recording` (recorders nest: only the newest one receives)."""
    rec = Recorder()
    _recorders.append(rec)
    return rec


def stop_recording(rec: Recorder) -> None:
    """Stop ``rec`` (and any recorder started after it)."""
    for i in range(len(_recorders) - 1, -1, -1):
        if _recorders[i] is rec:
            del _recorders[i:]
            return


def record(entry: CheckRecord) -> None:
    if _recorders:
        _recorders[-1].append(entry)
