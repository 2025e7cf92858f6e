"""The engine's speed goals, each measured side by side in one run (ratios are the figures;
absolute times on a shared 2-core machine drift between runs):

- the generic path against the structured path at Fig. 3's limits (p_max 0.25, t_min 0.5,
  target 0.3, no kernel, one thread): step maps per grid state and the wall-time ratio
  (goals: at most 100 maps per state, at most 3x);
- Fig. 3 on the structured path, one thread, against the closed-form computation of the same
  regions (stepreach.analytic_regions.regions; goal: at most 1x);
- the leg-mass model with the lead swing law (mass ratio 0.3, the paper's limits, state
  [0, 1.5]) at N = 100, one thread (goal: at most 2 s);
- `stepreach paper` end to end (goal: at most 3 s wall on 2 cores), with --paper;
- `stepreach study leg-mass --grid 100 --tol 1e-9` (goal: at most 30 s on 2 cores), with --study;
- peak memory of a region computation at N = 1000 and 10,000 (benchmarks/memory.py's child).

    python benchmarks/goals.py                      # N = 1000, without paper and study
    python benchmarks/goals.py --paper --study      # everything (minutes)
    python benchmarks/goals.py --quick              # seconds, for the smoke test

With --json PATH the figures are written to PATH too; ``main`` returns them: ``generic``
({N, maps_per_state_generic, maps_per_state_structured, wall_ratio}), ``closed_form``
({N, wall, wall_cf, ratio}), ``lead`` ({N, wall}), ``paper_wall``, ``study_wall`` (None when
not run) and ``memory`` ([{N, peak_mb}]).
"""

import argparse
import subprocess
import sys
import time

import _figures
import memory
import stepreach
from stepreach import analytic_regions as AR

FIG3 = dict(p_max=0.25, t_min=0.5)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def regions(model, N, path="auto", **kw):
    opts = dict(threads=1, kernel=False, progress=False, path=path)
    opts.update(kw)
    return timed(lambda: stepreach.compute_regions(model, 0.3, grid=N, **opts))


def generic_vs_structured(N):
    ip = stepreach.IP(**FIG3)
    s, ts = regions(ip, N, "auto")
    g, tg = regions(ip, N, "generic")
    row = dict(
        N=N,
        maps_per_state_structured=s.stats["evals"] / N,
        maps_per_state_generic=g.stats["evals"] / N,
        wall_structured=ts,
        wall_generic=tg,
        wall_ratio=tg / ts,
    )
    print(
        f"generic / structured, Fig. 3, N = {N}: {row['maps_per_state_generic']:.0f} vs "
        f"{row['maps_per_state_structured']:.1f} step maps per state, wall {tg:.2f} / {ts:.2f} s "
        f"= {row['wall_ratio']:.1f}x (goals: <= 100 maps per state, <= 3x)"
    )
    return row


def against_closed_form(N, max_steps):
    _, t = regions(stepreach.IP(**FIG3), N, max_steps=max_steps)
    _, t_cf = timed(lambda: AR.regions(0.3, max_steps=max_steps, tol=1e-10, **FIG3))
    row = dict(N=N, wall=t, wall_cf=t_cf, ratio=t / t_cf)
    print(
        f"Fig. 3, N = {N}, one thread: {t:.2f} s, closed form {t_cf:.2f} s = "
        f"{row['ratio']:.2f}x (goal: <= 1x)"
    )
    return row


def lead(N):
    lm = stepreach.LegMass(mass_ratio=0.3, law="lead", **FIG3)
    _, t = regions(lm, N, state=(0.0, 1.5))
    print(f"leg mass, lead law, N = {N}, one thread: {t:.2f} s (goal: <= 2 s)")
    return dict(N=N, wall=t)


def command_wall(args):
    _, t = timed(
        lambda: subprocess.run(
            [sys.executable, "-m", "stepreach.cli", *args], check=True, capture_output=True
        )
    )
    return t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=1000)
    ap.add_argument("--lead-grid", type=int, default=100)
    ap.add_argument("--memory-grid", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--paper", action="store_true", help="also time `stepreach paper`")
    ap.add_argument("--study", action="store_true", help="also time the leg-mass study")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke test)")
    _figures.add_json_option(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.grid, args.lead_grid, args.memory_grid = 12, 6, [12, 24]
    figs = dict(
        generic=generic_vs_structured(args.grid),
        closed_form=against_closed_form(args.grid, 3 if args.quick else 20),
        lead=lead(args.lead_grid),
        paper_wall=None,
        study_wall=None,
        memory=[],
    )
    if args.paper:
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            figs["paper_wall"] = command_wall(["paper", "--out", d])
        print(f"stepreach paper: {figs['paper_wall']:.1f} s wall (goal: <= 3 s)")
    if args.study:
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            figs["study_wall"] = command_wall(
                ["study", "leg-mass", "--grid", "100", "--tol", "1e-9", "--out", d]
            )
        print(
            f"stepreach study leg-mass --grid 100 --tol 1e-9: {figs['study_wall']:.1f} s wall "
            "(goal: <= 30 s)"
        )
    for N in sorted(args.memory_grid):
        mb = memory.peak_rss_mb(memory.CHILD.format(N=N))
        figs["memory"].append(dict(N=N, peak_mb=mb))
        print(f"peak memory, N = {N}: {mb:.0f} MB")
    return _figures.finish(figs, args.json)


if __name__ == "__main__":
    main()
