"""The file format of a :class:`~stepreach.Regions` result: one JSON document (``FORMAT``),
written as a .json file or inside a .npz numpy archive, and the checks a document passes when
it is read: every field on its own (type, range, shape) and the fields against each other
(limits and controls against the model ``model_spec`` makes, every set against the state
interval ``options.state`` and each extended region against the control box of its state;
every end's witness at its end, in ``extended_ends`` and ``set_ends``).
A file that fails raises :class:`~stepreach.errors.InvalidFile` naming the field.

Reading: only a regular file is read (a folder, a device, a FIFO is refused before it is
opened); a file or JSON text over ``max_bytes`` (default ``MAX_BYTES`` = 256 MiB: some 20
million interval ends, several GB once parsed) is refused before it is read.
Non-dimensional units (m = l = g = 1).
"""

from __future__ import annotations

import json
import math
import os
import re

import numpy as np

from . import options as _opts
from ._io import atomic_write, open_regular, read_limited, read_npz_text
from .errors import InvalidArgument, InvalidFile, StepreachError, short_repr
from .models import Model
from .results import END_KINDS, Convergence, Ends, SetEnds, control_names_problem

FORMAT = "stepreach.regions/1"
MAX_BYTES = 256 << 20
_MAX_BYTES_LIMIT = 1 << 40  # the largest max_bytes taken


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
    return {
        k: (None if isinstance(v, float) and math.isinf(v) and v > 0 else v) for k, v in d.items()
    }


def _jsonable_options(o):
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in o.items()}


def to_document(r) -> dict:
    """The JSON document of the result ``r`` (see :meth:`Regions.to_json_dict`)."""
    iv = lambda a: np.asarray(a, dtype=float).tolist()
    return {
        "format": FORMAT,
        "model": r.model,
        "target": iv(r.target),
        "limits": _jsonable(r.limits),
        "tol": r.tol,
        "grid": iv(r.grid),
        "C": [iv(c) for c in r.C],
        "C_inf": iv(r.C_inf),
        "converged_at": r.converged_at.as_dict(),
        "control_names": list(r.control_names),
        "extended": {k: [[iv(e) for e in step] for step in v] for k, v in r.extended.items()},
        "extended_ends": {
            k: [[iv(e) for e in step] for step in v] for k, v in r.extended_ends.items()
        },
        "set_ends": _set_ends_document(r.set_ends),
        "min_steps": np.asarray(r.min_steps).tolist(),
        "kernel": iv(r.kernel),
        "kernel_iterations": r.kernel_iterations,
        "stats": r.stats,
        "model_spec": None if r.model_spec is None else _jsonable(r.model_spec),
        "options": _jsonable_options(r.options),
        "stepreach_version": r.version,
    }


def _ends_document(e: Ends) -> list:
    """One set's ends: per interval [lower, upper], each end its witness [state, controls...]
    or the name of what it is ("bound", "target", "none")."""
    return [
        [
            np.asarray(e.witness[k, side], dtype=float).tolist()
            if e.kind[k, side] == "witness"
            else str(e.kind[k, side])
            for side in (0, 1)
        ]
        for k in range(len(e.kind))
    ]


def _set_ends_document(se) -> dict:
    if se is None:
        return {}
    kp = se.kernel_previous
    return {
        "C": [_ends_document(e) for e in se.C],
        "kernel": None if se.kernel is None else _ends_document(se.kernel),
        "kernel_previous": None if kp is None else np.asarray(kp, dtype=float).tolist(),
    }


def save(r, path) -> None:
    """Write the result ``r`` to ``path`` (see :meth:`Regions.save`)."""
    fmt = output_format(path)
    try:
        text = json.dumps(to_document(r), allow_nan=False)
    except ValueError as e:
        raise InvalidArgument(f"cannot save a result holding NaN or inf values: {e}") from None
    if fmt == "json":
        atomic_write(path, lambda f: f.write(text.encode()))
    else:
        atomic_write(path, lambda f: np.savez_compressed(f, regions_json=np.array(text)))


