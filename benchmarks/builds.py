"""One region computation with its step maps and regions saved, to compare two builds side by
side (the other one installed aside, for example with ``pip install --target DIR``, and put
on PYTHONPATH), or thread counts, or the two paths:

    python benchmarks/builds.py run fig3 100 --path generic --save new.npz
    PYTHONPATH=DIR python benchmarks/builds.py run fig3 100 --path generic --save old.npz
    python benchmarks/builds.py compare old.npz new.npz

The cases: fig3 (IP, p_max 0.25, t_min 0.5, target 0.3), fig2 (IP, no limits, target 0.3),
lip (LIP, t_min 0.3, x_max 0.8, target 0, state [0, 2]) and lead (LegMass 0.3, law "lead",
p_max 0.25, t_min 0.5, target 0.3, state [0, 1.5]); no kernel. ``run`` prints the wall time,
the step maps and the step maps per grid state; ``compare`` the largest difference between
the two runs' C_n and extended sets, the sets of another shape, and whether all are bitwise
the same. With --json PATH the figures are written to PATH too: ``run`` ({case, N, path,
threads, wall, evals, maps_per_state}), ``compare`` ({max_diff, other_shape, bitwise}).
"""

import argparse
import time

import numpy as np

import _figures
import stepreach

CASES = {
    "fig3": (lambda: stepreach.IP(p_max=0.25, t_min=0.5), 0.3, {}),
    "fig2": (lambda: stepreach.IP(), 0.3, {}),
    "lip": (lambda: stepreach.LIP(t_min=0.3, x_max=0.8), 0.0, dict(state=(0.0, 2.0))),
    "lead": (
        lambda: stepreach.LegMass(0.3, law="lead", p_max=0.25, t_min=0.5),
        0.3,
        dict(state=(0.0, 1.5)),
    ),
}


def flat(r):
    """Every C_n and extended set of the result r, by name, as (pieces, 2) arrays."""
    d = {f"C{n}": np.asarray(r.C[n], float).reshape(-1, 2) for n in range(r.nsteps + 1)}
    for name in r.extended:
        for n in range(1, r.nsteps + 1):
            for i, s in enumerate(r.extended[name][n]):
                d[f"E{name}_{n}_{i}"] = np.asarray(s, float).reshape(-1, 2)
    return d


def run(args):
    make, target, kw = CASES[args.case]
    t0 = time.perf_counter()
    r = stepreach.compute_regions(
        make(),
        target,
        grid=args.N,
        threads=args.threads,
        kernel=False,
        progress=False,
        path=args.path,
        **kw,
        **({} if args.max_steps is None else dict(max_steps=args.max_steps)),
    )
    wall = time.perf_counter() - t0
    if args.save:
        np.savez(args.save, **flat(r))
    ev = r.stats["evals"]
    print(
        f"{args.case} N = {args.N} path {args.path} threads {args.threads}: {wall:.2f} s, "
        f"{ev} step maps ({ev / args.N:.1f} per grid state), {r.nsteps} steps"
    )
    return _figures.run_row(
        r, wall, case=args.case, path=args.path, threads=args.threads, maps_per_state=ev / args.N
    )


def compare(args):
    a, b = dict(np.load(args.a)), dict(np.load(args.b))
    worst, other = 0.0, sorted(k for k in set(a) ^ set(b))
    for k in sorted(set(a) & set(b)):
        if a[k].shape != b[k].shape:
            other.append(k)
        elif a[k].size:
            worst = max(worst, float(np.abs(a[k] - b[k]).max()))
    bitwise = not other and all(np.array_equal(a[k], b[k]) for k in a)
    print(f"largest difference {worst:.3g}, sets of another shape {len(other)}, bitwise {bitwise}")
    return dict(max_diff=worst, other_shape=len(other), bitwise=bitwise)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run", help="one region computation")
    r.add_argument("case", choices=sorted(CASES))
    r.add_argument("N", type=int)
    r.add_argument("--path", default="auto", choices=["auto", "generic"])
    r.add_argument("--threads", type=int, default=1)
    r.add_argument("--max-steps", type=int, help="the engine's default if not given")
    r.add_argument("--save", metavar="NPZ", help="save the regions for compare")
    _figures.add_json_option(r)
    c = sub.add_parser("compare", help="two saved runs")
    c.add_argument("a")
    c.add_argument("b")
    _figures.add_json_option(c)
    args = ap.parse_args(argv)
    figs = run(args) if args.what == "run" else compare(args)
    return _figures.finish(figs, args.json)


if __name__ == "__main__":
    main()
