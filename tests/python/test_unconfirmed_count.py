"""stats["unconfirmed"] counts the ends of the result that no start confirmed: on a 4 x 4 scan
several starts search each piece, and one that fails inside a piece another confirmed leaves
no end unconfirmed. Every set is checked against the closed form, so a count of 0 is one that
the ends bear out."""

import numpy as np
import pytest

import stepreach
from stepreach import analytic_regions as AR


@pytest.mark.parametrize("limits", [dict(p_max=1e-4), dict(p_max=0.25, t_min=0.5)])
def test_no_unconfirmed_end_where_every_end_is_confirmed(limits):
    r = stepreach.compute_regions(
        stepreach.IP(**limits), 0.3, grid=20, max_steps=3, kernel=False, progress=False, scan=(4, 4)
    )
    worst, off, _ = AR.extended_differences(r, **limits)
    assert not off and worst < 1e-8, (worst, off[:3])
    cf, _ = AR.regions(0.3, max_steps=r.nsteps, **limits)
    for n in range(1, r.nsteps + 1):
        want = np.asarray(cf[n], dtype=float).reshape(-1, 2)
        assert r.C[n].shape == want.shape and np.abs(r.C[n] - want).max() < 1e-8
    assert r.stats["endpoints"] > 0
    assert r.stats["unconfirmed"] == 0, r.stats