def load(cls, path, max_bytes: int | None = None):
    """The result (a ``cls``) in the file ``path`` (see :meth:`Regions.load`)."""
    if max_bytes is None:
        max_bytes = MAX_BYTES
    elif (
        isinstance(max_bytes, (bool, np.bool_))
        or not isinstance(max_bytes, (int, np.integer))
        or not 1 <= max_bytes <= _MAX_BYTES_LIMIT
    ):
        raise InvalidArgument(
            f"max_bytes must be an int in [1, {_MAX_BYTES_LIMIT}], got {max_bytes!r}"
        )
    path = os.fspath(path)
    npz_name = os.path.splitext(os.fsdecode(path))[1].lower() == ".npz"
    with open_regular(path) as f:
        head = f.read(4)
        if npz_name or head[:2] == b"PK":
            if head[:2] != b"PK":
                what = "empty" if not head else "not a zip archive"
                raise InvalidFile(f"{path!r}: not a valid .npz archive (the file is {what})")
            text = read_npz_text(f, "regions_json", max_bytes)
        else:
            try:
                text = read_limited(f, max_bytes).decode("utf-8")
            except UnicodeDecodeError as e:
                raise InvalidFile(f"not UTF-8 JSON: {e}") from None
    return from_document(cls, parse_json(text))


# ---- reading and checking a saved document ----
def parse_json(text: str):
    """The JSON value of ``text`` (NaN and Infinity refused), or InvalidFile."""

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


def _num(v, where, lo=-math.inf, hi=math.inf, none=None) -> float:
    if v is None and none is not None:
        return none
    if type(v) not in (int, float):
        _bad(where, f"must be a number, got {short_repr(v)}")
    try:
        x = float(v)
    except OverflowError:
        _bad(where, f"must be in [{lo:g}, {hi:g}], got a {len(str(v))}-digit number")
    if not lo <= x <= hi:
        _bad(where, f"must be in [{lo:g}, {hi:g}], got {short_repr(v)}")
    return x


def _int(v, where, lo, hi, none_ok=False):
    if v is None and none_ok:
        return None
    if type(v) is not int or not lo <= v <= hi:
        _bad(
            where,
            f"must be an int in [{lo}, {hi}]"
            + (" or null" if none_ok else "")
            + f", got {short_repr(v)}",
        )
    return v


def _str(v, where):
    if type(v) is not str or not 0 < len(v) <= 200:
        _bad(where, f"must be a non-empty string, got {short_repr(v)}")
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
        if (
            type(p) is not list
            or len(p) != 2
            or type(p[0]) not in (int, float)
            or type(p[1]) not in (int, float)
        ):
            _bad(f"{where}[{k}]", f"must be a [lo, hi] pair of numbers, got {short_repr(p)}")
        try:
            a, b = float(p[0]), float(p[1])
        except OverflowError:
            _bad(f"{where}[{k}]", "numbers must be finite")
        if not (math.isfinite(a) and math.isfinite(b)):
            _bad(f"{where}[{k}]", f"numbers must be finite, got {short_repr(p)}")
        if a > b:
            _bad(f"{where}[{k}]", f"lo must be <= hi (a reversed interval), got {short_repr(p)}")
        if ordered and a < prev:
            _bad(f"{where}[{k}]", "intervals must be sorted by their lower ends")
        prev = a
        out[k] = a, b
    return out


_LIMITS = ("p_max", "t_min", "x_min", "x_max")
_OPTIONS = ("grid", "max_steps", "tol", "state", "scan", "kernel", "kernel_max_steps", "path")


_LIMITS = ("p_max", "t_min", "x_min", "x_max")
_OPTIONS = ("grid", "max_steps", "tol", "state", "scan", "kernel", "kernel_max_steps", "path")


