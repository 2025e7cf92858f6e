"""A user's claimed regions (C_n, extended regions, the kernel) against a computed
``stepreach.Regions``, set by set and end by end."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numbers

import numpy as np

from .. import InvalidArgument, Regions, intervals
from . import _record

#: bisection steps that place a claimed end given as a membership callable (to 2^-6 tol)
_BISECT = 6


class RegionMismatch(AssertionError):
    """Claimed regions differ from computed ones; ``rows`` are the :class:`RegionRow` of the
    comparison (the message lists the failing ones set by set)."""

    def __init__(self, message: str, rows: list):
        super().__init__(message)
        self.rows = rows


@dataclass(frozen=True)
class RegionRow:
    """One end, piece or gap of one set in a region comparison.

    ``set``: "C_3", "C_inf", "kernel", or "<control>_<n>" for the extended region of a
    control at step n (``index``/``state``: its grid index and state; None for C_n and the
    kernel). ``kind``:

    - "lo end" / "hi end": an end both sets have; ``claimed`` and ``computed`` are its two
      values, ``difference`` = computed - claimed;
    - "missing piece": a claimed piece (``claimed`` = (lo, hi)) that no computed piece comes
      within ``tol`` of; "extra piece": a computed piece (``computed``) the claim lacks;
    - "missing gap": a gap between two claimed pieces that the computed set fills
      (``claimed`` = the gap); "extra gap": a gap of the computed set inside a claimed piece
      (``computed`` = the gap).

    For a piece or a gap, ``difference`` is its width. ``ok`` is False iff the row fails
    (an end more than ``tol`` off, every piece or gap row). For a claim given as a membership
    callable, a claimed end is the one the bracket search located (to tol / 64)."""

    set: str
    index: int | None
    state: float | None
    kind: str
    claimed: object
    computed: object
    difference: float
    ok: bool

    def where(self) -> str:
        return (
            self.set
            if self.index is None
            else f"{self.set} at grid[{self.index}] = {self.state:.12g}"
        )


# ---------------------------------------------------------------- the claimed format
def _claimed_intervals(v, where) -> list:
    """A claimed set given as intervals: a number (a point), a (lo, hi) pair or (k, 2)."""
    if isinstance(v, (numbers.Real, np.number)) or isinstance(v, str):
        try:
            v = [[float(v), float(v)]]
        except (TypeError, ValueError):
            raise InvalidArgument(
                f"claimed {where} must be intervals (a number, a (lo, hi) pair "
                f"or a list of them) or a membership callable, got "
                f"{v!r:.100}"
            ) from None
    try:
        return intervals.union(v)
    except InvalidArgument as e:
        raise InvalidArgument(f"claimed {where}: {e}") from None


def _step_key(n, where):
    if n == "inf":
        return "inf"
    if (
        isinstance(n, bool)
        or not isinstance(n, (int, np.integer))
        or n < 0
        or (where != "C" and n < 1)
    ):
        allowed = "ints >= 0 or 'inf'" if where == "C" else "ints >= 1 or 'inf'"
        raise InvalidArgument(
            f"claimed[{where!r}] keys must be step numbers ({allowed}), got {n!r}"
        )
    return int(n)


def _at_step(reg: Regions, what: str, n):
    """The computed set list for step n (after convergence the last one stands for all)."""
    if what == "C":
        if n == "inf":
            return reg.C_inf
        if n <= reg.nsteps:
            return reg.C[n]
        if reg.converged_at.as_dict()["C"] is not None:
            return reg.C[reg.nsteps]
        raise InvalidArgument(
            f"claimed['C'][{n}]: the regions hold C_0 .. C_{reg.nsteps} and "
            f"did not converge, so C_{n} is not known"
        )
    if n != "inf" and n <= reg.nsteps:
        return reg.extended[what][n]
    if reg.converged_at.as_dict()[what] is not None:
        return reg.extended[what][reg.nsteps]
    raise InvalidArgument(
        f"claimed[{what!r}][{n!r}]: the regions hold steps 1 .. "
        f"{reg.nsteps} and {what} did not converge"
    )


def _grid_index(reg: Regions, key, where) -> int:
    g = np.asarray(reg.grid, dtype=float)
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        if not 0 <= key < g.size:
            raise InvalidArgument(f"claimed {where}: grid index {key} is outside 0 .. {g.size - 1}")
        return int(key)
    try:
        s = float(key)
    except (TypeError, ValueError):
        raise InvalidArgument(
            f"claimed {where}: a key must be a grid index (int) or a grid "
            f"state (float), got {key!r}"
        ) from None
    i = int(np.argmin(np.abs(g - s)))
    if not abs(g[i] - s) <= 1e-12 * max(1.0, abs(s)):
        raise InvalidArgument(
            f"claimed {where}: state {s!r} is no grid state (nearest grid[{i}] = {g[i]!r})"
        )
    return i


def _sets(claimed, reg: Regions):
    """(name, index, state, claimed set, computed (k, 2), domain) for every set claimed."""
    if not isinstance(claimed, dict):
        raise InvalidArgument(
            f"claimed must be a dict with keys among 'C', 'kernel' and the "
            f"controls {list(reg.control_names)}, got {type(claimed).__name__}"
        )
    allowed = ("C", "kernel") + tuple(reg.control_names)
    unknown = [k for k in claimed if k not in allowed]
    if unknown:
        raise InvalidArgument(f"claimed has unknown keys {unknown}: allowed are {list(allowed)}")
    opts = reg.options or {}
    s_dom = tuple(float(x) for x in opts.get("state", (reg.grid[0], reg.grid[-1])))
    model = reg.rebuild_model() if reg.model_spec is not None else None
    out = []
    for key in allowed:
        if key not in claimed:
            continue
        spec = claimed[key]
        if key == "kernel":
            out.append(("kernel", None, None, spec, reg.kernel, s_dom))
            continue
        if not isinstance(spec, dict):
            raise InvalidArgument(
                f"claimed[{key!r}] must be a dict {{step n: ...}}, got {type(spec).__name__}"
            )
        for n, v in spec.items():
            n = _step_key(n, key)
            if key == "C":
                out.append((f"C_{n}", None, None, v, _at_step(reg, "C", n), s_dom))
                continue
            per_state = _at_step(reg, key, n)
            where = f"[{key!r}][{n}]"
            if callable(v):
                items = [(i, v(float(s))) for i, s in enumerate(reg.grid)]
            elif isinstance(v, dict):
                items = [(_grid_index(reg, k, where), w) for k, w in v.items()]
            else:
                raise InvalidArgument(
                    f"claimed{where} must be a dict {{grid index or state: "
                    f"set}} or a callable state -> set, got {type(v).__name__}"
                )
            c = list(reg.control_names).index(key)
            for i, w in items:
                out.append(
                    (
                        f"{key}_{n}",
                        i,
                        float(reg.grid[i]),
                        w,
                        per_state[i],
                        _control_domain(model, reg.grid[i], c, per_state[i]),
                    )
                )
    return out


def _control_domain(model, state, c, computed):
    if model is not None:
        q = np.asarray([state], dtype=float)
        lo, hi = model.control_bounds(q if model.nq == 1 else q.reshape(1, -1))
        a, b = float(np.ravel(lo)[c]), float(np.ravel(hi)[c])
    else:
        a, b = -math.inf, math.inf
    comp = np.asarray(computed, float).reshape(-1, 2)
    if not math.isfinite(a):
        a = (comp[:, 0].min() if comp.size else 0.0) - 1.0
    if not math.isfinite(b):
        b = (comp[:, 1].max() if comp.size else a) + 1.0
    return (min(a, b), max(a, b))


# ---------------------------------------------------------------- intervals against intervals
def _compare_intervals(name, index, state, A, B, tol) -> list:
    """Rows for claimed pieces A against computed pieces B (both sorted, disjoint)."""
    row = lambda kind, c, n, d, ok: RegionRow(name, index, state, kind, c, n, d, ok)
    items = sorted([(lo, hi, 0) for lo, hi in A] + [(lo, hi, 1) for lo, hi in B])
    groups, cur_hi = [], -math.inf
    for it in items:
        if groups and it[0] <= cur_hi + tol:
            groups[-1].append(it)
            cur_hi = max(cur_hi, it[1])
        else:
            groups.append([it])
            cur_hi = it[1]
    rows = []
    for g in groups:
        a = [(lo, hi) for lo, hi, s in g if s == 0]
        b = [(lo, hi) for lo, hi, s in g if s == 1]
        if not b:
            rows += [row("missing piece", p, None, p[1] - p[0], False) for p in a]
            continue
        if not a:
            rows += [row("extra piece", None, p, p[1] - p[0], False) for p in b]
            continue
        end = lambda kind, x, y: row(kind, x, y, y - x, abs(y - x) <= tol)
        if len(a) == len(b):
            for p, q in zip(a, b):
                rows += [end("lo end", p[0], q[0]), end("hi end", p[1], q[1])]
            continue
        rows.append(end("lo end", a[0][0], b[0][0]))
        ga = [(a[k][1], a[k + 1][0]) for k in range(len(a) - 1)]
        gb = [(b[k][1], b[k + 1][0]) for k in range(len(b) - 1)]
        used = set()
        for x in ga:
            m = next(
                (
                    k
                    for k, y in enumerate(gb)
                    if k not in used and y[0] <= x[1] + tol and x[0] <= y[1] + tol
                ),
                None,
            )
            if m is None:
                rows.append(row("missing gap", x, None, x[1] - x[0], False))
            else:
                used.add(m)
                rows += [end("hi end", x[0], gb[m][0]), end("lo end", x[1], gb[m][1])]
        rows += [
            row("extra gap", None, y, y[1] - y[0], False) for k, y in enumerate(gb) if k not in used
        ]
        rows.append(end("hi end", a[-1][1], b[-1][1]))
    return rows


# ---------------------------------------------------------------- a membership callable
def _member(f, where):
    def m(x):
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        try:
            r = np.asarray(f(xs))
        except Exception:
            r = None
        if r is None or r.shape != xs.shape:
            r = np.array([bool(f(float(v))) for v in xs])
        if r.dtype.kind not in "bi" or r.shape != xs.shape:
            raise InvalidArgument(
                f"claimed {where}: a membership callable must return bools "
                f"(one per value), got {r!r:.100}"
            )
        return r.astype(bool)

    return m


def _bisect(m, inside, outside, prec):
    """The boundary of the claim between a member point and a non-member one, to ``prec``."""
    for _ in range(200):
        if abs(inside - outside) <= prec:
            break
        mid = 0.5 * (inside + outside)
        if m(mid)[0]:
            inside = mid
        else:
            outside = mid
    return 0.5 * (inside + outside)


def _compare_member(name, index, state, f, B, domain, tol, samples) -> list:
    """Rows for a claim given as a membership callable ``f`` against computed pieces ``B``
    (sorted, disjoint, gaps > tol) over ``domain`` (lo, hi)."""
    row = lambda kind, c, n, d, ok: RegionRow(name, index, state, kind, c, n, d, ok)
    # a stretch of the claim the computed set misses: from its first to its last point
    missing = lambda kind, pts: row(
        kind, (float(pts.min()), float(pts.max())), None, float(pts.max() - pts.min()), False
    )
    m = _member(f, name if index is None else f"{name} at grid[{index}]")
    prec = tol / 2**_BISECT
    d0 = min(domain[0], B[0][0]) if B else domain[0]
    d1 = max(domain[1], B[-1][1]) if B else domain[1]
    rows, covered, filled = [], [], set()
    for k, (lo, hi) in enumerate(B):
        probe = np.linspace(lo, hi, max(samples, 3)) if hi > lo else np.array([lo])
        inner = m(probe)
        if not inner.any():
            rows.append(row("extra piece", None, (lo, hi), hi - lo, False))
            continue
        found = {}
        for kind, e, sgn, k_nb in (("lo end", lo, +1, k - 1), ("hi end", hi, -1, k + 1)):
            # sgn: the direction from the end into the piece; the limit is the neighbouring
            # piece's near end or the domain end on the outside
            nb = 0 <= k_nb < len(B)
            limit = (B[k_nb][1] if sgn > 0 else B[k_nb][0]) if nb else (d0 if sgn > 0 else d1)
            x_in = e + sgn * tol if hi - lo > 2 * tol else 0.5 * (lo + hi)
            x_out = e - sgn * tol
            room = (x_out - limit) * sgn > 0  # x_out lies strictly inside the domain / gap
            m_in = bool(m(x_in)[0])
            m_out = bool(m(x_out)[0]) if room else False
            if m_out:  # the claim goes on beyond e: walk outwards to its end
                d, last_in, c = tol, x_out, None
                while c is None:
                    d *= 4.0
                    x = e - sgn * d
                    if (x - limit) * sgn <= 0:
                        x = limit
                    if not m(x)[0]:
                        c = _bisect(m, last_in, x, prec)
                    elif x == limit:
                        break
                    else:
                        last_in = x
                if c is None and nb:
                    gap = (limit, e) if sgn > 0 else (e, limit)
                    if gap not in filled:
                        filled.add(gap)
                        rows.append(row("extra gap", None, gap, gap[1] - gap[0], False))
                    covered.append(gap)
                    found[kind] = e
                    continue
                c = limit if c is None else c
                covered.append((min(c, e), max(c, e)))
            elif m_in:
                c = _bisect(m, x_in, x_out, prec) if room else e
            else:  # the claim begins inside the piece: from the first member probe
                j = np.nonzero(inner)[0]
                first = probe[j[0] if sgn > 0 else j[-1]]
                c = _bisect(m, first, x_in, prec)
            found[kind] = c
            rows.append(row(kind, c, e, e - c, abs(e - c) <= tol))
        # a gap of the claim inside the computed piece
        c_lo, c_hi = max(found["lo end"], lo), min(found["hi end"], hi)
        holes = probe[(~inner) & (probe > c_lo + tol) & (probe < c_hi - tol)]
        if holes.size:
            rows.append(missing("missing gap", holes))
    # claimed pieces in the computed gaps and beyond the ends (away from the stretches the
    # end searches found the claim in)
    if B:
        gaps = (
            [(d0, B[0][0])] + [(B[k][1], B[k + 1][0]) for k in range(len(B) - 1)] + [(B[-1][1], d1)]
        )
    else:
        gaps = [(d0, d1)]
    for g0, g1 in gaps:
        if g1 - g0 <= 2 * tol:
            continue
        xs = np.linspace(g0 + tol, g1 - tol, samples)
        keep = np.array([not any(a - tol <= x <= b + tol for a, b in covered) for x in xs])
        xs = xs[keep]
        if xs.size == 0:
            continue
        hit = m(xs)
        if hit.any():
            rows.append(missing("missing piece", xs[hit]))
    return rows


# ---------------------------------------------------------------- the public functions
def region_differences(claimed, regions: Regions, tol=None, *, samples: int = 16) -> list:
    """Compare ``claimed`` sets with the computed ``regions``; returns a list of
    :class:`RegionRow`, set by set (in the order C, kernel, controls; steps and grid
    states in the order claimed), end by end. See :func:`assert_regions_match` for the
    format of ``claimed``."""
    if not isinstance(regions, Regions):
        raise InvalidArgument(f"regions must be a stepreach.Regions, got {type(regions).__name__}")
    tol = _record.default_tol() if tol is None else _record.check_tol("tol", tol)
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= 10_000:
        raise InvalidArgument(f"samples must be an int in [1, 10000], got {samples!r}")
    rows = []
    for name, index, state, spec, computed, domain in _sets(claimed, regions):
        B = intervals.union(computed, tol)
        if callable(spec):
            rows += _compare_member(name, index, state, spec, B, domain, tol, samples)
        else:
            where = name if index is None else f"{name} at grid[{index}]"
            rows += _compare_intervals(
                name, index, state, intervals.union(_claimed_intervals(spec, where), tol), B, tol
            )
    ends = [r for r in rows if r.kind.endswith("end")]
    worst = max((abs(r.difference) for r in ends), default=math.nan)
    subject = (
        repr(regions.rebuild_model()) if regions.model_spec is not None else repr(regions.model)
    )
    _record.record(
        _record.CheckRecord(
            "regions",
            f"regions of {subject}",
            "claimed regions",
            len(rows),
            len(ends),
            worst,
            sum(not r.ok for r in rows),
        )
    )
    return rows


def format_region_rows(rows: list, tol: float, max_rows: int = 20) -> str:
    """The failing rows as text, set by set (what :func:`assert_regions_match` raises)."""
    bad = [r for r in rows if not r.ok]
    ends = [r for r in rows if r.kind.endswith("end")]
    worst = max((abs(r.difference) for r in ends), default=math.nan)
    lines = [
        f"claimed regions differ from the computed ones: {len(bad)} of {len(rows)} "
        f"rows off by more than tol = {tol:.3g} (worst end difference {worst:.3g})"
    ]
    shown, last = 0, None
    for r in bad:
        if shown == max_rows:
            lines.append(f"... and {len(bad) - shown} more (region_differences returns them all)")
            break
        if r.where() != last:
            lines.append(f"{r.where()}:")
            last = r.where()
        if r.kind.endswith("end"):
            lines.append(
                f"  {r.kind:13s} claimed {r.claimed:.12g}  computed {r.computed:.12g}  "
                f"difference {r.difference:+.3g}"
            )
        else:
            side = "claimed" if r.claimed is not None else "computed"
            piece = r.claimed if r.claimed is not None else r.computed
            lines.append(
                f"  {r.kind:13s} {side} [{piece[0]:.12g}, {piece[1]:.12g}]  "
                f"width {r.difference:.3g}"
            )
        shown += 1
    return "\n".join(lines)


def assert_regions_match(
    claimed, regions: Regions, tol=None, *, samples: int = 16, max_rows: int = 20
) -> list:
    """Assert that claimed sets agree with the computed ``regions`` (a
    :class:`stepreach.Regions`) to ``tol`` (the default tolerance, :func:`default_tol`, if
    None).

    ``claimed`` is a dict; each key is optional:

    - ``"C"``: ``{n: set}`` for C_n (n = 0, 1, ...; ``"inf"`` for C_inf; an n beyond
      ``regions.nsteps`` is C_inf when C_n converged);
    - ``"kernel"``: the viability kernel, a set;
    - a control name (``"x_st"``, ``"p"`` for the IP; ``regions.control_names``): ``{n:
      per_state}`` for the extended region of that control at step n (``"inf"``: the
      converged one), where ``per_state`` is
      a dict ``{grid index (int) or grid state (float): set}`` or a callable ``state -> set``
      called at every grid state.

    A set is intervals (a number for a point, a (lo, hi) pair, or a list or (k, 2) array of
    them) or a membership callable: called with a 1-D float array of values, it returns a
    bool array (True: in the set); a scalar function works too (called value by value).

    Intervals are compared end by end: pieces within ``tol`` of each other on the two sides
    are matched and each end's difference is reported; a piece or gap only one side has is
    reported as missing or extra. For a callable, the computed set's ends are probed at
    +-tol, and where membership disagrees a bracket search locates the claimed end; points
    evenly spaced (``samples`` per gap) in the computed set's gaps and beyond its ends
    (within the state interval, or the control box at that state) must not be members.

    Raises :class:`RegionMismatch` (an AssertionError) listing the failing rows set by set;
    returns the rows (:func:`region_differences`) otherwise."""
    tol_v = _record.default_tol() if tol is None else _record.check_tol("tol", tol)
    rows = region_differences(claimed, regions, tol_v, samples=samples)
    if any(not r.ok for r in rows):
        raise RegionMismatch(format_region_rows(rows, tol_v, max_rows), rows)
    return rows
