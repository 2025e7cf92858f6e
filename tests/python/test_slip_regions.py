"""The SLIP's regions (examples/slip.py as a script, at grid 6) checked independently: a second
integrator (scipy's DOP853 on the SLIP's equations, with its failures), energy conservation
along the step, and the closed form of the kernel's lower end (the lowest apex from which the
leg at the largest angle of attack, 70 degrees, reaches the ground)."""

import importlib.util
import math
import pathlib

import numpy as np
import pytest

import stepreach

pytest.importorskip("sympy")
scipy_integrate = pytest.importorskip("scipy.integrate")
from scipy.optimize import minimize_scalar  # noqa: E402

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"
M, K, L0, G, E = 80.0, 8200.0, 1.0, 9.81, 1877.08
A_LO, A_HI = -math.pi / 18, 7 * math.pi / 18  # the box of the angle of attack


def slip_step(s, a):
    """One apex-to-apex step by DOP853 (rtol = atol = 1e-12) with the SLIP's failures: the foot
    below the ground at the apex, the body on the ground, the horizontal speed reversing in
    stance (below -1e-5 m/s, the example's margin), a liftoff that does not rise. Returns
    (viable, next state s1, the largest energy error along the step [J])."""
    solve = scipy_integrate.solve_ivp
    y0 = s * E / (M * G)
    if y0 - L0 * math.cos(a) < 0:
        return False, math.nan, 0.0
    energy = lambda u, leg=None: (  # noqa: E731
        M * G * u[1]
        + M * (u[2] ** 2 + u[3] ** 2) / 2
        + (0.0 if leg is None else K * (L0 - leg) ** 2 / 2)
    )

    def ev(f, d):
        f.terminal, f.direction = True, d
        return f

    kw = dict(method="DOP853", rtol=1e-12, atol=1e-12, dense_output=False)
    fl = lambda t, u: [u[2], u[3], 0.0, -G]  # noqa: E731
    ground = ev(lambda t, u: u[1], -1)
    u = [0.0, y0, math.sqrt(2 * E * (1 - s) / M), 0.0]
    err = abs(energy(u) - E)
    r = solve(fl, (0, 50), u, events=[ev(lambda t, u: u[1] - L0 * math.cos(a), -1), ground], **kw)
    if not r.t_events[0].size:
        return False, math.nan, err
    u = r.y_events[0][0]
    u = [-L0 * math.sin(a), u[1], u[2], u[3]]  # the foot at the origin
    err = max(err, abs(energy(u, np.hypot(u[0], u[1])) - E))

    def stance(t, u):
        leg = np.hypot(u[0], u[1])
        f = K * (L0 - leg) / leg / M
        return [u[2], u[3], f * u[0], f * u[1] - G]

    liftoff = ev(lambda t, u: np.hypot(u[0], u[1]) - L0, 1)
    reverse = ev(lambda t, u: u[2] + 1e-5, -1)
    r = solve(stance, (0, 50), u, events=[liftoff, ground, reverse], **kw)
    if not r.t_events[0].size:
        return False, math.nan, err
    u = r.y_events[0][0]
    err = max(err, abs(energy(u, np.hypot(u[0], u[1])) - E))
    if not u[3] > 0:
        return False, math.nan, err
    r = solve(fl, (0, 50), u, events=[ev(lambda t, u: u[3], -1), ground], **kw)
    if not r.t_events[0].size:
        return False, math.nan, err
    u = r.y_events[0][0]
    err = max(err, abs(energy(u) - E))
    return True, M * G * u[1] / E, err


def in_set(ivs, v):
    return any(lo <= v <= hi for lo, hi in np.asarray(ivs).reshape(-1, 2))


