"""The IP with leg mass through the same model interface: exact reduction of the mirror law to
the time-rescaled IP (step map and regions), convergence to the IP as m -> 0 for both swing
laws, Newton-Euler consistency along trajectories, and refused parameters. The independent
sympy derivation of the equations of motion is in test_legmass_eom.py."""

import math

import numpy as np
import pytest

import stepreach as sr
from stepreach import analytic

LIMITS = dict(p_max=0.25, t_min=0.5)


def _triples(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.1, 0.9, n), rng.uniform(0.1, 1.2, n), rng.uniform(0.0, 0.3, n)


@pytest.mark.parametrize("law", ["mirror", "lead"])
def test_massless_legs_are_the_ip(law):
    th, x, p = _triples(2000, 1)
    a = sr.LegMass(0.0, law=law).step(th, x, p, threads=2)
    b = sr.IP().step(th, x, p, threads=2)
    assert np.array_equal(a.failure_code, b.failure_code)
    ok = b.viable
    # the same ODE; the extra root functions change CVODE's steps: integrator accuracy
    assert np.max(np.abs(a.theta1[ok] - b.theta1[ok])) < 1e-10
    assert np.max(np.abs(a.t_st[ok] - b.t_st[ok])) < 1e-10
    assert np.max(np.abs(a.tau_peak)) < 1e-12  # massless legs need no hip torque


@pytest.mark.parametrize("mu,b", [(0.1, 0.5), (0.3, 0.3), (0.5, 0.7)])
def test_mirror_law_is_the_rescaled_ip_step_map(mu, b):
    lm = sr.LegMass(mu, b=b, gyration=0.3, law="mirror", **LIMITS)
    omega, ip = lm.ip_equivalent()
    assert omega == pytest.approx(analytic.legmass_omega(mu, b), rel=1e-15)
    assert omega > 1.0
    th, x, p = _triples(3000, 2)
    a = lm.step(th, x, p, threads=2)
    r = ip.step(th / omega, x, p * omega, threads=2)
    # away from constraint boundaries the two agree on viability
    far = np.all(np.abs(np.clip(np.stack(list(r.margins.values())), -1, 1)) > 1e-6, axis=0)
    assert np.array_equal(a.viable[far], r.viable[far])
    ok = a.viable & r.viable
    assert ok.sum() > 500
    e1 = np.max(np.abs(a.theta1[ok] - omega * r.theta1[ok]))
    e2 = np.max(np.abs(omega * a.t_st[ok] - r.t_st[ok]))
    print(
        f"\nmirror law mu={mu} b={b}: omega {omega:.6f}, max|dtheta1| {e1:.1e}, "
        f"max|dt_st| {e2:.1e} over {ok.sum()} viable triples"
    )
    assert e1 < 1e-10 and e2 < 1e-10
    # short of mid-stance both turn back at the same angle; q1 is omega times the IP's there
    # too (the angle scaled by omega), so q1 = omega q1_ip on both sides of the section
    fb = (a.failure == "fall_back") & (r.failure == "fall_back")
    assert fb.sum() > 100
    e3 = np.max(np.abs(a.theta1[fb] - omega * r.theta1[fb]))
    assert np.all(a.theta1[fb] < 0) and e3 < 1e-10, e3


