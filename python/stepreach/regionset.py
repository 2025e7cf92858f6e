"""The n-step controllable regions of a model and what comes with them: the computation
(:func:`compute_regions`, :func:`controls`, by the C region engine: CVODE step maps, NLopt
endpoint refinement), the result (:class:`Regions`, with :class:`Convergence` and the per-step
sequences :class:`Steps`) and its files (JSON or npz).

All quantities are non-dimensional (m = l = g = 1). Sets are unions of closed intervals,
stored as float arrays of shape (k, 2) with rows [lo, hi]; boundaries are refined to ``tol``.
Every per-step result is indexed by the step n: ``C[n]`` is C_n (``C[0]`` the target) and
``extended[name][n]`` the extended region C-bar_n (n >= 1; C-bar_0 does not exist).
"""

from __future__ import annotations

import inspect
import json
import keyword
import math
import os
import re
import sys
import threading
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, make_dataclass

import numpy as np

from . import _chunks
from ._io import atomic_write, read_limited, read_npz_text
from ._stepreach_ffi import ffi, lib
from .errors import InvalidArgument, InvalidFile, StepreachError, check
from .models import Model, _float, _float_array, _int_arg, _threads


def _deprecated(what: str, use: str) -> None:
    warnings.warn(f"stepreach: {what} is deprecated and will be removed in the next version; "
                  f"use {use}", DeprecationWarning, stacklevel=3)


