"""How long Ctrl-C takes to stop a long call: the seconds from SIGINT to the exit of a child
that runs a batch of steps, a controls() call or a region computation (the tests only check
that the call stops inside; the latency is a figure, printed here).

    python benchmarks/interrupt.py              # each case 3 times
    python benchmarks/interrupt.py --repeat 1   # quick

With --json PATH the figures are written to PATH too; ``main`` returns them: ``rows``
([{case, stop_s}]) and ``worst_s``.
"""

import argparse
import signal
import subprocess
import sys
import time

import _figures

CHILD = """
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
import numpy as np, stepreach
from stepreach import _chunks
_chunks._after_chunk = lambda done, total: print("chunk", flush=True)
print("go", flush=True)
try:
    {call}
except KeyboardInterrupt:
    sys.exit(130)
"""

CASES = {
    "IP step batch (150000 steps)": "stepreach.IP().step(np.full(150000, 0.3), 0.6, 0.1)",
    "controls, generic path (400 states)": "stepreach.controls(stepreach.IP(), np.linspace(.05, .9, 400), 0.3, path='generic')",
    "regions, generic path (N 1000)": "stepreach.compute_regions(stepreach.IP(p_max=0.25, t_min=0.5), 0.3, grid=1000, "
    "path='generic', progress=False)",
}


def stop_seconds(call, wait_for):
    """Seconds from SIGINT to the child's exit, the signal sent once it printed ``wait_for``."""
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD.format(call=call)], stdout=subprocess.PIPE, text=True
    )
    while p.stdout.readline().strip() != wait_for:
        pass
    if wait_for == "go":
        time.sleep(1.0)  # into the region engine (no chunk event there)
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=600)
    dt = time.perf_counter() - t0
    if p.returncode != 130:
        raise RuntimeError(f"{call}: exit code {p.returncode}, not 130")
    return dt


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    _figures.add_json_option(ap)
    args = ap.parse_args(argv)
    rows = []
    for case, call in CASES.items():
        wait_for = "go" if "regions" in case else "chunk"
        for _ in range(args.repeat):
            rows.append({"case": case, "stop_s": stop_seconds(call, wait_for)})
        worst = max(r["stop_s"] for r in rows if r["case"] == case)
        print(f"{case:40s} stop after SIGINT: worst {worst:.3f} s of {args.repeat}")
    return _figures.finish({"rows": rows, "worst_s": max(r["stop_s"] for r in rows)}, args.json)


if __name__ == "__main__":
    main()
