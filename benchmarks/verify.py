"""The cost of re-checking a result (stepreach.verify) against the cost of computing it.

For the paper's Fig. 2 (no limits) and Fig. 3 (p_max 0.25, t_min 0.5), target 0.3: the region
computation as `stepreach regions` runs it (with the kernel), then the brackets of every
end (of the extended regions, the C_n and the kernel) taken by the model itself (Regions.brackets) and re-integrated with
CVODE's BDF method at tolerances x0.01 (stepreach.verify), in one run. Prints the wall times,
the step maps, whether every bracket holds, and the ratios verify / compute (the goal: at
most 1x) and brackets / compute.

    python benchmarks/verify.py                 # N = 1000, 2 threads
    python benchmarks/verify.py --grid 100 --threads 1
"""

import argparse
import math
import time

import stepreach

import _figures

CASES = {"fig2": dict(p_max=math.inf, t_min=0.0), "fig3": dict(p_max=0.25, t_min=0.5)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    _figures.add_json_option(ap)
    args = ap.parse_args()
    figs = dict(rows=[])
    print(
        f"{'case':5s} {'N':>5s} {'compute s':>10s} {'ends':>7s} {'own s':>7s} {'BDF s':>8s} "
        f"{'BDF maps':>9s} {'holds':>6s} {'BDF/compute':>12s}"
    )
    for name in args.cases:
        model = stepreach.IP(**CASES[name])
        t0 = time.perf_counter()
        reg = stepreach.compute_regions(
            model, 0.3, grid=args.grid, threads=args.threads, progress=False
        )
        compute = time.perf_counter() - t0
        t0 = time.perf_counter()
        own = reg.brackets(threads=args.threads)
        own_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        rep = stepreach.verify(reg, threads=args.threads)
        bdf_s = time.perf_counter() - t0
        row = _figures.run_row(
            reg,
            compute,
            case=name,
            ends=len(rep),
            own_wall=own_s,
            own_holds=own.ok,
            verify_wall=bdf_s,
            verify_maps=rep.step_maps,
            holds=rep.ok,
            verify_over_compute=bdf_s / compute,
            own_over_compute=own_s / compute,
        )
        figs["rows"].append(row)
        print(
            f"{name:5s} {args.grid:5d} {compute:10.2f} {len(rep):7d} {own_s:7.2f} {bdf_s:8.2f} "
            f"{rep.step_maps:9d} {str(rep.ok and own.ok):>6s} {bdf_s / compute:12.2f}",
            flush=True,
        )
        if not rep.ok:
            print(rep.format())
    return _figures.finish(figs, args.json)


if __name__ == "__main__":
    main()
