"""Unions of closed intervals of the real line, as used for every set of states and controls.

A set is a sequence of ``(lo, hi)`` pairs with lo <= hi: a float array of shape (k, 2) (the
form results hold) or a list of pairs. The empty set is an empty array or list. Lengths are
in the units of the values themselves (non-dimensional, m = l = g = 1).
"""

from __future__ import annotations

import numpy as np

__all__ = ["measure", "union"]


def measure(intervals) -> float:
    """Total length of a union of disjoint intervals: the sum of hi - lo (0.0 for the empty
    set)."""
    iv = np.asarray(intervals, dtype=float).reshape(-1, 2)
    return float(np.sum(iv[:, 1] - iv[:, 0])) if iv.size else 0.0


def union(intervals, tol: float = 0.0) -> list:
    """The union of closed intervals as a sorted list of disjoint ``(lo, hi)`` float pairs;
    intervals that overlap, touch or lie closer than ``tol`` are joined."""
    out = []
    for lo, hi in sorted((float(a), float(b)) for a, b in np.asarray(intervals, dtype=float)
                         .reshape(-1, 2)):
        if out and lo <= out[-1][1] + tol:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out
