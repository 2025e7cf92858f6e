"""Figures of n-step controllable regions in the style of "Two steps is enough" (Figs. 2, 3).

``regions_figure(reg)`` draws (a) the regions C_n as nested bars along the section-state
axis (the mid-stance rate), (b) the extended regions C-bar_n^{x_st} and (c) C-bar_n^p as
nested shades (darkest for n = 1), with the boundary of the last computed region (C_inf when
converged) as a line: the paper's Fig. 2 for the unconstrained IP.
``limited_regions_figure(reg_limited, reg_free)`` draws the same for a model with actuation
limits, with the unconstrained model's regions dimly behind: the paper's Fig. 3.
``state_action_figure(reg)`` draws one control's extended region of one step alone (with the
viability kernel as the target: the viable state-action set).
``save(fig, path)`` writes a PNG atomically. Axes are in the model's non-dimensional units
(m = l = g = 1).

Only :class:`matplotlib.figure.Figure` objects are used (no pyplot global state), so this
works under any backend, including Agg on headless machines.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib import colormaps
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ._io import atomic_write
from .deprecation import deprecated
from .errors import InvalidArgument
from .intervals import measure

__all__ = [
    "regions_figure",
    "limited_regions_figure",
    "state_action_figure",
    "save",
    "shown_steps",
    "MAX_SHADES",
    "AXIS_LABELS",
    "sweep_figure",
    "sweep_layout",
    "PAPER_CASES",
    "MAX_SWEEP_ROWS",
]

#: at most this many nested shades; later steps are grouped into the last shade
MAX_SHADES = 8

#: axis labels (non-dimensional names as in the paper)
AXIS_LABELS = {
    "theta0": r"$\dot{\theta}_0$  (mid-stance rate)",
    "x_st": r"$x_{st}$  (step length)",
    "p": r"$p$  (push-off)",
    "v0": r"$v_0$  (mid-stance hip speed)",
    "X": r"$X$  (step length)",
    "T": r"$T$  (step time from mid-stance)",
}

_MATH_NAMES = {"x_st": r"x_{st}", "p": r"p", "theta0": r"\dot{\theta}_0", "v0": r"v_0"}


def _state_key(reg) -> str:
    return "v0" if getattr(reg, "model", "") == "lip" else "theta0"


_LIMIT_TEXT = {  # key -> (format, value is "inactive")
    "p_max": (r"$p \leq {v}$", lambda v: math.isinf(v)),
    "t_min": (r"$t_{{st}} \geq {v}$", lambda v: v <= 0.0),
    "x_min": (r"$x_{{st}} \geq {v}$", lambda v: v <= 0.0),
    "x_max": (r"$x_{{st}} \leq {v}$", lambda v: v >= 2.0),
}
_TARGET_COLOR = "#c0392b"
_BOUNDARY_COLOR = "black"
_FREE_BOUNDARY_COLOR = "0.45"


# ---------------------------------------------------------------- step selection / labels
def _overall_convergence(reg) -> int | None:
    """Smallest n with C_n, C-bar_n^x_st and C-bar_n^p all equal to their limits, or None."""
    return reg.converged_at.overall


def shown_steps(reg, max_shades: int = MAX_SHADES) -> list:
    """The steps drawn as shades: a list of ``(n, label)`` (n = 1 .. nsteps, at most
    ``max_shades`` entries). Steps past convergence are identical and not repeated; when more
    steps remain than shades, the last shade is the last computed step and stands for all
    steps from ``max_shades`` on (labelled C_inf when converged)."""
    if max_shades < 1:
        raise ValueError(f"max_shades must be >= 1, got {max_shades!r}")
    K = reg.nsteps
    conv = _overall_convergence(reg)
    last = K if conv is None else max(1, min(K, conv))
    if last <= max_shades:
        ns = list(range(1, last + 1))
        grouped = False
    else:
        ns = list(range(1, max_shades)) + [last]
        grouped = True
    out = []
    for n in ns:
        if n == last and conv is not None:
            label = r"$C_\infty$" if grouped else rf"$C_{{{n}}} = C_\infty$"
        elif n == last and grouped:
            label = rf"$C_{{{max_shades}}} \ldots C_{{{n}}}$"
        else:
            label = rf"$C_{{{n}}}$"
        out.append((n, label))
    return out


def _boundary_label(reg) -> str:
    if _overall_convergence(reg) is not None:
        return r"$C_\infty$ boundary"
    return rf"$C_{{{reg.nsteps}}}$ boundary (not converged)"


def _fmt(v) -> str:
    return f"{float(v):.4g}"


def _target_text(reg) -> str:
    t = np.asarray(reg.target, dtype=float).reshape(-1, 2)
    name = r"v_t" if _state_key(reg) == "v0" else r"\dot{\theta}_t"
    if t.shape[0] == 1 and t[0, 0] == t[0, 1]:
        return rf"target ${name} = {_fmt(t[0, 0])}$"
    parts = [rf"[{_fmt(a)}, {_fmt(b)}]" for a, b in t]
    return rf"target ${name} \in$ " + r" $\cup$ ".join(parts)


def _limits_text(reg) -> str:
    parts = []
    lip = _state_key(reg) == "v0"
    for k, v in (reg.limits or {}).items():
        v = float(v)
        if lip and k == "p_max":
            continue  # the LIP has no push-off
        if k in _LIMIT_TEXT:
            fmt, inactive = _LIMIT_TEXT[k]
            if lip:
                fmt = fmt.replace("t_{{st}}", "T").replace("x_{{st}}", "X")
            if not inactive(v):
                parts.append(fmt.format(v=_fmt(v)))
        elif not (math.isinf(v) or v == 0.0):
            parts.append(f"{k} = {_fmt(v)}")
    return ", ".join(parts) if parts else "no actuation limits"


def _convergence_text(reg) -> str:
    conv = reg.converged_at.as_dict()
    if all(v is None for v in conv.values()):
        return f"not converged in {reg.nsteps} steps"
    bits = []
    for k, v in conv.items():
        if v is None:
            bits.append(
                rf"$\bar{{C}}^{{{_MATH_NAMES.get(k, k)}}}$ not converged"
                if k != "C"
                else r"$C$ not converged"
            )
        elif k == "C":
            bits.append(rf"$C_{{{v}}} = C_\infty$")
        else:
            bits.append(
                rf"$\bar{{C}}_{{{v}}}^{{{_MATH_NAMES.get(k, k)}}} = "
                rf"\bar{{C}}_\infty^{{{_MATH_NAMES.get(k, k)}}}$"
            )
    return ", ".join(bits)


def _colors(m: int, cmap="Blues_r", lo=0.0, hi=0.75):
    """m colours from a sequential map: index 0 (n = 1) darkest."""
    cm = colormaps[cmap]
    if m == 1:
        return [cm(lo + 0.2 * (hi - lo))]
    return [cm(lo + (hi - lo) * j / (m - 1)) for j in range(m)]


def _greys(m: int, lo=0.80, hi=0.93):
    """m opaque light greys (the dim background of limited_regions_figure), index 0
    darkest."""
    if m == 1:
        return [(lo,) * 3 + (1.0,)]
    return [(lo + (hi - lo) * j / (m - 1),) * 3 + (1.0,) for j in range(m)]


# ---------------------------------------------------------------- region geometry
def _strip_runs(grid, ext_step, Cn, smooth=True):
    """Geometry of one extended region from its per-grid-point intervals.

    Returns a list of runs (one per interval [a, b] of C_n); a run is a list of contiguous
    strips ``(x0, x1, A0, A1)`` where A0, A1 are (k, 2) interval arrays of control values at
    x0 and x1 (equal k; piece j is the trapezoid between A0[j] and A1[j]). Consecutive grid
    points with the same number of intervals are joined linearly (``smooth``), otherwise each
    grid point's intervals are held constant over half a grid cell on either side. At the ends
    of a C_n interval the end sections are held constant towards the C_n end point, over at
    most half a grid cell (a whole cell when the grid point beyond lies in C_n but has no
    section), so the shades never claim much more than one bar per grid column would.
    """
    grid = np.asarray(grid, dtype=float)
    N = grid.size
    if N == 0:
        return []
    span = float(grid[-1] - grid[0]) if N > 1 else 1.0
    eps = 1e-9 * max(span, 1.0)
    empty = np.zeros((0, 2))
    ivs = [np.asarray(e, dtype=float).reshape(-1, 2) for e in ext_step]
    ivs = [a if a.size else empty for a in ivs]
    iv = ivs.__getitem__

    def half(i, side):  # half the grid spacing on the given side of grid point i
        if N == 1:
            return 0.5 * eps
        j = i - 1 if side < 0 else i + 1
        j = min(max(j, 0), N - 1)
        if j == i:
            j = i + 1 if side < 0 else i - 1
        return 0.5 * abs(grid[i] - grid[j])

    runs = []
    for a, b in np.asarray(Cn, dtype=float).reshape(-1, 2):
        idx = np.nonzero((grid >= a - eps) & (grid <= b + eps))[0]
        full = [int(i) for i in idx if len(iv(int(i)))]
        if not full:
            continue
        # grid points at the ends of a C_n interval with no section (e.g. theta0 = 0, where the
        # robot stands still) are left out; the neighbouring section then extends over up to a
        # whole grid cell towards the C_n end point instead of half a cell
        i0, i1 = full[0], full[-1]
        reach0 = 2.0 if i0 > idx[0] else 1.0
        reach1 = 2.0 if i1 < idx[-1] else 1.0
        run = []
        x0 = max(a, grid[i0] - reach0 * half(i0, -1))
        if x0 < grid[i0]:
            run.append((x0, grid[i0], iv(i0), iv(i0)))
        for i in range(i0, i1):
            A, B = iv(i), iv(i + 1)
            if smooth and len(A) == len(B):
                run.append((grid[i], grid[i + 1], A, B))
            else:
                m = 0.5 * (grid[i] + grid[i + 1])
                run.append((grid[i], m, A, A))
                run.append((m, grid[i + 1], B, B))
        x1 = min(b, grid[i1] + reach1 * half(i1, +1))
        if x1 > grid[i1]:
            run.append((grid[i1], x1, iv(i1), iv(i1)))
        if not run:  # a C_n interval holding a single grid point and no width around it
            run.append((grid[i0], grid[i0], iv(i0), iv(i0)))
        runs.append(run)
    return runs


def _polygons(runs):
    """Fill polygons: the pieces of strips that join continuously (same number of pieces,
    same sections at the common edge) are merged into one polygon per piece, so there are
    no antialiasing seams inside a shade."""
    polys = []
    for run in runs:
        chain = []
        for strip in run + [None]:
            if chain and (
                strip is None
                or len(strip[2]) != len(chain[-1][3])
                or (strip[2] is not chain[-1][3] and not np.array_equal(strip[2], chain[-1][3]))
                or strip[0] != chain[-1][1]
            ):
                for j in range(len(chain[0][2])):
                    lower = [(x0, A0[j, 0]) for x0, _, A0, _ in chain]
                    upper = [(x0, A0[j, 1]) for x0, _, A0, _ in chain]
                    x1, A1 = chain[-1][1], chain[-1][3]
                    polys.append(lower + [(x1, A1[j, 0]), (x1, A1[j, 1])] + upper[::-1])
                chain = []
            if strip is not None and len(strip[2]):
                chain.append(strip)
    return polys


def _symdiff(A, B):
    """Symmetric difference of two unions of closed intervals, as merged (lo, hi) pairs."""
    pts = sorted({float(v) for v in np.ravel(A)} | {float(v) for v in np.ravel(B)})
    inside = lambda I, y: any(lo <= y <= hi for lo, hi in I)
    out = []
    for y0, y1 in zip(pts[:-1], pts[1:]):
        ym = 0.5 * (y0 + y1)
        if inside(A, ym) != inside(B, ym):
            if out and out[-1][1] == y0:
                out[-1] = (out[-1][0], y1)
            else:
                out.append((y0, y1))
    return out


def _outline(runs):
    """Line segments of the boundary of the region described by ``runs``."""
    segs = []
    empty = np.zeros((0, 2))
    for run in runs:
        for x0, x1, A0, A1 in run:
            for (l0, h0), (l1, h1) in zip(A0, A1):
                segs.append([(x0, l0), (x1, l1)])
                segs.append([(x0, h0), (x1, h1)])
        # vertical edges where the sections jump: run ends and breaks between strips
        breaks = [(run[0][0], empty, run[0][2])]
        breaks += [(s[1], s[3], t[2]) for s, t in zip(run[:-1], run[1:])]
        breaks.append((run[-1][1], run[-1][3], empty))
        for x, L, R in breaks:
            if L is R or (len(L) == len(R) and np.array_equal(L, R)):
                continue  # the sections join: no vertical edge
            for lo, hi in _symdiff(L, R):
                segs.append([(x, lo), (x, hi)])
    return segs


def _control_range(reg, name):
    """(smallest, largest) value of control ``name`` in the extended regions, at most and at
    least 0."""
    f8 = np.dtype(float)
    parts = [
        a.reshape(-1) if type(a) is np.ndarray and a.dtype == f8 else np.asarray(a, f8).reshape(-1)
        for step in reg.extended.get(name, [])
        for a in step
    ]
    parts = [a for a in parts if a.size]
    if not parts:
        return 0.0, 0.0
    v = np.concatenate(parts)
    return min(0.0, float(np.min(v))), max(0.0, float(np.max(v)))


# ---------------------------------------------------------------- panels
def _draw_extended(
    ax,
    reg,
    name,
    steps,
    colors,
    *,
    zorder=2.0,
    smooth=True,
    boundary_color=_BOUNDARY_COLOR,
    boundary_lw=1.3,
    boundary_ls="-",
):
    ext = reg.extended[name]
    for (n, _), col in reversed(list(zip(steps, colors))):
        runs = _strip_runs(reg.grid, ext[n], reg.C[n], smooth=smooth)
        polys = _polygons(runs)
        if polys:
            ax.add_collection(
                PolyCollection(
                    polys, facecolors=[col], edgecolors=[col], linewidths=0.4, zorder=zorder
                )
            )
    last = reg.nsteps
    runs = _strip_runs(reg.grid, ext[last], reg.C[last], smooth=smooth)
    segs = _outline(runs)
    if segs and boundary_color is not None:
        ax.add_collection(
            LineCollection(
                segs,
                colors=boundary_color,
                linewidths=boundary_lw,
                linestyles=boundary_ls,
                zorder=zorder + 0.5,
                capstyle="round",
                joinstyle="round",
            )
        )


def _draw_bars(ax, rows, colors, *, height=0.56, zorder=2.0, edge=None, lw=0.0):
    for (y, Cn), col in zip(rows, colors):
        iv = np.asarray(Cn, dtype=float).reshape(-1, 2)
        if iv.size == 0:
            continue
        ax.broken_barh(
            [(lo, hi - lo) for lo, hi in iv],
            (y - height / 2, height),
            facecolors=col,
            edgecolors=edge if edge is not None else col,
            linewidth=lw,
            zorder=zorder,
        )


def _draw_target(ax, reg, y=None):
    for lo, hi in np.asarray(reg.target, dtype=float).reshape(-1, 2):
        if y is None:  # a faint vertical guide in the extended-region panels
            if hi - lo > 0:
                ax.axvspan(lo, hi, color=_TARGET_COLOR, alpha=0.12, lw=0, zorder=3.0)
            else:
                ax.axvline(lo, color=_TARGET_COLOR, lw=0.9, ls=":", alpha=0.9, zorder=3.0)
        elif hi - lo > 0:
            ax.broken_barh([(lo, hi - lo)], (y - 0.3, 0.6), facecolors=_TARGET_COLOR, zorder=3)
        else:
            ax.plot([lo], [y], marker="D", ms=6, color=_TARGET_COLOR, zorder=3, ls="none")


def _build(reg, free=None, title=None, max_shades=MAX_SHADES, smooth=True):
    if reg.nsteps < 1 or not reg.extended:
        raise ValueError("the regions hold no steps (nsteps = 0): nothing to plot")
    steps = shown_steps(reg, max_shades)
    colors = _colors(len(steps))
    names = tuple(reg.control_names)
    fig = Figure(figsize=(12.0, 8.2), layout="constrained")
    gs = fig.add_gridspec(2, 2, height_ratios=[1.0, 2.1])
    ax_a = fig.add_subplot(gs[0, :])
    if len(names) == 1:  # one control: one panel of extended regions, the full width
        panels = ((fig.add_subplot(gs[1, :]), names[0], "b"),)
    else:
        ax_b = fig.add_subplot(gs[1, 0])
        ax_c = fig.add_subplot(gs[1, 1], sharex=ax_b)
        panels = ((ax_b, names[0], "b"), (ax_c, names[1], "c"))

    x_lo, x_hi = float(reg.grid[0]), float(reg.grid[-1])
    if free is not None:
        x_lo, x_hi = min(x_lo, float(free.grid[0])), max(x_hi, float(free.grid[-1]))
        free_steps = shown_steps(free, max_shades)
        greys = _greys(len(free_steps))

    # (a) C_n as nested bars, one row per shown step above the target C_0; every row also
    # shows the extent of the last computed C_n (C_inf when converged) as an outline
    last_C = reg.C[reg.nsteps]
    rows = [(j + 1, reg.C[n]) for j, (n, _) in enumerate(steps)]
    top = len(steps)
    if free is not None:
        frow = [(j + 1, free.C[min(n, free.nsteps)]) for j, (n, _) in enumerate(steps)]
        _draw_bars(ax_a, frow, [_greys(1)[0]] * len(frow), height=0.8, zorder=1.5)
    _draw_bars(ax_a, rows, colors, zorder=2.0)
    _draw_bars(
        ax_a,
        [(y, last_C) for y, _ in rows],
        ["none"] * len(rows),
        edge=_BOUNDARY_COLOR,
        lw=0.9,
        zorder=2.5,
    )
    _draw_target(ax_a, reg, y=0)
    for lo, hi in np.asarray(last_C).reshape(-1, 2):
        for x in (lo, hi):
            ax_a.axvline(x, color=_BOUNDARY_COLOR, lw=0.8, ls="--", alpha=0.5, zorder=1.8)
    inf_len = measure(last_C)
    conv = _overall_convergence(reg)
    inf_name = r"$C_\infty$" if conv is not None else rf"$C_{{{reg.nsteps}}}$"
    ax_a.set_yticks(range(top + 1), [r"$C_0$"] + [lab for _, lab in steps])
    ax_a.set_ylim(-0.6, top + 0.6)
    ax_a.set_xlim(x_lo, x_hi)
    ax_a.set_xlabel(AXIS_LABELS[_state_key(reg)])
    ax_a.set_title(r"(a)  n-step controllable regions $C_n$", loc="left")
    # share of C_inf (or of the last computed C_n) per row, as right-hand tick labels
    ax_r = ax_a.twinx()
    ax_r.set_ylim(ax_a.get_ylim())
    share = lambda c: "" if inf_len <= 0 else f"{100.0 * measure(c) / inf_len:.0f}%"
    ax_r.set_yticks(range(top + 1), [""] + [share(c) for _, c in rows])
    ax_r.tick_params(axis="y", length=0, labelsize=9, labelcolor="0.3")
    ax_r.set_ylabel(f"length / length of {inf_name}", color="0.3", fontsize=9)
    ax_a.grid(axis="x", color="0.9", lw=0.6, zorder=0)
    ax_a.set_axisbelow(True)

    # (b), (c) extended regions
    for ax, name, letter in panels:
        mname = _MATH_NAMES.get(name, name)
        ymin, ymax = _control_range(reg, name)
        if free is not None and name in free.extended:
            _draw_extended(
                ax,
                free,
                name,
                free_steps,
                greys,
                zorder=1.2,
                smooth=smooth,
                boundary_color=_FREE_BOUNDARY_COLOR,
                boundary_lw=0.8,
                boundary_ls=(0, (4, 2)),
            )
            fmin, fmax = _control_range(free, name)
            ymax, ymin = max(ymax, fmax), min(ymin, fmin)
        _draw_extended(ax, reg, name, steps, colors, zorder=2.0, smooth=smooth)
        _draw_target(ax, reg)
        ax.set_xlim(x_lo, x_hi)
        if ymin < 0.0:  # controls below 0 (an angle of attack): a margin on both sides
            pad = 0.06 * (ymax - ymin)
            ax.set_ylim(ymin - pad, ymax + pad)
        else:
            ax.set_ylim(0.0, 1.06 * ymax if ymax > 0 else 1.0)
        ax.set_xlabel(AXIS_LABELS[_state_key(reg)])
        ax.set_ylabel(AXIS_LABELS.get(name, name))
        ax.set_title(rf"({letter})  extended regions $\bar{{C}}_n^{{{mname}}}$", loc="left")
        ax.grid(color="0.92", lw=0.6, zorder=0)
        ax.set_axisbelow(True)

    # legend: one patch per shown step, the boundary, the target (and the unconstrained model)
    handles = [Patch(facecolor=c, edgecolor=c, label=lab) for (_, lab), c in zip(steps, colors)]
    handles.append(Line2D([], [], color=_BOUNDARY_COLOR, lw=1.3, label=_boundary_label(reg)))
    if free is not None:
        handles.append(
            Patch(
                facecolor=greys[0],
                edgecolor=_FREE_BOUNDARY_COLOR,
                ls="--",
                lw=0.8,
                label="unconstrained model",
            )
        )
    handles.append(
        Line2D([], [], color=_TARGET_COLOR, marker="D", ls=":", ms=5, lw=0.8, label=r"target $C_0$")
    )
    ax_a.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.07, 1.02),
        frameon=False,
        fontsize=10,
        handlelength=1.8,
    )

    if title is None:
        head = f"{reg.model.upper()} model" if reg.model else "n-step controllable regions"
        title = f"{head}: {_target_text(reg)}; {_limits_text(reg)}\n{_convergence_text(reg)}"
        if free is not None:
            title += f"  (grey: unconstrained, {_limits_text(free)})"
    fig.suptitle(title, fontsize=12)
    return fig


def regions_figure(reg, title=None, *, max_shades: int = MAX_SHADES, smooth: bool = True) -> Figure:
    """The regions of one :class:`~stepreach.Regions` result in three panels (the layout of
    the paper's Fig. 2): (a) C_n as nested bars along the section state, the target C_0 and
    C_inf (or the last computed C_n); (b), (c) the extended regions C-bar_n^{x_st} and
    C-bar_n^p (one panel (b) for a one-control model) as nested shades over (state, control)
    (darkest for n = 1), with the boundary of the last computed region as a line. ``max_shades`` caps the shades shown (later steps are
    grouped into the last); ``smooth`` joins neighbouring grid columns linearly instead of
    drawing one bar per grid column. Returns a :class:`matplotlib.figure.Figure` (write it
    with :func:`save`)."""
    return _build(reg, None, title, max_shades, smooth)


def limited_regions_figure(
    reg_limited, reg_free, title=None, *, max_shades: int = MAX_SHADES, smooth: bool = True
) -> Figure:
    """The panels of :func:`regions_figure` for ``reg_limited`` (a model with actuation
    limits), with the regions of the unconstrained model ``reg_free`` drawn dimly (grey)
    behind (the layout of the paper's Fig. 3)."""
    return _build(reg_limited, reg_free, title, max_shades, smooth)


def state_action_figure(
    reg,
    control: str | None = None,
    n: int = 1,
    *,
    state_label: str | None = None,
    control_label: str | None = None,
    title: str | None = None,
) -> Figure:
    """The state-action set of step ``n`` of ``reg`` in one panel: the states on the
    horizontal axis, ``control`` (default: the first) on the vertical, shaded where a viable
    step lands in C_{n-1} (the extended region C-bar_n of that control; with the viability
    kernel as the target and n = 1, the viable state-action set). Its boundary is drawn as
    refined: the control's ends at each grid state, joined linearly between them, and the
    state ends of C_n. Returns a :class:`matplotlib.figure.Figure`."""
    names = tuple(reg.control_names)
    control = names[0] if control is None else control
    if control not in names:
        raise InvalidArgument(f"control must be one of {list(names)}, got {control!r}")
    if not (isinstance(n, int) and 1 <= n <= reg.nsteps):
        raise InvalidArgument(f"n must be an int in [1, {reg.nsteps}], got {n!r}")
    fig = Figure(figsize=(8.0, 5.2), layout="constrained")
    ax = fig.add_subplot()
    col = _colors(1)[0]
    runs = _strip_runs(reg.grid, reg.extended[control][n], reg.C[n])
    polys = _polygons(runs)
    if polys:
        ax.add_collection(PolyCollection(polys, facecolors=[col], edgecolors=[col], linewidths=0.4))
    segs = _outline(runs)
    if segs:
        ax.add_collection(LineCollection(segs, colors=_BOUNDARY_COLOR, linewidths=1.2))
    lo, hi = _control_range(reg, control)
    pad = 0.06 * (hi - lo) if hi > lo else 1.0
    ax.set_xlim(float(reg.grid[0]), float(reg.grid[-1]))
    ax.set_ylim(lo - pad if lo < 0 else 0.0, hi + pad)
    ax.set_xlabel(state_label or AXIS_LABELS[_state_key(reg)])
    ax.set_ylabel(control_label or AXIS_LABELS.get(control, control))
    ax.grid(color="0.92", lw=0.6, zorder=0)
    ax.set_axisbelow(True)
    ax.legend(
        handles=[
            Patch(
                facecolor=col,
                edgecolor=col,
                label=rf"viable steps into {'the target ' if n == 1 else ''}$C_{{{n - 1}}}$",
            ),
            Line2D([], [], color=_BOUNDARY_COLOR, lw=1.2, label="refined boundary"),
        ],
        loc="best",
        frameon=False,
    )
    fig.suptitle(title or f"{reg.model}: state-action set of step {n}", fontsize=12)
    return fig


# ---- sweeps: |C_2| / |C_inf| over two axes of a sweep ----
# the paper's two cases: Fig. 2 (no limits) and Fig. 3 (p_max = 0.25, t_min = 0.5)
PAPER_CASES = (
    {"label": "Fig. 3: p$_{max}$ = 0.25, t$_{min}$ = 0.5", "p_max": 0.25, "t_min": 0.5},
    {
        "label": "Fig. 2: no limits (p$_{max}$ = $\\infty$, t$_{min}$ = 0)",
        "p_max": math.inf,
        "t_min": 0.0,
    },
)

# axis labels of sweep axes; any other axis is labelled by its name, subscript set ("x_max")
_SWEEP_LABELS = {
    "p_max": "p$_{max}$ (push-off limit)",
    "t_min": "t$_{st,min}$ (minimum step time)",
    "mass_ratio": "leg mass ratio m / M",
    "target": "target $\\dot\\theta_t$",
    "tau_max": "$\\tau_{max}$",
}


def _sweep_label(name: str) -> str:
    base, _, sub = name.partition("_")
    return _SWEEP_LABELS.get(name, f"{base}$_{{{sub}}}$" if sub in ("min", "max") else name)


#: at most this many rows of panels (one per value of the axes beyond the two mapped)
MAX_SWEEP_ROWS = 12


def sweep_layout(axes, x=None, y=None):
    """Which axes of a sweep the figure maps and which it draws a row of panels for:
    ``axes`` is [(name, values)] (values of more than one make an axis); returns (x, y, rows)
    with ``rows`` the names of the other axes (one row of panels per combination of their
    values). By default x and y are the first two numeric axes (the law is not mapped).
    InvalidArgument if there are not two, or more than MAX_SWEEP_ROWS rows."""
    from .errors import InvalidArgument

    multi = [(a, list(v)) for a, v in axes if len(v) > 1]
    numeric = [a for a, v in multi if not any(isinstance(t, str) for t in v)]
    names = [a for a, _ in multi]
    for a in (x, y):
        if a is not None and a not in numeric:
            raise InvalidArgument(
                f"{a} is not a numeric axis of more than one value of the sweep (those: {numeric})"
            )
    if x is None or y is None:
        rest = [a for a in numeric if a not in (x, y)]
        if len(rest) < (x is None) + (y is None):
            raise InvalidArgument(
                f"the map needs two numeric axes of more than one value, the "
                f"sweep has {numeric or 'none'} (a law axis is not mapped)"
            )
        x = x if x is not None else rest.pop(0)
        y = y if y is not None else rest.pop(0)
    if x == y:
        raise InvalidArgument(f"x and y must be two axes, got {x} twice")
    rows = [a for a in names if a not in (x, y)]
    n = math.prod(len(v) for a, v in multi if a in rows)
    if n > MAX_SWEEP_ROWS:
        raise InvalidArgument(
            f"the figure maps {x} and {y} and draws a row of panels per value "
            f"of {', '.join(rows)}: {n} rows, at most {MAX_SWEEP_ROWS} (fewer "
            f"values, or a sweep of two axes)"
        )
    return x, y, rows


def _axis_positions(values):
    """Where the values of a mapped axis are drawn: themselves, and +inf (p_max, tau_max: no
    limit) one step beyond the largest finite value, as a labelled column of its own.
    Returns (positions, ticks or None)."""
    v = np.asarray(values, dtype=float)
    inf = np.isinf(v)
    if not inf.any():
        return v, None
    fin = np.sort(v[~inf])
    step = fin[-1] - fin[-2] if fin.size >= 2 else (abs(fin[-1]) if fin.size and fin[-1] else 1.0)
    pos = v.copy()
    pos[inf] = (fin[-1] if fin.size else 0.0) + step
    shown = fin if fin.size <= 8 else fin[np.linspace(0, fin.size - 1, 6).round().astype(int)]
    ticks = (list(shown) + [pos[inf][0]], [f"{t:g}" for t in shown] + ["$\\infty$"])
    return pos, ticks


def sweep_figure(ds, x=None, y=None, legmass=None):
    """|C_2| / |C_inf| over two axes ``x``, ``y`` of a sweep ``ds`` (contours at 0.95 and
    0.99, the paper's cases marked where they fall on the axes) beside the step at which C_n
    converged; one row of these panels per value of each further axis (:func:`sweep_layout`);
    p_max = inf (no limit) is drawn as a column of its own, labelled, after the finite values.
    With ``legmass`` (a sweep of model "legmass" over ``mass_ratio`` and ``law``) a third panel
    of |C_1| / |C_inf| and |C_2| / |C_inf| against m / M for each swing law."""
    import itertools

    from .sweeps import sweep_document

    dims = list(ds["status"].dims)
    for a in (x, y):
        if a is not None and a not in dims:
            raise InvalidArgument(f"{a} is not an axis of the sweep (axes: {dims})")
    x, y, rows = sweep_layout([(d, ds[d].values.tolist()) for d in dims], x, y)
    single = {d: 0 for d in dims if d not in (x, y) and d not in rows}
    combos = list(itertools.product(*(range(ds.sizes[d]) for d in rows)))
    doc = sweep_document(ds)
    ncol = 3 if legmass is not None else 2
    fig = Figure(figsize=(5.2 * ncol, 4.6 * len(combos)), layout="constrained")
    axs = fig.subplots(len(combos), ncol, squeeze=False)
    for r, combo in enumerate(combos):
        sel = ds.isel({**single, **dict(zip(rows, combo))})
        where = ", ".join(
            f"{d} = {sel[d].values.item():g}"
            if not isinstance(sel[d].values.item(), str)
            else f"{d} = {sel[d].values.item()}"
            for d in rows
        )
        _sweep_row(axs[r], sel.sortby([x, y]).transpose(y, x), x, y, doc, where)
        if legmass is not None:
            if r == 0:
                _legmass_panel(axs[r][2], legmass)
            else:
                axs[r][2].set_axis_off()
    return fig


def _sweep_row(axs, sel, x, y, doc, where):
    """The two panels of one row: the map of |C_2| / |C_inf| and the convergence step."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    from .sweeps import STATUS_DONE

    X, xticks = _axis_positions(sel[x].values)
    Y, yticks = _axis_positions(sel[y].values)
    done = sel["status"].values == STATUS_DONE
    r2 = np.where(done, sel["ratio_2"].values, np.nan)
    conv = np.where(done, sel["converged_C"].values, -2).astype(float)

    def axes_labels(ax):
        ax.set_xlabel(_sweep_label(x))
        ax.set_ylabel(_sweep_label(y))
        if xticks is not None:
            ax.set_xticks(*xticks)
        if yticks is not None:
            ax.set_yticks(*yticks)

    ax = axs[0]
    m = ax.pcolormesh(
        X,
        Y,
        r2,
        shading="nearest",
        cmap="viridis",
        vmin=max(0.0, np.nanmin(r2) if np.isfinite(r2).any() else 0.0),
        vmax=1.0,
    )
    fig = ax.figure
    fig.colorbar(m, ax=ax, label="|C$_2$| / |C$_\\infty$|")
    if X.size > 1 and Y.size > 1 and np.isfinite(r2).sum() >= 4:
        cs = ax.contour(
            X,
            Y,
            np.where(np.isfinite(r2), r2, 1.0),
            levels=[0.95, 0.99],
            colors=["w", "k"],
            linewidths=[1.2, 1.6],
            linestyles=["--", "-"],
        )
        ax.clabel(cs, fmt={0.95: "0.95", 0.99: "0.99"}, fontsize=8)
    nan = ~np.isfinite(r2) & done
    if nan.any():
        yy, xx = np.nonzero(nan)
        ax.plot(X[xx], Y[yy], "x", color="tab:red", ms=5, label="|C$_\\infty$| = 0")
    vals = {x: sel[x].values.astype(float), y: sel[y].values.astype(float)}
    pos = {x: X, y: Y}

    def place(a, v):  # where value v of axis a is drawn (None: off the axis)
        if math.isinf(v):
            hit = np.isinf(vals[a])
            return float(pos[a][hit][0]) if hit.any() else None
        fin = vals[a][np.isfinite(vals[a])]
        return v if fin.size and fin.min() <= v <= fin.max() else None

    for case in PAPER_CASES:
        cx, cy = case.get(x), case.get(y)
        if cx is None or cy is None:
            continue
        px, py = place(x, cx), place(y, cy)
        if px is not None and py is not None:
            ax.plot(px, py, "*", color="tab:orange", mec="k", ms=14, label=case["label"])
        else:
            ax.annotate(
                case["label"] + " lies outside the map",
                xy=(0.02, 0.02),
                xycoords="axes fraction",
                fontsize=7,
                color="w",
            )
    axes_labels(ax)
    fixed = ", ".join(
        f"{k} = {v}"
        for k, v in doc["fixed"].items()
        if k in ("target", "grid", "max_steps")
        or (v not in (None, 0.0, 2.0) and k in ("p_max", "t_min", "x_min", "x_max"))
    )
    ax.set_title(
        f"{doc['model'].upper()}: |C$_2$| / |C$_\\infty$|  ({fixed})"
        + (f"\n{where}" if where else ""),
        fontsize=9,
    )
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper right")
    # the step at which C_n stopped changing
    ax = axs[1]
    ms = int(max(doc["fixed"].get("max_steps", 20) or 20, np.nanmax(conv) if conv.size else 1))
    levels = np.arange(-1.5, ms + 1.5)
    cmap = ListedColormap(
        ["lightgrey"] + [colormaps["plasma_r"](k / max(ms, 1)) for k in range(ms + 1)]
    )
    show = np.where(conv == -2, np.nan, conv)
    m = ax.pcolormesh(X, Y, show, shading="nearest", cmap=cmap, norm=BoundaryNorm(levels, cmap.N))
    cb = fig.colorbar(m, ax=ax, label="n at which C$_n$ = C$_\\infty$ (grey: not within max_steps)")
    cb.set_ticks([t for t in range(-1, ms + 1) if t == -1 or t % max(1, ms // 10) == 0])
    if X.size * Y.size <= 400:
        for j in range(Y.size):
            for i in range(X.size):
                if np.isfinite(show[j, i]):
                    v = int(show[j, i])
                    ax.text(
                        X[i],
                        Y[j],
                        ">" + str(ms) if v < 0 else str(v),
                        ha="center",
                        va="center",
                        fontsize=6,
                        color="k" if v < 0 or v < ms / 2 else "w",
                    )
    axes_labels(ax)
    ax.set_title("step at which C$_n$ converges" + (f" ({where})" if where else ""), fontsize=9)


def _legmass_panel(ax, lm):
    from .sweeps import STATUS_DONE, sweep_document

    if "mass_ratio" not in lm["status"].dims:
        raise InvalidArgument("the leg-mass panel needs a sweep over mass_ratio (and law)")
    laws = (
        list(lm["law"].values)
        if "law" in lm["status"].dims
        else [sweep_document(lm)["fixed"].get("law")]
    )
    styles = {
        "mirror": dict(color="tab:blue", marker="o"),
        "lead": dict(color="tab:red", marker="s"),
    }
    other = [d for d in lm["status"].dims if d not in ("mass_ratio", "law")]
    lm = lm.isel({d: 0 for d in other}) if other else lm
    for law in laws:
        sub = lm.sel(law=law) if "law" in lm["status"].dims else lm
        mu = sub["mass_ratio"].values
        ok = sub["status"].values == STATUS_DONE
        st = styles.get(str(law), dict(color="k", marker="^"))
        ax.plot(
            mu[ok], sub["ratio_2"].values[ok], ls="-", label=f"{law}: |C$_2$|/|C$_\\infty$|", **st
        )
        ax.plot(
            mu[ok],
            sub["ratio_1"].values[ok],
            ls="--",
            mfc="none",
            label=f"{law}: |C$_1$|/|C$_\\infty$|",
            **st,
        )
    doc = sweep_document(lm)
    lim = ", ".join(
        f"{k} = {doc['fixed'][k]}"
        for k in ("p_max", "t_min")
        if doc["fixed"].get(k) not in (None, 0.0)
    )
    ax.set_title(
        f"IP with leg mass ({lim or 'no limits'}; target {doc['fixed'].get('target')}, "
        f"grid {doc['fixed'].get('grid')})",
        fontsize=9,
    )
    ax.axhline(0.99, color="k", lw=0.6, ls=":")
    ax.axhline(0.95, color="grey", lw=0.6, ls=":")
    ax.set_xlabel(_sweep_label("mass_ratio"))
    ax.set_ylabel("fraction of C$_\\infty$")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")


def figure2(reg, title=None, *, max_shades: int = MAX_SHADES, smooth: bool = True) -> Figure:
    """Deprecated name of :func:`regions_figure` (it warns with a DeprecationWarning)."""
    deprecated("stepreach.plot.figure2", "stepreach.plot.regions_figure")
    return regions_figure(reg, title, max_shades=max_shades, smooth=smooth)


def figure3(
    reg_limited, reg_free, title=None, *, max_shades: int = MAX_SHADES, smooth: bool = True
) -> Figure:
    """Deprecated name of :func:`limited_regions_figure` (it warns with a
    DeprecationWarning)."""
    deprecated("stepreach.plot.figure3", "stepreach.plot.limited_regions_figure")
    return limited_regions_figure(
        reg_limited, reg_free, title, max_shades=max_shades, smooth=smooth
    )


def warm_up() -> None:
    """Load what drawing the first figure loads (the fonts, the mathtext parser) ahead of it,
    for a caller with a core to spare (``stepreach paper`` while one figure still computes).
    Changes no figure: only matplotlib's caches are filled."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(1.0, 1.0))
    fig.text(0.5, 0.5, r"$\bar{C}_\infty^{x_{st}}$ (a)", fontsize=10)
    FigureCanvasAgg(fig).draw()


def save(fig: Figure, path) -> None:
    """Write ``fig`` as a PNG (dpi 150) to ``path`` atomically: render to a temporary file
    in the same folder, then rename it over ``path``."""
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=150))
