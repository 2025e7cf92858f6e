"""Studies beyond the paper, computed with the region engine.

``leg_mass``: does "two steps is enough" survive leg mass? |C_1| / |C_inf|, |C_2| / |C_inf| and
the n at which C_n and both extended regions stop changing, against m / M, for both swing laws
of :class:`~stepreach.LegMass` and the paper's two limit sets. ``lip``: the same for the LIP's
stopping target against t_min and x_max, next to the closed-form region bounds.

All quantities non-dimensional (g = l = 1; leg-mass models have total mass 1). |C| is the total
length of the intervals of C.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, dataclass

import numpy as np

from . import analytic
from .errors import InvalidArgument
from .intervals import measure
from .models import LIP, LegMass, threads_arg
from .registry import MODELS, default

PAPER_LIMITS = {"none": {}, "paper": {"p_max": 0.25, "t_min": 0.5}}


@dataclass
class StudyRow:
    """One region computation of a study. ``ratio_1``, ``ratio_2``: |C_1| / |C_inf| and
    |C_2| / |C_inf| with C_inf the last computed C_n (C_inf itself when ``converged_C`` is not
    None); None (JSON null) where it is not defined: |C_inf| = 0, or C_2 not computed
    (``max_steps`` 1); ``converged_*``: the first n at which C_n and the extended regions stopped changing
    beyond ``tol`` (None: not within ``max_steps``); ``closed_form_*``: the same from the closed
    form where one exists (LIP); ``seconds``: wall time (with ``threads`` >= 2 the runs overlap,
    one thread each); ``evals``: step-map evaluations."""

    model: str
    law: str
    parameter: str
    value: float
    limits: str
    C_inf_length: float
    ratio_1: float | None
    ratio_2: float | None
    converged_C: int | None
    converged_u0: int | None
    converged_u1: int | None
    nsteps: int
    seconds: float
    evals: int
    closed_form_ratio_1: float | None = None
    closed_form_ratio_2: float | None = None
    closed_form_converged: int | None = None
    closed_form_C_inf_length: float | None = None


def _row(R, model, law, parameter, value, limits, seconds, **extra) -> StudyRow:
    names = R.control_names
    conv = R.converged_at.as_dict()
    Linf = measure(R.C_inf)
    ratio = lambda n: measure(R.C[n]) / Linf if Linf > 0 and R.nsteps >= n else None
    return StudyRow(
        model=model,
        law=law,
        parameter=parameter,
        value=float(value),
        limits=limits,
        C_inf_length=Linf,
        ratio_1=ratio(1),
        ratio_2=ratio(2),
        converged_C=conv["C"],
        converged_u0=conv[names[0]],
        converged_u1=conv[names[1]] if len(names) > 1 else None,
        nsteps=R.nsteps,
        seconds=float(seconds),
        evals=int(R.stats.get("evals", 0)),
        **extra,
    )


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.4f}"


def _say(msg, quiet):
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


def _compute_all(jobs, threads, on_done):
    """The region computations ``jobs`` (each (model, target, options, cost)), ``threads`` of
    them at once with one thread each (the costliest first, so that no long run is left alone
    at the end; the results do not depend on threads or order). ``on_done(k, regions,
    seconds)`` as each finishes. Ctrl-C cancels the running ones and raises
    KeyboardInterrupt."""
    from .compute import RegionRun

    order = sorted(range(len(jobs)), key=lambda k: -jobs[k][3])
    live, started = {}, {}
    try:
        while order or live:
            while order and len(live) < threads:
                k = order.pop(0)
                model, target, opts, _ = jobs[k]
                started[k] = time.monotonic()
                live[k] = RegionRun(model, target, threads=1, **opts)
            for k in [k for k, r in live.items() if r.done()]:
                run = live.pop(k)
                on_done(k, run.result(), time.monotonic() - started[k])
            if live:
                next(iter(live.values())).thread.join(0.05)
    except BaseException:
        for run in live.values():
            run.cancel()
        raise


def leg_mass(
    mass_ratios=(0.0, 0.1, 0.2, 0.3, 0.4, 0.5),
    laws=("mirror", "lead"),
    limit_sets=("none", "paper"),
    target=0.3,
    grid=40,
    max_steps=20,
    tol=1e-6,
    threads=1,
    state=MODELS["legmass"].default_state,
    b=default("legmass", "b"),
    gyration=default("legmass", "gyration"),
    lead=default("legmass", "lead"),
    quiet=True,
) -> list:
    """Region statistics of :class:`~stepreach.LegMass` for each law, limit set and mass
    ratio m / M (legs as uniform rods by default: b = 0.5, gyration 1/sqrt(12)). Targets
    the mid-stance rate ``target``; the state interval ``state`` must hold C_inf (the normal
    force caps the rate at mid-stance at about 1 / sqrt(M + 2m(1 - b)) <= 1.16 here).
    ``threads`` region computations run at once, one thread each (the results do not depend on
    it). Returns a list of :class:`StudyRow`."""
    if isinstance(limit_sets, str) or not all(k in PAPER_LIMITS for k in limit_sets):
        raise InvalidArgument(
            f"limit_sets must be a sequence of names in {sorted(PAPER_LIMITS)}, got {limit_sets!r}"
        )
    if isinstance(laws, str):
        raise InvalidArgument(f"laws must be a sequence of swing laws, got {laws!r}")
    cases = [(limits, law, mu) for limits in limit_sets for law in laws for mu in mass_ratios]
    opts = dict(grid=grid, max_steps=max_steps, tol=tol, state=state, kernel=False)
    jobs = [
        (
            LegMass(mu, b=b, gyration=gyration, law=law, lead=lead, **PAPER_LIMITS[limits]),
            target,
            opts,
            10.0 if law == "lead" and mu > 0 else 1.0,
        )  # the lead law: generic path
        for limits, law, mu in cases
    ]
    rows = [None] * len(cases)

    def done(k, R, seconds):
        limits, law, mu = cases[k]
        rows[k] = r = _row(R, "legmass", law, "mass_ratio", mu, limits, seconds)
        _say(
            f"leg mass {law:6s} limits {limits:5s} m/M {mu:.2f}: |C1|/|Cinf| "
            f"{_fmt(r.ratio_1)} |C2|/|Cinf| {_fmt(r.ratio_2)} converged C {r.converged_C} "
            f"x_st {r.converged_u0} p {r.converged_u1} ({r.seconds:.1f} s)",
            quiet,
        )

    _compute_all(jobs, threads_arg(threads), done)
    return rows


def _lip_closed(t_min, x_max, tol, max_steps):
    if not t_min > 0:
        raise ValueError("the LIP study needs t_min > 0 (C_inf is unbounded at t_min = 0)")
    c = analytic.lip_region_bounds(0.0, 10_000, t_min, x_max)
    c_inf = x_max / (2.0 * math.sinh(t_min))
    small = np.abs(np.diff(np.r_[0.0, c])) <= tol
    conv = int(np.argmax(small)) + 1 if small.any() else None
    return c[0] / c_inf, c[1] / c_inf, conv, c_inf


def lip(
    t_mins=(0.3, 0.4, 0.5, 0.7, 1.0),
    x_maxs=(0.4, 0.6, 0.8, 1.0, 1.2),
    x_max_fixed=1.0,
    t_min_fixed=0.5,
    grid=40,
    max_steps=25,
    tol=1e-6,
    threads=1,
    state=(0.0, 3.0),
    quiet=True,
) -> list:
    """Region statistics of the LIP's stopping target (v = 0) against t_min (at x_max =
    ``x_max_fixed``) and against x_max (at t_min = ``t_min_fixed``), next to the closed form
    (C_n = [0, c_n], c_inf = x_max / (2 sinh t_min), ``analytic.lip_region_bounds``)."""
    cases = [("t_min", t, dict(t_min=t, x_max=x_max_fixed)) for t in t_mins]
    cases += [("x_max", x, dict(t_min=t_min_fixed, x_max=x)) for x in x_maxs]
    opts = dict(grid=grid, max_steps=max_steps, tol=tol, state=state, kernel=False)
    jobs = [(LIP(**lim), 0.0, opts, 1.0) for _, _, lim in cases]
    rows = [None] * len(cases)

    def done(k, R, seconds):
        parameter, value, lim = cases[k]
        r1, r2, conv, c_inf = _lip_closed(lim["t_min"], lim["x_max"], tol, max_steps)
        rows[k] = r = _row(
            R,
            "lip",
            "",
            parameter,
            value,
            f"t_min={lim['t_min']:g},x_max={lim['x_max']:g}",
            seconds,
            closed_form_ratio_1=r1,
            closed_form_ratio_2=r2,
            closed_form_converged=conv,
            closed_form_C_inf_length=c_inf,
        )
        _say(
            f"LIP {parameter} {value:g}: |C1|/|C{r.nsteps}| {_fmt(r.ratio_1)}, closed form "
            f"|C1|/|Cinf| {r1:.4f}, |C2|/|Cinf| {r2:.4f}, converges at n = {conv} "
            f"({r.seconds:.1f} s)",
            quiet,
        )

    _compute_all(jobs, threads_arg(threads), done)
    return rows


def rows_to_json(rows) -> list:
    """Rows as JSON-ready dicts: every float finite, an undefined value None (JSON null)."""
    clean = lambda v: None if isinstance(v, float) and not math.isfinite(v) else v
    return [{k: clean(v) for k, v in asdict(r).items()} for r in rows]


def write_json(path, doc) -> None:
    """Write a study document atomically as strict JSON (no NaN or Infinity tokens: json's
    ``allow_nan=False``; undefined values are null)."""
    from ._io import atomic_write

    text = json.dumps(doc, indent=1, allow_nan=False)
    atomic_write(path, lambda f: f.write(text.encode()))


def _nan(v) -> float:
    return math.nan if v is None else v


def figure_leg_mass(rows, lip_rows=None):
    """The leg-mass study as a figure: |C_1| / |C_inf| and |C_2| / |C_inf| against m / M
    (one panel per limit set, both swing laws), the convergence step, and (if given) the LIP
    study against t_min and x_max with its closed form."""
    from matplotlib.figure import Figure

    ncol = 3 if lip_rows else 2
    fig = Figure(figsize=(4.6 * ncol, 7.2), layout="constrained")
    axs = fig.subplots(2, ncol, squeeze=False)
    styles = {
        "mirror": dict(color="tab:blue", marker="o"),
        "lead": dict(color="tab:red", marker="s"),
    }
    for j, limits in enumerate(("none", "paper")):
        ax, axc = axs[0, j], axs[1, j]
        for law in ("mirror", "lead"):
            rr = sorted(
                (r for r in rows if r.limits == limits and r.law == law), key=lambda r: r.value
            )
            if not rr:
                continue
            x = [r.value for r in rr]
            st = styles[law]
            ax.plot(
                x,
                [_nan(r.ratio_2) for r in rr],
                ls="-",
                label=f"{law}: |C$_2$|/|C$_\\infty$|",
                **st,
            )
            ax.plot(
                x,
                [_nan(r.ratio_1) for r in rr],
                ls="--",
                mfc="none",
                label=f"{law}: |C$_1$|/|C$_\\infty$|",
                **st,
            )
            conv = lambda v, r: v if v is not None else r.nsteps + 1
            axc.plot(x, [conv(r.converged_C, r) for r in rr], ls="-", label=f"{law}: C$_n$", **st)
            axc.plot(
                x,
                [conv(r.converged_u0, r) for r in rr],
                ls=":",
                label=f"{law}: $\\bar C_n^{{x}}$",
                **st,
            )
            axc.plot(
                x,
                [conv(r.converged_u1, r) for r in rr],
                ls="-.",
                mfc="none",
                label=f"{law}: $\\bar C_n^{{p}}$",
                **st,
            )
        title = "no limits" if limits == "none" else "p$_{max}$ = 0.25, t$_{st,min}$ = 0.5"
        ax.set_title(f"IP with leg mass, {title}")
        ax.set_xlabel("leg mass ratio m / M")
        ax.set_ylabel("fraction of C$_\\infty$")
        ax.set_ylim(0.5, 1.02)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="lower left")
        axc.set_xlabel("leg mass ratio m / M")
        from matplotlib.ticker import MaxNLocator

        axc.yaxis.set_major_locator(MaxNLocator(integer=True))
        axc.set_ylabel("n at which the region stops changing")
        axc.grid(alpha=0.3)
        if axc.get_legend_handles_labels()[0]:
            axc.legend(fontsize=7, loc="best")
    if lip_rows:
        for i, parameter in enumerate(("t_min", "x_max")):
            ax = axs[i, 2]
            rr = sorted((r for r in lip_rows if r.parameter == parameter), key=lambda r: r.value)
            x = [r.value for r in rr]
            ax.plot(
                x,
                [r.closed_form_ratio_2 for r in rr],
                "k-",
                label="closed form |C$_2$|/|C$_\\infty$|",
            )
            ax.plot(
                x,
                [r.closed_form_ratio_1 for r in rr],
                "k--",
                label="closed form |C$_1$|/|C$_\\infty$|",
            )
            # numeric C_1, C_2 over the closed-form C_inf (the numeric C_n approach C_inf
            # geometrically and need not have converged within the computed steps)
            n1 = [_nan(r.ratio_1) * r.C_inf_length / r.closed_form_C_inf_length for r in rr]
            n2 = [_nan(r.ratio_2) * r.C_inf_length / r.closed_form_C_inf_length for r in rr]
            ax.plot(
                x, n1, "o", color="tab:green", mfc="none", label="numeric |C$_1$| / |C$_\\infty$|"
            )
            ax.plot(x, n2, "s", color="tab:green", label="numeric |C$_2$| / |C$_\\infty$|")
            fixed = "x$_{max}$ = 1" if parameter == "t_min" else "t$_{min}$ = 0.5"
            ax.set_title(f"LIP, stopping target ({fixed})")
            ax.set_xlabel("t$_{st,min}$" if parameter == "t_min" else "x$_{max}$")
            ax.set_ylabel("fraction of C$_\\infty$")
            ax.set_ylim(0, 1.02)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="lower right" if parameter == "t_min" else "lower left")
    return fig