@dataclass(frozen=True)
class Convergence:
    """The first step n at which each region stopped changing beyond ``tol`` (None: not within
    the computed steps): ``C`` for C_n, and one field per control, named after it, for its
    extended region C-bar_n (the IP's: ``x_st`` and ``p``; the LIP's: ``X`` and ``T``).

    ``Convergence.of(("x_st", "p"), C=2, x_st=3, p=3)`` makes one; :meth:`as_dict` gives
    ``{"C": 2, "x_st": 3, "p": 3}`` (as saved in files) and :attr:`overall` the step from which
    on all of them are unchanged.
    """

    C: int | None

    @staticmethod
    def of(control_names, **steps) -> "Convergence":
        """A Convergence for the controls ``control_names`` with the steps given by name
        (``C`` and each control; each an int >= 0 or None)."""
        cls = _convergence_class(tuple(control_names))
        return cls(**steps)

    @property
    def control_names(self) -> tuple:
        """The controls whose extended regions have a field (in the model's order)."""
        return tuple(f.name for f in fields(self))[1:]

    def as_dict(self) -> dict:
        """``{"C": n, <control>: n, ...}`` in field order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def overall(self) -> int | None:
        """The first n with C_n and every extended region unchanged from then on (the largest
        of the fields), or None if one of them did not stop changing."""
        vals = list(self.as_dict().values())
        return None if any(v is None for v in vals) else max(int(v) for v in vals)

    def __reduce__(self):
        return (_make_convergence, (self.control_names, self.as_dict()))

    # a result's ``converged_at`` as the dict it is saved as, kept for one version
    def __getitem__(self, name):
        _deprecated("converged_at[name]", "converged_at.<name> (a Convergence) or "
                                          "converged_at.as_dict()[name]")
        try:
            return self.as_dict()[name]
        except KeyError:
            raise KeyError(name) from None

    def keys(self):
        _deprecated("converged_at.keys()", "converged_at.as_dict().keys()")
        return self.as_dict().keys()

    def values(self):
        _deprecated("converged_at.values()", "converged_at.as_dict().values()")
        return self.as_dict().values()

    def items(self):
        _deprecated("converged_at.items()", "converged_at.as_dict().items()")
        return self.as_dict().items()

    def __eq__(self, other):
        if isinstance(other, Convergence):
            return self.as_dict() == other.as_dict()
        if isinstance(other, Mapping):
            _deprecated("comparing converged_at with a dict",
                        "converged_at.as_dict() == {...}")
            return self.as_dict() == dict(other)
        return NotImplemented

    def __hash__(self):
        return hash(tuple(self.as_dict().items()))


_CONVERGENCE_CLASSES: dict = {}


def _convergence_class(names: tuple) -> type:
    """The Convergence subclass with the fields C, names[0], names[1], ... (one per control
    name tuple, made once)."""
    cls = _CONVERGENCE_CLASSES.get(names)
    if cls is None:
        why = _control_names_problem(names)
        if why:
            raise InvalidArgument(f"control names {names!r}: {why}")
        cls = make_dataclass("Convergence", [(n, "int | None") for n in names],
                             bases=(Convergence,), frozen=True, eq=False,
                             namespace={"__module__": __name__})
        cls.__qualname__ = "Convergence"
        _CONVERGENCE_CLASSES[names] = cls
    return cls


def _control_names_problem(names) -> str | None:
    """Why ``names`` cannot name the fields of a Convergence (None if they can)."""
    for n in names:
        if not isinstance(n, str) or not n.isidentifier() or keyword.iskeyword(n):
            return f"{n!r} is not a Python identifier"
        if n == "C" or n.startswith("_") or hasattr(Convergence, n):
            return f"{n!r} is reserved (C, names starting with _, Convergence's attributes)"
    if len(set(names)) != len(names):
        return "the names must differ"
    return None


def _make_convergence(names, steps):
    return Convergence.of(names, **steps)


class Steps:
    """Per-step results indexed by the step n = 1 .. ``nsteps``: ``steps[n]`` is the result of
    step n, ``steps[-1]`` the last one; ``steps[0]`` raises IndexError (there is no step 0:
    C_0 is the target). ``len(steps)`` is ``nsteps``; iterating yields steps 1 .. nsteps in
    order and :meth:`items` the pairs ``(n, steps[n])``. Read-only."""

    __slots__ = ("_items",)

    def __init__(self, items=()):
        self._items = tuple(items)

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, n):
        if isinstance(n, slice):
            raise TypeError("Steps are indexed by one step n; use [steps[n] for n in ...]")
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)):
            raise TypeError(f"a step must be an int, got {n!r}")
        K = len(self._items)
        if n == 0:
            raise IndexError(f"step 0 has no extended region: steps are n = 1 .. {K} "
                             f"(C-bar_n lands in C_(n-1); C_0 is the target)")
        if n > K or n < -K:
            raise IndexError(f"step {n} out of range: steps are n = 1 .. {K} (or -1 .. -{K} "
                             f"from the last)")
        return self._items[n - 1] if n > 0 else self._items[n]

    def __iter__(self):
        return iter(self._items)

    def items(self):
        """The pairs ``(n, steps[n])`` for n = 1 .. nsteps."""
        return list(zip(range(1, len(self._items) + 1), self._items))

    def __eq__(self, other):
        if not isinstance(other, Steps):
            return NotImplemented
        return len(self) == len(other) and all(_same_sets(a, b) for a, b in zip(self, other))

    __hash__ = None

    def __repr__(self):
        return f"<Steps n = 1 .. {len(self._items)}>"


def _same_sets(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return len(a) == len(b) and all(_same_sets(x, y) for x, y in zip(a, b))


@dataclass
class Regions:
    """Result of :func:`compute_regions`. Every per-step result is indexed by the step n.

    ``C[n]`` is C_n as an (k, 2) interval array (``C[0]`` the target, n = 0 .. ``nsteps``),
    ``C_inf`` the last C_n computed (C_inf itself when ``converged_at.C`` is not None),
    ``converged_at`` a :class:`Convergence`: the first n at which C_n and each extended region
    stopped changing (None if not within ``max_steps``). ``extended[name]`` is a
    :class:`Steps` of n = 1 .. ``nsteps``: ``extended[name][n][i]`` is C-bar_n for control
    ``name`` at grid state ``grid[i]``, the values of that control (an interval array) for
    which a viable step lands in C_(n-1); ``extended[name][0]`` raises IndexError.
    ``min_steps[i]``: fewest steps from
    ``grid[i]`` to the target (-1: not within the computed steps). ``kernel``: the viability
    kernel (intervals), ``kernel_iterations`` the iterations it took (None if not converged or
    not computed). ``stats``: step-map evaluations, endpoints decided (each end of a piece of an
    extended region or of a C_n boundary, once per stage that sets it), and of those the ones
    no step map confirmed.

    Provenance: ``model_spec`` (the model's ``spec``: its name and every constructor argument,
    see :meth:`rebuild_model`), ``options`` (the arguments of :func:`compute_regions` that
    shape the result: grid, max_steps, tol, state, scan, kernel, kernel_max_steps, path) and
    ``version`` (of stepreach). ``stepreach.compute_regions(r.rebuild_model(), r.target,
    **r.options)`` computes the result again. Results saved by stepreach 0.1 have
    ``model_spec`` None.

    Made by hand, ``converged_at`` may be a dict ``{"C": n, <control>: n, ...}`` and each
    ``extended[name]`` a list of the steps 1 .. nsteps in order: both are converted.
    """

    model: str
    target: np.ndarray
    limits: dict
    tol: float
    grid: np.ndarray
    C: list
    C_inf: np.ndarray
    converged_at: Convergence
    extended: dict
    min_steps: np.ndarray
    kernel: np.ndarray
    kernel_iterations: int | None
    stats: dict = field(default_factory=dict)
    control_names: tuple = ("x_st", "p")
    model_spec: dict | None = None
    options: dict = field(default_factory=dict)
    version: str | None = None

    def __post_init__(self):
        self.converged_at = self.converged_at  # converted now that control_names is set

    def __setattr__(self, key, value):
        if key == "extended":
            value = {k: v if isinstance(v, Steps) else Steps(v) for k, v in dict(value).items()}
        elif key == "converged_at" and not isinstance(value, Convergence) and \
                "control_names" in self.__dict__:
            value = Convergence.of(self.control_names, **dict(value))
        object.__setattr__(self, key, value)

    @property
    def nsteps(self) -> int:
        """Number of steps computed (C_0..C_nsteps)."""
        return len(self.C) - 1

    def rebuild_model(self) -> Model:
        """The model this result was computed with, made again from ``model_spec``."""
        if self.model_spec is None:
            raise InvalidArgument("this result records no model_spec (saved by stepreach 0.1 "
                                  "or made by hand): its model cannot be rebuilt")
        return Model.from_spec(self.model_spec)

    def recompute(self, threads: int = 1, progress: bool | None = None) -> "Regions":
        """Compute this result again from its provenance (the same model, target and options;
        the result does not depend on ``threads``)."""
        return compute_regions(self.rebuild_model(), self.target, threads=threads,
                               progress=progress, **self.options)

    # ---- save / load ----
    def to_json_dict(self) -> dict:
        """The JSON document :meth:`save` writes. Valid JSON only: +inf is written as null
        (limits, model_spec), nothing is NaN. ``C`` lists C_0 .. C_K, ``converged_at`` is
        ``{"C": n, <control>: n}`` and ``extended.<control>`` lists the steps 1 .. K (its first
        entry is step 1), each a list over the grid states of interval lists."""
        iv = lambda a: np.asarray(a, dtype=float).tolist()
        return {
            "format": FORMAT,
            "model": self.model, "target": iv(self.target), "limits": _jsonable(self.limits),
            "tol": self.tol, "grid": iv(self.grid), "C": [iv(c) for c in self.C],
            "C_inf": iv(self.C_inf), "converged_at": self.converged_at.as_dict(),
            "control_names": list(self.control_names),
            "extended": {k: [[iv(e) for e in step] for step in v] for k, v in self.extended.items()},
            "min_steps": np.asarray(self.min_steps).tolist(), "kernel": iv(self.kernel),
            "kernel_iterations": self.kernel_iterations, "stats": self.stats,
            "model_spec": None if self.model_spec is None else _jsonable(self.model_spec),
            "options": _jsonable_options(self.options),
            "stepreach_version": self.version,
        }

    @classmethod
    def from_json_dict(cls, d) -> "Regions":
        """A result from the document :meth:`to_json_dict` gives. Every field is checked:
        :class:`~stepreach.errors.InvalidFile` (a ValueError) names the first one that is
        missing or wrong."""
        return _from_doc(cls, d)

    def save(self, path) -> None:
        """Write to ``path`` atomically (temporary file, then rename): a name ending in
        ``.json`` as JSON, in ``.npz`` as a numpy archive holding the same JSON document (either
        case); other names are refused. A symlink is written through to its target; a path that
        is not a regular file (a folder, a device) is refused."""
        fmt = output_format(path)
        try:
            text = json.dumps(self.to_json_dict(), allow_nan=False)
        except ValueError as e:
            raise InvalidArgument(f"cannot save a result holding NaN or inf values: {e}") from None
        if fmt == "json":
            atomic_write(path, lambda f: f.write(text.encode()))
        else:
            atomic_write(path, lambda f: np.savez_compressed(f, regions_json=np.array(text)))

    @classmethod
    def load(cls, path, max_bytes: int = 1 << 32) -> "Regions":
        """Read a file written by :meth:`save` (JSON or npz, told apart by content). A file that
        is not a valid result raises :class:`~stepreach.errors.InvalidFile` (a ValueError)
        naming what is wrong; sizes are checked against the file before anything large is
        allocated, and files over ``max_bytes`` (of JSON text) are refused."""
        max_bytes = _int_arg("max_bytes", max_bytes, 1, 1 << 40)
        path = os.fspath(path)
        with open(path, "rb") as f:
            head = f.read(4)
        if head[:2] == b"PK":
            text = read_npz_text(path, "regions_json", max_bytes)
        else:
            try:
                text = read_limited(path, max_bytes).decode("utf-8")
            except UnicodeDecodeError as e:
                raise InvalidFile(f"not UTF-8 JSON: {e}") from None
        return cls.from_json_dict(_parse_json(text))


FORMAT = "stepreach.regions/1"


def output_format(path, name: str = "path") -> str:
    """'json' or 'npz' by the extension of ``path`` (either case); anything else is refused."""
    try:
        p = os.fspath(path)
    except TypeError:
        raise InvalidArgument(f"{name} must be a file name, got {path!r}") from None
    ext = os.path.splitext(os.fsdecode(p))[1].lower()
    if ext not in (".json", ".npz"):
        raise InvalidArgument(f"{name} must end in .json or .npz (either case), got {p!r}")
    return ext[1:]


def _jsonable(d):
    return {k: (None if isinstance(v, float) and math.isinf(v) and v > 0 else v)
            for k, v in d.items()}


def _jsonable_options(o):
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in o.items()}


def _unjson(d):
    return {k: (math.inf if v is None else v) for k, v in d.items()}


# ---- reading and checking a saved document ----
def _parse_json(text: str):
    def constant(name):
        raise InvalidFile(f"JSON holds {name}: not valid JSON (stepreach writes null for inf)")

    try:
        return json.loads(text, parse_constant=constant)
    except InvalidFile:
        raise
    except RecursionError:
        raise InvalidFile("JSON nested too deeply") from None
    except ValueError as e:  # JSONDecodeError, too many digits
        raise InvalidFile(f"not valid JSON: {e}") from None


def _bad(where, msg):
    raise InvalidFile(f"{where}: {msg}")


def _short(v) -> str:
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


def _num(v, where, lo=-math.inf, hi=math.inf, none=None) -> float:
    if v is None and none is not None:
        return none
    if type(v) not in (int, float):
        _bad(where, f"must be a number, got {_short(v)}")
    try:
        x = float(v)
    except OverflowError:
        _bad(where, f"must be in [{lo:g}, {hi:g}], got a {len(str(v))}-digit number")
    if not lo <= x <= hi:
        _bad(where, f"must be in [{lo:g}, {hi:g}], got {_short(v)}")
    return x


def _int(v, where, lo, hi, none_ok=False):
    if v is None and none_ok:
        return None
    if type(v) is not int or not lo <= v <= hi:
        _bad(where, f"must be an int in [{lo}, {hi}]" + (" or null" if none_ok else "")
             + f", got {_short(v)}")
    return v


def _str(v, where):
    if type(v) is not str or not 0 < len(v) <= 200:
        _bad(where, f"must be a non-empty string, got {_short(v)}")
    return v


def _dict(v, where):
    if type(v) is not dict:
        _bad(where, f"must be an object, got {type(v).__name__}")
    return v


def _list(v, where, n=None):
    if type(v) is not list:
        _bad(where, f"must be a list, got {type(v).__name__}")
    if n is not None and len(v) != n:
        _bad(where, f"must have {n} entries, got {len(v)}")
    return v


def _get(d, key, where):
    if key not in d:
        _bad(f"{where}{key}", "missing")
    return d[key]


def _ivs(v, where, ordered=True, nonempty=False) -> np.ndarray:
    """A list of [lo, hi] pairs of finite numbers with lo <= hi (``ordered``: sorted by lo)."""
    if type(v) is not list:
        _bad(where, f"must be a list of [lo, hi] pairs, got {type(v).__name__}")
    if nonempty and not v:
        _bad(where, "must hold at least one [lo, hi] pair")
    out = np.empty((len(v), 2))
    prev = -math.inf
    for k, p in enumerate(v):
        if type(p) is not list or len(p) != 2 or type(p[0]) not in (int, float) or \
                type(p[1]) not in (int, float):
            _bad(f"{where}[{k}]", f"must be a [lo, hi] pair of numbers, got {_short(p)}")
        try:
            a, b = float(p[0]), float(p[1])
        except OverflowError:
            _bad(f"{where}[{k}]", "numbers must be finite")
        if not (math.isfinite(a) and math.isfinite(b)):
            _bad(f"{where}[{k}]", f"numbers must be finite, got {_short(p)}")
        if a > b:
            _bad(f"{where}[{k}]", f"lo must be <= hi (a reversed interval), got {_short(p)}")
        if ordered and a < prev:
            _bad(f"{where}[{k}]", "intervals must be sorted by their lower ends")
        prev = a
        out[k] = a, b
    return out


_LIMITS = ("p_max", "t_min", "x_min", "x_max")
_OPTIONS = ("grid", "max_steps", "tol", "state", "scan", "kernel", "kernel_max_steps", "path")


def _from_doc(cls, d) -> Regions:
    _dict(d, "document")
    if "format" in d and d["format"] != FORMAT:
        _bad("format", f"must be {FORMAT!r}, got {_short(d['format'])}")
    model = _str(_get(d, "model", ""), "model")
    names = d.get("control_names", ["x_st", "p"])
    _list(names, "control_names", 2)
    names = (_str(names[0], "control_names[0]"), _str(names[1], "control_names[1]"))
    why = _control_names_problem(names)
    if why:
        _bad("control_names", f"must be two different identifiers: {why}")
    target = _ivs(_get(d, "target", ""), "target", ordered=False, nonempty=True)
    lim = _dict(_get(d, "limits", ""), "limits")
    extra = sorted(set(lim) - set(_LIMITS))
    if extra:
        _bad("limits", f"unknown keys {extra}; allowed {list(_LIMITS)}")
    limits = {"p_max": _num(_get(lim, "p_max", "limits."), "limits.p_max", 0.0, math.inf,
                            none=math.inf),
              "t_min": _num(_get(lim, "t_min", "limits."), "limits.t_min", 0.0, 1e300),
              "x_min": _num(_get(lim, "x_min", "limits."), "limits.x_min", 0.0, 2.0),
              "x_max": _num(_get(lim, "x_max", "limits."), "limits.x_max", 0.0, 2.0)}
    tol = _num(_get(d, "tol", ""), "tol", 1e-11, 1e-2)
    grid_l = _list(_get(d, "grid", ""), "grid")
    if len(grid_l) < 2:
        _bad("grid", f"must hold at least 2 states, got {len(grid_l)}")
    grid = np.array([_num(v, f"grid[{i}]", -1e6, 1e6) for i, v in enumerate(grid_l)])
    if np.any(np.diff(grid) < 0):
        _bad("grid", "states must be in increasing order")
    N = grid.size
    C_l = _list(_get(d, "C", ""), "C")
    if not C_l:
        _bad("C", "must hold at least C_0 (the target)")
    C = [_ivs(c, f"C[{n}]") for n, c in enumerate(C_l)]
    K = len(C) - 1
    C_inf = _ivs(_get(d, "C_inf", ""), "C_inf")
    conv = _dict(_get(d, "converged_at", ""), "converged_at")
    if set(conv) != {"C", *names}:
        _bad("converged_at", f"must have the keys {['C', *names]}, got {sorted(conv)}")
    converged_at = Convergence.of(names, **{k: _int(conv[k], f"converged_at.{k}", 0, K,
                                                    none_ok=True) for k in ("C", *names)})
    ext = _dict(_get(d, "extended", ""), "extended")
    for k in names:
        _get(ext, k, "extended.")
    extra = sorted(set(ext) - set(names))
    if extra:
        _bad("extended", f"unknown controls {extra}; the controls are {list(names)}")
    extended = {}
    for k in names:
        steps = _list(ext[k], f"extended.{k}", K)
        extended[k] = [[_ivs(e, f"extended.{k}[{n}][{i}]")
                        for i, e in enumerate(_list(step, f"extended.{k}[{n}]", N))]
                       for n, step in enumerate(steps)]
    ms = _list(_get(d, "min_steps", ""), "min_steps", N)
    min_steps = np.array([_int(v, f"min_steps[{i}]", -1, K) for i, v in enumerate(ms)],
                         dtype=np.int32)
    kernel = _ivs(_get(d, "kernel", ""), "kernel")
    kit = _int(_get(d, "kernel_iterations", ""), "kernel_iterations", 0, 10**6, none_ok=True)
    stats = _dict(d.get("stats", {}), "stats")
    stats = {_str(k, "stats"): _int(v, f"stats.{k}", 0, 2**63 - 1) for k, v in stats.items()}
    spec = d.get("model_spec")
    if spec is not None:
        _dict(spec, "model_spec")
        if spec.get("model") != model:
            _bad("model_spec.model", f"must be the result's model {model!r}, got "
                                     f"{_short(spec.get('model'))}")
        for k, v in spec.items():
            _str(k, "model_spec")
            if k == "params":
                for i, x in enumerate(_list(v, "model_spec.params")):
                    _num(x, f"model_spec.params[{i}]", -1e300, 1e300)
            elif type(v) is not str and v is not None:
                _num(v, f"model_spec.{k}", -1e300, 1e300)
        spec = {k: (math.inf if v is None else v) for k, v in spec.items()}
    opts = _dict(d.get("options", {}), "options")
    extra = sorted(set(opts) - set(_OPTIONS))
    if extra:
        _bad("options", f"unknown keys {extra}; allowed {list(_OPTIONS)}")
    options = {}
    for k, v in opts.items():
        w = f"options.{k}"
        if k in ("grid",):
            options[k] = _int(v, w, 2, 1_000_000)
        elif k in ("max_steps", "kernel_max_steps"):
            options[k] = _int(v, w, 1, 1000)
        elif k == "tol":
            options[k] = _num(v, w, 1e-11, 1e-2)
        elif k == "state":
            _list(v, w, 2)
            options[k] = (_num(v[0], w + "[0]", -1e6, 1e6), _num(v[1], w + "[1]", -1e6, 1e6))
        elif k == "scan":
            _list(v, w, 2)
            options[k] = (_int(v[0], w + "[0]", 3, 1000), _int(v[1], w + "[1]", 3, 1000))
        elif k == "kernel":
            if type(v) is not bool:
                _bad(w, f"must be true or false, got {_short(v)}")
            options[k] = v
        else:  # path
            options[k] = _str(v, w)
    version = d.get("stepreach_version")
    if version is not None:
        _str(version, "stepreach_version")
    return cls(model=model, target=target, limits=limits, tol=tol, grid=grid, C=C,
               C_inf=C_inf, converged_at=converged_at, extended=extended, min_steps=min_steps,
               kernel=kernel, kernel_iterations=kit, stats=stats, control_names=names,
               model_spec=spec, options=options, version=version)


def _target_array(target) -> np.ndarray:
    t = _float_array("target", target)
    if t.ndim == 0:
        t = np.array([[float(t), float(t)]])
    elif t.ndim == 1 and t.size == 2:
        t = t.reshape(1, 2)
    if t.ndim != 2 or t.shape[1] != 2 or t.shape[0] == 0:
        raise InvalidArgument("target must be a number (a point), a (lo, hi) pair or a list of "
                              f"(lo, hi) intervals, got shape {np.shape(t)}")
    return np.ascontiguousarray(t)


def _path_arg(path) -> int:
    if path not in ("auto", "generic"):
        raise InvalidArgument(f"path must be 'auto' or 'generic', got {path!r}")
    return 0 if path == "auto" else 1


def _scan_arg(scan):
    """(M0, M1) from an int or a pair of ints (integral floats taken)."""
    vals = (scan, scan) if not isinstance(scan, (tuple, list, np.ndarray)) else tuple(scan)
    if len(vals) != 2:
        raise InvalidArgument(f"scan must be an int in [3, 1000] or a pair of them, got {scan!r}")
    out = []
    for v in vals:
        if isinstance(v, (float, np.floating)) and math.isfinite(v) and float(v).is_integer():
            v = int(v)
        try:
            out.append(_int_arg("scan", v, 3, 1000))
        except InvalidArgument:
            raise InvalidArgument(f"scan must be ints in [3, 1000], got {scan!r}") from None
    return out


def _state_arg(model, state):
    """(lo, hi) of the state interval; each end checked against the model's state range, the
    message reporting the value given."""
    try:
        lo, hi = state
    except (TypeError, ValueError):
        raise InvalidArgument(f"state must be a (lo, hi) pair of numbers, got {_short(state)}") from None
    lo, hi = _float("state[0]", lo), _float("state[1]", hi)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InvalidArgument(f"state must be a finite interval (state_lo, state_hi) with "
                              f"state_lo < state_hi, got {_short(state)}")
    try:
        model.control_bounds(np.array([lo, hi]) if model.nq == 1 else np.array([[lo], [hi]]))
    except InvalidArgument as e:
        msg = re.sub(r"^at index \d+: ", "", str(e))
        raise InvalidArgument(f"state={state!r} is outside model {model.name!r}'s states: "
                              f"{msg}") from None
    except StepreachError:
        pass  # not a range problem: the engine reports it
    return lo, hi


def compute_regions(model: Model, target, grid: int = 200, max_steps: int = 20,
                    tol: float = 1e-9, threads: int = 1, state=(0.0, 1.0), scan=(32, 32),
                    kernel: bool = True,
                    kernel_max_steps: int = 50, progress: bool | None = None,
                    path: str = "auto") -> Regions:
    """Compute the n-step controllable regions C_0..C_K of ``model`` for ``target`` (K <=
    max_steps, stopping when nothing changes beyond ``tol``), the extended regions, the
    minimum number of steps and the viability kernel; returns a :class:`Regions`.
    Non-dimensional units (m = l = g = 1): states are the model's section state (the IP's
    mid-stance rate theta0, the LIP's hip speed v0).

    ``target``: a point (float), an interval (lo, hi) or a list of intervals of the section
    state. ``grid``: N states evenly spaced over ``state`` (both ends included); region
    boundaries are refined between them to ``tol`` and do not depend on N. ``scan``: samples
    per control of the box scan that brackets the feasible pieces at each state. ``progress``:
    show progress on stderr (default: when stderr is a terminal and the run takes > 1 s).
    ``path``: "auto" evaluates the searches on the step's structure where the model declares
    it (the IP, the LIP, the leg-mass IP with the mirror law and no torque limit), "generic"
    integrates every search evaluation; both confirm every
    endpoint with a full step map and give the same regions to ``tol``.
    Ctrl-C stops the computation within about a second with KeyboardInterrupt.
    """
    run = _Run(model, target, grid=grid, max_steps=max_steps, tol=tol, threads=threads,
               state=state, scan=scan, kernel=kernel, kernel_max_steps=kernel_max_steps,
               path=path)
    return _wait([run], progress)[0]


# compute_regions' defaults of the options a _Run takes (one place: its signature)
_RUN_DEFAULTS = {k: inspect.signature(compute_regions).parameters[k].default
                 for k in ("grid", "max_steps", "tol", "threads", "state", "scan", "kernel",
                           "kernel_max_steps", "path")}


class _Run:
    """One region computation on a thread of its own (the C call releases the GIL); the
    options are those of :func:`compute_regions` (its defaults where not given), checked
    here."""

    def __init__(self, model, target, **options):
        unknown = sorted(set(options) - set(_RUN_DEFAULTS))
        if unknown:
            raise TypeError(f"unknown option(s) {', '.join(unknown)}")
        opts = {**_RUN_DEFAULTS, **options}
        grid, max_steps, tol, threads, state, scan, kernel, kernel_max_steps, path = (
            opts[k] for k in _RUN_DEFAULTS)
        if not isinstance(model, Model):
            raise InvalidArgument(f"model must be a stepreach model, got {type(model).__name__}")
        t = _target_array(target)
        o = ffi.new("sr_region_opts *")
        lib.sr_region_opts_default(o)
        o.grid = _int_arg("grid", grid, 2, 1_000_000)
        o.max_steps = _int_arg("max_steps", max_steps, 1, 1000)
        o.threads = _threads(threads)
        o.tol = _float("tol", tol)
        if model.nq == 1 and model.nu == 2:  # else the engine refuses the model itself
            o.state_lo, o.state_hi = _state_arg(model, state)
        else:
            o.state_lo, o.state_hi = (_float("state", v) for v in state)
        o.scan[0], o.scan[1] = _scan_arg(scan)
        if not (isinstance(kernel, (bool, np.bool_)) or
                (isinstance(kernel, (int, np.integer)) and int(kernel) in (0, 1))):
            raise InvalidArgument(f"kernel must be True or False, got {_short(kernel)}")
        o.kernel = 1 if kernel else 0
        o.kernel_max_steps = _int_arg("kernel_max_steps", kernel_max_steps, 1, 1000)
        o.path = _path_arg(path)
        self.model, self.t, self.o, self.path = model, t, o, path
        self.prog = ffi.new("sr_progress *")
        self.out = ffi.new("sr_regions **")
        self.status = []
        self.tbuf = ffi.from_buffer("double[]", t)
        self.thread = threading.Thread(target=self._work, name="stepreach-regions", daemon=True)
        self.thread.start()

    def _work(self):  # the error message is thread-local: read it on this thread
        st = lib.sr_regions_compute(self.model._m, self.tbuf, self.t.shape[0], self.o,
                                    self.prog, self.out)
        self.status.append((st, ffi.string(lib.sr_errmsg()).decode("utf-8", "replace")))

    def done(self) -> bool:
        return not self.thread.is_alive()

    def cancel(self) -> None:
        """Stop the computation (within about a second) and free what it made."""
        self.prog.cancel = 1
        self.thread.join()
        if self.out[0] != ffi.NULL:
            lib.sr_regions_free(self.out[0])
            self.out[0] = ffi.NULL

    def result(self) -> Regions:
        """The finished computation's :class:`Regions` (its error as an exception)."""
        self.thread.join()
        check(*self.status[0])
        o, model = self.o, self.model
        r = ffi.gc(self.out[0], lib.sr_regions_free)
        self.out[0] = ffi.NULL
        res = _collect(model, r, self.t, o)
        res.model_spec = model.spec
        res.options = dict(grid=int(o.grid), max_steps=int(o.max_steps), tol=float(o.tol),
                           state=(float(o.state_lo), float(o.state_hi)),
                           scan=(int(o.scan[0]), int(o.scan[1])), kernel=bool(o.kernel),
                           kernel_max_steps=int(o.kernel_max_steps), path=self.path)
        res.version = ffi.string(lib.sr_version()).decode()
        return res


