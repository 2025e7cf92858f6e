"""n-step controllable regions, extended regions, minimum steps and the viability kernel,
computed by the C region engine (CVODE step maps, NLopt endpoint refinement).

All quantities are non-dimensional (m = l = g = 1). Sets are unions of closed intervals,
stored as float arrays of shape (k, 2) with rows [lo, hi]; boundaries are refined to ``tol``.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from ._io import atomic_write
from ._stepreach_ffi import ffi, lib
from .errors import InvalidArgument, check
from .models import Model, _threads


@dataclass
class Regions:
    """Result of :func:`regions`.

    ``C[n]`` is C_n as an (k, 2) interval array (``C[0]`` the target), ``C_inf`` the last
    C_n computed (C_inf itself when ``converged_at["C"]`` is not None), ``converged_at`` the
    first n at which C_n, C-bar_n^x_st and C-bar_n^p stopped changing (None if not within
    ``max_steps``). ``extended[name][n - 1][i]`` is C-bar_n for control ``name`` at grid state
    ``grid[i]`` (an interval array of control values). ``min_steps[i]``: fewest steps from
    ``grid[i]`` to the target (-1: not within the computed steps). ``kernel``: the viability
    kernel (intervals), ``kernel_iterations`` the iterations it took (None if not converged or
    not computed). ``stats``: step-map evaluations, endpoints refined, endpoints unconfirmed.
    """

    model: str
    target: np.ndarray
    limits: dict
    tol: float
    grid: np.ndarray
    C: list
    C_inf: np.ndarray
    converged_at: dict
    extended: dict
    min_steps: np.ndarray
    kernel: np.ndarray
    kernel_iterations: int | None
    stats: dict = field(default_factory=dict)
    control_names: tuple = ("x_st", "p")

    @property
    def nsteps(self) -> int:
        """Number of steps computed (C_0..C_nsteps)."""
        return len(self.C) - 1

    # ---- save / load ----
    def to_json_dict(self) -> dict:
        iv = lambda a: np.asarray(a).tolist()
        return {
            "model": self.model, "target": iv(self.target), "limits": _jsonable(self.limits),
            "tol": self.tol, "grid": iv(self.grid), "C": [iv(c) for c in self.C],
            "C_inf": iv(self.C_inf), "converged_at": self.converged_at,
            "control_names": list(self.control_names),
            "extended": {k: [[iv(e) for e in step] for step in v] for k, v in self.extended.items()},
            "min_steps": iv(self.min_steps), "kernel": iv(self.kernel),
            "kernel_iterations": self.kernel_iterations, "stats": self.stats,
        }

    @classmethod
    def from_json_dict(cls, d: dict) -> "Regions":
        arr = lambda a: np.asarray(a, dtype=float).reshape(-1, 2)
        return cls(model=d["model"], target=arr(d["target"]), limits=_unjson(d["limits"]),
                   tol=d["tol"], grid=np.asarray(d["grid"], dtype=float),
                   C=[arr(c) for c in d["C"]], C_inf=arr(d["C_inf"]),
                   converged_at=d["converged_at"],
                   extended={k: [[arr(e) for e in step] for step in v]
                             for k, v in d["extended"].items()},
                   min_steps=np.asarray(d["min_steps"], dtype=np.int32), kernel=arr(d["kernel"]),
                   kernel_iterations=d["kernel_iterations"], stats=d.get("stats", {}),
                   control_names=tuple(d.get("control_names", ("x_st", "p"))))

    def save(self, path) -> None:
        """Write to ``path`` atomically (temporary file, then rename): ``.json`` as JSON,
        anything else as a numpy ``.npz`` archive holding the same JSON document."""
        path = os.fspath(path)
        text = json.dumps(self.to_json_dict())
        if path.endswith(".json"):
            atomic_write(path, lambda f: f.write(text.encode()))
        else:
            atomic_write(path, lambda f: np.savez_compressed(f, regions_json=np.array(text)))

    @classmethod
    def load(cls, path) -> "Regions":
        """Read a file written by :meth:`save`."""
        path = os.fspath(path)
        if path.endswith(".json"):
            with open(path) as f:
                return cls.from_json_dict(json.load(f))
        with np.load(path) as z:
            return cls.from_json_dict(json.loads(str(z["regions_json"])))


def _jsonable(d):
    return {k: (None if isinstance(v, float) and math.isinf(v) else v) for k, v in d.items()}


def _unjson(d):
    return {k: (math.inf if v is None else v) for k, v in d.items()}


def _target_array(target) -> np.ndarray:
    t = np.asarray(target, dtype=float)
    if t.ndim == 0:
        t = np.array([[float(t), float(t)]])
    elif t.ndim == 1 and t.size == 2:
        t = t.reshape(1, 2)
    if t.ndim != 2 or t.shape[1] != 2 or t.shape[0] == 0:
        raise InvalidArgument("target must be a number (a point), a (lo, hi) pair or a list of "
                              f"(lo, hi) intervals, got shape {np.shape(target)}")
    return np.ascontiguousarray(t)


def _int_arg(name, v, lo, hi):
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
        raise InvalidArgument(f"{name} must be an int in [{lo}, {hi}], got {v!r}")
    return int(v)


def _path_arg(path) -> int:
    if path not in ("auto", "generic"):
        raise InvalidArgument(f"path must be 'auto' or 'generic', got {path!r}")
    return 0 if path == "auto" else 1


def regions(model: Model, target, grid: int = 200, max_steps: int = 20, tol: float = 1e-9,
            threads: int = 1, state=(0.0, 1.0), scan=(32, 32), kernel: bool = True,
            kernel_max_steps: int = 50, progress: bool | None = None,
            path: str = "auto") -> Regions:
    """Compute C_0..C_K (K <= max_steps, stopping when nothing changes beyond ``tol``), the
    extended regions, the minimum number of steps and the viability kernel.

    ``target``: a point (float), an interval (lo, hi) or a list of intervals of the section
    state. ``grid``: N states evenly spaced over ``state`` (both ends included); region
    boundaries are refined between them to ``tol`` and do not depend on N. ``scan``: samples
    per control of the box scan that brackets the feasible pieces at each state. ``progress``:
    show progress on stderr (default: when stderr is a terminal and the run takes > 1 s).
    ``path``: "auto" evaluates the searches on the step's structure where the model declares
    it (the IP and the LIP), "generic" integrates every search evaluation; both confirm every
    endpoint with a full step map and give the same regions to ``tol``.
    Ctrl-C stops the computation within about a second with KeyboardInterrupt.
    """
    if not isinstance(model, Model):
        raise InvalidArgument(f"model must be a stepreach model, got {type(model).__name__}")
    t = _target_array(target)
    o = ffi.new("sr_region_opts *")
    lib.sr_region_opts_default(o)
    o.grid = _int_arg("grid", grid, 2, 1_000_000)
    o.max_steps = _int_arg("max_steps", max_steps, 1, 1000)
    o.threads = _threads(threads)
    try:
        o.tol = float(tol)
        o.state_lo, o.state_hi = (float(v) for v in state)
        o.scan[0], o.scan[1] = (_int_arg("scan", int(v) if float(v).is_integer() else v, 3, 1000)
                                for v in scan)
    except (TypeError, ValueError) as e:
        if isinstance(e, InvalidArgument):
            raise
        raise InvalidArgument(f"tol, state and scan must be numbers: {e}") from None
    o.kernel = 1 if kernel else 0
    o.kernel_max_steps = _int_arg("kernel_max_steps", kernel_max_steps, 1, 1000)
    o.path = _path_arg(path)
    prog = ffi.new("sr_progress *")
    out = ffi.new("sr_regions **")
    status = []
    tbuf = ffi.from_buffer("double[]", t)

    def work():  # the error message is thread-local: read it on this thread
        st = lib.sr_regions_compute(model._m, tbuf, t.shape[0], o, prog, out)
        status.append((st, ffi.string(lib.sr_errmsg()).decode("utf-8", "replace")))

    th = threading.Thread(target=work, name="stepreach-regions", daemon=True)
    show = sys.stderr.isatty() if progress is None else bool(progress)
    t0 = time.monotonic()
    shown = False
    th.start()
    try:
        while th.is_alive():
            th.join(0.1)
            if show and time.monotonic() - t0 > 1.0 and th.is_alive():
                stage = ("scan", f"C_{prog.step}", f"kernel K_{prog.step}")[max(0, min(prog.stage, 2))]
                sys.stderr.write(f"\rstepreach regions: {stage}: {prog.done}/{prog.total} states, "
                                 f"{time.monotonic() - t0:5.1f} s   ")
                sys.stderr.flush()
                shown = True
    except KeyboardInterrupt:
        prog.cancel = 1
        th.join()
        if out[0] != ffi.NULL:
            lib.sr_regions_free(out[0])
        if shown:
            sys.stderr.write("\n")
        raise
    if shown:
        sys.stderr.write("\n")
    check(*status[0])
    r = ffi.gc(out[0], lib.sr_regions_free)
    return _collect(model, r, t, o)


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
    ext = {names[0]: [], names[1]: []}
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
        converged_at={"C": cv(conv[0]), names[0]: cv(conv[1]), names[1]: cv(conv[2])},
        extended=ext, min_steps=ms, kernel=kern,
        kernel_iterations=cv(it[0]) if o.kernel else None,
        stats={"evals": int(ev[0]), "endpoints": int(ep[0]), "unconfirmed": int(un[0])},
        control_names=names)


def controls(model: Model, states, target, fixed: dict | None = None, tol: float = 1e-9,
             scan: int = 32, threads: int = 1, path: str = "auto") -> dict:
    """Feasible controls of one step from each of ``states`` into ``target``.

    Without ``fixed``: {control name: list of (k, 2) interval arrays}, for each state the
    values of that control for which some value of the other gives a viable step landing in
    the target (the extended regions at arbitrary states). With ``fixed={name: values}``
    (one value per state): the feasible values of the other control while ``name`` is held
    at its value, as {other name: list of interval arrays}. Endpoints are refined to ``tol``.
    """
    if not isinstance(model, Model):
        raise InvalidArgument(f"model must be a stepreach model, got {type(model).__name__}")
    s = np.ascontiguousarray(np.atleast_1d(np.asarray(states, dtype=float)).ravel())
    t = _target_array(target)
    names = model.control_names
    fc, fv = -1, ffi.NULL
    if fixed:
        if len(fixed) != 1 or next(iter(fixed)) not in names:
            raise InvalidArgument(f"fixed must name one control of {names}, got {list(fixed)}")
        name, vals = next(iter(fixed.items()))
        fc = names.index(name)
        fixed_arr = np.ascontiguousarray(np.broadcast_to(np.asarray(vals, dtype=float), s.shape))
        fv = ffi.from_buffer("double[]", fixed_arr)
    o = ffi.new("sr_region_opts *")
    lib.sr_region_opts_default(o)
    o.tol = float(tol)
    o.threads = _threads(threads)
    o.scan[0] = o.scan[1] = _int_arg("scan", scan, 3, 1000)
    o.path = _path_arg(path)
    out = ffi.new("sr_regions **")
    check(lib.sr_controls_compute(model._m, s.size, ffi.from_buffer("double[]", s), fc, fv,
                                  ffi.from_buffer("double[]", t), t.shape[0], o, out))
    r = ffi.gc(out[0], lib.sr_regions_free)
    ivp, cnt = ffi.new("double **"), ffi.new("size_t *")
    ivc = ffi.cast("const double **", ivp)
    res = {}
    for c in range(2):
        if c == fc:
            continue
        lst = []
        for i in range(s.size):
            check(lib.sr_regions_extended(r, 1, c, i, ivc, cnt))
            lst.append(_intervals(ivp[0], cnt[0]))
        res[names[c]] = lst
    return res
