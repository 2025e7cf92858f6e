"""Cost of the models side by side in one run: the region computation (same engine, same
target 0.3, same limits as the paper's Fig. 3 and unconstrained) and the step map for the IP,
the IP with leg mass (m/M = 0.3, both swing laws) and the LIP (its stopping target), with the
ratio to the IP as the figure to read (absolute times on these machines are noisy).

    python benchmarks/models.py               # grid 200, 2 threads
    python benchmarks/models.py --quick       # seconds, for the smoke test

With --json PATH the figures are written to PATH too; ``main`` returns them: ``step_maps``
({model: {rate [steps/s], time_over_ip}}), ``regions`` (one dict per case and model: case,
model, seconds, time_over_ip, evals, converged_at) and ``lip_stop`` ({seconds, evals, nsteps,
C_last}).
"""

import argparse
import time

import numpy as np

import _figures
import stepreach


def models():
    lim = dict(p_max=0.25, t_min=0.5)
    return [
        ("IP", lambda **k: stepreach.IP(**k), 0.3, (0.0, 1.0)),
        (
            "leg mass, mirror",
            lambda **k: stepreach.LegMass(0.3, law="mirror", **k),
            0.3,
            (0.0, 1.5),
        ),
        ("leg mass, lead", lambda **k: stepreach.LegMass(0.3, law="lead", **k), 0.3, (0.0, 1.5)),
    ], lim


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=200)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--max-steps", type=int, default=20)
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--steps", type=int, default=20000, help="step-map evaluations per model")
    ap.add_argument("--quick", action="store_true", help="grid 12, 3 region steps, 2000 steps")
    _figures.add_json_option(ap)
    a = ap.parse_args(argv)
    if a.quick:
        a.grid, a.max_steps, a.steps = 12, 3, 2000
    rng = np.random.default_rng(0)
    th, x, p = (
        rng.uniform(0.1, 0.9, a.steps),
        rng.uniform(0.1, 1.2, a.steps),
        rng.uniform(0, 0.3, a.steps),
    )
    ms, lim = models()
    print(f"step map: {a.steps} steps, 1 thread")
    figs = dict(step_maps={}, regions=[], lip_stop=None)
    base = None
    for name, make, _, _ in ms:
        m = make()
        t0 = time.perf_counter()
        m.step(th, x, p)
        dt = time.perf_counter() - t0
        base = base or dt
        figs["step_maps"][name] = dict(rate=a.steps / dt, time_over_ip=dt / base)
        print(f"  {name:18s} {a.steps / dt:10.0f} steps/s   x{dt / base:5.2f} the IP's time")
    lip = stepreach.LIP()
    t0 = time.perf_counter()
    lip.step(th, x, 0.2 + p)
    dt = time.perf_counter() - t0
    figs["step_maps"]["LIP"] = dict(rate=a.steps / dt, time_over_ip=dt / base)
    print(f"  {'LIP':18s} {a.steps / dt:10.0f} steps/s   x{dt / base:5.2f} the IP's time")
    print(
        f"regions: target 0.3, grid {a.grid}, max_steps {a.max_steps}, tol {a.tol:g}, "
        f"{a.threads} threads, no kernel"
    )
    for case, kw in (("p_max 0.25, t_min 0.5", lim), ("no limits", {})):
        base = None
        for name, make, target, state in ms:
            m = make(**kw)
            t0 = time.perf_counter()
            R = stepreach.compute_regions(
                m,
                target,
                grid=a.grid,
                max_steps=a.max_steps,
                tol=a.tol,
                threads=a.threads,
                state=state,
                kernel=False,
                progress=False,
            )
            dt = time.perf_counter() - t0
            base = base or dt
            ev = R.stats["evals"]
            figs["regions"].append(
                dict(
                    case=case,
                    model=name,
                    seconds=dt,
                    time_over_ip=dt / base,
                    evals=ev,
                    converged_at=R.converged_at.as_dict(),
                )
            )
            print(
                f"  {case:22s} {name:18s} {dt:8.2f} s  x{dt / base:5.2f} the IP's   "
                f"{ev:9d} step maps  {1e6 * dt / ev * a.threads:7.1f} us/map/thread  "
                f"converged at {R.converged_at.as_dict()}"
            )
    m = stepreach.LIP(t_min=0.5, x_max=1.0)
    t0 = time.perf_counter()
    R = stepreach.compute_regions(
        m,
        0.0,
        grid=a.grid,
        max_steps=a.max_steps,
        tol=a.tol,
        threads=a.threads,
        state=(0.0, 3.0),
        kernel=False,
        progress=False,
    )
    dt = time.perf_counter() - t0
    print(
        f"  {'LIP stop, t_min 0.5, x_max 1':41s} {dt:8.2f} s   {R.stats['evals']:9d} step maps  "
        f"C_{R.nsteps} = {R.C[-1].tolist()}"
    )
    figs["lip_stop"] = dict(
        seconds=dt, evals=R.stats["evals"], nsteps=R.nsteps, C_last=R.C[-1].tolist()
    )
    return _figures.finish(figs, a.json)


if __name__ == "__main__":
    main()
