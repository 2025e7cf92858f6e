"""Independent sympy derivation of the "IP with leg mass" model, checked against stepreach.LegMass.

Model (non-dimensional: g = l = 1, total mass M + 2 m = 1, mu = m / M): stance foot at the
origin, hip point mass M at (sin theta, cos theta); two rigid legs of mass m, centre of mass at
distance b from the hip along the leg, inertia m k^2 about it. The unit vector from the swing
foot to the hip is (sin phi, cos phi). Both angles are clockwise-positive. The hip torque tau
acts with generalized forces Q_theta = -tau, Q_phi = +tau and enforces phi = h(theta).

Everything below (Lagrangian, constrained solve, kinematics, angular momentum, impact map,
quadratures) is derived here from scratch; the C implementation is only called through the
public Python API (probe / trajectory / step).
"""

import math

import numpy as np
import pytest
import sympy as sp
from scipy import integrate

import stepreach

# --------------------------------------------------------------------------------------------
# symbolic derivation (module level, done once)
# --------------------------------------------------------------------------------------------
_th, _ph, _thd, _phd, _thdd, _phdd, _tau = sp.symbols(
    "theta phi theta_d phi_d theta_dd phi_dd tau", real=True
)
_M, _m, _b, _k = sp.symbols("M m b k", real=True)
_H0, _H1, _H2 = sp.symbols("h0 h1 h2", real=True)  # h(theta), h'(theta), h''(theta)
_alpha, _a = sp.symbols("alpha a", real=True)

_q, _qd, _qdd = (_th, _ph), (_thd, _phd), (_thdd, _phdd)


def _ddt(expr):
    """Total time derivative of an expression in (q, qd)."""
    return sum(sp.diff(expr, _q[i]) * _qd[i] + sp.diff(expr, _qd[i]) * _qdd[i] for i in range(2))


_hip = sp.Matrix([sp.sin(_th), sp.cos(_th)])
_stance_com = _hip - _b * sp.Matrix([sp.sin(_th), sp.cos(_th)])
_swing_com = _hip - _b * sp.Matrix([sp.sin(_ph), sp.cos(_ph)])
_bodies = ((_M, _hip), (_m, _stance_com), (_m, _swing_com))
_I = _m * _k**2
_omegas = ((_m, _thd), (_m, _phd))  # (mass, clockwise angular velocity) of stance, swing leg

_vel = [sp.Matrix([_ddt(r[0]), _ddt(r[1])]) for _, r in _bodies]
_acc = [sp.Matrix([_ddt(v[0]), _ddt(v[1])]) for v in _vel]

_T = (
    sum(mass * (v.dot(v)) / 2 for (mass, _), v in zip(_bodies, _vel)) + _I * (_thd**2 + _phd**2) / 2
)
_V = sum(mass * r[1] for mass, r in _bodies)  # g = 1
_Lag = _T - _V
_Q = (-_tau, _tau)
_eom = [sp.expand(_ddt(sp.diff(_Lag, _qd[i])) - sp.diff(_Lag, _q[i]) - _Q[i]) for i in range(2)]

# angular momentum about a point (cx, cy), clockwise positive; gravity moment about the foot
_cx, _cy = sp.symbols("cx cy", real=True)
_L_about = sum(
    mass * ((r[1] - _cy) * v[0] - (r[0] - _cx) * v[1]) for (mass, r), v in zip(_bodies, _vel)
) + _I * (_thd + _phd)
_L_foot = sp.expand(_L_about.subs({_cx: 0, _cy: 0}))
_grav = sum(mass * r[0] for mass, r in _bodies)  # moment of (0, -mass g) at r, clockwise
_normal = sum(mass * (a[1] + 1) for (mass, _), a in zip(_bodies, _acc))

# constraint phi = h(theta): phi_d = h' theta_d, phi_dd = h' theta_dd + h'' theta_d^2
_con = {_ph: _H0, _phd: _H1 * _thd, _phdd: _H1 * _thdd + _H2 * _thd**2}
# both equations are linear in (theta_dd, tau): C [theta_dd, tau]^T + r = 0, solved by Cramer
_ceq = [sp.expand(e.subs(_con)) for e in _eom]
_C = sp.Matrix([[sp.diff(e, u) for u in (_thdd, _tau)] for e in _ceq])
_r = sp.Matrix([e.subs({_thdd: 0, _tau: 0}) for e in _ceq])
assert all(sp.expand(_ceq[i] - (_C[i, 0] * _thdd + _C[i, 1] * _tau + _r[i])) == 0 for i in range(2))
_det = _C[0, 0] * _C[1, 1] - _C[0, 1] * _C[1, 0]
_thdd_expr = (-_r[0] * _C[1, 1] + _r[1] * _C[0, 1]) / _det
_tau_expr = (-_C[0, 0] * _r[1] + _C[1, 0] * _r[0]) / _det