def from_document(cls, d):
    """The result (a ``cls``) a parsed JSON document describes, every field checked on its
    own and against the others; InvalidFile names the first field that is wrong."""
    _dict(d, "document")
    if "format" in d and d["format"] != FORMAT:
        _bad("format", f"must be {FORMAT!r}, got {short_repr(d['format'])}")
    model = _str(_get(d, "model", ""), "model")
    names = d.get("control_names", ["x_st", "p"])
    _list(names, "control_names")
    if len(names) not in (1, 2):
        _bad("control_names", f"must have 1 or 2 entries (the model's controls), got {len(names)}")
    names = tuple(_str(v, f"control_names[{c}]") for c, v in enumerate(names))
    why = control_names_problem(names)
    if why:
        _bad("control_names", f"must be different identifiers: {why}")
    target = _ivs(_get(d, "target", ""), "target", ordered=False, nonempty=True)
    lim = _dict(_get(d, "limits", ""), "limits")
    extra = sorted(set(lim) - set(_LIMITS))
    if extra:
        _bad("limits", f"unknown keys {extra}; allowed {list(_LIMITS)}")
    limits = {
        "p_max": _num(_get(lim, "p_max", "limits."), "limits.p_max", 0.0, math.inf, none=math.inf),
        "t_min": _num(_get(lim, "t_min", "limits."), "limits.t_min", 0.0, 1e300),
        "x_min": _num(_get(lim, "x_min", "limits."), "limits.x_min", 0.0, 2.0),
        "x_max": _num(_get(lim, "x_max", "limits."), "limits.x_max", 0.0, 2.0),
    }
    tol = _num(_get(d, "tol", ""), "tol", *_opts.bounds("tol"))
    state_range = (_opts.bounds("state_lo")[0], _opts.bounds("state_hi")[1])
    grid_l = _list(_get(d, "grid", ""), "grid")
    if len(grid_l) < _opts.bounds("grid")[0]:
        _bad("grid", f"must hold at least {_opts.bounds('grid')[0]} states, got {len(grid_l)}")
    grid = np.array([_num(v, f"grid[{i}]", *state_range) for i, v in enumerate(grid_l)])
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
    converged_at = Convergence.of(
        names, **{k: _int(conv[k], f"converged_at.{k}", 0, K, none_ok=True) for k in ("C", *names)}
    )
    ext = _dict(_get(d, "extended", ""), "extended")
    for k in names:
        _get(ext, k, "extended.")
    extra = sorted(set(ext) - set(names))
    if extra:
        _bad("extended", f"unknown controls {extra}; the controls are {list(names)}")
    extended = {}
    for k in names:
        steps = _list(ext[k], f"extended.{k}", K)
        extended[k] = [
            [
                _ivs(e, f"extended.{k}[{n}][{i}]")
                for i, e in enumerate(_list(step, f"extended.{k}[{n}]", N))
            ]
            for n, step in enumerate(steps)
        ]
    ms = _list(_get(d, "min_steps", ""), "min_steps", N)
    min_steps = np.array(
        [_int(v, f"min_steps[{i}]", -1, K) for i, v in enumerate(ms)], dtype=np.int32
    )
    kernel = _ivs(_get(d, "kernel", ""), "kernel")
    kit = _int(_get(d, "kernel_iterations", ""), "kernel_iterations", 0, 10**6, none_ok=True)
    stats = _dict(d.get("stats", {}), "stats")
    stats = {_str(k, "stats"): _int(v, f"stats.{k}", 0, 2**63 - 1) for k, v in stats.items()}
    spec = d.get("model_spec")
    if spec is not None:
        _dict(spec, "model_spec")
        if spec.get("model") != model:
            _bad(
                "model_spec.model",
                f"must be the result's model {model!r}, got {short_repr(spec.get('model'))}",
            )
        for k, v in spec.items():
            _str(k, "model_spec")
            if k == "params":
                for i, x in enumerate(_list(v, "model_spec.params")):
                    _num(x, f"model_spec.params[{i}]", -1e300, 1e300)
            elif type(v) is not str and v is not None:
                _num(v, f"model_spec.{k}", -1e300, 1e300)
        spec = {k: (math.inf if v is None else v) for k, v in spec.items()}
    options = _options(_dict(d.get("options", {}), "options"))
    version = d.get("stepreach_version")
    if version is not None:
        _str(version, "stepreach_version")

    # the fields against each other
    if spec is not None:
        _check_model(_rebuild(spec), model, names, limits)
    _check_options(options, N, tol, K, kit)
    if "state" in options:
        _check_sets(options["state"], tol, target, grid, C, C_inf, kernel)
    if spec is not None and "state" in options:
        _check_controls(_rebuild(spec), names, grid, extended, tol)
    extended_ends = _extended_ends(d.get("extended_ends", {}), names, extended)
    state = options.get("state", (float(grid[0]), float(grid[-1])))
    set_ends = _set_ends(d.get("set_ends", {}), len(names), C, kernel, state, tol, options)
    return cls(
        model=model,
        target=target,
        limits=limits,
        tol=tol,
        grid=grid,
        C=C,
        C_inf=C_inf,
        converged_at=converged_at,
        extended=extended,
        extended_ends=extended_ends,
        set_ends=set_ends,
        min_steps=min_steps,
        kernel=kernel,
        kernel_iterations=kit,
        stats=stats,
        control_names=names,
        model_spec=spec,
        options=options,
        version=version,
    )


