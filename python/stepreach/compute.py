"""The computation of n-step controllable regions by the C region engine (CVODE step maps,
NLopt endpoint refinement): :func:`compute_regions` (a :class:`~stepreach.Regions`),
:func:`controls` (the feasible controls of one step at given states), and the run objects
behind them: a :class:`RegionRun` computes on a thread of its own, :func:`wait_runs` waits for
several with progress and Ctrl-C. Defaults and ranges of the options come from the C option
table (:mod:`stepreach.options`).

All quantities are non-dimensional (m = l = g = 1); sets are (k, 2) arrays of intervals.
"""

from __future__ import annotations

import inspect
import math
import re
import signal
import sys
import threading
import time

import numpy as np

from . import _chunks
from .options import MAX_CONTROL_STATES_PER_CALL, MAX_SCAN_CELLS, PATHS, REGION_DEFAULTS, bounds
from ._stepreach_ffi import ffi, lib
from .errors import InvalidArgument, StepreachError, check, short_repr
from .models import Model, float_arg, float_array_arg, int_arg, threads_arg
from .results import END_KINDS, Convergence, Ends, Regions, SetEnds, Steps


def _target_array(target) -> np.ndarray:
    t = float_array_arg("target", target)
    if t.ndim == 0:
        t = np.array([[float(t), float(t)]])
    elif t.ndim == 1 and t.size == 2:
        t = t.reshape(1, 2)
    if t.ndim != 2 or t.shape[1] != 2 or t.shape[0] == 0:
        raise InvalidArgument(
            "target must be a number (a point), a (lo, hi) pair or a list of "
            f"(lo, hi) intervals, got shape {np.shape(t)}"
        )
    return np.ascontiguousarray(t)


def _path_arg(path) -> int:
    if not isinstance(path, str) or path not in PATHS:
        raise InvalidArgument(f"path must be {' or '.join(map(repr, PATHS))}, got {path!r}")
    return PATHS.index(path)


def _scan_arg(scan):
    """(M0, M1) from an int or a pair of ints (integral floats taken)."""
    lo, hi = bounds("scan")
    vals = (scan, scan) if not isinstance(scan, (tuple, list, np.ndarray)) else tuple(scan)
    if len(vals) != 2:
        raise InvalidArgument(
            f"scan must be an int in [{lo}, {hi}] or a pair of them, got {scan!r}"
        )
    out = []
    for v in vals:
        if isinstance(v, (float, np.floating)) and math.isfinite(v) and float(v).is_integer():
            v = int(v)
        try:
            out.append(int_arg("scan", v, lo, hi))
        except InvalidArgument:
            raise InvalidArgument(f"scan must be ints in [{lo}, {hi}], got {scan!r}") from None
    return out


def state_arg(model, state):
    """(lo, hi) of the state interval; each end checked against the model's state range, the
    message reporting the value given."""
    try:
        lo, hi = state
    except (TypeError, ValueError):
        raise InvalidArgument(
            f"state must be a (lo, hi) pair of numbers, got {short_repr(state)}"
        ) from None
    lo, hi = float_arg("state[0]", lo), float_arg("state[1]", hi)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InvalidArgument(
            f"state must be a finite interval (state_lo, state_hi) with "
            f"state_lo < state_hi, got {short_repr(state)}"
        )
    try:
        model.control_bounds(np.array([lo, hi]) if model.nq == 1 else np.array([[lo], [hi]]))
    except InvalidArgument as e:
        msg = re.sub(r"^at index \d+: ", "", str(e))
        raise InvalidArgument(
            f"state={state!r} is outside model {model.name!r}'s states: {msg}"
        ) from None
    except StepreachError:
        pass  # not a range problem: the engine reports it
    return lo, hi


_D = REGION_DEFAULTS  # the C option table's defaults