@pytest.fixture(scope="module")
def slip_run(tmp_path_factory):
    spec = importlib.util.spec_from_file_location("example_slip_regions", EXAMPLES / "slip.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    png = tmp_path_factory.mktemp("slip") / "slip.png"
    ns = mod.main(["--grid", "6", "--plot", str(png)])
    assert png.read_bytes()[:4] == b"\x89PNG"
    return ns


def test_kernel_ends(slip_run):
    """The kernel is one interval: its lower end the closed form s* = m g L0 cos(70 deg) / E
    (within 1e-9), with a scipy witness just above it and no placement below it; its upper
    end the state interval's end 0.999, with a scipy witness there."""
    K_ = slip_run.regions.kernel
    assert K_.shape == (1, 2)
    s_star = M * G * L0 * math.cos(A_HI) / E
    assert abs(K_[0, 0] - s_star) < 1e-9
    ok, s1, err = slip_step(s_star + 1e-7, A_HI)
    assert ok and in_set(K_, s1) and err < 1e-6
    # below s*, cos(alpha) >= cos(70 deg) for every angle of the box: no foot is placed
    assert not slip_step(s_star - 1e-7, A_HI)[0]
    assert K_[0, 1] == 0.999
    al = slip_run.keep.extended["alpha"][1][-1]
    ok, s1, err = slip_step(0.999, float(al[:, 0].mean() / 2 + al[:, 1].mean() / 2))
    assert ok and in_set(K_, s1) and err < 1e-6


def test_feasible_angles_keep_it_in_the_kernel(slip_run):
    """At each grid state, each end of the angles of attack that keep the SLIP in the kernel:
    1e-6 rad inside it the scipy step is viable, lands in the kernel and keeps the energy
    (1e-6 J); 1e-6 rad outside it (unless it is the box's end) it does not land in the
    kernel."""
    keep, K_ = slip_run.keep, slip_run.regions.kernel
    np.testing.assert_allclose(keep.C[0], K_, rtol=0, atol=0)
    checked = 0
    for s, al in zip(keep.grid, keep.extended["alpha"][1]):
        if s < K_[0, 0]:
            assert al.size == 0
            continue
        assert al.shape[0] >= 1
        for lo, hi in al:
            for e, inward in ((lo, 1.0), (hi, -1.0)):
                ok, s1, err = slip_step(s, e + inward * 1e-6)
                assert ok and in_set(K_, s1) and err < 1e-6, (s, e)
                if A_LO + 1e-6 < e < A_HI - 1e-6:
                    ok, s1, _ = slip_step(s, e - inward * 1e-6)
                    assert not (ok and in_set(K_, s1)), (s, e)
                checked += 1
    assert checked >= 8


def test_one_step_region_to_the_default_apex(slip_run):
    """C_1 of the target apex height 0.85 m (s_t = m g 0.85 / E) starts where the lowest apex
    the SLIP can reach in one step is s_t: by scipy, 1e-6 above C_1's lower end the lowest
    landing over the angles of attack is below s_t (a step reaches it: the landing is
    continuous), 1e-6 below it above s_t. C_2 is the kernel."""
    reg = slip_run.regions
    s_t = M * G * 0.85 / E
    np.testing.assert_allclose(reg.C[0], [[s_t, s_t]], rtol=0, atol=1e-15)
    lo = reg.C[1][0, 0]

    def lowest_landing(s):
        def f(a):
            ok, s1, _ = slip_step(s, a)
            return s1 if ok else 10.0

        r = minimize_scalar(f, bounds=(0.62, 0.64), method="bounded", options={"xatol": 1e-9})
        return r.fun

    assert lowest_landing(lo + 1e-6) < s_t < lowest_landing(lo - 1e-6)
    # the upper end, the state interval's: a scipy witness from 0.999 (an angle the engine
    # finds landing on s_t, to 1e-7)
    assert reg.C[1][0, 1] == 0.999
    al = stepreach.controls(slip_run.model, [0.999], s_t, state=(0.1, 0.999))["alpha"][0]
    assert al.shape[0] >= 1
    ok, s1, err = slip_step(0.999, float(al[0, 0]))
    assert ok and abs(s1 - s_t) < 1e-7 and err < 1e-6
    np.testing.assert_allclose(reg.C[2], reg.kernel, rtol=0, atol=1e-9)
