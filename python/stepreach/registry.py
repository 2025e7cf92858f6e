"""The models stepreach builds by name, in one table: each model's class, its parameters
(default, unit, allowed range), the limits it takes, its state and controls (names, units)
and its default state interval; and the region settings' defaults and ranges. The model
classes, ``stepreach regions``, ``stepreach sweep``, :func:`stepreach.sweep` and the studies
read their defaults here.

The defaults and ranges of the limits, the tolerances and the models' own parameters are read
from the C library's parameter tables (sr_param_info_at; csrc/core/sr_params.c and each
model's definition), those of the region settings from its option table
(:mod:`stepreach.options`): the C library checks them when a model is made, and this module
adds what only Python needs (units, help, the names of the swing laws).

All quantities non-dimensional: m = l = g = 1 (leg-mass models: total mass 1), times in
sqrt(l / g), rates in sqrt(g / l).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import options

__all__ = [
    "Param",
    "ModelEntry",
    "MODELS",
    "LIMITS",
    "TOLERANCES",
    "REGION",
    "LAWS",
    "model_names",
    "entry",
    "model_class",
    "parameters",
    "param",
    "default",
    "defaults",
    "make_model",
    "flag_help",
]


@dataclass(frozen=True)
class Param:
    """One parameter: its default, unit, a few words on what it is, and the values allowed:
    ``choices`` (names), or ``kind`` "int" / "float" in [lo, hi] (an open end if ``lo_open``
    / ``hi_open``; None: no bound), +inf also allowed if ``inf_ok`` (no limit)."""

    name: str
    default: object
    unit: str
    help: str
    kind: str = "float"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    inf_ok: bool = False
    choices: tuple = ()

    @property
    def flag(self) -> str:
        """The command-line flag: ``--mass-ratio`` for ``mass_ratio``."""
        return "--" + self.name.replace("_", "-")

    def range_text(self) -> str:
        """The allowed values in words: "[0, 1000]", "(0, 2]", ">= 0 or inf", "mirror or lead"."""
        if self.choices:
            return " or ".join(self.choices)
        num = (lambda v: str(int(v))) if self.kind == "int" else _number
        if self.hi is None:
            text = f"{'>' if self.lo_open else '>='} {num(self.lo)}"
        else:
            text = (
                f"{'(' if self.lo_open else '['}{num(self.lo)}, {num(self.hi)}"
                f"{')' if self.hi_open else ']'}"
            )
        return text + (" or inf" if self.inf_ok else "")

    def default_text(self) -> str:
        d = self.default
        if d == 1 / math.sqrt(12.0):
            return "1/sqrt(12)"
        if isinstance(d, float):
            return _number(d) if math.isfinite(d) else f"{d:g}"
        return str(d)


def _number(v) -> str:
    """A bound as written in the messages: 0.5, 1000, 1e-2, 1e-11."""
    if v > 0 and v < 0.05 and float(f"1e{round(math.log10(v))}") == v:
        return f"1e{round(math.log10(v))}"
    return f"{v:g}"


# the swing laws of the leg-mass model and their code in the C parameter block
LAWS = {"mirror": 0.0, "lead": 1.0}
_LAW_NAMES = {v: k for k, v in LAWS.items()}


def _c_rows(table: str) -> dict:
    """The rows of the C library's parameter table ``table`` (sr_param_info_at), by name."""
    from ._stepreach_ffi import ffi, lib

    n = ffi.new("int *")
    if lib.sr_param_count(table.encode(), n) != lib.SR_OK:  # pragma: no cover (a C bug)
        raise RuntimeError(ffi.string(lib.sr_errmsg()).decode())
    info = ffi.new("sr_param_info *")
    rows = {}
    for i in range(n[0]):
        lib.sr_param_info_at(table.encode(), i, info)
        rows[ffi.string(info.name).decode()] = (
            int(info.kind),
            float(info.default_value),
            float(info.lo),
            float(info.hi),
            bool(info.lo_open),
            bool(info.hi_open),
        )
    return rows


