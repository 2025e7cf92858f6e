"""A gap of the extended region that the neighbour repair must not fill: IP(p_max=0.1173,
x_max=1.6475) with the target [0.205, 0.2857] U [0.3947, 0.3953]; at theta0 = 0.4699 the
closed form's x_st set is two pieces around [0.6773, 0.6803] (the steps between land between
the target's pieces), and the neighbour states' sets span it as one piece."""

import numpy as np
import pytest

import stepreach
from stepreach import analytic_regions as AR

LIMITS = dict(p_max=0.1173, x_max=1.6475)
TARGET = [(0.205, 0.2857), (0.3947, 0.3953)]


@pytest.mark.parametrize("grid", [3, 11, 21])
def test_gap_between_target_pieces_stays_open(grid):
    r = stepreach.compute_regions(
        stepreach.IP(**LIMITS),
        TARGET,
        grid=grid,
        state=(0.0, 0.9398),
        max_steps=2,
        kernel=False,
        progress=False,
    )
    i = int(np.argmin(np.abs(r.grid - 0.4699)))
    assert abs(r.grid[i] - 0.4699) < 1e-12
    want = np.asarray(AR.extended(0.4699, TARGET, **LIMITS)[0], dtype=float)
    got = r.extended["x_st"][1][i]
    assert want.shape == (2, 2) and got.shape == want.shape, got
    assert np.abs(got - want).max() < 1e-8
    worst, off, _ = AR.extended_differences(r, **LIMITS)
    assert not off and worst < 1e-8, (worst, off[:3])
