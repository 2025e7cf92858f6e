"""Region computation cost, side by side in one run: the numeric engine (C: CVODE step maps,
NLopt endpoints) for the paper's Fig. 2 (no limits) and Fig. 3 (p_max = 0.25, t_min = 0.5),
target 0.3, at several grid sizes and thread counts, next to the closed-form Python
computation (stepreach.analytic_regions) of the same C_n, with the boundary error of each.

    python benchmarks/regions.py                    # N = 1000 and 2000, 1 and 2 threads (long)
    python benchmarks/regions.py --grid 100 200     # smaller
    python benchmarks/regions.py --quick            # seconds, for the smoke test
    python benchmarks/regions.py --grid 100 --path auto generic   # both engine paths
    python benchmarks/regions.py --paper 1000       # also `stepreach paper --grid 1000`

Each numeric row prints its wall time over the closed-form computation's ("x cf"). With
--paper N the end-to-end command (both figures with the kernel, plots and files) is timed
too, against the closed-form computation of both figures. With --json PATH the figures are
written to PATH too; ``main`` returns them: ``closed_form`` ({case: {wall, steps}}), ``rows``
(one dict per numeric run: case, path, N, threads, wall, x_cf, evals, steps, C_error,
ext_error, ext_sets_off, same_as_previous_threads: bitwise the same regions as the row with
fewer threads, whose closed-form check it shares), ``speedup_2_over_1`` ({case: {N: ratio}}) and ``paper_wall``.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import _figures
import stepreach
from stepreach import analytic_regions as AR

FIGS = {"Fig. 3 (p_max 0.25, t_min 0.5)": dict(p_max=0.25, t_min=0.5), "Fig. 2 (no limits)": {}}


def c_error(num, cf):
    """max |boundary difference| over the C_n both computed (n >= 1)."""
    err = 0.0
    for n in range(1, min(num.nsteps, len(cf) - 1) + 1):
        a, b = num.C[n], np.asarray(cf[n], dtype=float).reshape(-1, 2)
        err = max(err, np.abs(a - b).max() if a.shape == b.shape else np.inf)
    return err


def ext_error(num, limits):
    """(max endpoint difference, number of interval sets off by more than 1e-8 or in their
    number of pieces) of the extended regions at every grid state and step (closed form)."""
    worst, off, _ = AR.extended_differences(num, **limits)
    return worst, len(off)


def same_regions(a, b):
    """True if two results hold bitwise the same C_n and extended regions."""
    if a is None or a.nsteps != b.nsteps:
        return False
    if not all(np.array_equal(x, y) for x, y in zip(a.C, b.C)):
        return False
    return all(
        np.array_equal(u, v)
        for name in a.extended
        for n in range(1, a.nsteps + 1)
        for u, v in zip(a.extended[name][n], b.extended[name][n])
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, nargs="+", default=[1000, 2000])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--max-steps", type=int, default=20)
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument(
        "--path",
        nargs="+",
        default=["auto"],
        choices=["auto", "generic"],
        help="engine path(s): structured where the model has it, or generic",
    )
    ap.add_argument("--quick", action="store_true", help="grid 12, 3 steps (smoke test)")
    ap.add_argument(
        "--paper",
        type=int,
        default=None,
        metavar="N",
        help="also time `stepreach paper --grid N` end to end",
    )
    _figures.add_json_option(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.grid, args.threads, args.max_steps = [12], [1, 2], 3
    print(
        f"{'case':34s} {'path':>7s} {'N':>5s} {'thr':>3s} {'wall s':>8s} {'x cf':>6s} "
        f"{'step maps':>10s} {'steps':>5s} {'|dC_n|':>8s} {'|dext|':>8s} {'ext sets off':>12s}"
    )
    t_cf_all = 0.0
    figs = dict(closed_form={}, rows=[], speedup_2_over_1={}, paper_wall=None)
    for name, lim in FIGS.items():
        t0 = time.perf_counter()
        cf, _ = AR.regions(0.3, max_steps=args.max_steps, **lim)
        t_cf = time.perf_counter() - t0
        t_cf_all += t_cf
        figs["closed_form"][name] = dict(wall=t_cf, steps=len(cf) - 1)
        print(
            f"{name + ', closed form (Python)':34s} {'-':>7s} {'-':>5s} {'-':>3s} {t_cf:8.2f} "
            f"{1.0:6.2f} {'-':>10s} {len(cf) - 1:5d} {0.0:8.1e} {'-':>8s}"
        )
        walls = {}
        for path in args.path:
            for N in args.grid:
                prev, prev_ext = None, None
                for th in args.threads:
                    t0 = time.perf_counter()
                    r = stepreach.compute_regions(
                        stepreach.IP(**lim),
                        0.3,
                        grid=N,
                        max_steps=args.max_steps,
                        tol=args.tol,
                        threads=th,
                        kernel=False,
                        progress=False,
                        path=path,
                    )
                    wall = time.perf_counter() - t0
                    if path == args.path[0]:
                        walls[(N, th)] = wall
                    # a result bitwise equal to the previous thread count's has its closed-form
                    # check already (the check takes longer than the run)
                    same = same_regions(prev, r)
                    e_ext, n_off = prev_ext if same else ext_error(r, lim)
                    prev, prev_ext = r, (e_ext, n_off)
                    figs["rows"].append(
                        _figures.run_row(
                            r,
                            wall,
                            case=name,
                            path=path,
                            threads=th,
                            x_cf=wall / t_cf,
                            steps=r.nsteps,
                            C_error=c_error(r, cf),
                            ext_error=e_ext,
                            ext_sets_off=n_off,
                            same_as_previous_threads=same,
                        )
                    )
                    print(
                        f"{name:34s} {path:>7s} {N:5d} {th:3d} {wall:8.2f} {wall / t_cf:6.2f} "
                        f"{r.stats['evals']:10d} {r.nsteps:5d} {c_error(r, cf):8.1e} "
                        f"{e_ext:8.1e} {n_off:12d}"
                        + ("  (bitwise = fewer threads)" if same else ""),
                        flush=True,
                    )
        for N in args.grid:
            if (N, 1) in walls and (N, 2) in walls:
                figs["speedup_2_over_1"].setdefault(name, {})[N] = walls[(N, 1)] / walls[(N, 2)]
                print(
                    f"  N = {N}: speed-up 2 threads / 1 thread = {walls[(N, 1)] / walls[(N, 2)]:.2f}"
                )
        if len(args.grid) > 1:
            a, b = args.grid[0], args.grid[-1]
            th = args.threads[0]
            print(f"  N {a} -> {b} ({th} thread): wall x{walls[(b, th)] / walls[(a, th)]:.2f}")
    if args.paper:
        exe = os.path.join(os.path.dirname(sys.executable), "stepreach")
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            subprocess.run(
                [exe, "paper", "--grid", str(args.paper), "--out", out],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            wall = time.perf_counter() - t0
        figs["paper_wall"] = wall
        print(
            f"{'stepreach paper (both figures, kernel)':34s} {'auto':>7s} {args.paper:5d} "
            f"{'2':>3s} {wall:8.2f} {wall / t_cf_all:6.2f}   (x cf: over both closed forms, "
            f"{t_cf_all:.2f} s)"
        )
    return _figures.finish(figs, args.json)


if __name__ == "__main__":
    main()