def _extended_ends(doc, names, extended) -> dict:
    """The witnesses of the extended regions' ends (Regions.extended_ends): none ({}), or one
    [[controls at the lower end], [controls at the upper end]] per interval of every extended
    set, each with the end's own value of its control."""
    _dict(doc, "extended_ends")
    if not doc:
        return {}
    if set(doc) != set(names):
        _bad("extended_ends", f"must have the keys {list(names)}, got {sorted(doc)}")
    out = {}
    for c, k in enumerate(names):
        steps = _list(doc[k], f"extended_ends.{k}", len(extended[k]))
        out[k] = []
        for n, step in enumerate(steps):
            ivs = extended[k][n]
            rows = _list(step, f"extended_ends.{k}[{n}]", len(ivs))
            out[k].append(
                [
                    _end_pairs(e, f"extended_ends.{k}[{n}][{i}]", ivs[i], c, len(names))
                    for i, e in enumerate(rows)
                ]
            )
    return out


def _set_ends(doc, nu, C, kernel, state, tol, options):
    """The witnesses of the ends of every C_n and of the kernel (Regions.set_ends): none
    ({}: None), or {"C": one list per C_n, "kernel": one list or null, "kernel_previous":
    intervals or null}, each list holding per interval [lower end, upper end]."""
    _dict(doc, "set_ends")
    if not doc:
        return None
    keys = {"C", "kernel", "kernel_previous"}
    if set(doc) != keys:
        _bad("set_ends", f"must have the keys {sorted(keys)}, got {sorted(doc)}")
    steps = _list(doc["C"], "set_ends.C", len(C))
    ends = [
        _ends(e, f"set_ends.C[{n}]", C[n], nu, state, C[0], n == 0) for n, e in enumerate(steps)
    ]
    kd, kp = doc["kernel"], doc["kernel_previous"]
    if (kd is None) != (kp is None):
        _bad("set_ends", "kernel and kernel_previous must both be null or both be given")
    if kd is not None and options.get("kernel") is False:
        _bad("set_ends.kernel", "must be null when options.kernel is false")
    k_ends = k_prev = None
    if kd is not None:
        k_ends = _ends(kd, "set_ends.kernel", kernel, nu, state, C[0], False)
        k_prev = _ivs(kp, "set_ends.kernel_previous")
        for k, (a, b) in enumerate(kernel):
            if not np.any((k_prev[:, 0] <= a + tol) & (k_prev[:, 1] >= b - tol)):
                _bad(
                    "set_ends.kernel_previous",
                    f"must hold the kernel (its previous iterate holds it), but not kernel[{k}] "
                    f"= [{a!r}, {b!r}]",
                )
    return SetEnds(ends, k_ends, k_prev)


def _ends(v, where, ivs, nu, state, target, is_target) -> Ends:
    """One set's ends: per interval of ivs [lower, upper], each a witness [the end, nu
    controls] (finite) or what the end is: "bound" (the state interval's bound of its side),
    "target" (an end of the target on its side; every end of C_0) or "none"."""
    _list(v, where, len(ivs))
    w = np.full((len(ivs), 2, 1 + nu), np.nan)
    kind = np.full((len(ivs), 2), "none", dtype="<U7")
    for k, pair in enumerate(v):
        _list(pair, f"{where}[{k}]", 2)
        for side, e in enumerate(pair):
            at, end = f"{where}[{k}][{side}]", float(ivs[k, side])
            if is_target and e != "target":
                _bad(at, f'must be "target" (C_0 is the target), got {short_repr(e)}')
            if type(e) is str:
                if e not in END_KINDS[1:]:
                    _bad(at, f"must be a witness or one of {list(END_KINDS[1:])}, got {e!r}")
                if e == "bound" and end != state[side]:
                    _bad(at, f"is no end of the state interval {list(state)} on its side: {end!r}")
                if e == "target" and end not in target[:, side]:
                    _bad(at, f"is no end of the target on its side: {end!r}")
                kind[k, side] = e
                continue
            _list(e, at, 1 + nu)
            x = np.array([_num(q, f"{at}[{j}]") for j, q in enumerate(e)])
            if x[0] != end:
                _bad(at, f"the witness's state must be the end {end!r}, got {x[0]!r}")
            w[k, side], kind[k, side] = x, "witness"
    return Ends(w, kind)


