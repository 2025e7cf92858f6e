"""The numeric IP step map (C, CVODE) against the paper's closed form (stepreach.analytic)."""

import numpy as np
import pytest

import stepreach
from stepreach import analytic

AMAX = np.arccos(2.0 / 3.0)


def random_triples(n, seed):
    """theta0 in (0, 1), step angle in (0, arccos(2/3)), p in (0, the (6b) bound)."""
    rng = np.random.default_rng(seed)
    th0 = rng.uniform(0.0, 1.0, n)
    th0 = th0[th0 > 0]
    a = rng.uniform(0.0, AMAX, th0.size)
    a = np.where(a > 0, a, AMAX / 2)
    x = analytic.step_length(a)
    pb = np.minimum(analytic.impulse_bound(th0, x), 5.0)
    p = rng.uniform(0.0, 1.0, th0.size) * pb
    return th0, x, p


def test_numeric_matches_closed_form_on_10000_viable_triples():
    th0, x, p = random_triples(40_000, seed=1)
    r = stepreach.IP().step(th0, x, p, threads=2)
    mg = analytic.margins(th0, x, p)
    v_cf = analytic.viable(th0, x, p)
    both = v_cf & r.viable
    assert both.sum() >= 10_000
    d1 = np.abs(r.theta1[both] - analytic.step_map(th0, x, p)[both]).max()
    dt = np.abs(r.t_st[both] - analytic.step_time(th0, analytic.step_angle(x))[both]).max()
    drm = np.abs(r.rate_minus[both] - analytic.rate_minus(th0, analytic.step_angle(x))[both]).max()
    drp = np.abs(r.rate_plus[both] - analytic.rate_plus(th0, analytic.step_angle(x), p)[both]).max()
    print(
        f"\n{both.sum()} viable triples: max|dtheta1| = {d1:.2e}, max|dt_st| = {dt:.2e}, "
        f"max|drate-| = {drm:.2e}, max|drate+| = {drp:.2e}"
    )
    assert d1 <= 1e-9 and dt <= 1e-9 and drm <= 1e-9 and drp <= 1e-9
    # viable / failed agree everywhere except within 1e-8 of a constraint boundary
    dist = np.min(
        np.abs(np.stack([mg[k] for k in ("compression", "impulse", "fall_back")])), axis=0
    )
    far = dist > 1e-8
    disagree = (v_cf != r.viable) & far
    print(
        f"{(~v_cf).sum()} failed by the closed form; {(v_cf != r.viable).sum()} disagree, "
        f"{disagree.sum()} of them farther than 1e-8 from a boundary"
    )
    assert not disagree.any()
    assert (~v_cf & far).sum() > 1000  # the comparison covered failed steps too


def test_margins_match_closed_form():
    th0, x, p = random_triples(3000, seed=2)
    r = stepreach.IP(p_max=0.4, t_min=0.3, x_min=0.1, x_max=1.2).step(th0, x, p)
    mg = analytic.margins(th0, x, p, p_max=0.4, t_min=0.3, x_min=0.1, x_max=1.2)
    pairs = {
        "push_off_min": "push_off_min",
        "push_off_max": "push_off_max",
        "step_length_min": "step_length_min",
        "step_length_max": "step_length_max",
        "step_time": "step_time",
        "impulse": "impulse",
        "fall_back": "fall_back",
    }
    for num, cf in pairs.items():
        assert np.abs(r.margins[num] - mg[cf]).max() < 1e-9, num
    comp = np.minimum(r.margins["compression_1"], r.margins["compression_2"])
    assert np.abs(comp - mg["compression"]).max() < 1e-9


def test_failure_reasons():
    ip = stepreach.IP(p_max=0.25, t_min=0.5, x_min=0.2, x_max=1.0)
    cases = [  # (theta0, x_st, p, expected first failure)
        (0.3, 0.6, -0.01, "push_off"),
        (0.3, 0.6, 0.3, "push_off"),
        (0.3, 0.1, 0.1, "step_length"),
        (0.3, 1.2, 0.1, "step_length"),
        (0.95, 0.8, 0.1, "flight"),  # compression negative before heel-strike
        (0.9, 0.25, 0.0, "step_time"),  # a short, fast step
        (0.3, 0.5, 0.24, "impulse"),  # above the (6b) bound 0.2168
        (0.15, 0.9, 0.0, "fall_back"),
        (0.3, 0.5, 0.0, "none"),
    ]
    for th0, x, p, want in cases:
        r = ip.step(th0, x, p)
        assert str(r.failure) == want, (th0, x, p, r.failure, r.margins)
        assert bool(r.viable) == (want == "none")
        assert np.isfinite(r.theta1) and np.isfinite(r.t_st)


