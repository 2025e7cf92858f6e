"""The cost of re-checking a result (stepreach.verify) against the cost of computing it.

For the paper's Fig. 2 (no limits) and Fig. 3 (p_max 0.25, t_min 0.5), target 0.3: the region
computation as `stepreach regions` runs it (with the kernel), then the brackets of every
end (of the extended regions, the C_n and the kernel) taken by the model itself (Regions.brackets) and re-integrated with
CVODE's BDF method at tolerances x0.01 (stepreach.verify), in one run. Prints the wall times,
the step maps, whether every bracket holds, and the ratios verify / compute (the goal: at
most 1x) and brackets / compute.

With ``--user-grid N``, also the paper's IP written as a user model (examples/ip.py, Fig. 3's
limits) at grid N, re-checked both with CVODE's BDF and with its step driven in Python and
integrated by scipy's DOP853 (stepreach.verify(..., integrator="dop853")): the wall times and
the ratios DOP853 / compute and DOP853 / BDF.

    python benchmarks/verify.py                 # N = 1000, 2 threads
    python benchmarks/verify.py --grid 100 --threads 1
    python benchmarks/verify.py --cases fig3 --grid 100 --user-grid 20
"""

import argparse
import math
import pathlib
import sys
import time

import stepreach

import _figures

CASES = {"fig2": dict(p_max=math.inf, t_min=0.0), "fig3": dict(p_max=0.25, t_min=0.5)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument(
        "--user-grid",
        type=int,
        default=0,
        help="also re-check the user-model IP (examples/ip.py) at this grid with DOP853 (0: not)",
    )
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
    if args.user_grid > 0:
        figs["user"] = user_row(args.user_grid, args.threads)
    return _figures.finish(figs, args.json)


def user_row(grid: int, threads: int) -> dict:
    """The user-model IP at Fig. 3's limits: compute, then the BDF and the DOP853 re-checks."""
    examples = pathlib.Path(__file__).resolve().parents[1] / "examples"
    sys.path.insert(0, str(examples))
    import ip

    from stepreach.usermodel import UserModel

    model = UserModel(ip.IP, **CASES["fig3"])
    t0 = time.perf_counter()
    reg = stepreach.compute_regions(
        model, 0.3, grid=grid, threads=threads, state=(0, 1), progress=False
    )
    compute = time.perf_counter() - t0
    walls, reps = {}, {}
    for how in stepreach.certificates.INTEGRATORS:
        t0 = time.perf_counter()
        reps[how] = stepreach.verify(reg, model=model, threads=threads, integrator=how)
        walls[how] = time.perf_counter() - t0
    bdf, dop = walls["bdf"], walls["dop853"]
    print(
        f"\nuser-model IP (examples/ip.py, Fig. 3 limits), N = {grid}: compute {compute:.2f} s, "
        f"{len(reps['bdf'])} ends; BDF {bdf:.2f} s, DOP853 {dop:.2f} s "
        f"({reps['dop853'].step_maps} step maps); holds: BDF {reps['bdf'].ok}, DOP853 "
        f"{reps['dop853'].ok}; DOP853/compute {dop / compute:.2f}, DOP853/BDF {dop / bdf:.1f}"
    )
    for rep in reps.values():
        if not rep.ok:
            print(rep.format())
    return _figures.run_row(
        reg,
        compute,
        case="ip_user",
        ends=len(reps["bdf"]),
        bdf_wall=bdf,
        dop853_wall=dop,
        dop853_maps=reps["dop853"].step_maps,
        holds=reps["bdf"].ok and reps["dop853"].ok,
        dop853_over_compute=dop / compute,
        dop853_over_bdf=dop / bdf,
    )


if __name__ == "__main__":
    main()
