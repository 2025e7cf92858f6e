"""Checks of stepreach.analytic against independent computations: quadrature,
Carlson's R_F, direct integration of theta'' = sin(theta) with solve_ivp, and a
Cartesian impulse balance at support transfer."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.special import elliprf

from stepreach import analytic

ODE = dict(method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
SIM_TOL = 1e-8


def pendulum(t, y):
    return [y[1], math.sin(y[0])]


def quad_time(theta0, alpha):
    f = lambda th: 1.0 / math.sqrt(theta0**2 + 4.0 * math.sin(th / 2.0) ** 2)
    return quad(f, 0.0, alpha, epsabs=0.0, epsrel=1e-13, limit=200)[0]


def carlson_time(theta0, alpha):
    # (2/theta0) F(alpha/2 | -4/theta0^2) with F(phi|m) = sin(phi) R_F(cos^2, 1 - m sin^2, 1)
    h = alpha / 2.0
    return (
        2.0
        / theta0
        * np.sin(h)
        * elliprf(np.cos(h) ** 2, 1.0 + 4.0 / theta0**2 * np.sin(h) ** 2, 1.0)
    )


def transfer(rate_m, alpha, p):
    """Support transfer from first principles (m = 1): hip velocity before,
    plus push-off impulse along the trailing leg, then the plastic heel-strike
    removes the velocity component along the leading leg.  Returns the new
    stance rate and the heel-strike impulse."""
    v = rate_m * np.array([math.cos(alpha), -math.sin(alpha)])  # hip, theta = alpha
    v = v + p * np.array([math.sin(alpha), math.cos(alpha)])  # foot 1 -> hip
    lead = np.array([-math.sin(alpha), math.cos(alpha)])  # foot 2 -> hip
    tangent = np.array([math.cos(alpha), math.sin(alpha)])  # d hip / d theta at -alpha
    return v @ tangent, -(v @ lead)


def simulate_step(theta0, alpha, p):
    """Stance 1 from mid-stance to alpha, transfer, stance 2 until mid-stance
    or turn-back.  Returns dict of simulated quantities."""
    hit = lambda t, y: y[0] - alpha
    hit.terminal, hit.direction = True, 1
    s1 = solve_ivp(pendulum, (0.0, 200.0), [0.0, theta0], events=hit, **ODE)
    t1, (_, rate_m) = s1.t_events[0][0], s1.y_events[0][0]
    rate_p, impulse = transfer(rate_m, alpha, p)

    mid = lambda t, y: y[0]
    mid.terminal, mid.direction = True, 1
    turn = lambda t, y: y[1]
    turn.terminal, turn.direction = True, -1
    s2 = solve_ivp(pendulum, (0.0, 200.0), [-alpha, rate_p], events=[mid, turn], **ODE)
    reached = len(s2.t_events[0]) > 0

    def leg_force(sol, t_end):
        tt = np.linspace(0.0, t_end, 400)
        th, om = sol.sol(tt)
        return np.min(np.cos(th) - om**2)

    force = min(leg_force(s1, t1), leg_force(s2, s2.t[-1]))
    return dict(
        time=t1,
        rate_minus=rate_m,
        rate_plus=rate_p,
        impulse=impulse,
        reached=reached,
        force=force,
        theta1=s2.y_events[0][0][1] if reached else np.nan,
        turn=s2.y_events[1][0][0] if not reached else np.nan,
    )


def random_viable(n, seed=1):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        theta0 = rng.uniform(0.02, 0.8)
        x_st = rng.uniform(0.05, 1.45)
        p = rng.uniform(0.0, min(analytic.impulse_bound(theta0, x_st), 1.0))
        if analytic.viable(theta0, x_st, p):
            out.append((theta0, x_st, p))
    return out


# ---------------------------------------------------------------- step time
@pytest.mark.parametrize("theta0", [1e-3, 3e-3, 0.01, 0.05, 0.2, 0.7, 1.0, 2.0, 3.0])
def test_step_time_vs_quad(theta0):
    for alpha in [1e-6, 0.01, 0.1, 0.3, 0.6, 0.9, 1.2, 1.5, math.pi / 2 - 1e-9]:
        q = quad_time(theta0, alpha)
        assert analytic.step_time(theta0, alpha) == pytest.approx(q, rel=1e-12, abs=0)


def test_step_time_vs_carlson_grid():
    theta0 = np.geomspace(1e-3, 3.0, 120)[:, None]
    alpha = np.linspace(0.0, math.pi / 2, 121)[None, 1:-1]
    t = analytic.step_time(theta0, alpha)
    np.testing.assert_allclose(t, carlson_time(theta0, alpha), rtol=1e-14, atol=0)
    assert np.all(analytic.step_time(theta0, 0.0) == 0.0)


def test_step_time_monotone_and_small_angle():
    alpha = np.linspace(0.0, math.pi, 2001)
    for theta0 in [1e-3, 0.3, 3.0]:
        assert np.all(np.diff(analytic.step_time(theta0, alpha)) > 0)
        # near mid-stance the rate is ~theta0
        assert analytic.step_time(theta0, 1e-9) == pytest.approx(1e-9 / theta0, rel=1e-12)


# ----------------------------------------------------------------- inverse
def test_angle_at_time_round_trip():
    theta0 = np.geomspace(1e-3, 3.0, 80)[:, None]
    alpha = np.linspace(0.0, math.pi / 2, 200)[None, :-1]
    t = analytic.step_time(theta0, alpha)
    back = analytic.angle_at_time(theta0, t)
    np.testing.assert_allclose(back, np.broadcast_to(alpha, back.shape), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(analytic.step_time(theta0, back), t, rtol=1e-13, atol=1e-14)


def test_angle_at_time_vs_ode():
    for theta0 in [0.05, 0.4, 1.5]:
        ts = np.linspace(0.0, analytic.step_time(theta0, 1.5), 7)
        sol = solve_ivp(pendulum, (0.0, ts[-1]), [0.0, theta0], t_eval=ts, **ODE)
        np.testing.assert_allclose(
            analytic.angle_at_time(theta0, ts), sol.y[0], rtol=SIM_TOL, atol=SIM_TOL
        )


def test_angle_at_time_stays_below_pi():
    t = np.linspace(0.0, 100.0, 5001)
    for theta0 in [1e-3, 0.5, 3.0]:
        a = analytic.angle_at_time(theta0, t)
        assert np.all(a >= 0) and np.all(a < math.pi)
        assert np.all(np.diff(a) >= 0)


def test_min_step_length():
    for theta0 in [0.01, 0.3, 1.2]:
        for t_min in [0.0, 0.2, 0.5, 1.0]:
            x = analytic.min_step_length(theta0, t_min)
            if 0 < x < 2:
                t = analytic.step_time(theta0, analytic.step_angle(x))
                assert t == pytest.approx(t_min, rel=1e-12)
                ok = analytic.margins(theta0, x * (1 + 1e-9), 0.0, t_min=t_min)["step_time"]
                assert ok >= 0
        assert analytic.min_step_length(theta0, 0.0) == 0.0
        assert analytic.min_step_length(theta0, 1e3) == 2.0


# -------------------------------------------------------- simulated steps
@pytest.mark.parametrize("theta0,x_st,p", random_viable(50))
def test_viable_step_vs_simulation(theta0, x_st, p):
    alpha = analytic.step_angle(x_st)
    sim = simulate_step(theta0, alpha, p)
    m = analytic.margins(theta0, x_st, p)
    assert sim["reached"]
    assert analytic.step_time(theta0, alpha) == pytest.approx(sim["time"], abs=SIM_TOL)
    assert analytic.rate_minus(theta0, alpha) == pytest.approx(sim["rate_minus"], abs=SIM_TOL)
    assert analytic.rate_plus(theta0, alpha, p) == pytest.approx(sim["rate_plus"], abs=SIM_TOL)
    assert analytic.step_map(theta0, x_st, p) == pytest.approx(sim["theta1"], abs=SIM_TOL)
    assert m["fall_back"] == pytest.approx(sim["theta1"] ** 2, abs=SIM_TOL)
    assert m["impulse"] == pytest.approx(sim["impulse"], abs=SIM_TOL)
    # leg force sampled along both stance phases: minimum at the transfer
    assert m["compression"] == pytest.approx(sim["force"], abs=SIM_TOL)
    assert sim["force"] >= -SIM_TOL and sim["impulse"] >= -SIM_TOL


def test_fall_back_vs_simulation():
    rng = np.random.default_rng(7)
    n = 0
    while n < 15:
        theta0, x_st, p = rng.uniform(0.05, 0.6), rng.uniform(0.6, 1.9), rng.uniform(0, 0.2)
        if not np.isnan(analytic.step_map(theta0, x_st, p)):
            continue
        alpha = analytic.step_angle(x_st)
        sim = simulate_step(theta0, alpha, p)
        m = analytic.margins(theta0, x_st, p)
        assert not sim["reached"]
        assert not analytic.viable(theta0, x_st, p)
        if sim["rate_plus"] > 0:
            assert m["fall_back"] == pytest.approx(-(sim["turn"] ** 2), abs=1e-7)
            assert -(alpha**2) < m["fall_back"] < 0
        else:
            assert m["fall_back"] == -(alpha**2)
        n += 1


# ------------------------------------------------------- energy and map
def test_energy_invariants():
    rng = np.random.default_rng(3)
    theta0 = rng.uniform(0.01, 2.0, 500)
    x_st = rng.uniform(0.01, 1.99, 500)
    p = rng.uniform(0.0, 2.0, 500)
    alpha = analytic.step_angle(x_st)
    rm = analytic.rate_minus(theta0, alpha)
    rp = analytic.rate_plus(theta0, alpha, p)
    th1 = analytic.step_map(theta0, x_st, p)
    drop = 2.0 - 2.0 * np.cos(alpha)
    np.testing.assert_allclose(rm**2 - theta0**2, drop, rtol=1e-12, atol=1e-15)
    ok = ~np.isnan(th1)
    assert ok.sum() > 100
    np.testing.assert_allclose(rp[ok] ** 2 - th1[ok] ** 2, drop[ok], rtol=1e-12, atol=1e-14)
    # eq. 5 as printed in the paper, with theta_sw = -alpha
    tsw = -alpha[ok]
    lhs = np.sqrt(2 - 2 * np.cos(tsw) + th1[ok] ** 2)
    rhs = -p[ok] * np.sin(2 * tsw) + np.cos(2 * tsw) * np.sqrt(
        2 - 2 * np.cos(tsw) + theta0[ok] ** 2
    )
    np.testing.assert_allclose(lhs, rhs, rtol=1e-12)
    # compression margin <=> eq. 6a where theta1 exists
    m = analytic.margins(theta0, x_st, p)
    six_a = np.maximum(theta0**2, th1**2) <= 3 * np.cos(alpha) - 2
    assert np.array_equal((m["compression"] >= 0)[ok], six_a[ok])


def test_periodic_gait_and_pure_collision():
    theta0, x_st = np.linspace(0.1, 0.6, 6), np.linspace(0.2, 1.2, 6)
    alpha = analytic.step_angle(x_st)
    p = analytic.rate_minus(theta0, alpha) * np.tan(alpha)  # energy-neutral push-off
    np.testing.assert_allclose(analytic.step_map(theta0, x_st, p), theta0, rtol=1e-13)
    # without push-off the collision only loses energy (or the step falls back)
    th1 = analytic.step_map(theta0, x_st, 0.0)
    assert np.all((th1 < theta0) | np.isnan(th1)) and not np.all(np.isnan(th1))


def test_impulse_bound():
    theta0 = np.array([0.2, 0.5, 0.9])
    x_st = np.array([0.3, 1.0, 1.4])
    pb = analytic.impulse_bound(theta0, x_st)
    np.testing.assert_allclose(analytic.margins(theta0, x_st, pb)["impulse"], 0.0, atol=1e-14)
    assert np.all(analytic.margins(theta0, x_st, 0.99 * pb)["impulse"] > 0)
    assert np.all(analytic.margins(theta0, x_st, 1.01 * pb)["impulse"] < 0)
    assert np.all(np.isinf(analytic.impulse_bound(theta0, [1.5, 1.8, 1.99])))


def test_margins_limits_and_viable():
    m = analytic.margins(0.4, 0.8, 0.1, p_max=0.3, t_min=0.2, x_min=0.5, x_max=1.0)
    assert m["push_off_min"] == pytest.approx(0.1)
    assert m["push_off_max"] == pytest.approx(0.2)
    assert m["step_length_min"] == pytest.approx(0.3)
    assert m["step_length_max"] == pytest.approx(0.2)
    t = analytic.step_time(0.4, analytic.step_angle(0.8))
    assert m["step_time"] == pytest.approx(t - 0.2)
    assert analytic.viable(0.4, 0.8, 0.1)
    assert not analytic.viable(0.4, 0.8, 0.1, p_max=0.05)
    assert not analytic.viable(0.4, 0.8, 0.1, x_max=0.7)
    assert not analytic.viable(0.4, 0.8, 0.1, t_min=t + 1e-9)
    assert not analytic.viable(0.4, 0.8, -0.01)
    assert not analytic.viable(0.95, 0.8, 0.1)  # too fast: flight
    with pytest.raises(TypeError):
        analytic.viable(0.4, 0.8, 0.1, bogus=1)


# ------------------------------------------------ shapes, types, geometry
def test_broadcasting_and_types():
    assert isinstance(analytic.step_map(0.3, 0.5, 0.1), np.float64)
    assert isinstance(analytic.step_time(0.3, 0.5), np.float64)
    assert isinstance(analytic.viable(0.3, 0.5, 0.1), np.bool_)
    th1 = analytic.step_map(np.array([[0.2], [0.3]]), np.array([0.4, 0.5, 0.6]), 0.1)
    assert th1.shape == (2, 3) and th1.dtype == float
    m = analytic.margins(np.array([0.2, 0.3]), 0.5, 0.1)
    assert set(m) == {
        "push_off_min",
        "push_off_max",
        "step_length_min",
        "step_length_max",
        "compression",
        "step_time",
        "impulse",
        "fall_back",
    }
    assert all(v.shape == (2,) and v.dtype == float for v in m.values())
    assert analytic.viable([0.2, 0.3], 0.5, 0.1).shape == (2,)
    assert analytic.angle_at_time([0.2, 0.3], [[0.0], [1.0]]).shape == (2, 2)


def test_step_geometry():
    x = np.linspace(0.01, 1.99, 50)
    np.testing.assert_allclose(analytic.step_length(analytic.step_angle(x)), x, rtol=1e-14)
    assert analytic.step_angle(1.0) == pytest.approx(math.pi / 6)


# ----------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "call,name",
    [
        (lambda: analytic.step_map(-1.0, 0.5, 0.1), "theta0"),
        (lambda: analytic.step_map(0.0, 0.5, 0.1), "theta0"),
        (lambda: analytic.step_map(np.nan, 0.5, 0.1), "theta0"),
        (lambda: analytic.step_map(np.inf, 0.5, 0.1), "theta0"),
        (lambda: analytic.step_map(0.3, 2.0, 0.1), "x_st"),
        (lambda: analytic.step_map(0.3, [0.5, 0.0], 0.1), "x_st"),
        (lambda: analytic.step_map(0.3, 0.5, -0.1), "p"),
        (lambda: analytic.step_map(0.3, 0.5, np.nan), "p"),
        (lambda: analytic.step_angle(2.5), "x_st"),
        (lambda: analytic.step_length(math.pi / 2), "alpha"),
        (lambda: analytic.rate_minus(0.3, -0.1), "alpha"),
        (lambda: analytic.rate_plus(0.3, 0.5, -1.0), "p"),
        (lambda: analytic.impulse_bound(0.3, np.inf), "x_st"),
        (lambda: analytic.margins(0.3, 0.5, np.inf), "p"),
        (lambda: analytic.margins(0.3, 0.5, 0.1, t_min=-1.0), "t_min"),
        (lambda: analytic.margins(0.3, 0.5, 0.1, p_max=np.nan), "p_max"),
        (lambda: analytic.step_time(-0.3, 0.5), "theta0"),
        (lambda: analytic.step_time(0.3, 4.0), "alpha"),
        (lambda: analytic.angle_at_time(0.3, -1e-3), "t"),
        (lambda: analytic.angle_at_time(0.3, np.nan), "t"),
        (lambda: analytic.min_step_length(0.3, -1.0), "t_min"),
    ],
)
def test_bad_input(call, name):
    with pytest.raises(ValueError, match=rf"^{name} must be "):
        call()


def test_error_message_text():
    with pytest.raises(ValueError, match=r"^theta0 must be in \[1e-30, 1e3\], got -1\.0$"):
        analytic.step_map(-1.0, 0.5, 0.1)
    with pytest.raises(ValueError, match=r"^x_st must be in \(0, 2\), got 2\.5$"):
        analytic.step_map(0.3, 2.5, 0.1)
