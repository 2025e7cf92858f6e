"""Sets the grid does not resolve: pieces of C_n between grid states, thin slivers, coarse
grids, and C_n's independence of the grid size N (docs/regions.md, "Probe states").

Each expected value is independent of the engine: the closed form of the IP
(stepreach.analytic_regions) or of the LIP (derived in the comments)."""

import numpy as np
import pytest

import stepreach
from stepreach import analytic_regions as AR

from helpers import regions_only


def _cf(target, steps, **lim):
    cf, _ = AR.regions(target, max_steps=steps, **lim)
    return [np.asarray(c, dtype=float).reshape(-1, 2) for c in cf]


def _dC(r, cf):
    worst = 0.0
    for n in range(1, min(r.nsteps, len(cf) - 1) + 1):
        assert r.C[n].shape == cf[n].shape, (n, r.C[n], cf[n])
        worst = max(worst, float(np.abs(r.C[n] - cf[n]).max()))
    return worst


@pytest.mark.parametrize("grid, state", [(2, (0.0, 1.0)), (3, (0.0, 1.0)), (8, (0.0, 10.0))])
def test_coarse_grid_finds_C_n_between_grid_states(grid, state):
    """At N = 2 no grid state is in C_1 = [0, 0.8204] (theta0 = 0 is at rest): C_1 comes
    from probe states next to the target."""
    r = stepreach.compute_regions(
        stepreach.IP(), 0.3, grid=grid, state=state, max_steps=3, kernel=False, progress=False
    )
    cf = _cf(0.3, 3)
    assert _dC(r, cf) < 1e-8


@pytest.mark.parametrize(
    "limits", [{}, dict(p_max=0.25, t_min=0.5), dict(x_max=0.6), dict(p_max=0.15)]
)
def test_C_n_does_not_depend_on_N_down_to_3(limits):
    cf = _cf(0.3, 20, **limits)
    ends = []
    for N in (3, 5, 40):
        r = stepreach.compute_regions(
            stepreach.IP(**limits), 0.3, grid=N, kernel=False, progress=False
        )
        assert _dC(r, cf) < 1e-8, N
        ends.append(r.converged_at.C)
    assert len(set(ends)) == 1, ends


def test_lip_C_1_thinner_than_the_grid():
    """LIP, t_min = 5, x_max = 1, target 0 (rest): from v0 the COM is at v0 sinh T with speed
    v0 cosh T at T >= 5, and it comes to rest over the new foot only on the stable manifold,
    X = v0 e^T <= 1: C_1 = [0, e^-5]. The grid spacing is 3/59, eight times wider."""
    r = regions_only(
        stepreach.LIP(t_min=5.0, x_max=1.0), 0.0, grid=60, state=(0.0, 3.0), max_steps=1
    )
    assert r.C[1].shape == (1, 2)
    assert abs(r.C[1][0, 0]) < 1e-9
    assert abs(r.C[1][0, 1] - np.exp(-5.0)) < 1e-8


def test_lip_lower_end_with_x_min_does_not_depend_on_N():
    """LIP, x_min = 0.3, target 0.5: any v0 > 0 reaches 0.5 in one step (wait until the COM
    is ahead enough, T ~ ln(1/v0)), so every C_n starts at 0, not at the first grid state above 0."""
    res = []
    for N in (12, 24, 48):
        r = stepreach.compute_regions(
            stepreach.LIP(t_min=0.37, x_max=1.15, x_min=0.3),
            0.5,
            grid=N,
            state=(0.0, 3.0),
            max_steps=4,
            kernel=False,
            progress=False,
        )
        for n in range(1, 5):
            assert r.C[n].shape == (1, 2), (N, n, r.C[n])
            assert r.C[n][0, 0] <= 1e-9, (N, n, r.C[n])
        res.append(np.array([r.C[n][0] for n in range(1, 5)]))
    assert np.abs(res[0] - res[1]).max() < 1e-8
    assert np.abs(res[0] - res[2]).max() < 1e-8


