"""User models (stepreach.usermodel): the generated IP's step-map cost against the built-in C
IP at the same tolerances, the first build time (derivation, code generation, compiling) and
the time to load a built model from the cache in a new process.

    python benchmarks/usermodel.py            # full sizes
    python benchmarks/usermodel.py --quick    # seconds, for the smoke test
    python benchmarks/usermodel.py --quick --json out.json

``main`` returns the figures: ``step_cost_ratio`` (generated / built-in time per step, best of
``repeats``), ``rate_builtin`` and ``rate_user`` [steps/s], ``first_build_s``, ``cache_load_s``
(UserModel(...) in a new process whose imports are done) and ``import_s`` (that process's
import of stepreach.usermodel and the example, SymPy included).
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
    figs = dict(
        n=n,
        repeats=repeats,
        rate_builtin=n / best["builtin"],
        rate_user=n / best["user"],
        step_cost_ratio=best["user"] / best["builtin"],
        first_build_s=first_build,
        cache_load_s=load["load_s"],
        import_s=load["import_s"],
    )
    rates = f"built-in {figs['rate_builtin']:.0f} steps/s, generated {figs['rate_user']:.0f}"
    print(
        f"step map, {n} steps, rtol 1e-13: {rates} steps/s, cost ratio {figs['step_cost_ratio']:.3f}"
    )
    build = f"first build {first_build:.2f} s; cache load in a new process {load['load_s']:.3f} s"
    print(f"{build} (after its imports, {load['import_s']:.2f} s with SymPy)")
    return _figures.finish(figs, args.json)


if __name__ == "__main__":
    main()