def _has_bool(v) -> bool:
    """Whether nested lists (or an array) v hold a boolean."""
    if isinstance(v, np.ndarray):
        return v.dtype == bool or (v.dtype == object and any(map(_has_bool, v.ravel())))
    if isinstance(v, (list, tuple)):
        return any(map(_has_bool, v))
    return isinstance(v, (bool, np.bool_))


def _end_pairs(v, where, iv, c, nu) -> np.ndarray:
    """One extended set's witnesses: (k, 2, nu) finite numbers whose control c is the end."""
    a = np.array(_list(v, where, len(iv)), dtype=object)
    if not len(iv):
        return np.zeros((0, 2, nu))
    if _has_bool(v):  # numpy would take true as 1.0
        _bad(where, "must hold numbers, not true or false")
    try:
        u = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        _bad(where, f"must be a list of [[{nu} numbers], [{nu} numbers]] per interval")
    if u.shape != (len(iv), 2, nu) or a.shape[:1] != (len(iv),):
        _bad(where, f"must have shape ({len(iv)}, 2, {nu}), got {u.shape}")
    if not np.all(np.isfinite(u)):
        _bad(where, "numbers must be finite")
    if not np.array_equal(u[:, :, c], iv):
        _bad(where, "each witness must have its interval's end as the value of its control")
    return u


def _options(opts) -> dict:
    extra = sorted(set(opts) - set(_OPTIONS))
    if extra:
        _bad("options", f"unknown keys {extra}; allowed {list(_OPTIONS)}")
    options = {}
    for k, v in opts.items():
        w = f"options.{k}"
        if k in ("grid", "max_steps", "kernel_max_steps"):
            options[k] = _int(v, w, *_opts.bounds(k))
        elif k == "tol":
            options[k] = _num(v, w, *_opts.bounds("tol"))
        elif k == "state":
            _list(v, w, 2)
            lo = _num(v[0], w + "[0]", *_opts.bounds("state_lo"))
            hi = _num(v[1], w + "[1]", *_opts.bounds("state_hi"))
            if not lo < hi:
                _bad(w, f"must be an interval [lo, hi] with lo < hi, got {short_repr(v)}")
            options[k] = (lo, hi)
        elif k == "scan":
            _list(v, w, _opts.OPTIONS["scan"].count)
            options[k] = tuple(_int(x, f"{w}[{i}]", *_opts.bounds("scan")) for i, x in enumerate(v))
        elif k == "kernel":
            if type(v) is not bool:
                _bad(w, f"must be true or false, got {short_repr(v)}")
            options[k] = v
        else:  # path
            if v not in _opts.PATHS:
                _bad(w, f"must be one of {list(_opts.PATHS)}, got {short_repr(v)}")
            options[k] = v
    return options


_REBUILT: dict = {}


def _rebuild(spec) -> Model:
    """The model ``spec`` makes, its constructor's refusal as InvalidFile naming the field
    ``model_spec.<argument>``."""
    key = repr(sorted(spec.items()))
    if key in _REBUILT:
        return _REBUILT[key]
    try:
        m = Model.from_spec(spec)
    except (StepreachError, TypeError, ValueError) as e:
        msg = str(e)
        hit = re.search(r"unexpected keyword argument '(\w+)'", msg)
        if hit is None:  # the first argument of the spec the message names
            found = [
                (m.start(), k)
                for k in spec
                if k != "model"
                for m in [re.search(rf"(?<![\w.]){re.escape(k)}(?!\w)", msg)]
                if m
            ]
            hit_name = min(found)[1] if found else "model"
        else:
            hit_name = hit.group(1)
        _bad(f"model_spec.{hit_name}", f"the model cannot be made from model_spec: {msg}")
    if len(_REBUILT) > 64:
        _REBUILT.clear()
    _REBUILT[key] = m
    return m


