"""Certificates of a region result (a bracket per end), and their independent re-check.

The engine keeps, for every end of every extended region, the controls of the step it
confirmed there (``Regions.extended_ends``). A **bracket** of that end is two steps from the
grid state, ``tol`` apart in the end's control, the other control kept at the witness's:

- **inside**: the witness, the step the engine confirmed there (with the end's value of the
  control). It is viable and lands in C_(n-1) as the engine counts it: every margin >= -ctol
  (ctol = max(0.1 tol, 1e-11), :func:`ctol`) but those the engine enforces otherwise (the
  control box, and a landing margin that restates "the step reaches the section"), and the
  landing within ctol of an interval of C_(n-1) in the engine's kinetic-energy form q|q|
  (C's ``sr_region_step_confirms``; docs/regions.md, "The landing at small speeds");
- **outside**: the witness with the control moved ``tol`` beyond the end. The step fails:
  it leaves the control box (or the model refuses the control), violates a constraint, or
  lands outside C_(n-1). A step that worked there would lie in the extended region: the end
  would be wrong. Where the witness lands on an end of C_(n-1) (a point target: the feasible
  controls are a curve), the step with the other control solved to land there again (a
  secant from the witness's) must fail too.

The two points are ``tol`` apart, and the end is right to ``tol`` when the bracket holds.

:func:`brackets` gives the brackets with both steps taken by the model itself (the engine's
integrator); :func:`verify` takes both steps of every bracket again with CVODE's BDF method
at tolerances 100 times tighter (or, for a user model, ``integrator="dop853"``: a step driven
in Python on the definition's right-hand side, integrated by scipy's DOP853) and reports each
bracket that does not hold; it does not run the engine. All quantities are non-dimensional
(m = l = g = 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._stepreach_ffi import ffi, lib
from .errors import InvalidArgument, check
from .models import FAILURE_NAMES, Model, RecheckModel, threads_arg


def ctol(tol: float) -> float:
    """The engine's feasibility tolerance at boundary tolerance ``tol`` (the C library's
    sr_region_ctol): a confirmed step has every margin >= -ctol and lands within ctol of the
    target."""
    return float(lib.sr_region_ctol(float(tol)))


@dataclass(frozen=True)
class Points:
    """The two points of every bracket, one row per end of every extended region.

    ``n``: the step (1 .. nsteps; it lands in C_(n-1)); ``control``: the control's index in
    ``control_names``; ``index``: the grid state's index; ``state``: that state; ``side``: 0
    for an interval's lower end, 1 for its upper end; ``end``: the end's value; ``witness``:
    the controls the engine confirmed at the end (the inside point); ``outside``: the
    witness with the control moved ``tol`` beyond the end; both (rows, nu)."""

    control_names: tuple
    tol: float
    n: np.ndarray
    control: np.ndarray
    index: np.ndarray
    state: np.ndarray
    side: np.ndarray
    end: np.ndarray
    witness: np.ndarray
    outside: np.ndarray

    def __len__(self) -> int:
        return int(self.n.size)


@dataclass(frozen=True)
class Brackets:
    """The brackets of a result: the :class:`Points` and both steps taken by a model.

    Per bracket: ``holds`` (both points are what they claim); ``inside_ok``,
    ``inside_landing``
    (the next state), ``inside_margin`` (the smallest margin) and ``inside_binds`` (the
    constraint with that margin); ``outside_ok``, ``outside_landing`` and ``outside_fails``
    (what fails outside: "control box", a failure name of ``stepreach.FAILURE_NAMES``, or
    "landing"; "" where the outside step works); ``integrator``: how the steps were taken."""

    points: Points
    inside_ok: np.ndarray
    inside_landing: np.ndarray
    inside_margin: np.ndarray
    inside_binds: np.ndarray
    outside_ok: np.ndarray
    outside_landing: np.ndarray
    outside_fails: np.ndarray
    integrator: str
    step_maps: int

    def __len__(self) -> int:
        return len(self.points)

    @property
    def holds(self) -> np.ndarray:
        return self.inside_ok & self.outside_ok

    @property
    def ok(self) -> bool:
        """Whether every bracket holds."""
        return bool(np.all(self.holds))

    @property
    def failed(self) -> np.ndarray:
        """Indices of the brackets that do not hold."""
        return np.flatnonzero(~self.holds)

    def format(self, max_rows: int = 10) -> str:
        """A summary line, then the first ``max_rows`` brackets that do not hold."""
        b, bad = self.points, self.failed
        head = f"{len(b)} brackets ({self.integrator}, {self.step_maps} step maps): " + (
            "every bracket holds" if self.ok else f"{bad.size} do not hold"
        )
        if self.ok:
            return head
        lines = [head, "  step control  state            side end                  why"]
        for r in bad[:max_rows]:
            why = [] if self.inside_ok[r] else [f"inside fails ({self.inside_binds[r]})"]
            if not self.outside_ok[r]:
                why.append("outside works")
            lines.append(
                f"  {b.n[r]:4d} {b.control_names[b.control[r]]:8s} {b.state[r]:<16.12g} "
                f"{'lo' if b.side[r] == 0 else 'hi'}   {b.end[r]:<20.15g} {'; '.join(why)}"
            )
        if bad.size > max_rows:
            lines.append(f"  ... and {bad.size - max_rows} more")
        return "\n".join(lines)


def points(reg) -> Points:
    """The two points of the bracket of every end of every extended region of ``reg``."""
    names = tuple(reg.control_names)
    if not reg.extended_ends:
        raise InvalidArgument(
            "this result carries no certificates (it was made by hand, or read from a file "
            "without them): compute it again (Regions.recompute)"
        )
    rows = {k: [] for k in ("n", "control", "index", "side", "end", "witness")}
    for c, name in enumerate(names):
        for n, (step, ends) in enumerate(zip(reg.extended[name], reg.extended_ends[name]), 1):
            for i, (iv, u) in enumerate(zip(step, ends)):
                iv = np.asarray(iv, dtype=float).reshape(-1, 2)
                k = len(iv)
                if k == 0:
                    continue
                for key, v in (("n", n), ("control", c), ("index", i)):
                    rows[key].append(np.full(2 * k, v))
                rows["side"].append(np.tile([0, 1], k))
                rows["end"].append(iv.reshape(-1))
                rows["witness"].append(np.asarray(u, dtype=float).reshape(2 * k, len(names)))
    if not rows["n"]:
        raise InvalidArgument("the result has no extended region ends (every set is empty)")
    col = {k: np.concatenate(v) for k, v in rows.items()}
    control, side, end = col["control"].astype(np.int32), col["side"].astype(np.int8), col["end"]
    outside = col["witness"].copy()
    outside[np.arange(end.size), control] = np.where(side == 0, end - reg.tol, end + reg.tol)
    index = col["index"].astype(np.int64)
    return Points(
        names,
        float(reg.tol),
        col["n"].astype(np.int32),
        control,
        index,
        np.asarray(reg.grid)[index],
        side,
        end,
        col["witness"],
        outside,
    )


def _confirms(model: Model, p: Points, st, C, eps) -> np.ndarray:
    """Whether each step st (from p's states with p's witnesses) confirms its point as the
    engine does: it lands in some interval of C_(n-1) (sr_region_step_confirms)."""
    ok = np.zeros(len(p), dtype=bool)
    flag = ffi.new("int *")
    margins = np.ascontiguousarray(st.margins, dtype=float)
    u = np.ascontiguousarray(p.witness, dtype=float)
    for r in range(len(p)):
        mg = ffi.cast("double *", margins[r].ctypes.data)
        ur = ffi.cast("double *", u[r].ctypes.data)
        for a, b in np.asarray(C[p.n[r] - 1], dtype=float).reshape(-1, 2):
            check(
                lib.sr_region_step_confirms(
                    model._m, float(p.state[r]), ur, float(st.q1[r]), mg, a, b, eps, flag
                )
            )
            if flag[0]:
                ok[r] = True
                break
    return ok


def _in_sets(q1, n, C, slack) -> np.ndarray:
    """Whether each landing q1 of a step of step n lies in C_(n-1) widened by slack."""
    ok = np.zeros(q1.shape, dtype=bool)
    for m in np.unique(n):
        sel = n == m
        iv = np.asarray(C[m - 1], dtype=float).reshape(-1, 2)
        q = q1[sel][:, None]
        ok[sel] = ((q >= iv[:, 0] - slack) & (q <= iv[:, 1] + slack)).any(axis=1)
    return ok


class _Steps:
    """Steps of a model at (state, controls) rows: the next state, the smallest margin and its
    constraint, the failure code; ``refused``: rows whose controls the model does not take."""

    def __init__(self, model: Model, q, u, threads: int, rows=None):
        n = len(q)
        self.q1 = np.full(n, np.nan)
        self.margin = np.full(n, -np.inf)
        self.binds = np.full(n, "", dtype=object)
        self.failure = np.zeros(n, dtype=np.int32)
        self.margins = np.full((n, model.ncon), -np.inf)
        self.refused = np.zeros(n, dtype=bool)
        self.taken = n if rows is None else len(rows)
        self._take(model, q, u, np.arange(n) if rows is None else rows, threads)

    def _take(self, model, q, u, rows, threads):
        if rows.size == 0:
            return
        try:
            res = model.step_arrays(q[rows], u[rows], threads=threads)
        except InvalidArgument:
            if rows.size == 1:  # a control outside the model's own range
                self.refused[rows] = True
                self.failure[rows] = -1
                return
            half = rows.size // 2
            self._take(model, q, u, rows[:half], threads)
            self._take(model, q, u, rows[half:], threads)
            return
        self.q1[rows] = np.ravel(res.state)
        self.failure[rows] = res.failure_code
        if model.margin_names:
            m = np.stack([np.asarray(res.margins[k], dtype=float) for k in model.margin_names])
            self.margins[rows] = m.T
            m = np.where(np.isnan(m), -np.inf, m)
            k = np.argmin(m, axis=0)
            self.margin[rows] = m[k, np.arange(m.shape[1])]
            self.binds[rows] = np.asarray(model.margin_names, dtype=object)[k]
        else:
            self.margin[rows] = np.inf


def _judge(model: Model, reg, p: Points, integrator: str, threads: int) -> Brackets:
    """Both steps of every bracket taken by ``model``, and whether each bracket holds."""
    eps = ctol(reg.tol)
    ins = _Steps(model, p.state, p.witness, threads)
    at_end = p.witness[np.arange(len(p)), p.control] == p.end  # else no bracket of this end
    inside_ok = at_end & ~ins.refused & _confirms(model, p, ins, reg.C, eps)
    lo, hi = model.control_bounds(p.state, threads=threads)
    rng = np.arange(len(p))
    v = p.outside[rng, p.control]
    off_box = (v < lo[rng, p.control]) | (v > hi[rng, p.control])  # fails without a step
    out = _Steps(model, p.state, p.outside, threads, rows=np.flatnonzero(~off_box))
    off_box |= out.refused
    lands = _in_sets(out.q1, p.n, reg.C, 0.0)
    fails = out.failure != 0
    names = np.asarray(FAILURE_NAMES, dtype=object)[np.maximum(out.failure, 0)]
    why = np.where(off_box, "control box", np.where(fails, names, np.where(lands, "", "landing")))
    outside_ok = off_box | fails | ~lands
    extra = 0
    if len(p.control_names) == 2:
        works, extra = _along_landing(model, reg, p, ins.q1, out.q1, outside_ok, lo, hi, threads)
        outside_ok &= ~works
        why = np.where(works, "", why)
    return Brackets(
        points=p,
        inside_ok=inside_ok,
        inside_landing=ins.q1,
        inside_margin=ins.margin,
        inside_binds=ins.binds,
        outside_ok=outside_ok,
        outside_landing=out.q1,
        outside_fails=why,
        integrator=integrator,
        step_maps=len(p) + out.taken + extra,
    )


def _along_landing(model, reg, p: Points, q_in, q_out, outside_ok, lo, hi, threads):
    """Where the witness lands on an end a of C_(n-1) (within 1e-6): the outside point with
    the other control solved (secant, from the witness's) so that the step lands on a again.
    On a point target the feasible controls are a curve, and holding the other control fixed
    leaves it at once; this follows the curve past the end. Returns (works: such a step is
    viable and lands on a, so the end is short; the step maps taken)."""
    n = len(p)
    a = np.full(n, np.nan)
    for m in np.unique(p.n):
        sel = np.flatnonzero(p.n == m)
        ends = np.asarray(reg.C[m - 1], dtype=float).reshape(-1)
        k = np.argmin(np.abs(q_in[sel, None] - ends[None, :]), axis=1)
        a[sel] = ends[k]
    near = np.abs(q_in - a) <= 1e-6 * np.maximum(1.0, np.abs(a))
    # (an outside point off the control box took no step: nothing to follow there)
    rows = np.flatnonzero(outside_ok & near & np.isfinite(q_in) & np.isfinite(q_out))
    works = np.zeros(n, dtype=bool)
    if rows.size == 0:
        return works, 0
    o = 1 - p.control[rows]  # the other control
    r2 = np.arange(rows.size)
    u = p.outside[rows].copy()
    lo_o, hi_o = lo[rows, o], hi[rows, o]
    taken = 0

    def landing(uu):
        nonlocal taken
        st = _Steps(model, p.state[rows], uu, threads)
        taken += rows.size
        return st, st.q1 - a[rows]

    h = 1e-7 * np.maximum(1.0, np.abs(u[r2, o]))
    prev_u, prev_g = u[r2, o].copy(), q_out[rows] - a[rows]  # the outside step's, taken
    u[r2, o] = np.clip(prev_u + h, lo_o, hi_o)
    for _ in range(8):
        st, g = landing(u)
        du = u[r2, o] - prev_u
        dg = g - prev_g
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where((dg != 0) & np.isfinite(dg) & np.isfinite(g), g * du / dg, 0.0)
        prev_u, prev_g = u[r2, o].copy(), g
        u[r2, o] = np.clip(prev_u - step, lo_o, hi_o)
        if np.all(np.abs(step) <= 1e-15 * np.maximum(1.0, np.abs(prev_u))):
            break
    st, g = landing(u)
    # a solution: it lands on a (to 1e-12, far below any tolerance) and is viable; a solve
    # held at a bound of the other control is none (holding it there is the first check)
    ok = (st.failure == 0) & (np.abs(g) <= 1e-12 * np.maximum(1.0, np.abs(a[rows])))
    works[rows] = ok
    return works, taken


def brackets(reg, *, model: Model | None = None, threads: int = 1) -> Brackets:
    """The bracket of every end of every extended region of ``reg`` (a Regions), both steps
    taken by the result's model (``model``, default ``reg.rebuild_model()``: the engine's own
    integrator)."""
    threads = threads_arg(threads)
    m = reg.rebuild_model() if model is None else model
    return _judge(m, reg, points(reg), "the model's own integrator", threads)


#: the integrators :func:`verify` takes its steps with: CVODE's BDF method (every model), and
#: scipy's DOP853 on the definition's right-hand side in Python (user models only)
INTEGRATORS = ("bdf", "dop853")


def _python_steps(base: Model):
    """``base``'s steps taken in Python by scipy's DOP853 (stepreach.usermodel.pystep), or
    InvalidArgument naming ``integrator`` for a model without a right-hand side in Python."""
    try:
        from .usermodel.model import UserModel
        from .usermodel.pystep import DOP853Model
    except ImportError:  # no SymPy or SciPy: there is no user model either
        UserModel = None
    if UserModel is None or not isinstance(base, UserModel):
        raise InvalidArgument(
            f"integrator 'dop853' needs a model whose right-hand side is in Python (a user "
            f"model, stepreach.usermodel); model {base.name!r} is built in: use integrator "
            f"'bdf' (integrator must be one of {', '.join(map(repr, INTEGRATORS))})"
        )
    return DOP853Model(base)


def verify(
    reg,
    *,
    model: Model | None = None,
    tol_factor: float = 0.01,
    threads: int = 1,
    integrator: str = "bdf",
):
    """Take both steps of every bracket of ``reg`` (a Regions) again with another integrator
    and return the :class:`Brackets`: ``.ok`` if every bracket holds, ``.failed`` and
    ``.format()`` for the ones that do not (a wrong end). ``integrator``: "bdf", CVODE's BDF
    method at rtol and atol ``tol_factor`` times the model's (rtol at least 1e-15); or, for a
    user model (stepreach.usermodel), "dop853": the step driven in Python on the
    definition's right-hand side, integrated by scipy's DOP853 (rtol = atol = 1e-12;
    ``tol_factor`` is not used), the rule of a confirmed step still the C library's.
    ``model``: the result's model (default ``reg.rebuild_model()``). The engine is not run."""
    if integrator not in INTEGRATORS:
        raise InvalidArgument(
            f"integrator must be one of {', '.join(map(repr, INTEGRATORS))}, got {integrator!r}"
        )
    threads = threads_arg(threads)
    base = reg.rebuild_model() if model is None else model
    if integrator == "dop853":
        chk = _python_steps(base)
        how = f"scipy DOP853 in Python, rtol {chk.rtol:g}, atol {chk.atol:g}"
        return _judge(chk, reg, points(reg), how, threads)
    chk = RecheckModel(base, tol_factor)
    return _judge(chk, reg, points(reg), f"CVODE BDF, tolerances x{tol_factor:g}", threads)
