"""A bound of one control and a constraint active together: along the IP's longest step length
(the compression bound, where the leg would leave the ground) the largest push-off is also
limited by the landing. SLSQP is degenerate there; the endpoint solver goes on along the bound.
Checked against the closed form at states where the x_st set ends on the bound."""
import numpy as np

import stepreach
from stepreach import analytic_regions as AR


def _compression_bound(theta0):
    # leg compression 3 cos(a) - 2 - theta0^2 = 0 (energy, eq. 3): the step length 2 sin(a)
    return 2.0 * np.sin(np.arccos((2.0 + theta0 ** 2) / 3.0))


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