def _from_c(rows, name, unit, help, **extra):
    """A Param whose default and range are row ``name`` of a C parameter table."""
    from ._stepreach_ffi import lib

    kind, d, lo, hi, lo_open, hi_open = rows[name]
    if kind == lib.SR_PARAM_REAL_OR_INF:
        return Param(name, d, unit, help, lo=lo, lo_open=lo_open, inf_ok=True, **extra)
    if kind == lib.SR_PARAM_INT:
        return Param(name, int(d), unit, help, kind="int", lo=int(lo), hi=int(hi), **extra)
    return Param(name, d, unit, help, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, **extra)


# the actuation limits (every model takes some of them): the C library's "limits" table
_LIM = _c_rows("limits")
LIMITS = {
    "p_max": _from_c(_LIM, "p_max", "push-off impulse, sqrt(g l)", "push-off limit"),
    "t_min": _from_c(
        _LIM, "t_min", "time, sqrt(l / g)", "minimum step time (mid-stance to heel-strike)"
    ),
    "x_min": _from_c(_LIM, "x_min", "length, l", "minimum step length"),
    "x_max": _from_c(_LIM, "x_max", "length, l", "maximum step length"),
}

# the integrator's tolerances: the C library's "tolerances" table
_TOL = _c_rows("tolerances")
TOLERANCES = {
    "rtol": _from_c(_TOL, "rtol", "relative", "CVODE relative tolerance"),
    "atol": _from_c(_TOL, "atol", "absolute", "CVODE absolute tolerance"),
    "max_steps": _from_c(_TOL, "max_steps", "steps", "CVODE steps per model step at most"),
    "horizon": _from_c(_TOL, "horizon", "time, sqrt(l / g)", "longest time a step may take"),
}


# the region settings: defaults and ranges from the C library's option table (stepreach.options);
# the target's range is the state interval
def _region_param(name, unit, help, kind):
    lo, hi = options.bounds(name)
    return Param(name, options.default(name), unit, help, kind=kind, lo=lo, hi=hi)


REGION = {
    "target": Param("target", None, "mid-stance rate, sqrt(g / l)", "target mid-stance rate"),
    "grid": _region_param("grid", "states", "grid states N", "int"),
    "max_steps": _region_param("max_steps", "steps", "largest n", "int"),
    "tol": _region_param("tol", "tolerance", "boundary tolerance", "float"),
}


@dataclass(frozen=True)
class ModelEntry:
    """A model: ``name`` (as the C registry calls it), ``cls`` (the class's name in
    stepreach.models), ``params`` (its own parameters, in the order of the command-line
    flags and of a sweep's store; the constructor takes them by name),
    ``limits`` (the names of the limits it takes), ``state`` and ``controls`` ((name, unit)
    pairs, as the C model names them), ``default_state`` (the state interval the command line
    and the sweeps use when none is given) and ``limit_ranges`` (limits whose range is
    narrower for this model)."""

    name: str
    cls: str
    params: tuple
    limits: tuple
    state: tuple
    controls: tuple
    default_state: tuple
    limit_ranges: dict = field(default_factory=dict)
    description: str = ""


_IP_CONTROLS = (("x_st", "length, l"), ("p", "push-off impulse, sqrt(g l)"))
_LM = _c_rows("legmass")  # the leg-mass model's own parameters

