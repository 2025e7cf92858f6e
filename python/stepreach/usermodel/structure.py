"""The claim of the region engine's structured path by a definition (``structured=True``),
checked before any C is generated.

The structured path (docs/regions.md) records phase 0 once per grid state and answers steps
from backward curves of phase 1. It holds for a definition whose step keeps these promises
(sr_model.h), of which the symbolic ones are checked here; the ones that depend on the
parameters are checked on samples by every model made from it (C, sr_user_model_create):

- two phases, one coordinate (the ODE state is (configuration, rate), d configuration / dt =
  rate), two controls;
- phase 0 (its start, dynamics, failure events and path constraints) does not depend on the
  controls, and its end event depends on one of them, the end control;
- phase 1 (dynamics, events, path constraints) depends on the ODE state and the parameters
  only: it is autonomous and uses neither the section state, the controls nor the limits;
  it ends when the configuration rises through 0, and its result is the rate there;
- phase 1's finish sets no margin but landing ones (the structured path takes the landing
  from the curves and does not evaluate that finish);
- ``config_min``: the lowest configuration phase 1 starts at. Given, or found on samples of
  the controls' ranges when the map's configuration depends on the controls and parameters
  only. A step that starts below it is integrated in full (no error, only slower).
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .definition import t
from .errors import DefinitionError

SAMPLES = 201  # per control, for config_min


def claim(low, info) -> dict:
    """The layout fields of a structured definition (``low``: the lowering, ``info``: per
    phase its ODE right-hand side, mass matrix and forces, end event, failure events, path
    constraints, map and finish, in the generated C's symbols), or DefinitionError naming the
    promise that does not hold."""
    d = low.d
    if len(d.phases) != 2 or low.ny != 2 or len(d.controls) != 2:
        raise DefinitionError(
            f"structured: the structured path takes two phases, one coordinate and two "
            f"controls; this definition has {len(d.phases)} phases, an ODE state of "
            f"{low.ny} values and {len(d.controls)} controls"
        )
    U, W, Y = set(low.W[5:]), set(low.W), set(low.Y)
    user = {v: k for k, v in {**low.rep_s, **low.rep_y}.items()}  # C symbol -> user's
    p0, p1 = info
    _free_of(
        p0["dynamics"] + p0["fails"] + p0["path"] + p0["start"],
        U,
        "phase 0",
        "the controls",
        user,
    )
    used = [i for i, u in enumerate(low.W[5:]) if u in p0["end"].free_symbols]
    names = [c.symbol.name for c in d.controls]
    if len(used) != 1:
        raise DefinitionError(
            f"structured: phases[0].end must depend on one control (the end control), "
            f"it depends on {[names[i] for i in used] or 'none'}"
        )
    _free_of(
        p1["dynamics"] + p1["fails"] + p1["path"] + [p1["end"]],
        W | {t},
        "phase 1",
        "t, the section state, the controls and the limits (it must be autonomous)",
        user,
    )
    if sp.simplify(p1["ydot0"] - low.Y[1]) != 0:
        raise DefinitionError(
            "structured: the ODE state must be (configuration, rate): its first value's "
            "derivative is the second"
        )
    if sp.simplify(p1["end"] - low.Y[0]) != 0 or p1["direction"] != 1:
        raise DefinitionError(
            f"structured: phases[1].end must be the configuration rising through 0 "
            f"(Event({low.yfun[0]}, +1)), got {p1['end']} in direction {p1['direction']}"
        )
    if sp.simplify(p1["result"] - low.Y[1]) != 0:
        raise DefinitionError(
            f"structured: phases[1].finish's result must be the rate ({low.yfun[1]}), "
            f"got {p1['result']}"
        )
    landing = {m.name for m in d.margins if m.landing}
    other = sorted(set(p1["finish_margins"]) - landing)
    if other:
        raise DefinitionError(
            f"structured: phases[1].finish sets margin {other[0]!r}, which is not a landing "
            f"margin (the structured path does not evaluate that finish)"
        )
    static = set(d.static or {}) & set(p0["path_names"])
    if static:
        raise DefinitionError(
            f"structured: margin {sorted(static)[0]!r} is both static and a phase-0 path constraint"
        )
    return dict(structured=1, end_control=used[0], config_min=_config_min(low, p0["to0"], Y))


def _free_of(exprs, symbols, where, what, user):
    for e in exprs:
        bad = sorted(str(user.get(s, s)) for s in sp.sympify(e).free_symbols & symbols)
        if bad:
            raise DefinitionError(f"structured: {where} must not use {what}; it uses {bad[0]}")


def _config_min(low, to0, Y) -> float:
    """The definition's config_min, or the lowest configuration of the map's on samples of
    the controls' ranges (the parameters at their defaults)."""
    d = low.d
    if d.config_min is not None:
        v = float(d.config_min)
        if not (math.isfinite(v) and v < 0):
            raise DefinitionError(
                f"config_min must be a finite number < 0 (the lowest configuration phase 1 "
                f"starts at), got {d.config_min!r}"
            )
        return v
    free = to0.free_symbols
    if free & (Y | set(low.W[:5]) | {t}):
        raise DefinitionError(
            "structured: phase 1's start configuration (phases[0].map) depends on more than "
            "the controls and parameters: give config_min, the lowest configuration phase 1 "
            "starts at"
        )
    env = {s: float(p.default) for s, p in zip(low.P, d.params)}
    grids = [np.linspace(*map(float, c.range), SAMPLES) for c in d.controls]
    f = sp.lambdify(low.W[5:], to0.xreplace(env), "numpy")
    with np.errstate(all="ignore"):
        v = np.asarray(f(*np.meshgrid(*grids)), dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0 or not v.min() < 0:
        raise DefinitionError(
            "structured: phase 1 must start at configurations < 0 (before the section), "
            "its map gives none on samples of the controls' ranges"
        )
    return float(v.min())
