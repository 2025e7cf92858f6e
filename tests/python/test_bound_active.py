"""A bound of one control and a constraint active together: along the IP's longest step length
(the compression bound, where the leg would leave the ground) the largest push-off is also
limited by the landing. SLSQP is degenerate there; the endpoint solver goes on along the bound.
Checked against the closed form at states where the x_st set ends on the bound."""

import numpy as np

import stepreach
from stepreach import analytic_regions as AR

from helpers import regions_only


def _compression_bound(theta0):
    # leg compression 3 cos(a) - 2 - theta0^2 = 0 (energy, eq. 3): the step length 2 sin(a)
    return 2.0 * np.sin(np.arccos((2.0 + theta0**2) / 3.0))


def test_pushoff_end_on_the_step_length_bound():
    ip = stepreach.IP()
    cf, _ = AR.regions(0.3, max_steps=2)
    target = np.asarray(cf[1], dtype=float).reshape(-1, 2)  # C_1 of Fig. 2
    states = np.linspace(0.85, 0.94, 19)
    got = stepreach.controls(ip, states, target)
    on_bound = 0
    for i, s in enumerate(states):
        X, P = AR.extended(s, target)
        X = np.asarray(X, dtype=float).reshape(-1, 2)
        P = np.asarray(P, dtype=float).reshape(-1, 2)
        x_num = np.asarray(got["x_st"][i]).reshape(-1, 2)
        p_num = np.asarray(got["p"][i]).reshape(-1, 2)
        assert x_num.shape == X.shape and p_num.shape == P.shape, (s, x_num, X, p_num, P)
        assert np.abs(x_num - X).max() < 1e-8, (s, x_num, X)
        assert np.abs(p_num - P).max() < 1e-8, (s, p_num, P)
        on_bound += abs(X[-1, 1] - _compression_bound(s)) < 1e-9
    # the case is exercised: the longest step length is the compression bound at most states
    assert on_bound >= 15, on_bound


def test_ends_where_two_constraints_meet_at_a_small_angle():
    """The lower x_st end of step 2 at theta0 near 0.132 (target 0.2, p_max 0.15): the landing
    and the heel-strike impulse bound meet where the landing changes by only 0.009 per unit
    of x_st, so a constraint overshoot NLopt still counts feasible is 110 times larger in x_st
    (docs/regions.md, "NLopt's feasibility tolerance": a tolerance of ctol / 10 is not
    enough there). Checked against the closed form towards the computed C_1, as the
    closed-form benchmark does, to tol."""
    r = regions_only(stepreach.IP(p_max=0.15), 0.2, grid=2000, max_steps=2, threads=2)
    assert r.nsteps == 2
    worst = 0.0
    for i in range(240, 290):
        s = r.grid[i]
        X, P = AR.extended(s, r.C[1], p_max=0.15)
        for name, cf in (("x_st", X), ("p", P)):
            cf = np.asarray(cf, dtype=float).reshape(-1, 2)
            num = r.extended[name][2][i]
            assert num.shape == cf.shape, (i, name, num, cf)
            e = np.abs(num - cf)
            # a closed-form end at 0 is the model's smallest step length, 1e-9 (as in
            # analytic_regions.extended_differences)
            e[cf == 0.0] = np.maximum(e[cf == 0.0] - 1.1e-9, 0.0)
            worst = max(worst, float(e.max()))
    assert worst < 1e-9, worst


def test_no_answer_without_an_active_constraint():
    """The lower x_st end of step 4 at theta0 = 0.07608 (target 0.5, x_max 0.6, N = 1000) is
    where the landing at C_3's lower end and the heel-strike impulse bound meet; SLSQP can
    stop short there with neither constraint active. A point with nothing active is no
    answer, and COBYLA searches from the start (docs/regions.md, "Active within 1e-10").
    Every extended set of step 4 next to that state, against the closed form towards the
    computed C_3."""
    r = regions_only(stepreach.IP(x_max=0.6), 0.5, grid=1000, max_steps=4, threads=2)
    assert r.nsteps == 4
    worst = 0.0
    for i in range(66, 87):
        X, P = AR.extended(r.grid[i], r.C[3], x_max=0.6)
        for name, cf in (("x_st", X), ("p", P)):
            cf = np.asarray(cf, dtype=float).reshape(-1, 2)
            num = r.extended[name][4][i]
            assert num.shape == cf.shape, (i, name, num, cf)
            worst = max(worst, float(np.abs(num - cf).max()))
    assert worst < 1e-8, worst
