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
  it leaves the control box (or the model refuses the control), or the engine's searches
  would not count it (the same rule as inside, at their tolerance :func:`search_ctol`,
  ctol / 100: a margin below it or a landing beyond C_(n-1) by more). A step that worked
  there would lie in the extended region: the end would be wrong. Where the witness lands on an end of C_(n-1) (a point target: the feasible
  controls are a curve), the step with the other control solved to land there again (a
  secant from the witness's) must fail too.

The two points are ``tol`` apart, and the end is right to ``tol`` when the bracket holds.

The ends of the sets of states are bracketed too: every end of every C_n (n >= 1) and of the
viability kernel (``Regions.set_ends``). The engine keeps the state it refined there and the
controls of the step it confirmed from it. The bracket moves the state:

- **inside**: the witness's step from the end itself. It is viable and lands in C_(n-1) (the
  kernel's: in its previous iterate, ``set_ends.kernel_previous``), by the same rule;
- **outside**: the witness's controls, clipped into the control box there, from the state
  ``tol`` beyond the end. The step fails: the state is beyond the state interval, or the
  searches would not count it (at search_ctol with the state a variable, ctol / 10). A step that worked there would put that
  state in the set. Where the witness lands on an end of the set before, the step with each
  control in turn solved to land there again must fail too.

Each bracket says which set it belongs to (``Points.set``: "extended <control>", "C" or
"kernel"; ``Points.n`` the step). C_inf is the last C_n: its brackets are that C_n's. Ends
that need no bracket are counted, not bracketed (``Points.unbracketed``): the state
interval's own bounds, which the engine does not refine, and the target's ends, which are
given; an end the engine kept no witness for is a bracket that does not hold.

:func:`brackets` gives the brackets with both steps taken by the model itself (the engine's
integrator); :func:`verify` takes both steps of every bracket again with CVODE's BDF method
at tolerances 100 times tighter (or, for a user model, ``integrator="dop853"``: a step driven
in Python on the definition's right-hand side, integrated by scipy's DOP853) and reports each
bracket that does not hold; it does not run the engine. All quantities are non-dimensional
(m = l = g = 1).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ._stepreach_ffi import ffi, lib
from .errors import InvalidArgument, check
from .models import FAILURE_NAMES, Model, RecheckModel, threads_arg


def ctol(tol: float) -> float:
    """The engine's feasibility tolerance at boundary tolerance ``tol`` (the C library's
    sr_region_ctol): a confirmed step has every margin >= -ctol and lands within ctol of the
    target."""
    return float(lib.sr_region_ctol(float(tol)))


def search_ctol(tol: float, state_varies: bool = False) -> float:
    """The engine's searches' feasibility tolerance at boundary tolerance ``tol`` (the C
    library's sr_region_search_ctol): ctol / 100 for an end of an extended region (a search
    at a fixed state), ctol / 10 for an end of a set (``state_varies``: the state a variable
    of the search). An end lies where the steps the searches count feasible stop; a step tol
    beyond it that the searches would count feasible makes the end short."""
    return float(lib.sr_region_search_ctol(float(tol), int(bool(state_varies))))


@dataclass(frozen=True)
class Points:
    """The two points of every bracket, one row per end of every extended region, of every
    C_n (n >= 1) and of the kernel.

    ``set``: which set the end belongs to: ``"extended <control>"`` (an extended region),
    ``"C"`` (C_n) or ``"kernel"``; ``n``: the step (1 .. nsteps; its steps land in C_(n-1);
    for the kernel 0: they land in the kernel's previous iterate,
    ``Regions.set_ends.kernel_previous``); ``control``: the control's index in
    ``control_names`` (-1 for an end of C_n or of the kernel, where the state moves);
    ``index``: the grid state's index (for C_n and the kernel: the interval's index in the
    set); ``state``: the inside point's state (for C_n and the kernel: the witness's, the end
    itself); ``side``: 0 for an interval's lower end, 1 for its upper end; ``end``: the end's
    value; ``witness``: the controls the engine confirmed at the end (the inside point);
    ``outside``: the witness with the control moved ``tol`` beyond the end (for C_n and the
    kernel: the witness's controls; the brackets' steps clip them into the control box there),
    both (rows, nu); ``outside_state``: the outside point's state (the end moved ``tol``
    beyond for C_n and the kernel, else ``state``). C_inf is the last C_n: its brackets are
    those of ``n = nsteps``. ``unbracketed``: the ends of C_n (n >= 1) and of the kernel that
    need no bracket, by kind: ``"bound"`` (the state interval's own bound) and ``"target"``
    (an end of the target C_0)."""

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
    set: np.ndarray
    outside_state: np.ndarray
    unbracketed: dict

    def __len__(self) -> int:
        return int(self.n.size)

    def counts(self) -> dict:
        """The brackets of each set: {``"extended <control>"``, ``"C"``, ``"kernel"``: count}."""
        names = [f"extended {c}" for c in self.control_names] + ["C", "kernel"]
        return {k: int(np.count_nonzero(self.set == k)) for k in names}


@dataclass(frozen=True)
class Brackets:
    """The brackets of a result: the :class:`Points` and both steps taken by a model.

    Per bracket: ``holds`` (both points are what they claim); ``inside_ok``,
    ``inside_landing``
    (the next state), ``inside_margin`` (the smallest margin) and ``inside_binds`` (the
    constraint with that margin); ``outside_ok``, ``outside_landing`` and ``outside_fails``
    (what fails outside: "control box", "state interval" (an end of a set moved beyond the
    state interval), a failure name of ``stepreach.FAILURE_NAMES``, or "landing"; "" where the
    outside step works; "no witness" for an end of a set the engine kept none for: its inside
    fails); ``integrator``: how the steps were taken."""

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
        head += "\n  " + _count_line(b)
        if self.ok:
            return head
        lines = [head, "  step set      state            side end                  why"]
        for r in bad[:max_rows]:
            why = [] if self.inside_ok[r] else [f"inside fails ({self.inside_binds[r]})"]
            if not self.outside_ok[r]:
                why.append("outside works")
            what = b.control_names[b.control[r]] if b.control[r] >= 0 else str(b.set[r])
            lines.append(
                f"  {b.n[r]:4d} {what:8s} {b.state[r]:<16.12g} "
                f"{'lo' if b.side[r] == 0 else 'hi'}   {b.end[r]:<20.15g} {'; '.join(why)}"
            )
        if bad.size > max_rows:
            lines.append(f"  ... and {bad.size - max_rows} more")
        return "\n".join(lines)


def _count_line(p: Points) -> str:
    """The brackets of each set, and the ends that need none."""
    c = p.counts()
    line = "brackets: " + ", ".join(f"{k} {v}" for k, v in c.items())
    if c["C"]:
        last = int(p.n[p.set == "C"].max())
        line += f" (C_inf is C_{last}: its brackets are C_{last}'s)"
    u = p.unbracketed
    return (
        line + f"; not bracketed: {u.get('bound', 0)} at the state interval's bounds, "
        f"{u.get('target', 0)} of the target"
    )


def _set_rows(reg, rows, unbracketed):
    """The rows of the ends of every C_n (n >= 1) and of the kernel with a witness (or with
    none kept: a bracket that cannot hold); the others counted in unbracketed."""
    se = reg.set_ends
    nu = len(reg.control_names)
    sets = [("C", n, reg.C[n], e) for n, e in enumerate(se.C) if n >= 1]
    if se.kernel is not None:
        sets.append(("kernel", 0, reg.kernel, se.kernel))
    for label, n, ivs, ends in sets:
        ivs = np.asarray(ivs, dtype=float).reshape(-1, 2)
        for k in range(len(ivs)):
            for side in (0, 1):
                kind = str(ends.kind[k, side])
                if kind in ("bound", "target"):
                    unbracketed[kind] += 1
                    continue
                w = np.asarray(ends.witness[k, side], dtype=float)
                e = ivs[k, side]
                rows["n"].append([n])
                rows["control"].append([-1])
                rows["index"].append([k])
                rows["side"].append([side])
                rows["end"].append([e])
                rows["witness"].append(w[1 : 1 + nu].reshape(1, nu))
                rows["state"].append([w[0]])
                rows["outside_state"].append([e - reg.tol if side == 0 else e + reg.tol])
                rows["set"].append([label])


def points(reg) -> Points:
    """The two points of the bracket of every end of every extended region, of every C_n
    (n >= 1) and of the kernel of ``reg``."""
    names = tuple(reg.control_names)
    if not reg.extended_ends and reg.set_ends is None:
        raise InvalidArgument(
            "this result carries no certificates (it was made by hand, or read from a file "
            "without them): compute it again (Regions.recompute)"
        )
    keys = ("n", "control", "index", "side", "end", "witness", "state", "outside_state", "set")
    rows = {k: [] for k in keys}
    grid = np.asarray(reg.grid, dtype=float)
    for c, name in enumerate(names if reg.extended_ends else ()):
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
                rows["state"].append(np.full(2 * k, grid[i]))
                rows["outside_state"].append(np.full(2 * k, grid[i]))
                rows["set"].append(np.full(2 * k, f"extended {name}", dtype=object))
    unbracketed = {"bound": 0, "target": 0}
    if reg.set_ends is not None:
        _set_rows(reg, rows, unbracketed)
    if not rows["n"]:
        raise InvalidArgument("the result has no ends to bracket (every set is empty)")
    col = {k: np.concatenate([np.asarray(x) for x in v]) for k, v in rows.items()}
    col["witness"] = np.concatenate(rows["witness"]).astype(float).reshape(-1, len(names))
    control, side, end = col["control"].astype(np.int32), col["side"].astype(np.int8), col["end"]
    outside = col["witness"].copy()
    ext = np.flatnonzero(control >= 0)
    outside[ext, control[ext]] = np.where(side[ext] == 0, end[ext] - reg.tol, end[ext] + reg.tol)
    return Points(
        names,
        float(reg.tol),
        col["n"].astype(np.int32),
        control,
        col["index"].astype(np.int64),
        col["state"].astype(float),
        side,
        end.astype(float),
        col["witness"],
        outside,
        col["set"].astype(object),
        col["outside_state"].astype(float),
        unbracketed,
    )


def _landing_sets(reg, p: Points):
    """Per row the key of the set its steps must land in (n - 1: C_(n-1); -1: the kernel's
    previous iterate) and {key: that set's (k, 2) intervals}."""
    key = np.where(p.set == "kernel", -1, p.n.astype(np.int64) - 1)
    table = {}
    for g in np.unique(key):
        if g >= 0:
            table[int(g)] = np.asarray(reg.C[g], dtype=float).reshape(-1, 2)
        else:
            kp = reg.set_ends.kernel_previous if reg.set_ends is not None else None
            table[-1] = np.zeros((0, 2)) if kp is None else np.asarray(kp, float).reshape(-1, 2)
    return key, table


def _confirms(model: Model, q, u, st, sets, eps, margins: bool = True) -> np.ndarray:
    """Whether each step st (from the states q with the controls u, one row each) counts as
    the engine counts a step: viable and landing in some interval of its set (C_(n-1), or
    the kernel's previous iterate; sets: _landing_sets), both to the tolerance ``eps`` (one
    per row, or one for all), by C's sr_region_step_confirms (docs/regions.md, "The landing
    at small speeds"). The one rule of a step and its landing for every check of a bracket:
    the inside point (at ctol), the outside point and the landing followed past the end (at
    the searches' tolerance, search_ctol). ``margins=False``: the landing alone."""
    key, table = sets
    ok = np.zeros(len(q), dtype=bool)
    eps = np.broadcast_to(np.asarray(eps, dtype=float), (len(q),))
    flag = ffi.new("int *")
    margins = np.ascontiguousarray(st.margins if margins else np.full_like(st.margins, np.inf))
    u = np.ascontiguousarray(u, dtype=float)
    for r in np.flatnonzero(np.isfinite(st.q1) & np.all(np.isfinite(u), axis=1)):
        mg = ffi.cast("double *", margins[r].ctypes.data)
        ur = ffi.cast("double *", u[r].ctypes.data)
        for a, b in table[int(key[r])]:
            check(
                lib.sr_region_step_confirms(
                    model.handle, float(q[r]), ur, float(st.q1[r]), mg, a, b, eps[r], flag
                )
            )
            if flag[0]:
                ok[r] = True
                break
    return ok


def _box(model: Model, q, rows, threads):
    """The control box (lo, hi: (len(q), nu)) at the states q[rows] (NaN elsewhere, and where
    the model refuses the state), made once for each state (many ends share one)."""
    lo = np.full((len(q), model.nu), np.nan)
    hi = np.full((len(q), model.nu), np.nan)
    rows = np.asarray(rows, dtype=np.int64)
    if rows.size == 0:
        return lo, hi
    states, inv = np.unique(q[rows], return_inverse=True)
    slo = np.full((states.size, model.nu), np.nan)
    shi = np.full((states.size, model.nu), np.nan)

    def take(rr):
        a, b = model.control_bounds(states[rr], threads=threads)
        slo[rr], shi[rr] = np.reshape(a, (rr.size, -1)), np.reshape(b, (rr.size, -1))

    _by_halves(np.arange(states.size), take)
    lo[rows], hi[rows] = slo[inv], shi[inv]
    return lo, hi


def _by_halves(rows, take) -> np.ndarray:
    """take(rows) for the rows; where the model refuses them (InvalidArgument), for each half
    again, down to single rows. Returns the rows refused alone."""
    if rows.size == 0:
        return rows
    try:
        take(rows)
        return rows[:0]
    except InvalidArgument:
        if rows.size == 1:
            return rows
        half = rows.size // 2
        return np.concatenate([_by_halves(rows[:half], take), _by_halves(rows[half:], take)])


class _Steps:
    """Steps of a model at (state, controls) rows: the next state, the smallest margin and its
    constraint, the failure code; ``refused``: rows whose controls the model does not take.
    Each distinct step is taken once (``taken``: how many), in the order of its state and
    then of the control that decides phase 0 (sr_model_phase0_control), so that steps that
    share phase 0 follow each other and sr_step integrates it once for them; a step's result
    does not depend on the others, nor on the threads."""

    def __init__(self, model: Model, q, u, threads: int, rows=None):
        n = len(q)
        self.q1 = np.full(n, np.nan)
        self.margin = np.full(n, -np.inf)
        self.binds = np.full(n, "", dtype=object)
        self.failure = np.zeros(n, dtype=np.int32)
        self.margins = np.full((n, model.ncon), -np.inf)
        self.refused = np.zeros(n, dtype=bool)
        self.taken = 0
        self._take(model, q, u, np.arange(n) if rows is None else rows, threads)

    def _take(self, model, q, u, rows, threads):
        rows = np.asarray(rows, dtype=np.int64)
        if rows.size == 0:
            return
        u = np.reshape(u, (len(q), -1))
        key = np.column_stack([q[rows], u[rows]])
        _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
        one = rows[first]  # one row per distinct step
        ctl = ffi.new("int *")
        check(lib.sr_model_phase0_control(model.handle, ctl))
        e = int(ctl[0])
        cols = [u[one, k] for k in range(u.shape[1]) if k != e]
        one = one[np.lexsort(cols[::-1] + ([u[one, e]] if e >= 0 else []) + [q[one]])]

        def take(rr):
            self._keep(model, rr, model.step_arrays(q[rr], u[rr], threads=threads))

        refused = _by_halves(one, take)
        self.refused[refused] = True  # a control outside the model's own range
        self.failure[refused] = -1
        self.taken = int(one.size)
        src = rows[first][np.ravel(inv)]  # each row's distinct step
        for a in (self.q1, self.margin, self.binds, self.failure, self.margins, self.refused):
            a[rows] = a[src]

    def part(self, sl: slice) -> "_Steps":
        """The rows ``sl`` of these steps, as steps of their own (``taken``: 0)."""
        new = object.__new__(_Steps)
        for k in ("q1", "margin", "binds", "failure", "margins", "refused"):
            setattr(new, k, getattr(self, k)[sl])
        new.taken = 0
        return new

    def _keep(self, model, rows, res):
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
    rng = np.arange(len(p))
    is_set = p.control < 0  # an end of C_n or of the kernel: the state moves
    # a step beyond an end works where the engine's search for that end would count it
    eps_out = np.where(is_set, search_ctol(reg.tol, True), search_ctol(reg.tol, False))
    c = np.maximum(p.control, 0)
    known = np.isfinite(p.state) & np.all(np.isfinite(p.witness), axis=1)  # else no witness
    at_end = known & np.where(is_set, p.state == p.end, p.witness[rng, c] == p.end)
    sets = _landing_sets(reg, p)
    grid = np.asarray(reg.grid, dtype=float)
    s_lo, s_hi = reg.options.get("state", (grid[0], grid[-1]))
    off_state = is_set & ((p.outside_state < s_lo) | (p.outside_state > s_hi))
    lo, hi = _box(model, p.outside_state, np.flatnonzero(known & ~off_state), threads)
    v = p.outside[rng, c]
    off_box = ~is_set & ((v < lo[rng, c]) | (v > hi[rng, c]))  # fails without a step
    # an end of a set: the witness's controls as nearly as the box there allows
    u_out = np.where(is_set[:, None], np.clip(p.outside, lo, hi), p.outside)
    p = replace(p, outside=u_out)
    steps = np.flatnonzero(known & ~off_state & ~off_box & np.all(np.isfinite(u_out), axis=1))
    # the inside and the outside steps in one batch (an end of p shares phase 0 with its
    # outside point, an end at step n often its steps with step n + 1)
    n = len(p)
    both = _Steps(
        model,
        np.concatenate([p.state, p.outside_state]),
        np.concatenate([p.witness, u_out]),
        threads,
        rows=np.concatenate([np.flatnonzero(known), n + steps]),
    )
    ins, out = both.part(slice(0, n)), both.part(slice(n, 2 * n))
    inside_ok = at_end & ~ins.refused & _confirms(model, p.state, p.witness, ins, sets, eps)
    off_box |= out.refused | (known & ~off_state & ~np.all(np.isfinite(u_out), axis=1))
    # the outside step works where the engine's search would count it (the one rule)
    works = ~off_state & ~off_box & _confirms(model, p.outside_state, u_out, out, sets, eps_out)
    fails = out.failure != 0
    names = np.asarray(FAILURE_NAMES, dtype=object)[np.maximum(out.failure, 0)]
    why = np.where(off_box, "control box", np.where(works, "", np.where(fails, names, "landing")))
    why = np.where(off_state, "state interval", np.where(known, why, "no witness"))
    outside_ok = ~works
    extra = 0
    # the landing followed past the end: for an extended region's end, with the other control
    # solved; for an end of a set, with each control in turn
    solves = [(~is_set, 1 - c)] if len(p.control_names) == 2 else []
    solves += [(is_set, np.full(len(p), k)) for k in range(len(p.control_names))]
    for sel, solve in solves:
        works, taken = _along_landing(
            model, p, sets, eps_out, ins.q1, out.q1, outside_ok & sel, solve, lo, hi, threads
        )
        extra += taken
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
        step_maps=both.taken + extra,
    )