def test_no_push_off_at_all():
    """p_max = 0: the control box of p is one point; C_1 is still [0.3, 0.8204] (each step
    loses energy at the collision and none is added)."""
    r = stepreach.compute_regions(
        stepreach.IP(p_max=0.0), 0.3, grid=41, max_steps=2, tol=1e-6, kernel=False, progress=False
    )
    cf = _cf(0.3, 1, p_max=0.0)
    assert r.C[1].shape == cf[1].shape
    assert np.abs(r.C[1] - cf[1]).max() < 1e-6
    assert r.stats["evals"] > 0


def test_controls_on_a_sliver():
    """p in [0, 1e-4]: the step lengths that land at 0.3 from 0.31 are an interval of width
    2.6e-4 (closed form), found although no scan line across p meets the target."""
    c = stepreach.controls(stepreach.IP(p_max=1e-4), [0.31], 0.3)
    ex, ep = AR.extended(0.31, np.array([[0.3, 0.3]]), p_max=1e-4)
    assert c["x_st"][0].shape == (1, 2) and c["p"][0].shape == (1, 2)
    assert np.abs(c["x_st"][0][0] - np.array(ex[0])).max() < 1e-8
    assert np.abs(c["p"][0][0] - np.array(ep[0])).max() < 1e-8


@pytest.mark.parametrize(
    "make, target, grid, state",
    [
        (lambda: stepreach.IP(p_max=0.25, t_min=0.5), 0.3, 40, (0.0, 1.0)),
        (lambda: stepreach.IP(), 0.3, 30, (0.0, 1.0)),
        (lambda: stepreach.LIP(t_min=0.3, x_max=0.8), 0.0, 24, (0.0, 2.0)),
        (lambda: stepreach.LegMass(mass_ratio=0.1), 0.3, 12, (0.0, 1.0)),  # structured
        # the generic path, where sr_step reuses phase 0 across the steps a thread evaluates
        (lambda: stepreach.LegMass(mass_ratio=0.1, law="lead"), 0.3, 8, (0.0, 1.0)),
    ],
)
def test_results_bitwise_identical_for_1_2_4_threads(make, target, grid, state):
    """Every grid state is computed the same way whichever thread takes it: C_n, every
    extended set, the kernel and the counts agree bit for bit."""
    runs = [
        stepreach.compute_regions(
            make(), target, grid=grid, state=state, max_steps=6, threads=t, progress=False
        )
        for t in (1, 2, 4)
    ]
    a = runs[0]
    for b in runs[1:]:
        assert len(a.C) == len(b.C)
        for x, y in zip(a.C, b.C):
            assert np.array_equal(x, y)
        for name in a.extended:
            for sa, sb in zip(a.extended[name], b.extended[name]):
                for ea, eb in zip(sa, sb):
                    assert np.array_equal(ea, eb)
        assert np.array_equal(a.kernel, b.kernel)
        assert np.array_equal(a.min_steps, b.min_steps)
        assert a.stats["evals"] == b.stats["evals"]


@pytest.mark.parametrize(
    "grid, state", [(2, (0.0, 1.0)), (3, (0.0, 1.0)), (5, (0.0, 10.0)), (11, (0.0, 10.0))]
)
def test_kernel_between_grid_states(grid, state):
    """Without limits the IP's kernel is [0, 1]: theta0 <= 1 keeps the foot on the ground at
    mid-stance (normal force 1 - theta0^2 >= 0), and every theta0 in (0, 1] can repeat itself
    (an unlimited push-off). At N = 2 and on [0, 10] at N = 5 and 11 no grid state but
    theta0 = 0 is inside it: the kernel is seeded at the middle of C_inf's pieces
    (docs/regions.md, "The viability kernel"); at N = 3 the grid state 0.5 is."""
    r = stepreach.compute_regions(
        stepreach.IP(), 0.3, grid=grid, state=state, max_steps=3, progress=False
    )
    assert r.kernel.shape == (1, 2), r.kernel
    assert np.abs(r.kernel - [[0.0, 1.0]]).max() < 1e-8, r.kernel
    assert r.kernel_iterations is not None


def test_kernel_does_not_depend_on_N_with_limits():
    ref = stepreach.compute_regions(
        stepreach.IP(p_max=0.25, t_min=0.5), 0.3, grid=100, max_steps=6, progress=False
    ).kernel
    assert ref.shape == (1, 2) and ref[0, 1] > 0.8
    for grid in (2, 3, 5):
        k = stepreach.compute_regions(
            stepreach.IP(p_max=0.25, t_min=0.5), 0.3, grid=grid, max_steps=6, progress=False
        ).kernel
        assert k.shape == ref.shape and np.abs(k - ref).max() < 1e-8, (grid, k, ref)