def _wait(runs, progress=None, on_done=None) -> list:
    """Wait for ``runs`` (each a :class:`_Run`), showing progress on stderr as
    :func:`compute_regions` does; ``on_done(k, regions)`` is called as each finishes (in the
    order they finish). Ctrl-C cancels them all and raises KeyboardInterrupt. Returns their
    :class:`Regions` in the order of ``runs``."""
    show = sys.stderr.isatty() if progress is None else bool(progress)
    t0 = time.monotonic()
    shown = False
    res = [None] * len(runs)
    try:
        while any(r is None for r in res):
            for k, run in enumerate(runs):
                if res[k] is None and run.done():
                    res[k] = run.result()
                    if on_done is not None:
                        on_done(k, res[k])
            live = [r for k, r in enumerate(runs) if res[k] is None]
            if not live:
                break
            live[0].thread.join(0.1)
            if show and time.monotonic() - t0 > 1.0 and not live[0].done():
                parts = []
                for run in live:
                    p = run.prog
                    stage = ("scan", f"C_{p.step}", f"kernel K_{p.step}")[max(0, min(p.stage, 2))]
                    parts.append(f"{stage}: {p.done}/{p.total} states")
                sys.stderr.write(f"\rstepreach regions: {'; '.join(parts)}, "
                                 f"{time.monotonic() - t0:5.1f} s   ")
                sys.stderr.flush()
                shown = True
    except BaseException:
        for k, run in enumerate(runs):
            if res[k] is None:
                run.cancel()
        if shown:
            sys.stderr.write("\n")
        raise
    if shown:
        sys.stderr.write("\n")
    return res


