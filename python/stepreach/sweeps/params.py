"""The parameters of a sweep: which each model takes, their defaults and units, the axes and
fixed values of a call checked, and the points of the product of the axes.

Units non-dimensional (m = l = g = 1; leg-mass models have total mass 1).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

import stepreach
from ..errors import InvalidArgument

MAX_POINTS = 1_000_000

# parameters each model takes, in the order of the dimensions when several are axes
MODEL_PARAMS = {
    "ip": ("p_max", "t_min", "x_min", "x_max"),
    "lip": ("t_min", "x_min", "x_max"),
    "legmass": ("mass_ratio", "law", "b", "gyration", "lead", "tau_max", "p_max", "t_min",
                "x_min", "x_max"),
}
REGION_PARAMS = ("target", "grid", "max_steps", "tol")
DEFAULTS = dict(p_max=math.inf, t_min=0.0, x_min=0.0, x_max=2.0, mass_ratio=0.3, b=0.5,
                gyration=1 / math.sqrt(12.0), law="mirror", lead=0.5, tau_max=math.inf,
                grid=200, max_steps=20, tol=1e-9)
DEFAULT_STATE = {"ip": (0.0, 1.0), "lip": (0.0, 1.0), "legmass": (0.0, 1.5)}
UNITS = dict(p_max="push-off impulse, sqrt(g l)", t_min="time, sqrt(l / g)", x_min="length, l",
             x_max="length, l", mass_ratio="m / M", b="length, l", gyration="length, l",
             law="swing law", lead="lead of the lead law", tau_max="torque, M g l",
             target="mid-stance rate, sqrt(g / l)", grid="states", max_steps="steps",
             tol="tolerance")


def is_axis(v) -> bool:
    return isinstance(v, (list, tuple, np.ndarray, range))


def check_value(name, v, model_name):
    """A fixed value or one axis value, checked: returns it as a plain Python value."""
    if name == "law":
        from ..models import LAWS

        if not isinstance(v, str) or v not in LAWS:
            raise InvalidArgument(f"law must be one of {sorted(LAWS)}, got {v!r}")
        return v
    if name in ("grid", "max_steps"):
        lo, hi = (2, 1_000_000) if name == "grid" else (1, 1000)
        if isinstance(v, (float, np.floating)) and float(v).is_integer():
            v = int(v)
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or \
                not lo <= v <= hi:
            raise InvalidArgument(f"{name} must be an int in [{lo}, {hi}], got {v!r}")
        return int(v)
    if isinstance(v, (bool, np.bool_, str, bytes)) or not isinstance(v, (int, float, np.integer,
                                                                        np.floating)):
        raise InvalidArgument(f"{name} must be a number ({UNITS.get(name, '')}), got {v!r}")
    x = float(v)
    if math.isnan(x) or (math.isinf(x) and not (name in ("p_max", "tau_max") and x > 0)):
        raise InvalidArgument(f"{name} must be finite{' or +inf' if name in ('p_max', 'tau_max') else ''}, got {v!r}")
    if name == "tol" and not 1e-11 <= x <= 1e-2:
        raise InvalidArgument(f"tol must be in [1e-11, 1e-2], got {v!r}")
    return x


def parse(model_name, params, state):
    """(axes: [(name, values)], fixed: {name: value}) from the keyword arguments."""
    if model_name not in MODEL_PARAMS:
        raise InvalidArgument(f"model must be one of {sorted(MODEL_PARAMS)}, got {model_name!r}")
    allowed = MODEL_PARAMS[model_name] + REGION_PARAMS
    extra = [k for k in params if k not in allowed]
    if extra:
        raise InvalidArgument(f"model {model_name!r} has no parameter {', '.join(extra)}; "
                              f"the parameters are {', '.join(allowed)}")
    if "target" not in params:
        raise InvalidArgument("target is required (a mid-stance rate, or a list of them)")
    axes, fixed = [], {}
    for name in params:  # in the order given
        v = params[name]
        if is_axis(v):
            vals = list(np.asarray(v).ravel()) if isinstance(v, np.ndarray) else list(v)
            if not vals:
                raise InvalidArgument(f"{name} must hold at least one value, got an empty axis")
            vals = [check_value(name, x, model_name) for x in vals]
            if len(set(vals)) != len(vals):
                raise InvalidArgument(f"{name} values must be distinct, got {vals!r}")
            axes.append((name, vals))
        else:
            fixed[name] = check_value(name, v, model_name)
    for name in MODEL_PARAMS[model_name] + REGION_PARAMS[1:]:
        if name not in params:
            fixed[name] = DEFAULTS[name]
    lo, hi = (float(s) for s in state)
    tvals = dict(axes).get("target", [fixed.get("target")])
    for t in tvals:
        if not lo <= t <= hi:
            raise InvalidArgument(f"target must be in the state interval [{lo:g}, {hi:g}] "
                                  f"(a mid-stance rate), got {t!r}")
    n = math.prod(len(v) for _, v in axes)
    if n > MAX_POINTS:
        raise InvalidArgument(f"a sweep has at most {MAX_POINTS} points, got {n}")
    return axes, fixed


def make_model(model_name, values):
    """The model of one point ({parameter: value})."""
    kw = {k: values[k] for k in MODEL_PARAMS[model_name]}
    if model_name == "ip":
        return stepreach.IP(**kw)
    if model_name == "lip":
        return stepreach.LIP(**kw)
    mu = kw.pop("mass_ratio")
    return stepreach.LegMass(mu, **kw)


def points(model_name, axes, fixed):
    """Every point as (index tuple, {parameter: value}), in C order of the axes."""
    names = [a for a, _ in axes]
    for idx in itertools.product(*(range(len(v)) for _, v in axes)):
        values = dict(fixed)
        values.update({a: axes[k][1][j] for k, (a, j) in enumerate(zip(names, idx))})
        yield idx, values
