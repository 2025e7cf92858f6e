"""Regions at small scales against the closed forms: the LIP with step lengths up to 1e-6,
1e-4 and 1e-2 (its C_n scale with x_max), the feasible controls at states of that size, and
pieces within tol of each other joined (the IP at target 0)."""

import numpy as np
import pytest

import stepreach
from stepreach import analytic
from stepreach import analytic_regions as AR

TOL = 1e-9


@pytest.mark.parametrize("x_max", [1e-6, 1e-4, 1e-2])
@pytest.mark.parametrize("t_min", [0.0, 0.3])
@pytest.mark.parametrize("grid", [5, 20])
def test_lip_small_scale_regions(x_max, t_min, grid):
    r = stepreach.compute_regions(
        stepreach.LIP(x_max=x_max, t_min=t_min),
        0.0,
        grid=grid,
        max_steps=3,
        kernel=False,
        progress=False,
    )
    cf = analytic.lip_region_bounds(0.0, 3, t_min, x_max)
    assert r.nsteps == 3
    for n in range(1, 4):
        c = np.asarray(r.C[n])
        assert c.shape == (1, 2), (n, c)
        assert c[0, 0] == 0.0
        assert abs(c[0, 1] - cf[n - 1]) <= TOL, (n, c[0, 1], cf[n - 1])


def test_lip_small_scale_controls():
    # from v0 into the stopping target 0: X in [v0, x_max] (up to T's lower bound 1e-9) and
    # T up to asinh((x_max^2 - v0^2) / (2 v0 x_max)), where the foot at x_max stops it
    x_max = 1e-6
    lip = stepreach.LIP(x_max=x_max)
    c1 = analytic.lip_region_bounds(0.0, 1, 0.0, x_max)[0]
    assert 2.5e-6 > c1  # outside C_1: nothing is feasible there
    out = stepreach.controls(lip, [2.5e-6], [[0.0, 0.0]])
    assert out["X"][0].size == 0 and out["T"][0].size == 0
    for v0 in (5e-7, 9e-7):
        out = stepreach.controls(lip, [v0], [[0.0, 0.0]])
        X, T = out["X"][0], out["T"][0]
        assert X.shape == (1, 2) and T.shape == (1, 2)
        assert abs(X[0, 0] - v0) <= TOL and abs(X[0, 1] - x_max) <= TOL
        t_hi = np.arcsinh((x_max**2 - v0**2) / (2.0 * v0 * x_max))
        # the step time's end moves by about 1 / (v0 x_max) per unit of landing energy
        assert abs(T[0, 1] - t_hi) <= 1e-8, (T[0, 1], t_hi)


def test_pieces_within_tol_are_joined():
    # C_1 for target 0 is [0, 0.7916] in the closed form; the target {0} and pre(T), which
    # starts an ulp above 0, are one piece
    lim = dict(p_max=0.25, t_min=0.5)
    r = stepreach.compute_regions(
        stepreach.IP(**lim), 0.0, grid=20, max_steps=2, kernel=True, progress=False
    )
    cf, _ = AR.regions(0.0, max_steps=2, **lim)
    for n in (1, 2):
        c = np.asarray(r.C[n])
        want = np.asarray(cf[n], dtype=float).reshape(-1, 2)
        assert c.shape == want.shape, (n, c, want)
        assert np.abs(c - want).max() <= TOL
    assert np.asarray(r.C_inf).reshape(-1, 2).shape[0] == 1
    assert np.asarray(r.kernel).shape[0] == 1
    for name in r.extended:
        for n in range(1, r.nsteps + 1):
            for s in r.extended[name][n]:
                s = np.asarray(s)
                if s.shape[0] > 1:
                    assert (s[1:, 0] - s[:-1, 1]).min() > TOL, (name, n, s)


@pytest.mark.parametrize("x_max", [1e-7, 1e-8])
def test_step_lengths_below_the_guaranteed_range_refused(x_max):
    # below max(10 tol, atol / tol) = 1e-6 (tol 1e-9, atol 1e-15) the step time's ends move by
    # more than tol (about atol / L): refused, naming the range
    lip = stepreach.LIP(x_max=x_max)
    with pytest.raises(stepreach.InvalidArgument, match="x_max - x_min"):
        stepreach.compute_regions(lip, 0.0, grid=5, max_steps=1, kernel=False, progress=False)
    with pytest.raises(stepreach.InvalidArgument, match="x_max - x_min"):
        stepreach.controls(lip, [0.9 * x_max], 0.0)