def _lip_kernel_iterate(n, t_min, x_max):
    """Upper end u_n of the LIP's K_n for the state interval [0, 3]: K_1 ends where the foot at
    x_max no longer lands ahead of the hip at t_min (u_1 = x_max / sinh t_min < 3); then the
    slowest landing puts the foot at x_max at t_min, so u_n solves
    u_n^2 + 2 u_n x_max sinh t_min - x_max^2 = u_{n-1}^2 (analytic.lip_step's energy)."""
    s, c = np.sinh(t_min), np.cosh(t_min)
    u = x_max / s
    for _ in range(n - 1):
        u = -x_max * s + np.sqrt((x_max * c) ** 2 + u * u)
    return u


@pytest.mark.parametrize("grid, scan", [(100, (8, 8)), (10, (8, 8)), (3, (8, 8)), (100, (32, 32))])
def test_lip_kernel_iterations_match_the_closed_form(grid, scan):
    """K_40 of the LIP (t_min 0.3, x_max 0.8, state [0, 3]) against the closed-form recursion,
    also with a coarse scan. Its upper end approaches the fixed point x_max / (2 sinh t_min)
    from above; with the 8 x 8 scan, a boundary refinement whose COBYLA fallback stopped after
    four evaluations (both controls on their bounds, no constraint active) once gave K_35 a
    boundary 5.4e-3 short, and every later K_n with it."""
    n = 40
    r = stepreach.compute_regions(
        stepreach.LIP(t_min=0.3, x_max=0.8),
        0.0,
        grid=grid,
        state=(0.0, 3.0),
        scan=scan,
        max_steps=1,
        kernel_max_steps=n,
        progress=False,
    )
    assert r.kernel_iterations is None  # not converged: K_40 itself is compared
    assert r.kernel.shape == (1, 2) and r.kernel[0, 0] < 1e-8, r.kernel
    assert abs(r.kernel[0, 1] - _lip_kernel_iterate(n, 0.3, 0.8)) < 1e-8, r.kernel
    assert r.stats["unconfirmed"] == 0


@pytest.mark.parametrize("grid", [3, 20, 50, 100])
def test_feasible_set_between_a_viable_and_a_failed_sample(grid):
    """IP(t_min=0.1303, x_max=0.2504), target 0.0837: at the grid states of C_1 the feasible
    push-offs (about 5e-3 wide, from the landing at the target to the heel-strike impulse
    bound) lie between two scan samples of which only the lower one is viable, on every line,
    and are found from the segment between them (docs/regions.md, "Between a viable sample
    and a failed one"). Every extended set against the closed form, steps 1 to 3."""
    lim = dict(t_min=0.1303, x_max=0.2504)
    r = stepreach.compute_regions(
        stepreach.IP(**lim), 0.0837, grid=grid, max_steps=3, kernel=False, progress=False
    )
    cf = _cf(0.0837, 3, **lim)
    assert _dC(r, cf) < 1e-8
    assert cf[1].shape == (1, 2) and cf[1][0, 1] - cf[1][0, 0] > 0.017
    worst, bad, total = AR.extended_differences(r, **lim)
    assert not bad, bad[:5]
    assert r.stats["unconfirmed"] == 0


@pytest.mark.parametrize(
    "limits, target, grid",
    [
        (dict(p_max=1e-4, t_min=0.3108), 0.4753, 2),  # C_1 holds [0.5030, 0.8580]
        (dict(p_max=1e-4, t_min=0.3108), 0.4753, 3),
        (dict(p_max=0.1, t_min=0.336), [(0.7296, 0.799)], 5),  # and [0.8099, 0.9228]
        (dict(p_max=0.1, x_min=0.5181), 0.6612, 3),  # and [0.7173, 0.9063]
    ],
)
def test_coarse_grid_piece_away_from_the_target(limits, target, grid):
    """A piece of C_1 that holds no grid state and does not touch the target: on a grid of
    fewer than 32 states the engine probes 32 states of the interval for such pieces
    (docs/regions.md, "Probe states": "Coarse grids") and refines each one it finds."""
    r = stepreach.compute_regions(
        stepreach.IP(**limits), target, grid=grid, max_steps=2, kernel=False, progress=False
    )
    cf = _cf(target, 2, **limits)
    assert cf[1].shape[0] == 2  # the target and a piece apart from it
    assert _dC(r, cf) < 1e-8
    assert r.stats["unconfirmed"] == 0


