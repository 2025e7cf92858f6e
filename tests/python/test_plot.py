"""stepreach.plot: Fig. 2 / Fig. 3 style figures of the n-step controllable regions."""

import os
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

import stepreach
from stepreach import plot

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def synthetic(nsteps, converged=None, grid=21, split=False):
    """Nested made-up regions: C_n = [0.5^n / 2, 1 - 0.5^n / 2], sections [0, h_n] (two
    pieces at some grid points when ``split``)."""
    g = np.linspace(0.0, 1.0, grid)
    C = [np.array([[0.5, 0.5]])]
    ext = {"x_st": [], "p": []}
    for n in range(1, nsteps + 1):
        lo, hi = 0.5**n / 2, 1 - 0.5**n / 2
        C.append(np.array([[lo, hi]]))
        h = 1.0 - 0.5**n
        inside = (g >= lo) & (g <= hi)
        xs = [
            np.array([[0.0, h * (1 - x * x)]]) if k else np.zeros((0, 2)) for x, k in zip(g, inside)
        ]
        if split:
            ps = [
                np.array([[0.0, 0.2 * h], [0.3, 0.3 + 0.5 * h]])
                if k and i % 3
                else (np.array([[0.0, 0.8 * h]]) if k else np.zeros((0, 2)))
                for i, k in enumerate(inside)
            ]
        else:
            ps = [np.array([[0.0, 0.8 * h]]) if k else np.zeros((0, 2)) for k in inside]
        ext["x_st"].append(xs)
        ext["p"].append(ps)
    cv = {"C": converged, "x_st": converged, "p": converged}
    return stepreach.Regions(
        model="ip",
        target=np.array([[0.5, 0.5]]),
        limits=dict(p_max=np.inf, t_min=0.0, x_min=0.0, x_max=2.0),
        tol=1e-9,
        grid=g,
        C=C,
        C_inf=C[-1].copy(),
        converged_at=cv,
        extended=ext,
        min_steps=np.zeros(grid, dtype=np.int32),
        kernel=np.zeros((0, 2)),
        kernel_iterations=None,
    )


def panels(fig):
    """(a), (b), (c) axes of a figure (the right-hand share axis of (a) left out)."""
    L = plot.AXIS_LABELS
    by = {ax.get_ylabel(): ax for ax in fig.axes}
    a = [ax for ax in fig.axes if ax.get_xlabel() == L["theta0"] and ax.get_ylabel() == ""]
    assert len(a) == 1
    return a[0], by[L["x_st"]], by[L["p"]]


def legend_labels(fig):
    ax_a = panels(fig)[0]
    leg = ax_a.get_legend()
    assert leg is not None
    return [t.get_text() for t in leg.get_texts()]


def check_png(path):
    assert path.exists()
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 30_000  # three filled panels at dpi 150, not a blank canvas
    left = [p.name for p in path.parent.iterdir() if p.name.startswith(".tmp-")]
    assert left == []


def check_labels_and_legend(fig, reg, extra):
    L = plot.AXIS_LABELS
    ax_a, ax_b, ax_c = panels(fig)
    for ax in (ax_a, ax_b, ax_c):
        assert ax.get_xlabel() == L["theta0"]
    assert ax_b.get_ylabel() == L["x_st"]
    assert ax_c.get_ylabel() == L["p"]
    assert "(a)" in ax_a.get_title(loc="left") and "(b)" in ax_b.get_title(loc="left")
    steps = plot.shown_steps(reg)
    labels = legend_labels(fig)
    # one legend entry per shown step, in order, then boundary, extras, target
    assert labels[: len(steps)] == [lab for _, lab in steps]
    assert len(labels) == len(steps) + 2 + len(extra)
    assert "boundary" in labels[len(steps)]
    for e in extra:
        assert e in labels
    assert labels[-1].startswith("target")
    # one row per shown step (plus C_0) in panel (a)
    assert len(ax_a.get_yticks()) == len(steps) + 1