def _along_landing(model, p: Points, sets, eps, q_in, q_out, cand, solve, lo, hi, threads):
    """Where the witness lands on an end a of its set (within 1e-6; rows cand, whose outside
    step failed): the outside point with control ``solve`` (per row) solved (secant, from the
    outside point's) so that the step lands on a again. On a point target the feasible
    controls are a curve, and holding the controls leaves it at once; this follows the curve
    past the end. Returns (works: such a step counts as the engine's search counts a step,
    to ``eps`` per row (the outside point's rule, _confirms), so the end is short; the step
    maps taken)."""
    n = len(p)
    key, table = sets
    a = np.full(n, np.nan)
    for g, iv in table.items():
        sel = np.flatnonzero(key == g)
        ends = iv.reshape(-1)
        if sel.size and ends.size:
            k = np.argmin(np.abs(q_in[sel, None] - ends[None, :]), axis=1)
            a[sel] = ends[k]
    with np.errstate(invalid="ignore"):
        near = np.abs(q_in - a) <= 1e-6 * np.maximum(1.0, np.abs(a))
    # (an outside point off the control box took no step: nothing to follow there)
    rows = np.flatnonzero(cand & near & np.isfinite(q_in) & np.isfinite(q_out))
    works = np.zeros(n, dtype=bool)
    if rows.size == 0:
        return works, 0
    o = solve[rows]
    r2 = np.arange(rows.size)
    u = p.outside[rows].copy()
    lo_o, hi_o = lo[rows, o], hi[rows, o]
    q = p.outside_state[rows]
    taken = 0
    h = 1e-7 * np.maximum(1.0, np.abs(u[r2, o]))
    prev_u, prev_g = u[r2, o].copy(), q_out[rows] - a[rows]  # the outside step's, taken
    u[r2, o] = np.clip(prev_u + h, lo_o, hi_o)
    found = np.zeros(rows.size, dtype=bool)
    live = np.ones(rows.size, dtype=bool)  # rows still solved
    sub = (key[rows], table)
    # the step a first difference away, then up to 8 secant steps; each row stops where its
    # step works (a step tol beyond the end that counts: the end is short) or the secant
    # has converged: its step lands on the set by the same rule, or moves no more (its last
    # step is the solution, and it does not work), or it has stalled: twice in a row no
    # closer to a than half the closest yet (the landing does not reach a: a fold)
    best = np.abs(prev_g)
    stalls = np.zeros(rows.size, dtype=np.int8)
    for it in range(9):
        idx = np.flatnonzero(live)
        st = _Steps(model, q, u, threads, rows=idx)
        taken += st.taken  # each distinct step once
        # a solution counts as the engine counts a step (the one rule, _confirms); a solve
        # held at a bound of the other control is none (holding it there is the first check)
        ok = live & ~st.refused & _confirms(model, q, u, st, sub, eps[rows])
        found |= ok
        g = st.q1 - a[rows]
        du = u[r2, o] - prev_u
        dg = g - prev_g
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where((dg != 0) & np.isfinite(dg) & np.isfinite(g), g * du / dg, 0.0)
        still = np.abs(step) > 1e-15 * np.maximum(1.0, np.abs(u[r2, o]))
        still &= ~_confirms(model, q, u, st, sub, eps[rows], margins=False)
        with np.errstate(invalid="ignore"):
            closer = np.abs(g) < 0.5 * best
        stalls = np.where(live & ~closer & (it > 0), stalls + 1, 0)  # (not the difference)
        best = np.where(live & closer, np.abs(g), best)
        still &= stalls < 2
        prev_u, prev_g = np.where(live, u[r2, o], prev_u), np.where(live, g, prev_g)
        live &= ~ok & still
        if it == 8 or not live.any():
            break
        u[r2, o] = np.where(live, np.clip(prev_u - step, lo_o, hi_o), u[r2, o])
    works[rows] = found
    return works, taken


def brackets(reg, *, model: Model | None = None, threads: int = 1) -> Brackets:
    """The bracket of every end of every extended region, C_n and kernel of ``reg`` (a
    Regions), both steps taken by the result's model (``model``, default
    ``reg.rebuild_model()``: the engine's own integrator)."""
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
