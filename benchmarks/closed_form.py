"""The extended regions at every grid state and step against the closed form, for the IP
cases of the test suite (tests/python/test_extended_complete.py) and three more, at large N.

    python benchmarks/closed_form.py                 # N = 1000 and 2000 (long)
    python benchmarks/closed_form.py --grid 200      # smaller
    python benchmarks/closed_form.py --quick         # seconds, for the smoke test
    python benchmarks/closed_form.py --cases 3 4     # some of the cases only

Prints, per case and N: the wall time, step maps, the largest endpoint difference and the
number of interval sets more than 1e-8 off (or with another number of pieces), of how many.
With --json PATH the figures are written to PATH too; ``main`` returns them: ``rows`` (one
dict per case and N: target, limits, N, wall, evals, max_d, sets_off, sets) and
``sets_off_in_all``.
"""

import argparse
import time

import numpy as np

import _figures
import stepreach
from stepreach import analytic_regions as AR

CASES = [  # (target, limits): the seven of test_extended_complete, then three more
    (0.3, {}),
    (0.3, dict(p_max=0.25, t_min=0.5)),
    (0.5, dict(x_max=0.6)),
    (0.2, dict(p_max=0.15)),
    ((0.4, 0.5), dict(p_max=0.3, t_min=0.3)),
    (0.1, {}),
    (0.7, dict(p_max=0.2)),
    (0.3, dict(t_min=0.5)),
    (0.5, dict(p_max=0.1, x_max=1.0)),
    ((0.2, 0.3), dict(x_min=0.2, x_max=0.9)),
]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, nargs="+", default=[1000, 2000])
    ap.add_argument("--max-steps", type=int, default=6)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="grid 12, 2 steps, 2 cases")
    ap.add_argument(
        "--cases",
        type=int,
        nargs="+",
        default=None,
        metavar="K",
        help="only these cases (0-based indices into CASES)",
    )
    _figures.add_json_option(ap)
    args = ap.parse_args(argv)
    cases = CASES if args.cases is None else [CASES[k] for k in args.cases]
    if args.quick:
        args.grid, args.max_steps, cases = [12], 2, CASES[:2]
    print(
        f"{'target':>12s} {'limits':34s} {'N':>5s} {'wall s':>7s} {'step maps':>9s} "
        f"{'max d':>8s} {'sets off':>9s} {'of':>7s}"
    )
    total_off = 0
    figs = dict(rows=[], sets_off_in_all=None)
    for target, lim in cases:
        tg = [tuple(target)] if np.ndim(target) else target
        for N in args.grid:
            t0 = time.perf_counter()
            r = stepreach.compute_regions(
                stepreach.IP(**lim),
                tg,
                grid=N,
                max_steps=args.max_steps,
                threads=args.threads,
                kernel=False,
                progress=False,
            )
            wall = time.perf_counter() - t0
            worst, bad, total = AR.extended_differences(r, **lim)
            total_off += len(bad)
            figs["rows"].append(
                _figures.run_row(
                    r, wall, target=target, limits=lim, max_d=worst, sets_off=len(bad), sets=total
                )
            )
            print(
                f"{str(target):>12s} {str(lim):34s} {N:5d} {wall:7.2f} {r.stats['evals']:9d} "
                f"{worst:8.1e} {len(bad):9d} {total:7d}",
                flush=True,
            )
    print(f"sets off in all: {total_off}")
    figs["sets_off_in_all"] = total_off
    return _figures.finish(figs, args.json)


if __name__ == "__main__":
    main()