def _intervals(ptr, count) -> np.ndarray:
    if count == 0:
        return np.zeros((0, 2))
    return np.frombuffer(ffi.buffer(ptr, 16 * count), dtype=float).reshape(count, 2).copy()


def _collect(model, r, t, o) -> Regions:
    ns = ffi.new("int *")
    check(lib.sr_regions_steps(r, ns))
    K = ns[0]
    sp, sn = ffi.new("double **"), ffi.new("size_t *")
    check(lib.sr_regions_grid(r, ffi.cast("const double **", sp), sn))
    N = sn[0]
    grid = np.frombuffer(ffi.buffer(sp[0], 8 * N), dtype=float).copy()
    ivp, cnt = ffi.new("double **"), ffi.new("size_t *")
    ivc = ffi.cast("const double **", ivp)
    C = []
    for n in range(K + 1):
        check(lib.sr_regions_C(r, n, ivc, cnt))
        C.append(_intervals(ivp[0], cnt[0]))
    names = model.control_names
    ext = {names[0]: [], names[1]: []}  # steps 1 .. K
    for n in range(1, K + 1):
        for c in range(2):
            step = []
            for i in range(N):
                check(lib.sr_regions_extended(r, n, c, i, ivc, cnt))
                step.append(_intervals(ivp[0], cnt[0]))
            ext[names[c]].append(step)
    conv = ffi.new("int[3]")
    check(lib.sr_regions_converged(r, conv))
    cv = lambda v: None if v < 0 else int(v)
    msp = ffi.new("int32_t **")
    check(lib.sr_regions_min_steps(r, ffi.cast("const int32_t **", msp)))
    ms = np.frombuffer(ffi.buffer(msp[0], 4 * N), dtype=np.int32).copy()
    it = ffi.new("int *")
    check(lib.sr_regions_kernel(r, ivc, cnt, it))
    kern = _intervals(ivp[0], cnt[0])
    ev, ep, un = ffi.new("long *"), ffi.new("long *"), ffi.new("long *")
    check(lib.sr_regions_stats(r, ev, ep, un))
    return Regions(
        model=model.name, target=t.copy(), limits=dict(model.limits), tol=float(o.tol),
        grid=grid, C=C, C_inf=C[-1].copy(),
        converged_at=Convergence.of(names, **{"C": cv(conv[0]), names[0]: cv(conv[1]),
                                               names[1]: cv(conv[2])}),
        extended={k: Steps(v) for k, v in ext.items()}, min_steps=ms, kernel=kern,
        kernel_iterations=cv(it[0]) if o.kernel else None,
        stats={"evals": int(ev[0]), "endpoints": int(ep[0]), "unconfirmed": int(un[0])},
        control_names=names)


