"""The parameters of a sweep: which each model takes, their defaults and units, the axes and
fixed values of a call checked, and the points of the product of the axes.

Units non-dimensional (m = l = g = 1; leg-mass models have total mass 1).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .. import registry
from ..deprecation import deprecated
from ..errors import InvalidArgument

MAX_POINTS = 1_000_000

# read from stepreach.registry: each model's parameters (in the order of the dimensions when
# several are axes), the region settings, the defaults, the units and the state intervals
MODEL_PARAMS = {m: registry.parameters(m) for m in registry.MODELS}
REGION_PARAMS = tuple(registry.REGION)
DEFAULTS = {
    **{k: p.default for k, p in registry.LIMITS.items()},
    **{p.name: p.default for e in registry.MODELS.values() for p in e.params},
    **{k: p.default for k, p in registry.REGION.items() if k != "target"},
}
DEFAULT_STATE = {m: e.default_state for m, e in registry.MODELS.items()}
UNITS = {
    **{k: p.unit for k, p in registry.LIMITS.items()},
    **{p.name: p.unit for e in registry.MODELS.values() for p in e.params},
    **{k: p.unit for k, p in registry.REGION.items()},
}


def is_user_model(model_name) -> bool:
    """Whether ``model_name`` names a user model, "path/to/file.py:NAME" (docs/your-model.md)."""
    return isinstance(model_name, str) and model_name.rpartition(":")[0].endswith(".py")


_USER: dict = {}  # "path/to/file.py:NAME" -> (its parameters as registry.Param, default state)


def _user_entry(model_name):
    """The parameters (the definition's, then the limits) and the default state interval of a
    user model, read from its definition once per process."""
    if model_name not in _USER:
        from ..usermodel import load_definition

        d = load_definition(model_name)
        own = tuple(
            registry.Param(
                str(q.symbol), float(q.default), q.unit, q.unit, lo=q.range[0], hi=q.range[1]
            )
            for q in d.params
        )
        _USER[model_name] = (own, tuple(d.state.interval or d.state.range))
    return _USER[model_name]


def model_params(model_name) -> tuple:
    """A model's parameters (its own, then the limits it takes): a registry model's, or a user
    model's ("path/to/file.py:NAME")."""
    if is_user_model(model_name):
        return tuple(q.name for q in _user_entry(model_name)[0]) + tuple(registry.LIMITS)
    if model_name not in MODEL_PARAMS:
        raise InvalidArgument(
            f"model must be one of {sorted(MODEL_PARAMS)} or a user model "
            f"path/to/file.py:NAME, got {model_name!r}"
        )
    return MODEL_PARAMS[model_name]


def default_state(model_name) -> tuple:
    """The state interval a sweep of the model takes by default."""
    if is_user_model(model_name):
        return _user_entry(model_name)[1]
    return DEFAULT_STATE.get(model_name, (0.0, 1.0))


def _param(model_name, name):
    """registry.param for a registry model; a user model's own parameters from its definition,
    its limits and the region settings from the registry."""
    if is_user_model(model_name):
        for q in _user_entry(model_name)[0]:
            if q.name == name:
                return q
        return registry.LIMITS[name] if name in registry.LIMITS else registry.REGION[name]
    return registry.param(model_name, name)


def is_axis(v) -> bool:
    return isinstance(v, (list, tuple, range)) or (isinstance(v, np.ndarray) and v.ndim > 0)


def _targets(params) -> dict:
    """The keyword arguments with the point targets under ``target``: ``targets=[...]`` is the
    axis; a list given as ``target`` is taken for it with a DeprecationWarning (in
    compute_regions, ``target=(lo, hi)`` is an interval)."""
    if "targets" not in params:
        if "target" in params and is_axis(params["target"]):
            deprecated(
                "sweep(target=[...]) for an axis of point targets",
                "targets=[...], each a mid-stance rate (in compute_regions, "
                "target=(lo, hi) is an interval)",
                stacklevel=5,
            )
        return params
    if "target" in params:
        raise InvalidArgument(
            "give target (one point target) or targets (an axis of them), not both"
        )
    if not is_axis(params["targets"]):
        raise InvalidArgument(
            f"targets is an axis of point targets (a list of mid-stance "
            f"rates, sqrt(g / l)); for one target give target=, got "
            f"{params['targets']!r}"
        )
    return {("target" if k == "targets" else k): v for k, v in params.items()}


def check_value(name, v, model_name):
    """A fixed value or one axis value, checked: returns it as a plain Python value."""
    spec = _param(model_name, name)
    if spec.choices:
        if not isinstance(v, str) or v not in spec.choices:
            raise InvalidArgument(f"{name} must be one of {sorted(spec.choices)}, got {v!r}")
        return v
    if spec.kind == "int":
        lo, hi = spec.lo, spec.hi
        if isinstance(v, (float, np.floating)) and float(v).is_integer():
            v = int(v)
        if (
            isinstance(v, (bool, np.bool_))
            or not isinstance(v, (int, np.integer))
            or not lo <= v <= hi
        ):
            raise InvalidArgument(f"{name} must be an int in [{lo}, {hi}], got {v!r}")
        return int(v)
    if isinstance(v, (bool, np.bool_, str, bytes)) or not isinstance(
        v, (int, float, np.integer, np.floating)
    ):
        raise InvalidArgument(f"{name} must be a number ({UNITS.get(name, '')}), got {v!r}")
    x = float(v)
    if math.isnan(x) or (math.isinf(x) and not (spec.inf_ok and x > 0)):
        raise InvalidArgument(
            f"{name} must be finite{' or +inf' if spec.inf_ok else ''}, got {v!r}"
        )
    if name == "tol" and not spec.lo <= x <= spec.hi:
        raise InvalidArgument(f"tol must be in {spec.range_text()}, got {v!r}")
    own = is_user_model(model_name) and spec in _user_entry(model_name)[0]  # its range here
    if own and not spec.lo <= x <= spec.hi:
        raise InvalidArgument(f"{name} must be in {spec.range_text()}, got {v!r}")
    return x


def parse(model_name, params, state):
    """(axes: [(name, values)], fixed: {name: value}) from the keyword arguments."""
    allowed = model_params(model_name) + REGION_PARAMS
    params = _targets(params)
    extra = [k for k in params if k not in allowed]
    if extra:
        raise InvalidArgument(
            f"model {model_name!r} has no parameter {', '.join(extra)}; "
            f"the parameters are {', '.join(allowed)}"
        )
    if "target" not in params:
        raise InvalidArgument(
            "target is required (a mid-stance rate; targets=[...] for an axis of them)"
        )
    axes, fixed = [], {}
    for name in params:  # in the order given
        v = params[name]
        if isinstance(v, np.ndarray) and v.ndim == 0:
            v = v.item()
        if is_axis(v):
            if isinstance(v, np.ndarray) and v.ndim != 1:
                raise InvalidArgument(
                    f"{name} must be a 1-D axis (a list or a 1-D array of "
                    f"values), got an array of shape {v.shape}"
                )
            vals = list(v)
            if not vals:
                raise InvalidArgument(f"{name} must hold at least one value, got an empty axis")
            vals = [check_value(name, x, model_name) for x in vals]
            if len(set(vals)) != len(vals):
                raise InvalidArgument(f"{name} values must be distinct, got {vals!r}")
            axes.append((name, vals))
        else:
            fixed[name] = check_value(name, v, model_name)
    for name in model_params(model_name) + REGION_PARAMS:
        if name not in params and name != "target":
            fixed[name] = _param(model_name, name).default
    lo, hi = (float(s) for s in state)
    tvals = dict(axes).get("target", [fixed.get("target")])
    for t in tvals:
        if not lo <= t <= hi:
            raise InvalidArgument(
                f"target must be in the state interval [{lo:g}, {hi:g}] "
                f"(a mid-stance rate), got {t!r}"
            )
    n = math.prod(len(v) for _, v in axes)
    if n > MAX_POINTS:
        raise InvalidArgument(f"a sweep has at most {MAX_POINTS} points, got {n}")
    return axes, fixed


def make_model(model_name, values):
    """The model of one point ({parameter: value})."""
    if is_user_model(model_name):
        from ..usermodel import load

        return load(model_name, **{k: values[k] for k in model_params(model_name)})
    return registry.make_model(model_name, **{k: values[k] for k in MODEL_PARAMS[model_name]})


def points(model_name, axes, fixed):
    """Every point as (index tuple, {parameter: value}), in C order of the axes."""
    names = [a for a, _ in axes]
    for idx in itertools.product(*(range(len(v)) for _, v in axes)):
        values = dict(fixed)
        values.update({a: axes[k][1][j] for k, (a, j) in enumerate(zip(names, idx))})
        yield idx, values