_par = (_M, _m, _b, _k)
_state = (_th, _H0, _H1, _H2, _thd)
_f_thdd = sp.lambdify(_state + _par, _thdd_expr, "numpy")
_f_tau = sp.lambdify(_state + _par, _tau_expr, "numpy")
# kinematic quantities as functions of (state..., theta_dd)
_f_normal = sp.lambdify(_state + (_thdd,) + _par, _normal.subs(_con), "numpy")
_Lc = sp.expand(_L_foot.subs(_con))  # constrained L(theta, theta_d) with h symbols
_f_L = sp.lambdify(_state + _par, _Lc, "numpy")
_f_grav = sp.lambdify(_state + _par, _grav.subs(_con), "numpy")
# dL/dtheta (chain rule through h, h') and dL/dtheta_d of the constrained L
_dL_dth = sp.diff(_Lc, _th) + sp.diff(_Lc, _H0) * _H1 + sp.diff(_Lc, _H1) * _H2
_dL_dthd = sp.diff(_Lc, _thd)  # = A(theta): L = A(theta) theta_d
_f_dL_dth = sp.lambdify(_state + _par, _dL_dth, "numpy")
_f_A = sp.lambdify(_state + _par, _dL_dthd, "numpy")

# impact: angular momentum about the new contact (2 sin alpha, 0) of the pre-impact motion
_L_pre = _L_about.subs({_cx: 2 * sp.sin(_alpha), _cy: 0}).subs(
    {_th: _alpha, _ph: -_alpha, _phd: _H1 * _thd}
)  # here H1 = h0'(alpha)
_L_post_coef = sp.diff(
    _L_foot.subs({_th: -_alpha, _ph: _alpha, _phd: _H2 * _thd}), _thd
)  # H2 = h1'(-alpha)
# angular impulse (clockwise) about C of p (sin a, cos a) applied at the origin
_ppush = sp.symbols("p", real=True)
_rx, _ry = -2 * sp.sin(_alpha), 0
_Px, _Py = _ppush * sp.sin(_alpha), _ppush * sp.cos(_alpha)
_push_cw = -(_rx * _Py - _ry * _Px)
_rate_plus_expr = (_L_pre + _push_cw) / _L_post_coef
_f_rate_plus = sp.lambdify((_thd, _alpha, _ppush, _H1, _H2) + _par, _rate_plus_expr, "numpy")

# the swing laws: h(theta; alpha, a) per (law, phase), with h' and h''
_LAWS = {
    ("mirror", 0): -_th,
    ("mirror", 1): -_th,
    ("lead", 0): -_th - _a * _th * (_alpha - _th) / _alpha,
    ("lead", 1): -_th - _a * _th * (_th + _alpha) / _alpha,
}
_LAWF = {
    key: tuple(
        sp.lambdify((_th, _alpha, _a), sp.diff(h, _th, n) + 0 * _th, "numpy") for n in range(3)
    )
    for key, h in _LAWS.items()
}


def masses(mu):
    return 1.0 / (1.0 + 2.0 * mu), mu / (1.0 + 2.0 * mu)


def law_h(law, a, phase, theta, alpha):
    """h, h', h'' of the law, elementwise over phase (0 / 1)."""
    theta, alpha, phase = np.broadcast_arrays(
        np.asarray(theta, float), np.asarray(alpha, float), np.asarray(phase)
    )
    out = [np.empty(theta.shape) for _ in range(3)]
    for ph in (0, 1):
        sel = phase == ph
        for n in range(3):
            out[n][sel] = np.broadcast_to(
                _LAWF[(law, ph)][n](theta[sel], alpha[sel], a), theta[sel].shape
            )
    return out


def reference(law, a, mu, b, k, phase, theta, theta_d, x_st, theta_dd=None):
    """The sympy model's probe values (theta_dd from the sympy EOM unless given)."""
    M, m = masses(mu)
    par = (M, m, b, k)
    alpha = np.arcsin(np.asarray(x_st, float) / 2.0)
    h0, h1, h2 = law_h(law, a, phase, theta, alpha)
    st = (theta, h0, h1, h2, theta_d)
    tdd = _f_thdd(*st, *par) if theta_dd is None else theta_dd
    return {
        "theta_dd": tdd,
        "phi": h0,
        "phi_d": h1 * theta_d,
        "phi_dd": h1 * tdd + h2 * theta_d**2,
        "tau": _f_tau(*st, *par),
        "normal_force": _f_normal(*st, tdd, *par),
        "L_foot": _f_L(*st, *par),
        "gravity_moment": _f_grav(*st, *par),
        "dL_dtheta": _f_dL_dth(*st, *par),
        "A": _f_A(*st, *par),
    }