MAX_CONTROL_STATES = 10_000_000
_MAX_SCAN_CELLS = 50_000_000  # the engine's limit on states x scan[0] x scan[1] per call


def controls(model: Model, states, target, fixed: dict | None = None, tol: float = 1e-9,
             scan: int = 32, threads: int = 1, path: str = "auto", state=(0.0, 1.0)) -> dict:
    """Feasible controls of one step from each of ``states`` into ``target``.

    Without ``fixed``: {control name: list of (k, 2) interval arrays}, for each state the
    values of that control for which some value of the other gives a viable step landing in
    the target (the extended regions at arbitrary states). With ``fixed={name: values}``
    (one value, or one per state): the feasible values of the other control while ``name`` is
    held at its value, as {other name: list of interval arrays}. Endpoints are refined to
    ``tol``. ``state``: the state interval (lo, hi) the target must lie in, as in
    :func:`compute_regions` (e.g. ``(0, 1.5)`` for a leg-mass model's faster states).
    Ctrl-C stops the computation within about a second with KeyboardInterrupt (the states
    are computed in chunks; the results do not depend on them).
    """
    if not isinstance(model, Model):
        raise InvalidArgument(f"model must be a stepreach model, got {type(model).__name__}")
    s = np.ascontiguousarray(np.atleast_1d(_float_array("states", states)).ravel())
    if not 1 <= s.size <= MAX_CONTROL_STATES:
        raise InvalidArgument(f"states must hold 1 to {MAX_CONTROL_STATES} values, got {s.size}")
    n = s.size
    t = _target_array(target)
    names = model.control_names
    fc = -1
    fixed_arr = None
    if fixed is not None and not (isinstance(fixed, dict) and not fixed):  # {}: nothing fixed
        if not isinstance(fixed, dict) or len(fixed) != 1 or next(iter(fixed)) not in names:
            got = list(fixed) if isinstance(fixed, dict) else fixed
            raise InvalidArgument(f"fixed must be a dict naming one control of {names}, got "
                                  f"{got!r}")
        name, vals = next(iter(fixed.items()))
        fc = names.index(name)
        v = _float_array(f"fixed[{name!r}]", vals)
        if v.size == 1:
            v = np.full(n, float(v.ravel()[0]))
        elif v.size != n or v.ndim != 1 and v.shape != np.shape(states):
            raise InvalidArgument(f"fixed[{name!r}] must be one value or one per state ({n} "
                                  f"values), got shape {v.shape}")
        fixed_arr = np.ascontiguousarray(v.ravel())
    o = ffi.new("sr_region_opts *")
    lib.sr_region_opts_default(o)
    o.tol = _float("tol", tol)
    o.threads = _threads(threads)
    o.scan[0] = o.scan[1] = _int_arg("scan", scan, 3, 1000)
    o.path = _path_arg(path)
    if model.nq == 1 and model.nu == 2:
        o.state_lo, o.state_hi = _state_arg(model, state)
    res = {names[c]: [None] * n for c in range(2) if c != fc}
    tbuf = ffi.from_buffer("double[]", t)
    ivp, cnt = ffi.new("double **"), ffi.new("size_t *")
    ivc = ffi.cast("const double **", ivp)

    def run(i, j):  # states i..j-1: each is computed on its own, chunks change nothing
        out = ffi.new("sr_regions **")
        fv = ffi.NULL if fixed_arr is None else ffi.from_buffer("double[]", fixed_arr[i:j])
        try:
            check(lib.sr_controls_compute(model._m, j - i, ffi.from_buffer("double[]", s[i:j]),
                                          fc, fv, tbuf, t.shape[0], o, out))
        except InvalidArgument as e:
            msg = re.sub(r"(states|fixed)\[(\d+)\]",
                         lambda m: f"{m.group(1)}[{int(m.group(2)) + i}]", str(e), count=1)
            raise InvalidArgument(msg) from None
        r = ffi.gc(out[0], lib.sr_regions_free)
        for c in range(2):
            if c == fc:
                continue
            lst = res[names[c]]
            for k in range(j - i):
                check(lib.sr_regions_extended(r, 1, c, k, ivc, cnt))
                lst[i + k] = _intervals(ivp[0], cnt[0])

    cells = (1 if fc == 0 else o.scan[0]) * (1 if fc == 1 else o.scan[1])
    _chunks.run_chunked(n, o.threads, run, first=2 * o.threads, target=_chunks.CONTROLS_SECONDS,
                        max_chunk=max(1, _MAX_SCAN_CELLS // cells // 2))
    return res
