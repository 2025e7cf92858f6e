"""Checks of stepreach.analytic_regions (closed-form n-step controllable
regions): exactness against independently solved closed-form boundary
equations, the invariants of the paper (sections II-IV), and brute-force
sampling of steps through analytic.step_map / analytic.viable only."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import stepreach
from stepreach import analytic
from stepreach import analytic_regions as ar

LIMITED = dict(p_max=0.25, t_min=0.5)  # the paper's Fig. 3 limits
SHORT = dict(x_max=0.6)
EPS = 1e-12


def contains(intervals, x, pad=0.0):
    x = np.asarray(x, dtype=float)
    out = np.zeros(x.shape, dtype=bool)
    for lo, hi in intervals:
        out |= (x >= lo - pad) & (x <= hi + pad)
    return out


def dist_outside(intervals, x):
    """Distance of x to the union of intervals (0 inside)."""
    x = np.asarray(x, dtype=float)
    d = np.full(x.shape, np.inf)
    for lo, hi in intervals:
        d = np.minimum(d, np.maximum(np.maximum(lo - x, x - hi), 0.0))
    return d


def a_hi_acos(theta0):
    # first-stance compression theta0^2 = 3 cos(a) - 2, written differently from the module
    return math.acos((theta0 * theta0 + 2.0) / 3.0)


def l2_at(theta0, alpha):
    # slowest landing (p at its lower end, rp = rm cos 2a): theta1^2 = rm^2 cos^2 2a - (2 - 2 cos a)
    drop = 2.0 - 2.0 * math.cos(alpha)
    return (theta0 * theta0 + drop) * math.cos(2 * alpha) ** 2 - drop


# ------------------------------------------------------------- brute force
def brute_landings(theta0, x_st, p, target, lim, band=1e-6):
    """Brute force on a (theta0, x_st) x p grid (p along the last axis):
    returns a bool per (theta0, x_st) row, True if some viable sample lands
    within `band` of the target intervals, or two consecutive viable samples
    straddle a target end and bisection (step_map only) gives a p that is
    viable (analytic.viable) and lands within 1e-12 of it."""
    th1 = analytic.step_map(theta0[..., None], x_st[..., None], p)
    ok = analytic.viable(theta0[..., None], x_st[..., None], p, **lim)
    th1 = np.where(ok, th1, np.nan)
    found = np.zeros(th1.shape[:-1], dtype=bool)
    for lo, hi in target:
        with np.errstate(invalid="ignore"):
            found |= np.any((th1 >= lo - band) & (th1 <= hi + band), axis=-1)
        for end in {lo, hi}:
            sg = np.sign(th1 - end)
            cross = sg[..., :-1] * sg[..., 1:] < 0
            rows = np.any(cross, axis=-1) & ~found
            if not rows.any():
                continue
            j = np.argmax(cross[rows], axis=-1)
            t0, x = theta0[rows], x_st[rows]
            pa, pb = p[j], p[j + 1]
            fa = analytic.step_map(t0, x, pa) - end
            for _ in range(60):
                pm = 0.5 * (pa + pb)
                fm = analytic.step_map(t0, x, pm) - end
                left = np.sign(fm) == np.sign(fa)
                pa, fa = np.where(left, pm, pa), np.where(left, fm, fa)
                pb = np.where(left, pb, pm)
            pm = 0.5 * (pa + pb)
            good = analytic.viable(t0, x, pm, **lim) & (
                np.abs(analytic.step_map(t0, x, pm) - end) <= 1e-12
            )
            found[rows] |= good
    return found


def x_range(lim):
    return max(lim.get("x_min", 0.0), 1e-3), min(lim.get("x_max", 2.0), 1.999)


def p_grid(lim, n):
    return np.linspace(0.0, min(lim.get("p_max", np.inf), 1.2), n)


CASES = [
    (0.3, {}),
    (0.3, LIMITED),
    (0.5, SHORT),
    ([(0.2, 0.4)], dict(p_max=0.1, x_min=0.3)),
    ([(0.45, 0.55), 0.75], dict(t_min=0.3, x_max=1.2)),
]


# ========================================================== reach_interval
@pytest.mark.parametrize("lim", [{}, LIMITED, SHORT, dict(p_max=0.1, x_min=0.3, t_min=0.2)])
def test_reach_interval_exact_ends(lim):
    rng = np.random.default_rng(11)
    theta0 = rng.uniform(0.02, 0.98, 400)
    x_st = rng.uniform(0.01, 1.99, 400)
    lo, hi = ar.reach_interval(theta0, x_st, **lim)
    assert lo.shape == (400,)
    alpha = analytic.step_angle(x_st)
    s2, drop = np.sin(2 * alpha), 2 - 2 * np.cos(alpha)
    rm = analytic.rate_minus(theta0, alpha)
    pgrid = p_grid(lim, 801)
    th1 = analytic.step_map(theta0[:, None], x_st[:, None], pgrid)
    ok = analytic.viable(theta0[:, None], x_st[:, None], pgrid, **lim)
    none = np.isnan(lo)
    assert np.array_equal(none, np.isnan(hi))
    assert 40 < np.sum(~none) < 400
    # sound: no viable sample where the interval is empty, all samples inside it
    assert not np.any(ok[none])
    th1 = np.where(ok, th1, np.nan)
    with np.errstate(invalid="ignore"):
        assert not np.any(th1 < lo[:, None] - EPS) and not np.any(th1 > hi[:, None] + EPS)
    # sharp: the end push-offs (eq. 5 inverted) are viable just inside, not just outside
    for i in np.nonzero(~none & (hi - lo > 1e-6))[0]:
        p_end = [
            (math.sqrt(t * t + drop[i]) - rm[i] * math.cos(2 * alpha[i])) / s2[i]
            for t in (lo[i], hi[i])
        ]
        w = p_end[1] - p_end[0]
        assert analytic.viable(theta0[i], x_st[i], p_end[0] + 1e-9 * w, **lim)
        assert analytic.viable(theta0[i], x_st[i], p_end[1] - 1e-9 * w, **lim)
        assert not analytic.viable(theta0[i], x_st[i], p_end[0] - 1e-7, **lim)
        assert not analytic.viable(theta0[i], x_st[i], p_end[1] + 1e-7, **lim)
        assert analytic.step_map(theta0[i], x_st[i], p_end[1] - 1e-9 * w) == pytest.approx(
            hi[i], abs=1e-8
        )


def test_reach_interval_scalar_and_empty():
    lo, hi = ar.reach_interval(0.3, 0.8)
    assert np.ndim(lo) == 0 and 0 <= lo < hi
    assert np.all(np.isnan(ar.reach_interval(0.95, 1.5)))  # leg would lose contact
    assert np.all(np.isnan(ar.reach_interval(0.3, 0.5, x_max=0.4)))
    with pytest.raises(ValueError):
        ar.reach_interval(0.3, 2.5)


# ============================================== exact boundaries, closed form
def test_pre_boundaries_vs_independent_equations():
    # upper end of C_1, target 0.3: longest step (first-stance compression active),
    # zero push-off, lands exactly at 0.3
    r = brentq(lambda t: l2_at(t, a_hi_acos(t)) - 0.09, 0.5, 0.99, xtol=1e-16, rtol=1e-15)
    assert ar.pre(0.3) == [(0.0, pytest.approx(r, abs=EPS))]
    assert r == pytest.approx(0.82, abs=0.005)  # paper section IV
    # with p_max the gain is bounded: theta1^2 <= theta0^2 + p_max^2 (Cauchy-Schwarz on
    # rm cos 2a + p sin 2a), attained where the heel-strike impulse vanishes
    ((lo, hi),) = ar.pre(0.3, **LIMITED)
    assert lo == pytest.approx(math.sqrt(0.09 - 0.0625), abs=EPS)
    assert hi == pytest.approx(r, abs=EPS)
    ((lo, hi),) = ar.pre(0.5, **LIMITED)
    assert lo == pytest.approx(math.sqrt(0.25 - 0.0625), abs=EPS)
    # short steps: both ends at alpha = asin(0.3)
    a = math.asin(0.3)
    c2, s2, drop = math.cos(2 * a), math.sin(2 * a), 2 - 2 * math.cos(a)
    up = math.sqrt((0.25 + drop * s2 * s2)) / c2  # zero push-off lands at 0.5
    down = math.sqrt(0.25 * c2 * c2 - drop * s2 * s2)  # impulse bound lands at 0.5
    assert ar.pre(0.5, **SHORT) == [(pytest.approx(down, abs=EPS), pytest.approx(up, abs=EPS))]


def test_limited_c_inf_end_is_where_no_step_is_left():
    # the step-time limit and the first-stance compression leave no step angle
    r = brentq(
        lambda t: analytic.angle_at_time(t, 0.5) - a_hi_acos(t), 0.5, 0.99, xtol=1e-16, rtol=1e-15
    )
    C, n = ar.regions(0.3, max_steps=3, **LIMITED)
    assert C[2][-1][1] == pytest.approx(r, abs=EPS)
    assert r == pytest.approx(0.845, abs=0.001)  # paper: "> 0.84"
    lo, hi = ar.alpha_bounds([r - 1e-9, r + 1e-9], **LIMITED)
    assert lo[0] <= hi[0] and lo[1] > hi[1]


def test_witness_just_inside_boundaries():
    for target, lim in CASES:
        for lo, hi in ar.pre(target, **lim):
            for theta0 in (lo + 1e-10, hi - 1e-10, 0.5 * (lo + hi)):
                if theta0 <= 1e-9 or theta0 >= 1 - 1e-9:
                    continue
                x_st, p, th1 = ar.witness(theta0, target, **lim)
                m = analytic.margins(theta0, x_st, p, **lim)
                assert min(m.values()) >= -1e-12, (target, lim, theta0, m)
                assert analytic.step_map(theta0, x_st, p) == pytest.approx(th1, abs=1e-12)
                assert contains(ar._intervals(target), th1, pad=1e-12)
    assert ar.witness(0.1, 0.3, **LIMITED) is None


# ========================================================= regions, paper
def nested(C):
    return all(
        contains(C[n], [x for iv in C[n - 1] for x in iv], pad=1e-12).all()
        for n in range(1, len(C))
    )


def test_regions_unconstrained_target_03():
    C, n_stop = ar.regions(0.3, max_steps=8)
    assert nested(C) and n_stop is None
    assert C[0] == [(0.3, 0.3)]
    ends = [c[-1][1] for c in C[1:]]
    assert all(len(c) == 1 and c[0][0] == 0.0 for c in C[1:])
    assert ends[0] == pytest.approx(0.8204, abs=1e-4)
    assert np.all(np.diff(ends) > 0) and ends[-1] > 0.9999
    # the gap to the state bound 1 shrinks geometrically: C_inf = (0, 1)
    gaps = 1 - np.array(ends)
    assert np.all(gaps[1:] / gaps[:-1] < 0.35)
    # paper: C_2 is ~95 % of C_inf
    assert ar.total_length(C[2]) == pytest.approx(0.95, abs=0.005)


def test_regions_limited_two_steps_is_enough():
    C, n_stop = ar.regions(0.3, max_steps=6, **LIMITED)
    assert nested(C) and n_stop == 2
    for n in range(3, 7):
        assert ar._same(C[n], C[2], 1e-10)
    assert C[2] == [(0.0, pytest.approx(0.845, abs=5e-4))]


def test_limited_c_inf_independent_of_reachable_targets():
    ref = None
    steps = {}
    for t in (0.2, 0.3, 0.5):
        C, n_stop = ar.regions(t, max_steps=6, **LIMITED)
        assert n_stop is not None and nested(C)
        steps[t] = n_stop
        ref = ref or C[-1]
        assert ar._same(C[-1], ref, 1e-10)
    # speeding up from rest gains at most p_max^2 in theta^2 per step, so
    # target 0.5 needs ceil(0.25 / 0.0625) = 4 steps from low speeds
    assert steps == {0.2: 2, 0.3: 2, 0.5: 4}


def test_limited_high_target_unreachable():
    # with p_max = 0.25 and t_min = 0.5 no viable step ends above ~0.674
    assert ar.pre([(0.68, 1.0)], **LIMITED) == []
    assert ar.pre([(0.67, 1.0)], **LIMITED) != []
    C, n_stop = ar.regions(0.7, max_steps=3, **LIMITED)
    assert n_stop == 0 and C[-1] == [(0.7, 0.7)]
    rng = np.random.default_rng(5)
    n = 400_000
    theta0, x_st, p = rng.uniform(0.4, 0.9, n), rng.uniform(0.3, 1.5, n), rng.uniform(0, 0.25, n)
    ok = analytic.viable(theta0, x_st, p, **LIMITED)
    best = np.max(analytic.step_map(theta0[ok], x_st[ok], p[ok]))
    assert 0.66 < best < 0.68


def test_regions_short_steps_need_many_steps():
    C, n_stop = ar.regions(0.5, max_steps=8, **SHORT)
    assert nested(C) and n_stop is None
    lows = [c[0][0] for c in C[1:]]
    assert lows[0] > 0.3 and lows[3] == 0.0
    assert ar.total_length(C[2]) < 0.6 * ar.total_length(C[8])


def test_converged_region_is_a_fixed_point():
    C, n_stop = ar.regions(0.3, max_steps=3, **LIMITED)
    c_inf = C[n_stop]
    assert ar._same(ar.merge(c_inf + ar.pre(c_inf, **LIMITED)), c_inf, 1e-12)


# ============================================================= brute force
@pytest.mark.parametrize("target,lim", CASES)
def test_pre_vs_brute_force(target, lim):
    rng = np.random.default_rng(2024)
    tgt = ar._intervals(target)
    band = [(lo - 1e-6, hi + 1e-6) for lo, hi in tgt]
    exact = ar.pre(tgt, **lim)
    wide = ar.pre(band, **lim)
    assert exact and all(contains(wide, [x for iv in exact for x in iv], pad=1e-12))
    ends = np.array([x for iv in exact for x in iv if 1e-6 < x < 1 - 1e-6])
    # (theta0, x_st) rows: uniform, and concentrated around the boundaries of pre
    n = 3000
    theta0 = np.r_[
        rng.uniform(1e-3, 0.999, n),
        np.clip(rng.choice(ends, n) + rng.normal(0, 0.004, n), 1e-4, 0.9999),
    ]
    x_st = rng.uniform(*x_range(lim), theta0.size)
    hits = brute_landings(theta0, x_st, p_grid(lim, 96), band, lim, band=0.0)
    assert hits.sum() > 100
    # sound: never a landing in the 1e-6 band from outside pre(band),
    # nor an exact landing (bisected) from beyond 1e-6 outside pre(target)
    assert np.max(dist_outside(wide, theta0[hits])) <= 1e-9
    exact_hits = brute_landings(theta0, x_st, p_grid(lim, 96), tgt, lim, band=0.0)
    assert np.max(dist_outside(exact, theta0[exact_hits]), initial=0.0) <= 1e-6
    # complete: from points inside pre (5e-3 from its ends) a landing is found
    inner = []
    for lo, hi in exact:
        inner.extend(np.linspace(lo + 5e-3, hi - 5e-3, 12))
    xs = np.linspace(*x_range(lim), 400)
    rows = brute_landings(
        np.repeat(inner, xs.size), np.tile(xs, len(inner)), p_grid(lim, 400), tgt, lim, band=0.0
    ).reshape(len(inner), xs.size)
    assert np.all(rows.any(axis=1)), (target, lim, np.array(inner)[~rows.any(axis=1)])


@pytest.mark.parametrize("target,lim", CASES)
def test_boundaries_local_brute_force(target, lim):
    """At each boundary of pre: the witness just inside (1e-10) is viable (see
    test_witness...), and a dense local search around it finds landings 1e-5
    inside but none 1e-8 outside."""
    tgt = ar._intervals(target)
    x_lo, x_hi = x_range(lim)
    checked = 0
    for lo, hi in ar.pre(tgt, **lim):
        for b, inward in ((lo, 1.0), (hi, -1.0)):
            if not 1e-6 < b < 1 - 1e-6:
                continue
            x0, p0, _ = ar.witness(b + inward * 1e-10, tgt, **lim)
            xs = np.clip(x0 + np.linspace(-2e-3, 2e-3, 201), x_lo, x_hi)
            ps = np.linspace(max(p0 - 2e-3, 0.0), min(p0 + 2e-3, lim.get("p_max", np.inf)), 401)
            inside = brute_landings(np.full(xs.size, b + inward * 1e-5), xs, ps, tgt, lim, 0.0)
            outside = brute_landings(np.full(xs.size, b - inward * 1e-8), xs, ps, tgt, lim, 0.0)
            assert inside.any() and not outside.any(), (target, lim, b)
            checked += 1
    assert checked >= 1


@pytest.mark.parametrize("target,lim", CASES[:3])
def test_pre_brute_force_on_n_step_target(target, lim):
    # the brute-force soundness check on pre(C_1) (an interval target)
    C, _ = ar.regions(target, max_steps=1, **lim)
    exact = ar.pre(C[1], **lim)
    rng = np.random.default_rng(9)
    theta0 = rng.uniform(1e-3, 0.999, 4000)
    x_st = rng.uniform(*x_range(lim), theta0.size)
    hits = brute_landings(theta0, x_st, p_grid(lim, 64), C[1], lim, band=0.0)
    assert hits.sum() > 100
    assert np.max(dist_outside(exact, theta0[hits])) <= 1e-9
    miss = ~contains(exact, theta0)
    assert miss.sum() == 0 or not hits[miss].any()


# ================================================================ extended
@pytest.mark.parametrize("target,lim", CASES[:3])
def test_extended_vs_brute_force(target, lim):
    C, _ = ar.regions(target, max_steps=1, **lim)
    for t0 in (0.15, 0.45, 0.7):
        X, P = ar.extended(t0, C[1], **lim)
        Xb, Pb = ar.extended(t0, C[0], **lim)
        # nesting of the extended regions (C_1 contains C_0)
        assert all(contains(X, [x for iv in Xb for x in iv], pad=1e-12))
        assert all(contains(P, [x for iv in Pb for x in iv], pad=1e-12))
        assert bool(X) == bool(P) == bool(contains(ar.pre(C[1], **lim), t0))
        # x_st: in X iff some p on a fine grid lands in C_1
        xs = np.linspace(*x_range(lim), 400)
        hit = brute_landings(np.full(xs.size, t0), xs, p_grid(lim, 1500), C[1], lim, band=0.0)
        far = dist_outside(X, xs) > 1e-9
        assert not np.any(hit & far)
        deep = contains([(lo + 2e-3, hi - 2e-3) for lo, hi in X], xs)
        assert np.all(hit[deep])
        # p: in P iff some x_st on a fine grid lands in C_1 (grid along x_st)
        ps = p_grid(lim, 300)
        xg = np.linspace(*x_range(lim), 1500)
        th1 = analytic.step_map(t0, xg[None, :], ps[:, None])
        ok = analytic.viable(t0, xg[None, :], ps[:, None], **lim)
        land = np.any(ok & contains(C[1], np.where(ok, th1, -1.0)), axis=1)
        assert not np.any(land & (dist_outside(P, ps) > 1e-9))
        deep = contains([(lo + 2e-3, hi - 2e-3) for lo, hi in P], ps)
        assert np.all(land[deep])


def test_extended_target_03_shape():
    # for any theta0 the longest useful step is where 3 cos(a) - 2 = 0.09
    x_cap = 2 * math.sqrt(1 - (2.09 / 3) ** 2)
    for t0 in (0.1, 0.3):
        X, P = ar.extended(t0, 0.3)
        assert X[-1][1] == pytest.approx(x_cap, abs=EPS)
    X, P = ar.extended(0.1, 0.3, **LIMITED)
    assert X == [] and P == []
    X, P = ar.extended(0.3, 0.3, **LIMITED)
    assert P[-1][1] == pytest.approx(0.25, abs=EPS)


# ================================================================== inputs
def test_inputs():
    assert ar.merge([(0.3, 0.5), (0.1, 0.2), (0.45, 0.6)]) == [(0.1, 0.2), (0.3, 0.6)]
    assert ar._intervals(0.3) == [(0.3, 0.3)]
    assert ar._intervals([0.3, (0.1, 0.2)]) == [(0.1, 0.2), (0.3, 0.3)]
    for bad in ([(0.5, 0.4)], [(-0.1, 0.2)], [(0.1, np.nan)]):
        with pytest.raises(ValueError):
            ar.pre(bad)
    with pytest.raises(ValueError):
        ar.pre(0.3, p_max=-1)
    with pytest.raises(ValueError):
        ar.pre(0.3, t_min=-1)
    with pytest.raises(ValueError):
        ar.pre(0.3, state=(0.5, 0.2))
    assert ar.pre(0.3, state=(0.5, 0.7)) == [(0.5, 0.7)]
    assert ar.pre(0.3, state=(0.5, 0.9)) == [(0.5, pytest.approx(0.8204233481691, abs=1e-12))]


def test_pushoff_end_where_two_pieces_cross_off_the_subgrid():
    """The largest push-off at theta0 = 0.94897 into [0, 0.98600578621] (x_max = 0.6) lies where
    the compression and the landing pieces cross; a dense scan of the pieces finds it, and the
    step map confirms a push-off 3e-8 above what a search missing that crossing returned."""
    s, b = 0.9489744872436218, 0.9860057862115945
    _, P = ar.extended(s, [(0.0, b)], x_max=0.6)
    al = np.linspace(0.1355, 0.1370, 300001)
    pieces = [ar._p_impulse(s, al), ar._p_compression(s, al), ar._p_of(s, al, b)]
    dense = float(np.max(np.min(pieces, axis=0)))
    assert abs(P[-1][1] - dense) < 1e-10, (P, dense)
    ip = stepreach.IP(x_max=0.6)
    r = ip.step(s, 0.2716068298, 0.26768424)  # 3.3e-8 above the missed value 0.2676842074
    assert r.viable and r.theta1 <= b


def test_capped_maximum_equals_the_full_refinement():
    # the largest push-off with p_max among its pieces: where the grid attains p_max the
    # shortcut returns it; elsewhere it refines as before. Either way the same value as the
    # refinement without the shortcut, at states where p_max is and is not reached.
    rng = np.random.default_rng(7)
    C, _ = ar.regions(0.3, max_steps=3, **LIMITED)
    hit = miss = 0
    for theta0 in np.r_[rng.uniform(0.02, 1.0, 40), 0.95, 0.5]:
        for a, b in np.r_[np.asarray(C[0]).reshape(-1, 2), np.asarray(C[1]).reshape(-1, 2)]:
            for lo, hi in ar._alpha_set(theta0, a, b, ar._limits(**LIMITED)):
                pieces = [
                    lambda al: ar._p_impulse(theta0, al),
                    lambda al: ar._p_compression(theta0, al),
                    lambda al: ar._p_of(theta0, al, b),
                    lambda al: np.full_like(np.asarray(al, dtype=float), 0.25),
                ]
                full = ar._max_of_min(pieces, lo, hi)[0]
                capped = ar._max_of_min(pieces, lo, hi, cap=0.25)[0]
                assert capped == full
                hit += full == 0.25
                miss += full < 0.25
    assert hit > 0 and miss > 0


@pytest.mark.parametrize("x_max", [1e-4, 0.01, 0.02])
def test_pre_finds_the_thin_piece_of_short_steps_around_a_point_target(x_max):
    """With a short x_max a step changes the rate by O(x_max^2), so pre({0.3}) is a piece
    around 0.3 far narrower than the theta0 scan (3e-5 wide at x_max = 0.01). The closed form
    finds it: 1e-12 inside each end a viable step (analytic.margins >= 0) lands on 0.3, and
    1e-9 beyond it there is none; the numeric engine's C_1 agrees."""
    cf = ar.pre([[0.3, 0.3]], x_max=x_max)
    assert len(cf) == 1
    lo, hi = cf[0]
    assert lo < 0.3 < hi and hi - lo < 4 * x_max**2
    d = 1e-12
    for end, out in ((lo + d, lo - 1e-9), (hi - d, hi + 1e-9)):
        x_st, p, theta1 = ar.witness(end, [[0.3, 0.3]], x_max=x_max)
        assert theta1 == 0.3 and x_st <= x_max
        m = analytic.margins(end, x_st, p, x_max=x_max)
        assert min(float(np.min(v)) for v in m.values()) > -1e-12
        assert abs(float(analytic.step_map(end, x_st, p)) - 0.3) < 1e-12
        assert ar.witness(out, [[0.3, 0.3]], x_max=x_max) is None
    if x_max >= 0.01:  # the numeric engine, at a scale its results are promised for
        r = stepreach.compute_regions(
            stepreach.IP(x_max=x_max), 0.3, grid=20, max_steps=1, kernel=False, progress=False
        )
        assert r.C[1].shape == (1, 2) and np.abs(r.C[1][0] - cf[0]).max() < 1e-8
