"""Sweep throughput: a 16-point sweep (4 x 4 over p_max and t_min of the IP, target 0.3) on a
dask LocalCluster of 1 and of 2 worker processes, the ratio of the two wall times, and the
per-point overhead of the executor against calling the region function directly on the same
points in this process.

Usage: python benchmarks/sweep.py [--grid 40] [--max-steps 20] [--quick]
Units non-dimensional (m = l = g = 1); times in seconds. The clusters are started before the
clock starts (their start-up, about 2 s, is printed on its own).
"""

import argparse
import time

import numpy as np

import stepreach
from stepreach.sweeps import runners


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grid", type=int, default=40)
    ap.add_argument("--max-steps", type=int, default=20)
    ap.add_argument("--quick", action="store_true", help="a 2 x 2 sweep at grid 10 (smoke)")
    args = ap.parse_args()
    import distributed

    n = 2 if args.quick else 4
    grid = 10 if args.quick else args.grid
    axes = dict(p_max=list(np.linspace(0.15, 0.45, n)), t_min=list(np.linspace(0.3, 0.9, n)))
    settings = dict(
        target=0.3,
        grid=grid,
        max_steps=3 if args.quick else args.max_steps,
        tol=1e-6 if args.quick else 1e-9,
    )
    if args.quick:
        settings["scan"] = (8, 8)
    pts = n * n
    print(
        f"sweep benchmark: IP, {pts} points (p_max x t_min, {n} x {n}), target 0.3, "
        f"grid {grid}, max_steps {settings['max_steps']}, tol {settings['tol']:g}"
    )

    # direct: the region function on every point, in this process
    t0 = time.perf_counter()
    direct = []
    for pm in axes["p_max"]:
        for tm in axes["t_min"]:
            a = time.perf_counter()
            stepreach.compute_regions(
                stepreach.IP(p_max=pm, t_min=tm),
                0.3,
                progress=False,
                grid=settings["grid"],
                max_steps=settings["max_steps"],
                tol=settings["tol"],
                scan=settings.get("scan", (32, 32)),
            )
            direct.append(time.perf_counter() - a)
    t_direct = time.perf_counter() - t0

    wall = {}
    for w in (1, 2):
        a = time.perf_counter()
        with (
            runners.local_cluster(w) as cluster,
            distributed.Client(cluster) as client,
        ):
            client.wait_for_workers(w)
            up = time.perf_counter() - a
            t0 = time.perf_counter()
            ds = stepreach.sweep("ip", scheduler=client, progress=False, **axes, **settings)
            wall[w] = time.perf_counter() - t0
            inside = float(ds["seconds"].sum())
        print(
            f"  {w} worker{'s' if w > 1 else ' '}: {wall[w]:7.2f} s wall ({up:.1f} s cluster "
            f"start-up not counted), region time inside the workers {inside:.2f} s"
        )
    print(f"  speed-up 2 workers over 1: {wall[1] / wall[2]:.2f}x (goal >= 1.8x)")
    per_direct = t_direct / pts
    per_sweep = wall[1] / pts
    over = per_sweep - per_direct
    print(
        f"  direct calls: {t_direct:.2f} s, {per_direct:.3f} s per point; sweep on 1 worker: "
        f"{per_sweep:.3f} s per point"
    )
    print(
        f"  executor overhead per point: {over * 1e3:.1f} ms = {100 * over / per_direct:.1f} % "
        f"of a point (goal < 5 %)"
    )


if __name__ == "__main__":
    main()