def _check_model(m: Model, model: str, names, limits) -> None:
    """The result's controls and limits are those of the model its spec makes."""
    if tuple(m.control_names) != tuple(names):
        _bad(
            "control_names",
            f"must be model {model!r}'s controls {list(m.control_names)} "
            f"(as model_spec makes it), got {list(names)}",
        )
    for k in _LIMITS:
        if limits[k] != m.limits[k]:
            want = None if math.isinf(m.limits[k]) else m.limits[k]
            _bad(
                f"limits.{k}",
                f"must be {want!r}, the value model_spec implies, got "
                f"{None if math.isinf(limits[k]) else limits[k]!r}",
            )


def _check_options(options, N, tol, K, kit) -> None:
    if "grid" in options and options["grid"] != N:
        _bad("options.grid", f"must be the number of grid states {N}, got {options['grid']}")
    if "tol" in options and options["tol"] != tol:
        _bad("options.tol", f"must be the result's tol {tol!r}, got {options['tol']!r}")
    if "max_steps" in options and K > options["max_steps"]:
        _bad("C", f"holds C_0 .. C_{K}, more steps than options.max_steps = {options['max_steps']}")
    if kit is not None and options.get("kernel") is False:
        _bad("kernel_iterations", f"must be null when options.kernel is false, got {kit}")
    if kit is not None and "kernel_max_steps" in options and kit > options["kernel_max_steps"]:
        _bad(
            "kernel_iterations",
            f"must be <= options.kernel_max_steps = {options['kernel_max_steps']}, got {kit}",
        )


def _inside(where, sets, lo, hi, slack) -> None:
    for k, (a, b) in enumerate(sets):
        if a < lo - slack or b > hi + slack:
            _bad(
                f"{where}[{k}]",
                f"must lie inside the state interval options.state = "
                f"[{lo!r}, {hi!r}], got [{a!r}, {b!r}]",
            )


def _check_sets(state, tol, target, grid, C, C_inf, kernel) -> None:
    """Every set of states inside the state interval (the target and the grid exactly, the
    refined sets to their tolerance)."""
    lo, hi = state
    _inside("target", target, lo, hi, 0.0)
    if grid[0] < lo or grid[-1] > hi:
        i = 0 if grid[0] < lo else grid.size - 1
        _bad(
            f"grid[{i}]",
            f"must lie inside the state interval options.state = [{lo!r}, {hi!r}], got {grid[i]!r}",
        )
    for n, c in enumerate(C):
        _inside(f"C[{n}]", c, lo, hi, tol)
    _inside("C_inf", C_inf, lo, hi, tol)
    _inside("kernel", kernel, lo, hi, tol)


def _check_controls(m: Model, names, grid, extended, tol) -> None:
    """Each extended region inside the control box of its grid state (the model's control
    bounds there, to the tolerance)."""
    if m.nq != 1 or m.nu not in (1, 2):
        return
    try:
        lo, hi = m.control_bounds(grid)
    except InvalidArgument as e:
        i = re.search(r"at index (\d+)", str(e))
        _bad(f"grid[{i.group(1)}]" if i else "grid", f"not a state of the model: {e}")
    except StepreachError as e:  # the engine computed these bounds for the result it made
        _bad(
            "model_spec",
            f"the model's control bounds at the grid states cannot be "
            f"computed, so it cannot have made this result: {e}",
        )
    for c, name in enumerate(names):
        for n, step in enumerate(extended[name]):
            for i, sets in enumerate(step):
                if not sets.size:
                    continue
                a, b = float(sets[:, 0].min()), float(sets[:, 1].max())
                if a < lo[i, c] - tol or b > hi[i, c] + tol:
                    _bad(
                        f"extended.{name}[{n}][{i}]",
                        f"must lie inside the control box [{lo[i, c]!r}, {hi[i, c]!r}] of "
                        f"{name} at grid[{i}] = {grid[i]!r}, got [{a!r}, {b!r}]",
                    )