@pytest.mark.parametrize(
    "limits, target, grid, steps, scan",
    [
        (dict(p_max=1e-3), 0.7868, 2, 1, (32, 32)),
        (dict(p_max=1e-3), 0.7868, 5, 1, (32, 32)),
        (dict(p_max=1e-3, x_max=0.4264), 0.1033, 3, 4, (12, 10)),
    ],
)
def test_strip_below_a_point_target(limits, target, grid, steps, scan):
    """With a small p_max, C_1 reaches sqrt(a^2 - p_max^2) below the point target a (6.4e-7
    for p_max 1e-3, a = 0.7868), where only the shortest steps land on it; the probe next to
    the target's lower end finds no such step in its scan, and the piece is refined across
    the target's end from the probe above it (docs/regions.md, "Probes next to the target's
    ends"). The lower end lies below a, at C_1 and at C_4 (0.1033), as in the closed form."""
    r = regions_only(stepreach.IP(**limits), target, grid=grid, max_steps=steps, scan=scan)
    cf = _cf(target, steps, **limits)
    assert target - cf[1][0, 0] > 1e-7
    assert _dC(r, cf) < 1e-8


def test_an_end_left_between_two_probes_is_unconfirmed():
    """LIP (t_min 0.3, x_max 0.1497), point target 0.01313, N = 3, a 10 x 5 scan: C_1 reaches
    down to 0 only as the step time grows without bound, and below about 3.5e-7 the probes'
    scans of five step times miss the narrow window that lands on the target. The lower end
    then stays there; it was counted confirmed (docs/regions.md, "A refinement that stalls").
    The result is right to 1e-8 or says that an end is not."""
    r = regions_only(
        stepreach.LIP(t_min=0.3, x_max=0.1497),
        0.01313,
        grid=3,
        state=(0.0, 3.0),
        scan=(10, 5),
        max_steps=1,
    )
    from stepreach.analytic import lip_region_bounds

    assert r.C[1].shape == (1, 2)
    assert abs(r.C[1][0, 1] - lip_region_bounds(0.01313, 1, 0.3, 0.1497)[0]) < 1e-8
    assert r.C[1][0, 0] < 1e-8 or r.stats["unconfirmed"] > 0, (r.C[1], r.stats)


@pytest.mark.parametrize(
    "limits, target, grid, steps, scan",
    [
        (dict(t_min=0.7907236599059974), [(0.1339, 0.1668), (0.3039, 0.3039)], 94, 2, (32, 32)),
        (dict(p_max=0.019523547705591615, t_min=0.3434697408782532), 0.4267, 13, 2, (17, 23)),
        (dict(p_max=0.006288125041605338, x_min=0.37853486398996417), 0.3356, 96, 2, (32, 32)),
        (
            dict(t_min=0.27502931836911926, x_min=0.5891769713312099),
            [(0.0348, 0.1038), (0.1613, 0.205)],
            13,
            1,
            (32, 32),
        ),
    ],
)
def test_gaps_of_the_target_are_not_filled(limits, target, grid, steps, scan):
    """A target (or a C_{n-1}) of several pieces: where neighbouring scan lines land in
    different pieces, the landing crosses the gap between them, and the extended region can
    have a gap there too; one run of lines over both gave one piece over the gap (push-offs
    0.3325 to 0.3468 reported feasible at theta0 = 0.6774 although every step with them lands
    between the target's pieces), or its end short (1e-2 on the coarse grid). Every extended
    set against the closed form (docs/regions.md, "Gaps of the target")."""
    r = regions_only(stepreach.IP(**limits), target, grid=grid, max_steps=steps, scan=scan)
    worst, bad, total = AR.extended_differences(r, **limits)
    assert not bad, bad[:5]
