"""The numeric engine (CVODE + NLopt) against the closed-form region computation of
stepreach.analytic_regions (eq. 5, 6 and the elliptic step time only, no integration)."""

import numpy as np
import pytest

import stepreach
from stepreach import analytic_regions as AR

CASES = [  # (target, limits)
    (0.3, {}),
    (0.3, dict(p_max=0.25, t_min=0.5)),
    (0.5, dict(x_max=0.6)),  # a step-length limit: many steps needed
    (0.2, dict(p_max=0.15)),
    ((0.4, 0.5), dict(p_max=0.3, t_min=0.3)),  # an interval target
]


def _as_list(target):
    return [target] if np.ndim(target) == 1 else target


@pytest.mark.parametrize("target, limits", CASES)
def test_C_n_bounds_agree_to_1e7(target, limits):
    num = stepreach.compute_regions(
        stepreach.IP(**limits), target, grid=30, max_steps=6, threads=2, kernel=False
    )
    cf, _ = AR.regions(_as_list(target) if np.ndim(target) else target, max_steps=6, **limits)
    err = 0.0
    for n in range(1, 7):
        a = num.C[min(n, num.nsteps)]  # after convergence C_n = C_inf
        b = np.asarray(cf[n], dtype=float).reshape(-1, 2)
        assert a.shape == b.shape, (n, a, b)
        err = max(err, np.abs(a - b).max())
    print(f"\n{target} {limits}: max |C_n numeric - closed form| over n = 1..6: {err:.1e}")
    assert err <= 1e-7


def test_extended_regions_agree_with_closed_form():
    """Per-grid-state extended regions of both controls, n = 1..3, against the closed form."""
    lim = dict(p_max=0.25, t_min=0.5)
    r = stepreach.compute_regions(
        stepreach.IP(**lim), 0.3, grid=30, max_steps=3, threads=2, kernel=False
    )
    total = good = 0
    worst = 0.0
    for n in range(1, r.nsteps + 1):
        for i, s in enumerate(r.grid):
            if s <= 0:
                continue
            X, P = AR.extended(s, r.C[n - 1], **lim)
            for name, cf in (("x_st", X), ("p", P)):
                cf = np.asarray(cf, dtype=float).reshape(-1, 2)
                num = r.extended[name][n][i]
                total += max(len(cf), 1)
                if num.shape != cf.shape:
                    continue
                if num.size == 0:
                    good += 1
                    continue
                e = np.abs(num - cf).max()
                worst = max(worst, e)
                good += e <= 1e-7
                # never outside the closed-form set
                assert num[:, 0].min() >= cf[:, 0].min() - 1e-7
                assert num[:, 1].max() <= cf[:, 1].max() + 1e-7
    print(f"\nextended regions: {good}/{total} interval sets agree to 1e-7, worst {worst:.1e}")
    assert good == total and worst <= 1e-7
    # tighter than the acceptance line: the step-length bound set by t_min came from the scan's
    # looser integration once and put 1.2e-8 errors into the lower x_st ends
    assert worst <= 1e-8