def impact_rate_plus(law, a, mu, b, k, rate_minus, x_st, p):
    M, m = masses(mu)
    alpha = math.asin(x_st / 2.0)
    hp_pre = _LAWF[(law, 0)][1](alpha, alpha, a)
    hp_post = _LAWF[(law, 1)][1](-alpha, alpha, a)
    return _f_rate_plus(rate_minus, alpha, p, hp_pre, hp_post, M, m, b, k)


def A_and_G(law, a, mu, b, k, phase, theta, x_st):
    """L = A(theta) theta_d and gravity moment G(theta) on the constraint."""
    ref = reference(
        law,
        a,
        mu,
        b,
        k,
        np.full(np.shape(theta), phase),
        np.asarray(theta, float),
        np.ones(np.shape(theta)),
        x_st,
    )
    return ref["A"], ref["gravity_moment"]


def relerr(x, ref):
    x, ref = np.asarray(x, float), np.asarray(ref, float)
    return np.abs(x - ref) / np.maximum(1.0, np.abs(ref))


# --------------------------------------------------------------------------------------------
# parameters
# --------------------------------------------------------------------------------------------
PARAMS = [(0.5, 0.3, 0.25), (0.1, 0.5, 1.0 / math.sqrt(12.0)), (0.3, 0.5, 0.29)]
LAWS = [("mirror", 0.0), ("lead", 0.5)]
CASES = [
    pytest.param(law, a, mu, b, k, id=f"{law}-mu{mu:g}-b{b:g}-k{k:.3g}")
    for law, a in LAWS
    for mu, b, k in PARAMS
]
KEYS = ("theta_dd", "phi", "phi_d", "phi_dd", "tau", "normal_force", "L_foot", "gravity_moment")


def make_model(law, a, mu, b, k):
    if not hasattr(stepreach, "LegMass"):
        pytest.fail("stepreach.LegMass is not available")
    kw = dict(mass_ratio=mu, b=b, gyration=k, law=law)
    if law == "lead":
        kw["lead"] = a
    return stepreach.LegMass(**kw)


def viable_steps(mdl, n_max=6):
    out = []
    for th0 in (0.2, 0.4, 0.6, 0.8):
        for x in (0.3, 0.5, 0.8):
            for p in (0.0, 0.1, 0.2):
                r = mdl.step(th0, x, p)
                if bool(np.all(r.viable)):
                    out.append((th0, x, p, r))
    assert len(out) >= 3, f"only {len(out)} viable steps on the grid"
    # spread the choice over the grid
    idx = np.unique(np.linspace(0, len(out) - 1, min(n_max, len(out))).round().astype(int))
    return [out[i] for i in idx]


# --------------------------------------------------------------------------------------------
# the sympy derivation on its own (no C needed)
# --------------------------------------------------------------------------------------------
def test_sympy_ip_limit():
    """m = 0: theta_dd = sin(theta), tau = 0, N = cos(theta) - ... for any law."""
    rng = np.random.default_rng(0)
    th, thd = rng.uniform(-0.9, 0.9, 50), rng.uniform(-2, 2, 50)
    for h1 in (-1.0, -0.3, 0.7):
        st = (th, -th, np.full(50, h1), np.full(50, 2.3), thd)
        par = (1.0, 0.0, 0.4, 0.3)
        np.testing.assert_allclose(_f_thdd(*st, *par), np.sin(th), rtol=0, atol=1e-14)
        np.testing.assert_allclose(_f_tau(*st, *par), 0.0, rtol=0, atol=1e-14)
        n = _f_normal(*st, np.sin(th), *par)
        np.testing.assert_allclose(n, 1 - np.sin(th) ** 2 - np.cos(th) * thd**2, atol=1e-14)
        np.testing.assert_allclose(_f_L(*st, *par), thd, atol=1e-14)
    # impact map of the IP
    for x, p, rm in ((0.5, 0.1, 0.7), (1.2, 0.0, 1.1), (0.3, 0.3, 0.4)):
        al = math.asin(x / 2)
        got = _f_rate_plus(rm, al, p, -1.0, -0.4, 1.0, 0.0, 0.3, 0.2)
        assert abs(got - (rm * math.cos(2 * al) + p * math.sin(2 * al))) < 1e-14