def compute_regions(
    model: Model,
    target,
    grid: int = _D["grid"],
    max_steps: int = _D["max_steps"],
    tol: float = _D["tol"],
    threads: int = _D["threads"],
    state=_D["state"],
    scan=_D["scan"],
    kernel: bool = _D["kernel"],
    kernel_max_steps: int = _D["kernel_max_steps"],
    progress: bool | None = None,
    path: str = _D["path"],
) -> Regions:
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
    run = RegionRun(
        model,
        target,
        grid=grid,
        max_steps=max_steps,
        tol=tol,
        threads=threads,
        state=state,
        scan=scan,
        kernel=kernel,
        kernel_max_steps=kernel_max_steps,
        path=path,
    )
    return wait_runs([run], progress)[0]


# compute_regions' defaults of the options a RegionRun takes (one place: its signature)
_RUN_DEFAULTS = {
    k: inspect.signature(compute_regions).parameters[k].default
    for k in (
        "grid",
        "max_steps",
        "tol",
        "threads",
        "state",
        "scan",
        "kernel",
        "kernel_max_steps",
        "path",
    )
}


class RegionRun:
    """One region computation on a thread of its own (the C call releases the GIL); the
    options are those of :func:`compute_regions` (its defaults where not given), checked
    here."""

    def __init__(self, model, target, **options):
        unknown = sorted(set(options) - set(_RUN_DEFAULTS))
        if unknown:
            raise TypeError(f"unknown option(s) {', '.join(unknown)}")
        opts = {**_RUN_DEFAULTS, **options}
        grid, max_steps, tol, threads, state, scan, kernel, kernel_max_steps, path = (
            opts[k] for k in _RUN_DEFAULTS
        )
        if not isinstance(model, Model):
            raise InvalidArgument(f"model must be a stepreach model, got {type(model).__name__}")
        t = _target_array(target)
        o = ffi.new("sr_region_opts *")
        lib.sr_region_opts_default(o)
        o.grid = int_arg("grid", grid, *bounds("grid"))
        o.max_steps = int_arg("max_steps", max_steps, *bounds("max_steps"))
        o.threads = threads_arg(threads)
        o.tol = float_arg("tol", tol)
        if model.nq == 1 and model.nu in (1, 2):  # else the engine refuses the model itself
            o.state_lo, o.state_hi = state_arg(model, state)
        else:
            o.state_lo, o.state_hi = (float_arg("state", v) for v in state)
        o.scan[0], o.scan[1] = _scan_arg(scan)
        if not (
            isinstance(kernel, (bool, np.bool_))
            or (isinstance(kernel, (int, np.integer)) and int(kernel) in (0, 1))
        ):
            raise InvalidArgument(f"kernel must be True or False, got {short_repr(kernel)}")
        o.kernel = 1 if kernel else 0
        o.kernel_max_steps = int_arg(
            "kernel_max_steps", kernel_max_steps, *bounds("kernel_max_steps")
        )
        o.path = _path_arg(path)
        self.model, self.t, self.o, self.path = model, t, o, path
        self.prog = ffi.new("sr_progress *")
        self.out = ffi.new("sr_regions **")
        self.status = []
        self.tbuf = ffi.from_buffer("double[]", t)
        self.thread = threading.Thread(target=self._work, name="stepreach-regions", daemon=True)
        try:
            self._start()
        except BaseException:  # a Ctrl-C as it starts: the engine, if it runs, is stopped
            if self.thread.is_alive():
                self.cancel()
            raise

    def _start(self):
        """Start the thread with Ctrl-C held back (the main thread on POSIX): a Ctrl-C cannot
        cut Thread.start short once the engine runs; it arrives when the mask is restored,
        here, and __init__ stops the engine."""
        hold = (
            hasattr(signal, "pthread_sigmask")
            and threading.current_thread() is threading.main_thread()
        )
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if hold else None
        try:
            self.thread.start()
        finally:
            if hold:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)

    def _work(self):  # the error message is thread-local: read it on this thread
        st = lib.sr_regions_compute(
            self.model.handle, self.tbuf, self.t.shape[0], self.o, self.prog, self.out
        )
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
        res.options = dict(
            grid=int(o.grid),
            max_steps=int(o.max_steps),
            tol=float(o.tol),
            state=(float(o.state_lo), float(o.state_hi)),
            scan=(int(o.scan[0]), int(o.scan[1])),
            kernel=bool(o.kernel),
            kernel_max_steps=int(o.kernel_max_steps),
            path=self.path,
        )
        res.version = ffi.string(lib.sr_version()).decode()
        return res