MODELS = {
    "ip": ModelEntry(
        "ip",
        "IP",
        (),
        tuple(LIMITS),
        ("theta0", "mid-stance rate, sqrt(g / l)"),
        _IP_CONTROLS,
        (0.0, 1.0),
        description="the paper's inverted pendulum",
    ),
    "lip": ModelEntry(
        "lip",
        "LIP",
        (),
        ("t_min", "x_min", "x_max"),
        ("v0", "mid-stance hip speed, sqrt(g l)"),
        (("X", "length, l"), ("T", "time, sqrt(l / g)")),
        (0.0, 1.0),
        # its step times T are in [1e-9, 100]: it narrows t_min (its "lip.limits" table)
        limit_ranges={
            "t_min": _from_c(
                _c_rows("lip.limits"),
                "t_min",
                "time, sqrt(l / g)",
                "minimum step time (from mid-stance)",
            )
        },
        description="linear inverted pendulum (controls X, T; no p_max)",
    ),
    "legmass": ModelEntry(
        "legmass",
        "LegMass",
        (
            _from_c(_LM, "mass_ratio", "m / M", "leg mass over hip mass"),
            Param(
                "law",
                _LAW_NAMES[_LM["law"][1]],
                "swing law",
                "swing law",
                kind="choice",
                choices=tuple(LAWS),
            ),
            _from_c(_LM, "b", "length, l", "leg centre of mass from the hip"),
            _from_c(
                _LM, "gyration", "length, l", "gyration radius of a leg about its centre of mass"
            ),
            _from_c(_LM, "lead", "non-dimensional", "lead of the lead law"),
            _from_c(_LM, "tau_max", "torque, (total mass) g l", "hip torque limit"),
        ),
        tuple(LIMITS),
        ("theta0", "mid-stance rate, sqrt(g / l)"),
        _IP_CONTROLS,
        (0.0, 1.5),
        description="the IP with leg mass",
    ),
}


def model_names() -> tuple:
    """The models of this table (the C registry may know more: stepreach.models.model_names)."""
    return tuple(MODELS)


def entry(model: str) -> ModelEntry:
    from .errors import InvalidArgument

    if not isinstance(model, str) or model not in MODELS:
        raise InvalidArgument(f"model must be one of {sorted(MODELS)}, got {model!r}")
    return MODELS[model]


def model_class(model: str):
    """The class of a model (stepreach.IP for "ip")."""
    from . import models

    return getattr(models, entry(model).cls)


def parameters(model: str) -> tuple:
    """The names of a model's parameters: its own, then the limits it takes."""
    e = entry(model)
    return tuple(p.name for p in e.params) + e.limits


def param(model: str, name: str) -> Param:
    """A parameter of a model (its own, a limit, a tolerance), or a region setting."""
    e = entry(model)
    for p in e.params:
        if p.name == name:
            return p
    if name in e.limits:
        return e.limit_ranges.get(name, LIMITS[name])
    if name in REGION:
        return REGION[name]
    if name in TOLERANCES:
        return TOLERANCES[name]
    from .errors import InvalidArgument

    raise InvalidArgument(
        f"model {model!r} has no parameter {name!r}; its parameters are "
        f"{', '.join(parameters(model))}"
    )


def default(model: str, name: str):
    """The default of a parameter of a model (or of a region setting, a tolerance)."""
    return param(model, name).default


def defaults(model: str) -> dict:
    """Every parameter of a model with its default, in the order of :func:`parameters`."""
    return {k: default(model, k) for k in parameters(model)}


def make_model(model: str, **values):
    """The model ``model`` with ``values`` for some of its parameters (the rest default)."""
    return model_class(model)(**{**defaults(model), **values})


def flag_help(name: str) -> str:
    """The help of a parameter's command-line flag: the models that take it (if not all),
    what it is, its unit, its range and its default (each model's, where they differ)."""
    ms = [m for m in MODELS if name in parameters(m)] or list(MODELS)
    p = param(ms[0], name)
    per = lambda f: "; ".join(  # one value, or each with the models it is theirs for
        [f(param(ms[0], name))]
        if len({f(param(m, name)) for m in ms}) == 1
        else [f"{m} {f(param(m, name))}" for m in ms]
    )
    who = "" if len(ms) == len(MODELS) else ", ".join(ms) + ": "
    unit = "" if p.unit == p.help else f"{p.unit}; "
    rng = per(lambda q: q.range_text()) if (p.lo is not None or p.choices) else ""
    d = "required" if p.default is None else f"default {per(lambda q: q.default_text())}"
    return f"{who}{p.help} ({unit}{rng + '; ' if rng else ''}{d})"
