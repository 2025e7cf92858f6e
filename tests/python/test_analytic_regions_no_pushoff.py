"""analytic_regions with p_max = 0: the reachable theta1 for each step angle is a single
value, M(theta0) = a^2 exactly over the whole of pre, where rounding can cut C_1 into over 100
fragments. C_1 of target 0.3 is one interval [0.3, t*] with t* computed here
independently: with no push-off theta1 falls as the step gets longer (eq. 5), so t* is where
the longest step leg compression allows (theta0^2 = 3 cos(alpha) - 2) lands exactly at 0.3;
the numeric model (CVODE) agrees."""

import math

from scipy.optimize import brentq

import stepreach
from stepreach import analytic
from stepreach import analytic_regions as ar


def _upper_end():
    def theta1_at_longest_step(theta0):
        alpha = math.acos((theta0 * theta0 + 2.0) / 3.0)
        t1 = float(analytic.step_map(theta0, 2.0 * math.sin(alpha), 0.0))
        return -1.0 if math.isnan(t1) else t1 - 0.3  # NaN: falls back short of mid-stance

    return brentq(theta1_at_longest_step, 0.5, 0.99, xtol=1e-15)


def test_one_step_region_without_push_off_is_one_interval():
    t_star = _upper_end()
    assert abs(t_star - 0.8204) < 1e-4
    # the numeric model (CVODE) agrees: its longest step (the leg-compression bound, where the
    # compression margin is 0 to roundoff; taken 1e-10 inside it) from t* with no push-off
    # lands at 0.3
    ip = stepreach.IP(p_max=0.0)
    r = ip.step(t_star, ip.control_bounds(t_star)[1][0] * (1.0 - 1e-10), 0.0)
    assert r.viable and abs(r.theta1 - 0.3) < 1e-8
    C, _ = ar.regions(0.3, max_steps=1, p_max=0.0)
    c1 = C[1]
    assert len(c1) == 1, f"{len(c1)} fragments: {c1[:4]}"
    assert abs(c1[0][0] - 0.3) < 1e-12 and abs(c1[0][1] - t_star) < 1e-10


def test_two_step_region_without_push_off_is_one_interval():
    C, _ = ar.regions(0.3, max_steps=2, p_max=0.0)
    assert [len(c) for c in C] == [1, 1, 1]
    assert C[2][0][1] > C[1][0][1]