def _reach_push_off(lm, th, x):
    """The push-off at which the step from th with step length x just reaches mid-stance."""
    q1 = lambda p: float(lm.step(th, x, p).theta1)
    lo, hi = 0.0, 1.0
    assert q1(lo) < 0 < q1(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if q1(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("law", ["mirror", "lead"])
def test_landing_extension_is_smooth_across_the_section(law):
    """The region engine constrains q1 |q1| to the target; next to a target end at 0 its
    solver needs it continuously differentiable across q1 = 0. q1 |q1| is about twice the
    energy surplus over the summit on both sides: as a function of the push-off its slopes
    just short of the section and just beyond it agree (before the fall-back angle was
    scaled by omega they differed by the factor omega^2, 1.23 and 1.26 here)."""
    lm = sr.LegMass(0.3, law=law, lead=0.5)
    th, x = 0.3, 0.9
    ps = _reach_push_off(lm, th, x)
    d = 1e-4
    q = lm.step(np.full(4, th), np.full(4, x), ps + d * np.array([-2.0, -1.0, 1.0, 2.0])).theta1
    g = q * np.abs(q)
    below, above = (g[1] - g[0]) / d, (g[3] - g[2]) / d
    print(f"\n{law}: slopes of q1|q1| in p below and above the section {below:.6f} {above:.6f}")
    assert q[1] < 0 < q[2]
    assert abs(above / below - 1.0) < 5e-3


def test_lead_law_omega_is_the_linearised_second_stance():
    """The scale of the lead law's fall-back angle is the rate of the second stance's
    linearisation at the upright: a turn back just short of mid-stance (theta_turn -> 0)
    has q1 = -omega |theta_turn| with omega^2 = theta'' / theta next to the upright, where
    theta'' is the model's own (probe theta_dd)."""
    lm = sr.LegMass(0.3, law="lead", lead=0.5)
    eps = 1e-7
    w2 = float(lm.probe(0.3, 0.9, 0.1, 1, -eps, 0.0)["theta_dd"]) / -eps
    th, x = 0.3, 0.9
    ps = _reach_push_off(lm, th, x)
    r = lm.step(th, x, ps - 1e-9)
    assert str(r.failure) == "fall_back"
    turn = float(lm.trajectory(th, x, ps - 1e-9)["y"][-1, 0])
    assert turn < 0
    print(f"\nlead law: omega^2 {w2:.9f}, q1 {float(r.theta1):.3e}, turn {turn:.3e}")
    assert float(r.theta1) == pytest.approx(-math.sqrt(w2) * abs(turn), rel=1e-6)


def test_mirror_law_regions_match_rescaled_ip_regions():
    mu, b = 0.3, 0.5
    lm = sr.LegMass(mu, b=b, law="mirror", **LIMITS)
    omega, ip = lm.ip_equivalent()
    kw = dict(grid=30, max_steps=4, kernel=False, threads=2)
    A = sr.compute_regions(lm, 0.3, state=(0.0, 1.0), **kw)
    B = sr.compute_regions(ip, 0.3 / omega, state=(0.0, 1.0 / omega), **kw)
    assert A.nsteps == B.nsteps
    worst = 0.0
    for n in range(1, A.nsteps + 1):
        assert A.C[n].shape == B.C[n].shape, (n, A.C[n], B.C[n])
        worst = max(worst, np.max(np.abs(A.C[n] - omega * B.C[n])))
    # extended regions at corresponding grid states: x_st unchanged, p scaled by 1/omega
    np.testing.assert_allclose(A.grid, omega * B.grid, atol=1e-15)
    total = close = 0
    for n in range(1, A.nsteps + 1):
        for i in range(A.grid.size):
            for name, scale in (("x_st", 1.0), ("p", 1.0 / omega)):
                a, b_ = A.extended[name][n][i], B.extended[name][n][i] * scale
                assert a.shape == b_.shape, (name, n, i)
                if not a.size:
                    continue
                total += 1
                d = np.max(np.abs(a - b_))
                close += d < 1e-7
    print(
        f"\nmirror law regions vs rescaled IP: C_n {worst:.1e}; extended regions: {close} of "
        f"{total} grid-state intervals within 1e-7"
    )
    assert worst < 1e-7
    assert close == total


@pytest.mark.parametrize("law", ["mirror", "lead"])
def test_step_map_converges_to_ip_as_leg_mass_vanishes(law):
    th, x, p = _triples(500, 3)
    r = sr.IP().step(th, x, p)
    errs = []
    for mu in (1e-2, 1e-3, 1e-4):
        a = sr.LegMass(mu, law=law).step(th, x, p)
        ok = a.viable & r.viable
        errs.append(np.max(np.abs(a.theta1[ok] - r.theta1[ok])))
    print(f"\n{law}: max|theta1 - IP| at m/M = 1e-2, 1e-3, 1e-4: {errs}")
    assert errs[0] < 0.05
    assert errs[1] < errs[0] / 5 and errs[2] < errs[1] / 5  # first order in m


def test_regions_converge_to_ip_as_leg_mass_vanishes():
    kw = dict(grid=24, max_steps=3, kernel=False, threads=2)
    ref = sr.compute_regions(sr.IP(**LIMITS), 0.3, **kw)
    d = []
    for mu in (1e-2, 1e-3):
        R = sr.compute_regions(sr.LegMass(mu, law="lead", **LIMITS), 0.3, **kw)
        assert [c.shape for c in R.C] == [c.shape for c in ref.C]
        d.append(max(np.max(np.abs(R.C[n] - ref.C[n])) for n in range(1, R.nsteps + 1)))
    print(f"\nlead law: max C_n difference to the IP at m/M = 1e-2, 1e-3: {d}")
    assert d[0] < 0.05 and d[1] < d[0] / 5


@pytest.mark.parametrize("law", ["mirror", "lead"])
def test_newton_euler_along_trajectories(law):
    lm = sr.LegMass(0.4, b=0.4, gyration=0.3, law=law)
    for th0, x, p in [(0.3, 0.4, 0.05), (0.6, 0.7, 0.1), (0.45, 0.55, 0.0)]:
        r = lm.step(th0, x, p)
        assert r.viable
        tr = lm.trajectory(th0, x, p)
        assert tr["t"][-1] == pytest.approx(r.t_st + r.t_2, abs=1e-14)
        assert tr["y"][-1, 1] == r.theta1  # the same integration as step()
        v = lm.probe(th0, x, p, tr["phase"], tr["y"][:, 0], tr["y"][:, 1])
        assert np.max(np.abs(v["L_foot_rate"] - v["gravity_moment"])) < 1e-12
        assert v["swing_height"].min() >= -1e-15  # the swing foot never below the ground
        assert np.abs(np.max(np.abs(v["tau"])) - r.tau_peak) < 1e-6


def test_torque_limit_and_bad_parameters():
    free = sr.LegMass(0.3, law="lead")
    r = free.step(0.5, 0.6, 0.1)
    assert r.viable and r.tau_peak > 0
    lim = sr.LegMass(0.3, law="lead", tau_max=0.5 * float(r.tau_peak))
    r2 = lim.step(0.5, 0.6, 0.1)
    assert r2.failure == "torque"
    for kw, name in [
        (dict(mass_ratio=-1), "mass_ratio"),
        (dict(b=1.5), "b"),
        (dict(gyration=np.nan), "gyration"),
        (dict(lead=2.0), "lead"),
        (dict(tau_max=0.0), "tau_max"),
        (dict(law="swing"), "law"),
    ]:
        with pytest.raises(ValueError, match=name):
            sr.LegMass(**{"mass_ratio": 0.3, **kw})
    with pytest.raises(ValueError, match="phase"):
        free.probe(0.5, 0.6, 0.1, 2, 0.1, 0.5)
    with pytest.raises(ValueError, match="out of range"):  # overflow is refused, not NaN
        free.probe(0.5, 0.6, 0.1, 0, 0.1, 1e200)
    with pytest.raises(ValueError, match=r"ODE state y = \(0\.1\d*, 9\.9\d*e\+199\) of phase 0"):
        free.probe(0.5, 0.6, 0.1, 0, 0.1, 1e200)  # the message shows the whole ODE state


def test_torque_peak_does_not_depend_on_the_limit():
    peaks = [
        float(sr.LegMass(0.3, law="lead", tau_max=t).step(0.4, 0.6, 0.1).tau_peak)
        for t in (math.inf, 1e6, 1e9, 1e200)
    ]
    assert max(peaks) - min(peaks) < 1e-15 and peaks[0] > 0.01


def test_stall_after_heel_strike_is_not_a_landing():
    # a horizon too short to reach mid-stance: q1 stays below 0 (not a landing at 0)
    for m in (sr.IP(horizon=1.0), sr.LegMass(0.2, horizon=1.0)):
        r = m.step(0.3, 0.52, 0.0)
        assert not r.viable and r.theta1 < 0


def test_probe_refuses_malformed_arrays():
    lm = sr.LegMass(0.3)
    for kw in (dict(y=0.2), dict(u=0.5), dict(phase=2**40), dict(q0="a")):
        args = dict(q0=0.4, u=[0.5, 0.1], phase=0, y=[0.1, 0.5])
        args.update(kw)
        with pytest.raises(ValueError, match=next(iter(kw))):
            lm.probe_arrays(**args)
    with pytest.raises(ValueError, match="empty arrays"):  # not blamed on phase
        lm.probe([], 0.5, 0.1, 0, 0.1, 0.5)
    with pytest.raises(ValueError, match="empty arrays"):
        lm.probe_arrays(np.empty(0), [0.5, 0.1], 0, [0.1, 0.5])
    v = lm.probe(0.4, 0.5, 0.1, [0, 1], 0.1, 0.5)  # phase broadcasts with the rest
    assert v["tau"].shape == (2,)


@pytest.mark.parametrize("law", ["mirror", "lead"])
def test_path_constraint_rates_are_the_derivatives_along_the_stance(law):
    """The rates that place the normal-force and torque minima (forward-mode derivatives in
    C) against a central difference of the probe values along the ODE's vector field."""
    m = sr.LegMass(0.3, law=law)
    rng = np.random.default_rng(5)
    worst = 0.0
    for phase in (0, 1):
        for _ in range(25):
            theta0, x = rng.uniform(0.2, 0.8), rng.uniform(0.3, 1.2)
            alpha = math.asin(x / 2)
            th = rng.uniform(0.0, alpha) if phase == 0 else rng.uniform(-alpha, 0.0)
            thd = rng.uniform(0.2, 1.0)
            v = m.probe(theta0, x, 0.1, phase, th, thd)
            h = 1e-5
            vp = m.probe(theta0, x, 0.1, phase, th + h * thd, thd + h * v["theta_dd"])
            vm = m.probe(theta0, x, 0.1, phase, th - h * thd, thd - h * v["theta_dd"])
            for name in ("normal_force", "tau"):
                fd = (vp[name] - vm[name]) / (2 * h)
                worst = max(worst, abs(float(v[name + "_rate"] - fd)))
    assert worst < 1e-8, worst


def test_path_constraint_rates_next_to_the_upright_equilibrium():
    """Next to the upright equilibrium the normal force is 1 to within 1e-18; its rate must
    still be exact (a difference quotient is round-off noise there), as the mirror law's
    closed form N = cos(theta) (cos(theta) - sigma theta'^2) gives, and a step from
    theta0 = 1e-17 must take about as many CVODE steps as the IP's."""
    mu, b = 0.3, 0.5
    m = sr.LegMass(mu, law="mirror", b=b)
    M = 1 / (1 + 2 * mu)
    sigma = M + 2 * mu * M * (1 - b)
    omega = 1 / math.sqrt(sigma)
    for th in (-1e-9, -1e-6, 1e-9):
        thd = -omega * th if th < 0 else omega * th
        thdd = math.sin(th) / sigma
        exact = -math.sin(th) * thd * (math.cos(th) - sigma * thd**2) + math.cos(th) * (
            -math.sin(th) * thd - 2 * sigma * thd * thdd
        )
        v = m.probe(0.3, 0.6, 0.1, 0 if th > 0 else 1, th, thd)
        assert abs(float(v["normal_force_rate"]) - exact) <= 1e-9 * abs(exact), (th, exact)
    u = [0.70966, 0.30052]
    n_lm = len(m.trajectory_arrays([1e-17], u)["t"])
    n_ip = len(sr.IP().trajectory_arrays([1e-17], u)["t"])
    assert n_lm < 2 * n_ip, (n_lm, n_ip)


def _inside(ivs, v, pad):
    """Whether each value of v lies in the union of intervals ivs ((k, 2) array), padded."""
    ivs = np.asarray(ivs, dtype=float).reshape(-1, 2)
    v = np.asarray(v, dtype=float)
    return ((v[:, None] >= ivs[None, :, 0] - pad) & (v[:, None] <= ivs[None, :, 1] + pad)).any(
        axis=1
    )


def test_lead_law_regions_hold_every_sampled_step():
    # The lead law has no closed form and takes the engine's generic path (scan, searches,
    # repair). Brute force: random controls at every grid state, each step integrated on
    # its own (a batch of step maps, no search). A step that is viable and lands inside
    # C_{n-1} with room to spare (1e-7) must have its state in C_n, its step length in the
    # extended region C-bar_n^x_st and its push-off in C-bar_n^p (each to 1e-9).
    # an interval target: a point target has no room inside it for a sampled landing
    model = sr.LegMass(0.3, law="lead", **LIMITS)
    R = sr.compute_regions(
        model,
        (0.25, 0.35),
        grid=24,
        max_steps=2,
        tol=1e-9,
        state=(0.0, 1.5),
        threads=2,
        kernel=False,
        progress=False,
    )
    rng = np.random.default_rng(11)
    m = 300
    states = np.asarray(R.grid, dtype=float)
    keep = states > 0
    s = np.repeat(states[keep], m)
    x = rng.uniform(0.05, 1.6, s.size)
    p = rng.uniform(0.0, 0.25, s.size)
    res = model.step(s, x, p, threads=2)
    margins = np.min(np.stack(list(res.margins.values())), axis=0)
    viable = (res.failure_code == 0) & (margins >= 1e-7)
    idx = np.repeat(np.nonzero(keep)[0], m)
    hits = {}
    for n in (1, 2):
        T = np.asarray(R.C[n - 1], dtype=float).reshape(-1, 2)
        lands = viable & _inside(T + np.array([1e-7, -1e-7]), res.state, 0.0)
        hits[n] = int(lands.sum())
        assert _inside(R.C[n], s[lands], 1e-9).all()
        for i in np.unique(idx[lands]):
            sel = lands & (idx == i)
            X, P = R.extended["x_st"][n][i], R.extended["p"][n][i]
            assert _inside(X, x[sel], 1e-9).all(), (n, i, x[sel][~_inside(X, x[sel], 1e-9)], X)
            assert _inside(P, p[sel], 1e-9).all(), (n, i, p[sel][~_inside(P, p[sel], 1e-9)], P)
    # the samples reach both targets often enough to test the regions of both steps
    assert hits[1] > 100 and hits[2] > hits[1], hits