def test_flight_after_heel_strike_is_caught():
    # a long step with a big push-off: compression fails only in the second stance
    th0, x, p = 0.3, 1.3, 1.0
    a = analytic.step_angle(x)
    assert p < analytic.impulse_bound(th0, x)
    assert analytic.rate_plus(th0, a, p) ** 2 > np.cos(a) > analytic.rate_minus(th0, a) ** 2
    r = stepreach.IP().step(th0, x, p)
    assert str(r.failure) == "flight"
    assert r.margins["compression_1"] > 0 > r.margins["compression_2"]


def test_t_min_bound_agrees_with_elliptic_inverse():
    rng = np.random.default_rng(3)
    th0 = rng.uniform(0.02, 1.0, 100)
    t_min = rng.uniform(0.05, 1.5, 100)
    err = 0.0
    for t, tm in zip(th0, t_min):
        ip = stepreach.IP(t_min=tm)
        a_num = np.arcsin(ip.min_step_length(t) / 2)
        a_cf = analytic.angle_at_time(t, tm)
        if a_cf >= np.pi / 2:
            assert ip.min_step_length(t) == 2.0
            continue
        err = max(err, abs(a_num - a_cf))
        # at the bound the step time equals t_min, to integrator accuracy
        r = ip.step(t, ip.min_step_length(t), 0.0)
        assert abs(r.t_st - tm) < 1e-9
    print(f"\nmax |alpha_min numeric - elliptic inverse| = {err:.2e}")
    assert err <= 1e-10


def test_threads_give_identical_results():
    th0, x, p = random_triples(2000, seed=4)
    ip = stepreach.IP(p_max=0.3)
    r1, r2 = ip.step(th0, x, p, threads=1), ip.step(th0, x, p, threads=2)
    assert np.array_equal(r1.theta1, r2.theta1) and np.array_equal(r1.failure_code, r2.failure_code)
    for k in r1.margins:
        assert np.array_equal(r1.margins[k], r2.margins[k])


def test_broadcasting_and_shapes():
    ip = stepreach.IP()
    r = ip.step(np.full((3, 4), 0.4), np.linspace(0.2, 0.8, 4), 0.05)
    assert r.theta1.shape == (3, 4) and r.failure.shape == (3, 4)
    s = ip.step(0.4, 0.5, 0.05)
    assert s.theta1.shape == () and float(s.theta1) == pytest.approx(
        float(analytic.step_map(0.4, 0.5, 0.05)), abs=1e-9
    )


def test_zero_rate_stalls_with_finite_outputs():
    r = stepreach.IP().step(0.0, 0.5, 0.1)
    assert str(r.failure) == "stall" and np.isfinite(r.theta1) and np.isfinite(r.t_st)


def test_trajectory_is_the_steps_integration_and_keeps_the_energy():
    """IP.trajectory: the states of the integration step() does (it ends at the next
    mid-stance with step()'s theta1), and theta'^2/2 + cos theta is constant in each stance
    (theta'' = sin theta), a check independent of the integrator."""
    ip = stepreach.IP()
    th0, x, p = 0.5, 0.6, 0.1
    tr = ip.trajectory(th0, x, p)
    r = ip.step(th0, x, p)
    y, ph = tr["y"], tr["phase"]
    assert set(ph.tolist()) == {0, 1} and np.all(np.diff(ph) >= 0) and np.all(np.diff(tr["t"]) >= 0)
    assert abs(y[-1, 0]) < 1e-12 and y[-1, 1] == pytest.approx(float(r.theta1), abs=1e-14)
    assert y[0].tolist() == [0.0, th0]
    a = analytic.step_angle(x)
    assert y[ph == 0][-1, 0] == pytest.approx(a, abs=1e-12)
    assert y[ph == 1][0, 0] == pytest.approx(-a, abs=1e-12)
    for k in (0, 1):
        e = 0.5 * y[ph == k, 1] ** 2 + np.cos(y[ph == k, 0])
        assert np.ptp(e) < 1e-11, (k, np.ptp(e))