def test_regions_figure_and_limited_regions_figure_from_computed_regions(limited, free, tmp_path):
    assert limited.nsteps >= 1 and free.nsteps >= 1
    f2 = plot.regions_figure(free)
    f3 = plot.limited_regions_figure(limited, free)
    assert isinstance(f2, Figure) and isinstance(f3, Figure)
    p2, p3 = tmp_path / "fig2.png", tmp_path / "fig3.png"
    plot.save(f2, p2)
    plot.save(f3, p3)
    check_png(p2)
    check_png(p3)
    check_labels_and_legend(f2, free, extra=())
    check_labels_and_legend(f3, limited, extra=("unconstrained model",))
    # the title names target and limits
    t3 = f3._suptitle.get_text()
    assert "0.3" in t3 and "0.25" in t3 and "0.5" in t3
    assert "no actuation limits" in f2._suptitle.get_text()
    # limited_regions_figure draws the unconstrained regions behind: more shaded collections
    # than regions_figure
    nb = lambda fig: sum(isinstance(c, PolyCollection) for c in panels(fig)[1].collections)
    assert nb(f3) > nb(plot.regions_figure(limited))


def test_regions_figure_of_limited_regions_and_custom_title(limited, tmp_path):
    fig = plot.regions_figure(limited, title="my title")
    assert fig._suptitle.get_text() == "my title"
    plot.save(fig, tmp_path / "f.png")
    check_png(tmp_path / "f.png")
    check_labels_and_legend(fig, limited, extra=())


def test_shown_steps_caps_and_groups():
    s = plot.shown_steps(synthetic(12))
    assert [n for n, _ in s] == [1, 2, 3, 4, 5, 6, 7, 12]
    assert s[-1][1] == r"$C_{8} \ldots C_{12}$"
    s = plot.shown_steps(synthetic(12, converged=10))
    assert [n for n, _ in s] == [1, 2, 3, 4, 5, 6, 7, 10]
    assert s[-1][1] == r"$C_\infty$"
    s = plot.shown_steps(synthetic(5, converged=3))
    assert [n for n, _ in s] == [1, 2, 3]
    assert s[-1][1] == r"$C_{3} = C_\infty$"
    assert [lab for _, lab in plot.shown_steps(synthetic(3))] == ["$C_{1}$", "$C_{2}$", "$C_{3}$"]
    assert len(plot.shown_steps(synthetic(12), max_shades=3)) == 3
    with pytest.raises(ValueError):
        plot.shown_steps(synthetic(2), max_shades=0)


def test_many_steps_split_sections_and_bars_style(tmp_path):
    reg = synthetic(12, split=True)
    for smooth in (True, False):
        fig = plot.regions_figure(reg, smooth=smooth)
        check_labels_and_legend(fig, reg, extra=())
        assert len(plot.shown_steps(reg)) == plot.MAX_SHADES
        plot.save(fig, tmp_path / f"many{smooth}.png")
        check_png(tmp_path / f"many{smooth}.png")
    fig = plot.limited_regions_figure(synthetic(2, converged=2), reg)
    plot.save(fig, tmp_path / "f3.png")
    check_png(tmp_path / "f3.png")