@pytest.mark.parametrize("mu,b,k", PARAMS)
def test_sympy_mirror_closed_form(mu, b, k):
    """Mirror law: L_foot = (M + 2m(1-b)) theta_d and theta_dd = (M+2m)/(M+2m(1-b)) sin theta."""
    M, m = masses(mu)
    rng = np.random.default_rng(1)
    th, thd = rng.uniform(-0.9, 0.9, 100), rng.uniform(-2, 2, 100)
    x = rng.uniform(0.05, 1.6, 100)
    ref = reference("mirror", 0.0, mu, b, k, np.zeros(100, int), th, thd, x)
    np.testing.assert_allclose(
        ref["theta_dd"], (M + 2 * m) / (M + 2 * m * (1 - b)) * np.sin(th), rtol=0, atol=1e-14
    )
    np.testing.assert_allclose(ref["L_foot"], (M + 2 * m * (1 - b)) * thd, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ref["gravity_moment"], (M + 2 * m) * np.sin(th), rtol=0, atol=1e-14)


@pytest.mark.parametrize("law,a,mu,b,k", CASES)
def test_sympy_momentum_balance_identity(law, a, mu, b, k):
    """Internal consistency: dL_foot/dt = gravity moment with the sympy theta_dd (the hip torque
    is internal), and the same for the Lagrange equations summed."""
    rng = np.random.default_rng(2)
    n = 200
    th, thd = rng.uniform(-0.9, 0.9, n), rng.uniform(-2, 2, n)
    x, ph = rng.uniform(0.05, 1.6, n), rng.integers(0, 2, n)
    ref = reference(law, a, mu, b, k, ph, th, thd, x)
    dLdt = ref["dL_dtheta"] * thd + ref["A"] * ref["theta_dd"]
    assert relerr(dLdt, ref["gravity_moment"]).max() < 1e-12
    # sum of the two Lagrange equations is tau-free and equals dL/dt - gravity moment
    diff = sp.lambdify(
        (_th, _ph, _thd, _phd, _thdd, _phdd, _tau) + _par,
        _eom[0] + _eom[1] - (_ddt(_L_foot) - _grav),
        "numpy",
    )
    M, m = masses(mu)
    v = diff(*rng.uniform(-2, 2, (7, n)), M, m, b, k)
    assert np.abs(v).max() < 1e-13


# --------------------------------------------------------------------------------------------
# against the C model
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("law,a,mu,b,k", CASES)
def test_probe_matches_sympy(law, a, mu, b, k):
    mdl = make_model(law, a, mu, b, k)
    rng = np.random.default_rng([len(law), int(mu * 1000), int(b * 1000), int(k * 1000)])
    n = 256
    th, thd = rng.uniform(-0.9, 0.9, n), rng.uniform(-2, 2, n)
    x = rng.uniform(0.05, 1.6, n)
    phase = np.arange(n) % 2
    got = mdl.probe(0.5, x, 0.1, phase, th, thd)
    ref = reference(law, a, mu, b, k, phase, th, thd, x)
    bad = []
    for key in KEYS:
        e = relerr(got[key], ref[key])
        if not e.max() <= 1e-12:
            i = int(np.nanargmax(e))
            bad.append(
                f"{key}: max rel err {e.max():.3e} at phase={phase[i]} theta={th[i]:.6f} "
                f"theta_d={thd[i]:.6f} x_st={x[i]:.6f}: C {np.asarray(got[key])[i]!r} "
                f"sympy {ref[key][i]!r}"
            )
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("law,a,mu,b,k", CASES)
def test_trajectory_momentum_balance(law, a, mu, b, k):
    """Along CVODE trajectories: d/dt L (sympy L, C theta_dd) = sympy gravity moment."""
    mdl = make_model(law, a, mu, b, k)
    worst = 0.0
    for th0, x, p, _ in viable_steps(mdl):
        tr = mdl.trajectory(th0, x, p)
        y, phase = np.asarray(tr["y"]), np.asarray(tr["phase"])
        assert y.shape[0] >= 4 and set(np.unique(phase)) == {0, 1}
        th, thd = y[:, 0], y[:, 1]
        tdd = np.asarray(mdl.probe(th0, x, p, phase, th, thd)["theta_dd"])
        ref = reference(law, a, mu, b, k, phase, th, thd, x, theta_dd=tdd)
        dLdt = ref["dL_dtheta"] * thd + ref["A"] * tdd
        e = relerr(dLdt, ref["gravity_moment"]).max()
        assert e <= 1e-9, f"theta0={th0} x_st={x} p={p}: max |dL/dt - G| rel {e:.3e}"
        worst = max(worst, e)
    print(f"max rel |dL/dt - G| = {worst:.2e}")


