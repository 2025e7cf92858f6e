"""An end on the structured path where SLSQP stops at its start and COBYLA, its fallback,
stops short on the bound of the other control: the IP's largest push-off at theta0 = 24/29
(grid 30, target 0.9) lies on the longest step length, the compression bound, where the leg
compression of phase 0 is 0 to roundoff for every push-off. That constraint is active along
the whole bound, so COBYLA's point 7.8e-6 short of the extreme passed as an extreme; the
search goes on along the bound, that control held (docs/regions.md, "Rules": "A bound and a
constraint active together"). Checked against the closed form towards the computed C_{n-1}."""

import numpy as np

import stepreach
from stepreach import analytic_regions as AR


def test_pushoff_end_on_the_compression_bound_after_cobyla():
    r = stepreach.compute_regions(stepreach.IP(), 0.9, grid=30, kernel=False, progress=False)
    assert r.nsteps >= 2
    worst, where = 0.0, None
    for n in range(1, r.nsteps + 1):
        for i, s in enumerate(r.grid):
            if s <= 0:
                continue
            X, P = AR.extended(s, r.C[n - 1])
            for name, cf in (("x_st", X), ("p", P)):
                cf = np.asarray(cf, dtype=float).reshape(-1, 2)
                num = r.extended[name][n][i]
                assert num.shape == cf.shape, (name, n, i, num, cf)
                if not num.size:
                    continue
                e = np.abs(num - cf)
                e[cf == 0.0] = np.maximum(e[cf == 0.0] - 1.1e-9, 0.0)  # the box's x_st floor
                if e.max() > worst:
                    worst, where = float(e.max()), (name, n, i, num, cf)
    assert worst < 1e-8, where
    assert r.stats["unconfirmed"] == 0


def test_pushoff_end_at_one_state():
    """The same end from stepreach.controls at that state alone (target: the computed C_1)."""
    ip = stepreach.IP()
    r = stepreach.compute_regions(ip, 0.9, grid=30, max_steps=1, kernel=False, progress=False)
    s = r.grid[24]
    _, P = AR.extended(s, r.C[1])
    got = np.asarray(stepreach.controls(ip, [s], r.C[1])["p"][0]).reshape(-1, 2)
    P = np.asarray(P, dtype=float).reshape(-1, 2)
    assert got.shape == P.shape, (got, P)
    assert abs(got[-1, 1] - P[-1, 1]) < 1e-8, (got, P)
