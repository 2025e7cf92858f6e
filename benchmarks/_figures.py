"""The --json option every benchmark script has: its figures written as JSON."""

import json


def add_json_option(ap) -> None:
    """Add ``--json PATH`` to the argparse parser ``ap``."""
    ap.add_argument("--json", metavar="PATH", help="also write the figures to PATH (JSON)")


def finish(figs: dict, path) -> dict:
    """Write ``figs`` to ``path`` as JSON (nothing if ``path`` is None); return ``figs``."""
    if path:
        with open(path, "w") as f:
            json.dump(figs, f, indent=1)
    return figs


def run_row(r, wall: float, **figures) -> dict:
    """A table row of one region computation ``r``: its grid size N, wall time (s) and
    step-map evaluations, then ``figures``."""
    return dict(N=r.grid.size, wall=wall, evals=r.stats["evals"], **figures)
