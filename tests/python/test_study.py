"""The leg-mass study's numbers against independent references: at m = 0 the closed-form IP
regions, for the mirror law at m > 0 the closed-form regions of the rescaled IP, and for the
LIP the closed-form recursion; plus its figure and command line."""

import json
import math

import pytest

from stepreach import analytic, analytic_regions, study

PAPER = dict(p_max=0.25, t_min=0.5)


def _closed_ratios(target, limits, state):
    C, n_stop = analytic_regions.regions(target, max_steps=8, tol=1e-10, state=state, **limits)
    L = lambda iv: sum(b - a for a, b in iv)
    assert n_stop is not None
    return L(C[1]) / L(C[n_stop]), L(C[2]) / L(C[n_stop]), n_stop


BOTH_LAWS = dict(laws=("mirror", "lead"), limit_sets=("paper",))  # at the paper's limits


def test_leg_mass_study_matches_closed_form_ip():
    rows = study.leg_mass(
        mass_ratios=(0.0, 0.5), **BOTH_LAWS, grid=16, max_steps=6, tol=1e-9, threads=2
    )
    assert len(rows) == 4
    by = {(r.law, r.value): r for r in rows}
    # m = 0: both laws are the IP
    r1, r2, n = _closed_ratios(0.3, PAPER, (0.0, 1.0))
    for law in ("mirror", "lead"):
        r = by[(law, 0.0)]
        assert abs(r.ratio_1 - r1) < 1e-7 and abs(r.ratio_2 - r2) < 1e-7
        assert r.converged_C == n
    # mirror law, m/M = 0.5: the IP with theta0 / omega, p_max omega, t_min omega
    w = analytic.legmass_omega(0.5, 0.5)
    r1, r2, n = _closed_ratios(0.3 / w, dict(p_max=0.25 * w, t_min=0.5 * w), (0.0, 1.0))
    r = by[("mirror", 0.5)]
    assert abs(r.ratio_1 - r1) < 1e-7 and abs(r.ratio_2 - r2) < 1e-7 and r.converged_C == n
    # two steps are enough with the paper's limits, with leg mass too
    assert all(r.ratio_2 == pytest.approx(1.0, abs=1e-9) for r in rows)


def test_lip_study_matches_closed_form():
    rows = study.lip(t_mins=(0.7,), x_maxs=(), grid=16, max_steps=4, tol=1e-9, threads=2)
    (r,) = rows
    c = analytic.lip_region_bounds(0.0, 4, 0.7, 1.0)
    assert r.nsteps == 4 and r.converged_C is None
    # numeric |C_1| and |C_2| (C_n = [0, c_n]) against the recursion
    assert abs(r.ratio_1 * r.C_inf_length - c[0]) < 1e-8
    assert abs(r.ratio_2 * r.C_inf_length - c[1]) < 1e-8
    assert r.closed_form_C_inf_length == pytest.approx(1.0 / (2 * math.sinh(0.7)), rel=1e-14)


def test_study_figure_and_json(tmp_path):
    rows = study.leg_mass(
        mass_ratios=(0.0, 0.2),
        laws=("mirror",),
        limit_sets=("paper",),
        grid=8,
        max_steps=3,
        tol=1e-6,
    )
    lrows = study.lip(t_mins=(1.0,), x_maxs=(1.0,), grid=16, max_steps=3, tol=1e-6)
    fig = study.figure_leg_mass(rows, lrows)
    assert len(fig.axes) == 6
    from stepreach import plot

    plot.save(fig, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 10_000
    doc = json.loads(json.dumps(study.rows_to_json(rows + lrows)))
    assert {"ratio_1", "ratio_2", "converged_C", "seconds"} <= set(doc[0])


def test_runs_at_once_give_the_rows_of_runs_one_by_one():
    # threads 2: two region computations at once, the costliest first; the rows come back in
    # the study's order with the same values as one run after the other
    kw = dict(mass_ratios=(0.0, 0.3), **BOTH_LAWS, grid=10, max_steps=3, tol=1e-6)
    one, two = study.leg_mass(threads=1, **kw), study.leg_mass(threads=2, **kw)
    strip = lambda rows: [
        {k: v for k, v in study.asdict(r).items() if k != "seconds"} for r in rows
    ]
    assert strip(one) == strip(two)
    assert [(r.law, r.value) for r in two] == [
        ("mirror", 0.0),
        ("mirror", 0.3),
        ("lead", 0.0),
        ("lead", 0.3),
    ]
    lip1 = study.lip(t_mins=(0.5, 1.0), x_maxs=(), grid=10, max_steps=4, tol=1e-6, threads=1)
    lip2 = study.lip(t_mins=(0.5, 1.0), x_maxs=(), grid=10, max_steps=4, tol=1e-6, threads=2)
    assert strip(lip1) == strip(lip2)
