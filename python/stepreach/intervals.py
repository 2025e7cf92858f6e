"""Unions of closed intervals of the real line, as used for every set of states and controls.

A set is a sequence of ``(lo, hi)`` pairs with lo <= hi: a float array of shape (k, 2) (the
form results hold) or a list of pairs. The empty set is an empty array or list. Lengths are
in the units of the values themselves (non-dimensional, m = l = g = 1).
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidArgument

__all__ = ["measure", "union"]


def _pairs(intervals) -> np.ndarray:
    """The intervals as a (k, 2) float array, or InvalidArgument: numbers, in pairs, with
    lo <= hi (infinite ends allowed, NaN not)."""
    try:
        iv = np.asarray(intervals, dtype=float)
    except (TypeError, ValueError):
        raise InvalidArgument(
            f"intervals must be (lo, hi) pairs of numbers, got {intervals!r:.200}"
        ) from None
    if iv.size == 0:
        return iv.reshape(0, 2)
    if iv.ndim > 2 or iv.shape[-1] != 2:
        raise InvalidArgument(
            f"intervals must be (lo, hi) pairs (shape (k, 2)), got shape {iv.shape}"
        )
    iv = iv.reshape(-1, 2)
    bad = np.isnan(iv).any(axis=1) | (iv[:, 0] > iv[:, 1])
    if bad.any():
        k = int(np.argmax(bad))
        raise InvalidArgument(
            f"intervals must have lo <= hi and no NaN, got ({iv[k, 0]!r}, "
            f"{iv[k, 1]!r}) at index {k}"
        )
    return iv


def measure(intervals) -> float:
    """Total length of a union of disjoint intervals: the sum of hi - lo (0.0 for the empty
    set)."""
    iv = _pairs(intervals)
    return float(np.sum(iv[:, 1] - iv[:, 0])) if iv.size else 0.0


def union(intervals, tol: float = 0.0) -> list:
    """The union of closed intervals as a sorted list of disjoint ``(lo, hi)`` float pairs;
    intervals that overlap, touch or lie closer than ``tol`` are joined."""
    tol = float(tol)
    if not tol >= 0.0:
        raise InvalidArgument(f"tol must be >= 0, got {tol!r}")
    out = []
    for lo, hi in sorted((float(a), float(b)) for a, b in _pairs(intervals)):
        if out and lo <= out[-1][1] + tol:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out