@pytest.mark.parametrize("law,a,mu,b,k", CASES)
def test_heel_strike_map(law, a, mu, b, k):
    mdl = make_model(law, a, mu, b, k)
    for th0, x, p, r in viable_steps(mdl):
        rm, rp = float(r.rate_minus), float(r.rate_plus)
        want = impact_rate_plus(law, a, mu, b, k, rm, x, p)
        assert relerr(rp, want) <= 1e-11, (
            f"theta0={th0} x_st={x} p={p}: rate_minus={rm!r} C rate_plus={rp!r} "
            f"sympy rate_plus={want!r} (diff {rp - want:.3e})"
        )


def _gauss_cumulative(f, nodes, order=24):
    """Cumulative integrals of f from nodes[0] to each node (Gauss-Legendre per interval)."""
    xg, wg = np.polynomial.legendre.leggauss(order)
    lo, hi = nodes[:-1], nodes[1:]
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    pts = mid[:, None] + half[:, None] * xg[None, :]
    vals = f(pts.ravel()).reshape(pts.shape)
    seg = (vals * wg[None, :]).sum(axis=1) * half
    return np.concatenate([[0.0], np.cumsum(seg)])


@pytest.mark.parametrize("law,a,mu,b,k", CASES)
def test_trajectory_first_integral(law, a, mu, b, k):
    """On the constraint L = A(theta) theta_d and dL/dt = G(theta), so L^2/2 - int A G dtheta is
    constant within each phase: checks the integrated states, not just the right-hand side."""
    mdl = make_model(law, a, mu, b, k)
    for th0, x, p, r in viable_steps(mdl):
        tr = mdl.trajectory(th0, x, p)
        y, phase = np.asarray(tr["y"]), np.asarray(tr["phase"])
        for ph in (0, 1):
            sel = phase == ph
            th, thd = y[sel, 0], y[sel, 1]
            assert np.all(np.diff(th) > 0), "theta not increasing within a phase"
            ref = reference(law, a, mu, b, k, np.full(th.size, ph), th, thd, x)
            AG = lambda s: np.prod(A_and_G(law, a, mu, b, k, ph, s, x), axis=0)
            W = _gauss_cumulative(AG, th)
            inv = ref["L_foot"] ** 2 / 2 - W
            e = np.abs(inv - inv[0]).max() / max(1.0, abs(inv[0]))
            assert e <= 1e-9, f"theta0={th0} x_st={x} p={p} phase {ph}: invariant drift {e:.3e}"


@pytest.mark.parametrize("law,a,mu,b,k", CASES)
def test_step_outputs_by_quadrature(law, a, mu, b, k):
    """rate_minus, t_st and theta1 of the step from quadratures of the sympy model (with the
    sympy impact map in between)."""
    mdl = make_model(law, a, mu, b, k)
    opts = dict(epsabs=1e-14, epsrel=1e-13, limit=200)
    for th0, x, p, r in viable_steps(mdl):
        al = math.asin(x / 2)
        AG = lambda s, ph: float(np.prod(A_and_G(law, a, mu, b, k, ph, np.array([s]), x)))
        A = lambda s, ph: float(A_and_G(law, a, mu, b, k, ph, np.array([s]), x)[0][0])
        L0 = A(0.0, 0) * th0
        Lm = math.sqrt(L0**2 + 2 * integrate.quad(AG, 0.0, al, args=(0,), **opts)[0])
        rm = Lm / A(al, 0)
        L_of = lambda s: math.sqrt(L0**2 + 2 * integrate.quad(AG, 0.0, s, args=(0,), **opts)[0])
        t_st = integrate.quad(
            lambda s: A(s, 0) / L_of(s), 0.0, al, epsabs=1e-13, epsrel=1e-12, limit=200
        )[0]
        rp = impact_rate_plus(law, a, mu, b, k, rm, x, p)
        Lp = A(-al, 1) * rp
        L1sq = Lp**2 + 2 * integrate.quad(AG, -al, 0.0, args=(1,), **opts)[0]
        assert L1sq > 0
        th1 = math.sqrt(L1sq) / A(0.0, 1)
        msg = f"theta0={th0} x_st={x} p={p}"
        assert relerr(r.rate_minus, rm) <= 1e-9, (
            f"{msg}: rate_minus C {float(r.rate_minus)!r} vs {rm!r}"
        )
        assert relerr(r.t_st, t_st) <= 1e-9, f"{msg}: t_st C {float(r.t_st)!r} vs {t_st!r}"
        assert relerr(r.theta1, th1) <= 1e-9, f"{msg}: theta1 C {float(r.theta1)!r} vs {th1!r}"
