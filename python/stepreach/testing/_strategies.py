"""Hypothesis strategies of a model's states, controls and steps (hypothesis is imported only
when one is made: it is a test extra, not a dependency of stepreach)."""

from __future__ import annotations

import inspect
import math

import numpy as np

from .. import InvalidArgument, Model, compute_regions

#: distance beyond the finite end of a control's box at which an unlimited end is cut for
#: drawing (the IP's push-off without p_max: p in [0, 1])
CONTROL_SPAN = 1.0
#: the default states start this fraction of the state interval above its lower end (a state
#: at the end, 0, stands still; one of 1e-300 is valid but stalls in stance for ever)
STATE_MARGIN = 1e-3


def _hypothesis():
    try:
        import hypothesis
        import hypothesis.strategies as st
    except ImportError:
        raise ImportError(
            "stepreach.testing's random points need hypothesis, a test extra of "
            "stepreach: pip install 'stepreach[test]' (or pip install hypothesis), "
            "or give the points explicitly"
        ) from None
    return hypothesis, st


def is_strategy(v) -> bool:
    """True if ``v`` is a hypothesis strategy (without importing hypothesis)."""
    return any(
        c.__name__ == "SearchStrategy" and c.__module__.startswith("hypothesis")
        for c in type(v).__mro__
    )


def default_states() -> tuple:
    """The state interval of :func:`stepreach.compute_regions` (its default ``state``)."""
    lo, hi = inspect.signature(compute_regions).parameters["state"].default
    return float(lo), float(hi)


def _model(model):
    if not isinstance(model, Model):
        raise InvalidArgument(f"model must be a stepreach model, got {type(model).__name__}")
    return model


def _ends(name, v, nq):
    a = np.broadcast_to(np.asarray(v, dtype=float), (nq,))
    if not np.isfinite(a).all():
        raise InvalidArgument(f"{name} must be finite, got {v!r}")
    return [float(x) for x in a]


def states(model: Model, lo=None, hi=None):
    """A hypothesis strategy of section states of ``model``: floats in [lo, hi] (a tuple of
    ``model.nq`` floats for a model with more than one state component; ``lo``/``hi`` may then
    be one value per component). Default: the state interval of
    :func:`stepreach.compute_regions`, (0, 1], without its lowest :data:`STATE_MARGIN` (so
    [0.001, 1]); a given ``lo`` is included."""
    _, st = _hypothesis()
    _model(model)
    d_lo, d_hi = default_states()
    los = _ends("lo", d_lo + STATE_MARGIN * (d_hi - d_lo) if lo is None else lo, model.nq)
    his = _ends("hi", d_hi if hi is None else hi, model.nq)
    if any(a >= b for a, b in zip(los, his)):
        raise InvalidArgument(f"states: lo must be < hi, got lo={lo!r}, hi={hi!r}")
    parts = [st.floats(a, b, allow_nan=False, allow_subnormal=False) for a, b in zip(los, his)]
    return parts[0] if model.nq == 1 else st.tuples(*parts)


def control_box(model: Model, state, span: float = CONTROL_SPAN):
    """(lo, hi) lists of the controls' box at ``state`` (``model.control_bounds``), an
    unlimited end cut at ``span`` beyond the other end, an empty box (lo > hi) turned round."""
    _model(model)
    q = np.asarray(state, dtype=float)
    lo, hi = model.control_bounds(q if model.nq == 1 else q.reshape(1, model.nq))
    lo, hi = np.asarray(lo, float).reshape(-1), np.asarray(hi, float).reshape(-1)
    outl, outh = [], []
    for a, b in zip(lo, hi):
        a, b = min(a, b), max(a, b)
        if not math.isfinite(a):
            a = (b if math.isfinite(b) else 0.0) - span
        if not math.isfinite(b):
            b = a + span
        outl.append(float(a))
        outh.append(float(b))
    return outl, outh


def controls(model: Model, state, span: float = CONTROL_SPAN):
    """A hypothesis strategy of control tuples (in the order of ``model.control_names``) in
    the control box of ``model`` at ``state`` (``model.control_bounds(state)``: the limits,
    and state-dependent bounds such as the shortest step ``t_min`` allows); an unlimited end
    is cut at ``span`` beyond the other one. The controls satisfy the box, not necessarily
    the other constraints: some steps drawn are not viable."""
    _, st = _hypothesis()
    lo, hi = control_box(model, state, span)
    return st.tuples(
        *(st.floats(a, b, allow_nan=False, allow_subnormal=False) for a, b in zip(lo, hi))
    )


def steps(model: Model, lo=None, hi=None, span: float = CONTROL_SPAN):
    """A hypothesis strategy of steps ``(*state, *controls)`` in the order of ``model.step``'s
    arguments: a state from :func:`states` and controls from :func:`controls` at it."""
    _model(model)
    s = states(model, lo, hi)

    def with_controls(q):
        qt = (q,) if model.nq == 1 else tuple(q)
        return controls(model, q, span).map(lambda u: qt + tuple(u))

    return s.flatmap(with_controls)


def draw_points(model: Model, strategy, examples: int, seed: int) -> list:
    """``examples`` points drawn from ``strategy`` (default :func:`steps` of ``model``), as a
    list of per-argument lists; the same draws for the same ``seed``."""
    hypothesis, _ = _hypothesis()
    if isinstance(examples, bool) or not isinstance(examples, int) or not 1 <= examples <= 100_000:
        raise InvalidArgument(f"examples must be an int in [1, 100000], got {examples!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise InvalidArgument(f"seed must be an int, got {seed!r}")
    strategy = steps(model) if strategy is None else strategy
    drawn = []

    @hypothesis.seed(seed)
    @hypothesis.settings(
        max_examples=examples,
        database=None,
        deadline=None,
        phases=(hypothesis.Phase.explicit, hypothesis.Phase.generate),
        suppress_health_check=list(hypothesis.HealthCheck),
    )
    @hypothesis.given(strategy)
    def collect(point):
        drawn.append(tuple(point))

    collect()
    width = len(model.state_names) + len(model.control_names)
    if not drawn or any(len(p) != width for p in drawn):
        raise InvalidArgument(
            f"the strategy must give tuples of {width} numbers (state and "
            f"controls in the order of model.step's arguments)"
        )
    return [list(col) for col in zip(*drawn)]
