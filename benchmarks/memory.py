"""Peak memory of a region computation against the grid size N (each N in a fresh process):
the engine holds a scan of scan[0] x scan[1] steps per grid state (9 bytes each) and the
extended-region intervals, so memory grows linearly with N.

    python benchmarks/memory.py                 # N = 100, 200, 400, 800
    python benchmarks/memory.py --grid 50 100   # others

With --json PATH the figures are written to PATH too; ``main`` returns them: ``import_mb``,
``rows`` ([{N, peak_mb}]) and ``slope_kb_per_state`` (None for a single N).
"""

import argparse
import resource
import subprocess
import sys

import _figures

CHILD = (
    "import stepreach; stepreach.compute_regions(stepreach.IP(p_max=0.25, t_min=0.5), 0.3, "
    "grid={N}, max_steps=2, threads=2, kernel=False, progress=False)"
)


def peak_rss_mb(code):
    """Peak resident memory of a child Python running code, in MB (ru_maxrss is in kB)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    subprocess.run([sys.executable, "-c", code], check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(after, before) / 1024.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, nargs="+", default=[100, 200, 400, 800])
    _figures.add_json_option(ap)
    args = ap.parse_args(argv)
    # children's ru_maxrss is the largest child so far: run sizes in increasing order
    base = peak_rss_mb("import stepreach")
    print(f"python + stepreach imported: {base:.1f} MB peak")
    rows = []
    for N in sorted(args.grid):
        mb = peak_rss_mb(CHILD.format(N=N))
        rows.append((N, mb))
        print(f"N = {N:6d}: peak {mb:8.1f} MB   (+{mb - base:7.1f} MB over the import)")
    figs = dict(
        import_mb=base, rows=[dict(N=N, peak_mb=mb) for N, mb in rows], slope_kb_per_state=None
    )
    if len(rows) >= 2:
        (n0, m0), (n1, m1) = rows[0], rows[-1]
        figs["slope_kb_per_state"] = (m1 - m0) * 1024 / (n1 - n0)
        print(
            f"slope: {figs['slope_kb_per_state']:.1f} kB per grid state "
            f"(scan 32 x 32; the scan cache alone is 9.2 kB)"
        )
    return _figures.finish(figs, args.json)


if __name__ == "__main__":
    main()
