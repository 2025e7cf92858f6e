"""Extended regions at every grid state, both controls, n = 1..6, against the closed form
(stepreach.analytic_regions): no piece missing, no end short. The scan that brackets the
pieces resolves 1/32 of the control box; thinner pieces next to the edge of C_n and thin tips
beyond the outermost scan line are found by the neighbour repair and the join with the
previous step's regions (without them: largest push-offs 1e-3..1e-2 short at a few
states, whole pieces missing at states inside C_1)."""

import numpy as np
import pytest

import stepreach
from stepreach import analytic_regions as AR

CASES = [  # (target, limits, grid)
    (0.3, {}, 100),
    (0.3, dict(p_max=0.25, t_min=0.5), 30),
    (0.5, dict(x_max=0.6), 30),
    (0.2, dict(p_max=0.15), 30),
    ((0.4, 0.5), dict(p_max=0.3, t_min=0.3), 30),
    # a run of scan hits holding two local maxima of the largest push-off, and a narrow peak
    # rising beyond the outermost scan line between its samples (without the second
    # starts, the inner line's starts and the compression bound: 10 sets off by up to 8e-3
    # and 2 by 6e-3)
    (0.1, {}, 60),
    (0.7, dict(p_max=0.2), 60),
]


@pytest.mark.parametrize("target, limits, grid", CASES)
def test_every_grid_state_extended_region_matches_closed_form(target, limits, grid):
    tg = [target] if np.ndim(target) else target
    r = stepreach.compute_regions(
        stepreach.IP(**limits), tg, grid=grid, max_steps=6, threads=2, kernel=False, progress=False
    )
    worst, bad, total = AR.extended_differences(r, **limits)
    print(
        f"\n{target} {limits} grid {grid}: {total - len(bad)}/{total} interval sets within "
        f"1e-8 of the closed form (worst {worst:.1e})"
    )
    assert not bad, bad[:5]


def test_states_in_C_n_have_controls():
    """A grid state inside C_n (n >= 1) has a non-empty extended region of both controls at
    some step <= n: the regions and C_n are one answer."""
    lim = dict(x_max=0.6)
    r = stepreach.compute_regions(
        stepreach.IP(**lim), 0.5, grid=30, max_steps=4, threads=2, kernel=False, progress=False
    )
    for n in range(1, r.nsteps + 1):
        for i, s in enumerate(r.grid):
            inside = any(lo <= s <= hi for lo, hi in r.C[n]) and not any(
                lo <= s <= hi for lo, hi in r.C[0]
            )
            if not inside:
                continue
            has = [any(r.extended[c][m][i].size for m in range(1, n + 1)) for c in ("x_st", "p")]
            assert all(has), (n, i, s, has)