def polygon_area(poly):
    x, y = np.asarray(poly, dtype=float).T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_geometry_of_the_shades_and_outline():
    g = np.linspace(0.0, 1.0, 11)
    const = [np.array([[1.0, 2.0]]) for _ in g]
    # a rectangle over C = [0, 1]: one polygon of area 1, outline = its four sides
    runs = plot._strip_runs(g, const, np.array([[0.0, 1.0]]))
    polys = plot._polygons(runs)
    assert len(polys) == 1 and polygon_area(polys[0]) == pytest.approx(1.0)
    segs = plot._outline(runs)
    length = sum(np.hypot(*np.subtract(b, a)) for a, b in segs)
    assert length == pytest.approx(4.0)
    # the shade is clipped to C_n and reaches at most half a grid cell past the grid points
    runs = plot._strip_runs(g, const, np.array([[0.27, 0.58]]))
    xs = [x for r in runs for s in r for x in s[:2]]
    assert min(xs) == pytest.approx(0.27) and max(xs) == pytest.approx(0.55)
    # linear joins: a triangle-ish section hi = x gives area 1/2 over [0, 1]
    tri = [np.array([[0.0, x]]) for x in g]
    area = sum(polygon_area(p) for p in plot._polygons(plot._strip_runs(g, tri, [[0.0, 1.0]])))
    assert area == pytest.approx(0.5)
    # bars style (smooth=False): one constant bar per grid column, half cells at both ends
    bars = plot._strip_runs(g, tri, [[0.0, 1.0]], smooth=False)
    area = sum(polygon_area(p) for p in plot._polygons(bars))
    assert area == pytest.approx(sum(x * 0.1 for x in g) - 0.05 * 1.0)
    # where the piece count changes, each column holds its sections over half a cell and
    # the outline has a vertical edge at the cell boundary
    two = [np.array([[0.0, 1.0]]) if x < 0.5 else np.array([[0.0, 0.3], [0.6, 1.0]]) for x in g]
    runs = plot._strip_runs(g, two, [[0.0, 1.0]])
    vert = [s for s in plot._outline(runs) if s[0][0] == s[1][0] and 0 < s[0][0] < 1]
    assert len(vert) == 1 and vert[0][0][0] == pytest.approx(0.45)
    assert sorted(vert[0][i][1] for i in (0, 1)) == pytest.approx([0.3, 0.6])
    # empty sections at the ends of C_n (theta0 = 0) are left out, the neighbour reaches C_n
    holes = [np.zeros((0, 2))] + const[1:]
    runs = plot._strip_runs(g, holes, [[1e-15, 1.0]])
    assert min(x for r in runs for s in r for x in s[:2]) == pytest.approx(1e-15)
    assert plot._symdiff([(0, 1)], [(0.5, 2)]) == [(0, 0.5), (1, 2)]
    assert plot._symdiff([(0, 1)], [(0, 1)]) == []


def test_save_is_atomic(tmp_path):
    fig = plot.regions_figure(synthetic(2))
    path = tmp_path / "out.png"
    path.write_bytes(b"old")
    plot.save(fig, str(path))
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]
    with pytest.raises(OSError):
        plot.save(fig, tmp_path / "missing" / "out.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]


def test_warm_up_loads_the_mathtext_parser_and_changes_no_figure(tmp_path):
    # each render in a fresh process: one cold, one after warm_up(); the PNGs are the same bytes
    code = (
        "import sys, stepreach, stepreach.plot as p, matplotlib.mathtext as mt;"
        "r = stepreach.Regions.load(sys.argv[1]);"
        "w = sys.argv[3] == '1';"
        "assert mt.MathTextParser._parser is None;"
        "w and p.warm_up();"
        "assert (mt.MathTextParser._parser is not None) == w, 'warm_up loads the parser';"
        "p.save(p.limited_regions_figure(r, r), sys.argv[2])"
    )
    src = tmp_path / "r.json"
    synthetic(4, split=True).save(str(src))
    env = dict(os.environ, MPLBACKEND="Agg")
    for w in ("0", "1"):
        subprocess.run(
            [sys.executable, "-c", code, str(src), str(tmp_path / f"{w}.png"), w],
            check=True,
            env=env,
        )
    assert (tmp_path / "0.png").read_bytes() == (tmp_path / "1.png").read_bytes()


def test_no_pyplot_and_no_steps_refused(tmp_path):
    code = (
        "import sys, stepreach, stepreach.plot as p;"
        "r = stepreach.Regions.load(sys.argv[1]); p.save(p.regions_figure(r), sys.argv[2]);"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'"
    )
    src = tmp_path / "r.json"
    synthetic(3).save(str(src))
    env = dict(os.environ, MPLBACKEND="Agg")
    subprocess.run(
        [sys.executable, "-c", code, str(src), str(tmp_path / "x.png")], check=True, env=env
    )
    assert (tmp_path / "x.png").stat().st_size > 10_000
    reg = synthetic(1)
    reg.C = reg.C[:1]
    reg.extended = {"x_st": [], "p": []}
    with pytest.raises(ValueError):
        plot.regions_figure(reg)