def wait_runs(runs, progress=None, on_done=None) -> list:
    """Wait for ``runs`` (each a :class:`RegionRun`), showing progress on stderr as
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
                sys.stderr.write(
                    f"\rstepreach regions: {'; '.join(parts)}, {time.monotonic() - t0:5.1f} s   "
                )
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


def _end_controls(ptr, count) -> np.ndarray:
    """(count, 2, 2): the controls at each interval's lower and upper end."""
    if count == 0:
        return np.zeros((0, 2, 2))
    return np.frombuffer(ffi.buffer(ptr, 32 * count), dtype=float).reshape(count, 2, 2).copy()


def _set_ends(wp, kp, count, nu) -> Ends:
    """The Ends of a set of count intervals from the C library's witnesses and kinds."""
    if count == 0:
        return Ends(np.zeros((0, 2, 1 + nu)), np.zeros((0, 2), dtype="<U7"))
    w = np.frombuffer(ffi.buffer(wp, 48 * count), dtype=float).reshape(count, 2, 3)
    k = np.frombuffer(ffi.buffer(kp, 8 * count), dtype=np.int32).reshape(count, 2)
    names = {getattr(lib, "SR_END_" + e.upper()): e for e in END_KINDS}
    return Ends(w[..., : 1 + nu].copy(), np.vectorize(names.get, otypes=["<U7"])(k))


def _extended_sets(r, n, c, N, nu, up, ivp, cnt):
    """The extended sets of step n, control c at the N grid states, and the controls at their
    ends: two lists of N arrays (one C call each; the arrays are copies)."""
    ends_of, sets_of = lib.sr_regions_extended_ends, lib.sr_regions_extended
    upc, ivc = ffi.cast("const double **", up), ffi.cast("const double **", ivp)
    array, buffer, empty, f8 = np.ndarray, ffi.buffer, np.empty, np.float64
    step, wit = [], []
    for i in range(N):
        st = ends_of(r, n, c, i, upc, cnt)
        if st:
            check(st)
        k = cnt[0]
        if not k:
            wit.append(empty((0, 2, nu)))
        elif nu == 2:
            wit.append(array((k, 2, 2), f8, buffer(up[0], 32 * k)).copy())
        else:
            wit.append(array((k, 2, 2), f8, buffer(up[0], 32 * k))[..., :nu].copy())
        st = sets_of(r, n, c, i, ivc, cnt)
        if st:
            check(st)
        k = cnt[0]
        step.append(array((k, 2), f8, buffer(ivp[0], 16 * k)).copy() if k else empty((0, 2)))
    return step, wit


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
    names = tuple(model.control_names)  # one or two
    ext = {name: [] for name in names}  # steps 1 .. K
    ends = {name: [] for name in names}  # their witnesses
    up = ffi.new("double **")
    for n in range(1, K + 1):
        for c in range(len(names)):
            step, wit = _extended_sets(r, n, c, N, len(names), up, ivp, cnt)
            ext[names[c]].append(step)
            ends[names[c]].append(wit)
    wp, kp = ffi.new("double **"), ffi.new("int32_t **")
    wc, kc = ffi.cast("const double **", wp), ffi.cast("const int32_t **", kp)
    c_ends = []
    for n in range(K + 1):
        check(lib.sr_regions_C_ends(r, n, wc, kc, cnt))
        c_ends.append(_set_ends(wp[0], kp[0], cnt[0], len(names)))
    k_ends = k_prev = None
    if o.kernel:
        check(lib.sr_regions_kernel_ends(r, wc, kc, cnt))
        k_ends = _set_ends(wp[0], kp[0], cnt[0], len(names))
        check(lib.sr_regions_kernel_previous(r, ivc, cnt))
        k_prev = _intervals(ivp[0], cnt[0])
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
        model=model.name,
        target=t.copy(),
        limits=dict(model.limits),
        tol=float(o.tol),
        grid=grid,
        C=C,
        C_inf=C[-1].copy(),
        converged_at=Convergence.of(
            names, C=cv(conv[0]), **{name: cv(conv[1 + c]) for c, name in enumerate(names)}
        ),
        extended={k: Steps(v) for k, v in ext.items()},
        extended_ends={k: Steps(v) for k, v in ends.items()},
        set_ends=SetEnds(c_ends, k_ends, k_prev),
        min_steps=ms,
        kernel=kern,
        kernel_iterations=cv(it[0]) if o.kernel else None,
        stats={"evals": int(ev[0]), "endpoints": int(ep[0]), "unconfirmed": int(un[0])},
        control_names=names,
    )


