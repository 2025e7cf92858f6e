"""User models (stepreach.usermodel): the generated IP's step-map cost against the built-in C
IP at the same tolerances, the first build time (derivation, code generation, compiling) and
the time to load a built model from the cache in a new process.

    python benchmarks/usermodel.py            # full sizes
    python benchmarks/usermodel.py --quick    # seconds, for the smoke test
    python benchmarks/usermodel.py --quick --json out.json

``main`` returns the figures: ``step_cost_ratio`` (generated / built-in time per step, best of
``repeats``), ``rate_builtin`` and ``rate_user`` [steps/s], ``first_build_s``, ``cache_load_s``
(UserModel(...) in a new process whose imports are done, its structured claim checked) and
``import_s`` (that process's import of stepreach.usermodel and the example, SymPy included);
and the regions at Fig. 3's limits (target 0.3, one thread) of the example, which claims the
structured path, and of the same definition without the claim (the generic path), over the
built-in IP's: ``regions_ratio_structured``, ``regions_ratio_generic`` (wall time),
``evals_structured``, ``evals_generic``, ``evals_builtin`` (step maps) and
``regions_max_difference`` (the largest difference of an end of C_n or of an extended set
between the example's and the built-in's).
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

import _figures
import stepreach

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"

LOAD = r"""
import json, sys, time
t0 = time.perf_counter()
sys.path.insert(0, sys.argv[1])
import ip
from stepreach.usermodel import UserModel
t1 = time.perf_counter()
m = UserModel(ip.IP)
t2 = time.perf_counter()
print(json.dumps(dict(import_s=t1 - t0, load_s=t2 - t1)))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke test)")
    _figures.add_json_option(ap)
    args = ap.parse_args(argv)
    n, repeats = (200, 2) if args.quick else (20000, 5)
    with tempfile.TemporaryDirectory() as cache:
        os.environ["STEPREACH_CACHE"] = cache
        sys.path.insert(0, str(EXAMPLES))
        import ip
        from stepreach.usermodel import UserModel

        t0 = time.perf_counter()
        user = UserModel(ip.IP)
        first_build = time.perf_counter() - t0
        r = subprocess.run(
            [sys.executable, "-c", LOAD, str(EXAMPLES)],
            capture_output=True,
            text=True,
            check=True,
            env=dict(os.environ),
        )
        load = json.loads(r.stdout.strip().splitlines()[-1])
    builtin = stepreach.IP()
    rng = np.random.default_rng(0)
    th0, x, p = rng.uniform(0.1, 0.8, n), rng.uniform(0.1, 1.2, n), rng.uniform(0, 0.3, n)
    best = {}
    for _ in range(repeats):  # alternated, best of each: the machine is shared
        for name, m in (("builtin", builtin), ("user", user)):
            t0 = time.perf_counter()
            m.step(th0, x, p)
            best[name] = min(best.get(name, np.inf), time.perf_counter() - t0)
    figs_regions = regions(ip.IP, UserModel, 10 if args.quick else 100)
    figs = dict(
        n=n,
        repeats=repeats,
        rate_builtin=n / best["builtin"],
        rate_user=n / best["user"],
        step_cost_ratio=best["user"] / best["builtin"],
        first_build_s=first_build,
        cache_load_s=load["load_s"],
        import_s=load["import_s"],
        **figs_regions,
    )
    rates = f"built-in {figs['rate_builtin']:.0f} steps/s, generated {figs['rate_user']:.0f}"
    print(
        f"step map, {n} steps, rtol 1e-13: {rates} steps/s, cost ratio {figs['step_cost_ratio']:.3f}"
    )
    build = f"first build {first_build:.2f} s; cache load in a new process {load['load_s']:.3f} s"
    print(f"{build} (after its imports, {load['import_s']:.2f} s with SymPy)")
    print(
        f"regions at Fig. 3's limits, N = {figs['regions_grid']}: structured claim "
        f"{figs['regions_ratio_structured']:.2f}x the built-in IP's time "
        f"({figs['evals_structured']} step maps, built-in {figs['evals_builtin']}), generic "
        f"path {figs['regions_ratio_generic']:.1f}x ({figs['evals_generic']}); largest "
        f"difference of an end {figs['regions_max_difference']:.1e}"
    )
    return _figures.finish(figs, args.json)


def _ends(reg):
    """Every end of C_n and of the extended sets, in one array (same shapes asserted)."""
    out = [np.ravel(reg.C[n]) for n in range(reg.nsteps + 1)]
    for u in reg.extended:
        for n in range(1, reg.nsteps + 1):
            out += [np.ravel(v) for v in reg.extended[u][n]]
    return out


def regions(definition, UserModel, grid):
    """The example's regions (structured claim), without the claim, and the built-in's."""
    import dataclasses

    lim = dict(p_max=0.25, t_min=0.5)
    generic = dataclasses.replace(definition, name=definition.name + "_generic", structured=False)
    models = dict(
        builtin=stepreach.IP(**lim),
        structured=UserModel(definition, **lim),
        generic=UserModel(generic, **lim),
    )
    secs, regs = {}, {}
    for name, m in models.items():
        t0 = time.perf_counter()
        regs[name] = stepreach.compute_regions(m, 0.3, grid=grid, state=(0, 1), progress=False)
        secs[name] = time.perf_counter() - t0
    a, b = _ends(regs["structured"]), _ends(regs["builtin"])
    diff = max(
        (float(np.max(np.abs(x - y))) if x.shape == y.shape and x.size else 0.0)
        if x.shape == y.shape
        else np.inf
        for x, y in zip(a, b)
    )
    return dict(
        regions_grid=grid,
        regions_ratio_structured=secs["structured"] / secs["builtin"],
        regions_ratio_generic=secs["generic"] / secs["builtin"],
        evals_structured=regs["structured"].stats["evals"],
        evals_generic=regs["generic"].stats["evals"],
        evals_builtin=regs["builtin"].stats["evals"],
        regions_max_difference=diff if len(a) == len(b) else np.inf,
    )


if __name__ == "__main__":
    main()