MAX_CONTROL_STATES = 10_000_000  # states of one controls() call (computed in chunks)


def controls(
    model: Model,
    states,
    target,
    fixed: dict | None = None,
    tol: float = _D["tol"],
    scan: int = _D["scan"][0],
    threads: int = _D["threads"],
    path: str = _D["path"],
    state=_D["state"],
) -> dict:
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
    s = np.ascontiguousarray(np.atleast_1d(float_array_arg("states", states)).ravel())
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
            raise InvalidArgument(
                f"fixed must be a dict naming one control of {names}, got {got!r}"
            )
        name, vals = next(iter(fixed.items()))
        if len(names) == 1:
            raise InvalidArgument(
                f"fixed must be None for model {model.name!r}, which has one control "
                f"({names[0]!r}): holding it leaves no control to solve for"
            )
        fc = names.index(name)
        v = float_array_arg(f"fixed[{name!r}]", vals)
        if v.size == 1:
            v = np.full(n, float(v.ravel()[0]))
        elif v.size != n or v.ndim != 1 and v.shape != np.shape(states):
            raise InvalidArgument(
                f"fixed[{name!r}] must be one value or one per state ({n} "
                f"values), got shape {v.shape}"
            )
        fixed_arr = np.ascontiguousarray(v.ravel())
    o = ffi.new("sr_region_opts *")
    lib.sr_region_opts_default(o)
    o.tol = float_arg("tol", tol)
    o.threads = threads_arg(threads)
    o.scan[0] = o.scan[1] = int_arg("scan", scan, *bounds("scan"))
    o.path = _path_arg(path)
    if model.nq == 1 and model.nu in (1, 2):
        o.state_lo, o.state_hi = state_arg(model, state)
    res = {names[c]: [None] * n for c in range(len(names)) if c != fc}
    tbuf = ffi.from_buffer("double[]", t)
    ivp, cnt = ffi.new("double **"), ffi.new("size_t *")
    ivc = ffi.cast("const double **", ivp)

    def run(i, j):  # states i..j-1: each is computed on its own, chunks change nothing
        out = ffi.new("sr_regions **")
        fv = ffi.NULL if fixed_arr is None else ffi.from_buffer("double[]", fixed_arr[i:j])
        try:
            check(
                lib.sr_controls_compute(
                    model.handle,
                    j - i,
                    ffi.from_buffer("double[]", s[i:j]),
                    fc,
                    fv,
                    tbuf,
                    t.shape[0],
                    o,
                    out,
                )
            )
        except InvalidArgument as e:
            msg = re.sub(
                r"(states|fixed)\[(\d+)\]",
                lambda m: f"{m.group(1)}[{int(m.group(2)) + i}]",
                str(e),
                count=1,
            )
            raise InvalidArgument(msg) from None
        r = ffi.gc(out[0], lib.sr_regions_free)
        for c in range(len(names)):
            if c == fc:
                continue
            lst = res[names[c]]
            for k in range(j - i):
                check(lib.sr_regions_extended(r, 1, c, k, ivc, cnt))
                lst[i + k] = _intervals(ivp[0], cnt[0])

    cells = (1 if fc == 0 else o.scan[0]) * (1 if fc == 1 else o.scan[1])
    _chunks.run_chunked(
        n,
        o.threads,
        run,
        first=2 * o.threads,
        target=_chunks.CONTROLS_SECONDS,
        max_chunk=max(1, min(MAX_CONTROL_STATES_PER_CALL, MAX_SCAN_CELLS // cells // 2)),
    )
    return res
