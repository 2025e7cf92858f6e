"""Closed forms for the 2-D inverted-pendulum (IP) biped of "Two steps is enough",
section III (equations 1-6).

Units: everything is non-dimensional, m = l = g = 1. Angles are in radians,
time is in units of sqrt(l/g), angular rates in rad per unit time, and the
push-off p is an impulse in units of m*sqrt(g*l) (it has the dimension of a rate).

Convention (fixed throughout):

* ``theta`` is the stance-leg angle from the vertical, positive forward; in
  single stance ``theta'' = sin(theta)``, so the energy
  ``thetadot**2 / 2 + cos(theta)`` is conserved.
* ``theta0 > 0`` is the rate at mid-stance (theta = 0), the Poincare section.
* ``x_st`` in (0, 2) is the step length, ``alpha = asin(x_st / 2)`` in (0, pi/2)
  the step angle; ``alpha = -theta_sw`` of the paper (eq. 2).
* Stance 1 runs from theta = 0 to theta = alpha.  Just before heel-strike the
  push-off ``p >= 0`` acts along the trailing leg; then stance 2 starts at
  theta = -alpha with rate ``rate_plus`` (eq. 1) and, if viable, reaches the
  next mid-stance with rate ``theta1`` (eq. 5).

All functions accept scalars or arrays, broadcast them, and return float
arrays (numpy scalars for scalar input).  Invalid input raises ValueError.
"""

import numpy as np

__all__ = [
    "step_angle",
    "step_length",
    "rate_minus",
    "rate_plus",
    "step_map",
    "impulse_bound",
    "margins",
    "viable",
    "step_time",
    "angle_at_time",
    "min_step_length",
    "lip_step",
    "lip_region_bounds",
    "legmass_omega",
]

_BELOW_PI = np.nextafter(np.pi, 0.0)


# --------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------
def _check(name, value, ok, allowed, allow_inf=False):
    """Return ``value`` as a float array; raise ValueError unless ``ok`` holds
    everywhere and nothing is NaN (or infinite, unless allow_inf)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be {allowed} (a number or an array of numbers), got {value!r:.100}"
        ) from None
    good = ~np.isnan(a) & (allow_inf | np.isfinite(a)) & ok(a)
    if not np.all(good):
        bad = float(np.ravel(a[~good])[0])
        raise ValueError(f"{name} must be {allowed}, got {bad!r}")
    return a


def _scalar(name, v, ok, allowed):
    """A float from a number (not an array), checked as _check does."""
    a = _check(name, v, ok, allowed)
    if a.ndim:
        raise ValueError(f"{name} must be a number, got an array of shape {a.shape}")
    return float(a)


def _theta0(v):
    # the closed forms overflow outside (step_time(1e-40) was inf, rate_minus(1e200) inf)
    return _check("theta0", v, lambda a: (a >= 1e-30) & (a <= 1e3), "in [1e-30, 1e3]")


def _x_st(v):
    return _check("x_st", v, lambda a: (a > 0) & (a < 2), "in (0, 2)")


def _alpha(v):
    return _check("alpha", v, lambda a: (a > 0) & (a < np.pi / 2), "in (0, pi/2)")


def _p(v):
    return _check("p", v, lambda a: a >= 0, ">= 0 and finite")


def _finite(name, v):
    return _check(name, v, lambda a: True, "finite")


def _out(a):
    """0-d arrays -> numpy scalars, everything else unchanged."""
    return a[()]


# --------------------------------------------------------------------------
# step geometry and collision map (eqs. 1, 2, 5)
# --------------------------------------------------------------------------
def step_angle(x_st):
    """Step angle alpha = asin(x_st / 2) in (0, pi/2) [rad] for step length
    x_st in (0, 2) [leg lengths]; alpha = -theta_sw of eq. 2."""
    return _out(np.arcsin(_x_st(x_st) / 2.0))


def step_length(alpha):
    """Step length x_st = 2 sin(alpha) [leg lengths] for alpha in (0, pi/2) (eq. 2)."""
    return _out(2.0 * np.sin(_alpha(alpha)))


def _rate_minus(theta0, alpha):
    # energy from mid-stance: thetadot^2 = theta0^2 + 2 - 2 cos(alpha)
    return np.sqrt(theta0**2 + 4.0 * np.sin(alpha / 2.0) ** 2)


def _rate_plus(theta0, alpha, p):
    # eq. 1 with theta_sw = -alpha
    return _rate_minus(theta0, alpha) * np.cos(2 * alpha) + p * np.sin(2 * alpha)


def rate_minus(theta0, alpha):
    """Stance rate just before push-off/heel-strike [rad / sqrt(l/g)]:
    sqrt(theta0^2 + 2 - 2 cos alpha) (energy conservation in stance 1)."""
    return _out(_rate_minus(_theta0(theta0), _alpha(alpha)))


def rate_plus(theta0, alpha, p):
    """Stance rate just after heel-strike, at theta = -alpha [rad / sqrt(l/g)]:
    rate_minus cos(2 alpha) + p sin(2 alpha) (eq. 1 with theta_sw = -alpha).
    p >= 0 is the push-off impulse [m sqrt(g l)]."""
    return _out(_rate_plus(_theta0(theta0), _alpha(alpha), _p(p)))


def _theta1(rp, alpha):
    """Mid-stance rate after the step (eq. 5), NaN if stance 2 turns back."""
    h = 2.0 * np.sin(alpha / 2.0)  # sqrt(2 - 2 cos alpha)
    reaches = (rp > 0) & (rp >= h)
    radicand = np.where(reaches, (rp - h) * (rp + h), np.nan)
    return np.sqrt(radicand)


def step_map(theta0, x_st, p):
    """Step (Poincare) map, eq. 5: next mid-stance rate theta1 [rad / sqrt(l/g)]
    from the mid-stance rate theta0 > 0, step length x_st in (0, 2) and
    push-off p >= 0.  theta1 = sqrt(rate_plus^2 - 2 + 2 cos alpha); NaN where
    rate_plus <= 0 or the radicand is negative (the step falls back before
    mid-stance).  Constraints (6) are not checked here; see margins()."""
    theta0, x_st, p = _theta0(theta0), _x_st(x_st), _p(p)
    alpha = np.arcsin(x_st / 2.0)
    return _out(_theta1(_rate_plus(theta0, alpha, p), alpha))


def impulse_bound(theta0, x_st):
    """Largest push-off p [m sqrt(g l)] allowed by eq. 6b (non-negative
    heel-strike impulse): rate_minus tan(2 alpha) if cos(2 alpha) > 0,
    +inf otherwise (x_st >= sqrt 2)."""
    theta0, x_st = _theta0(theta0), _x_st(x_st)
    alpha = np.arcsin(x_st / 2.0)
    c2 = np.cos(2 * alpha)
    rm = _rate_minus(theta0, alpha)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(c2 > 0, rm * np.sin(2 * alpha) / c2, np.inf)
    return _out(bound)


# --------------------------------------------------------------------------
# constraints (eqs. 3, 4, 6)
# --------------------------------------------------------------------------
def margins(theta0, x_st, p, p_max=np.inf, t_min=0.0, x_min=0.0, x_max=2.0):
    """Signed constraint margins of one step; each entry is >= 0 iff satisfied.

    theta0 > 0 and x_st in (0, 2) as usual; p may be any finite real here (a
    negative p just gives a negative "push_off_min").  p_max may be +inf,
    t_min >= 0 [sqrt(l/g)], x_min and x_max [leg lengths] finite.

    Returns a dict of float arrays of the broadcast shape (a = alpha):

    push_off_min     p                                   (eq. 6c)
    push_off_max     p_max - p
    step_length_min  x_st - x_min
    step_length_max  x_max - x_st
    compression      min(cos a - rate_minus^2, cos a - rate_plus^2): leg force
                     (eq. 3) at its minima, push-off and heel-strike (eq. 4a)
    step_time        step_time(theta0, alpha) - t_min   (stance 1 duration)
    impulse          rate_minus sin 2a - p cos 2a, the heel-strike impulse
                     (eq. 4b / 6b)
    fall_back        theta1^2 if stance 2 reaches mid-stance, else minus the
                     square of the angle where stance 2 turns back,
                     turn = -2 asin(sqrt(sin^2(a/2) - rate_plus^2/4)), i.e.
                     cos(turn) = cos a + rate_plus^2/2 (turn = -alpha if
                     rate_plus <= 0). Squares: both sides are then about
                     linear in the energy surplus near the boundary.
    """
    theta0, x_st = _theta0(theta0), _x_st(x_st)
    p = _finite("p", p)
    p_max = _check("p_max", p_max, lambda a: a > -np.inf, "finite or +inf", allow_inf=True)
    t_min = _check("t_min", t_min, lambda a: a >= 0, ">= 0 and finite")
    x_min, x_max = _finite("x_min", x_min), _finite("x_max", x_max)

    alpha = np.arcsin(x_st / 2.0)
    ca = np.cos(alpha)
    rm = _rate_minus(theta0, alpha)
    rp = _rate_plus(theta0, alpha, p)
    theta1 = _theta1(rp, alpha)
    s = np.sin(alpha / 2.0)
    rp_pos = np.maximum(rp, 0.0)
    # turning angle of stance 2: sin^2(turn/2) = sin^2(alpha/2) - rate_plus^2/4
    sin2_half = np.maximum((s - rp_pos / 2) * (s + rp_pos / 2), 0.0)
    turn = -2.0 * np.arcsin(np.sqrt(sin2_half))
    fall_back = np.where(np.isnan(theta1), -(np.where(rp > 0, turn, -alpha) ** 2), theta1**2)

    out = {
        "push_off_min": p,
        "push_off_max": p_max - p,
        "step_length_min": x_st - x_min,
        "step_length_max": x_max - x_st,
        "compression": np.minimum(ca - rm**2, ca - rp**2),
        "step_time": _step_time(theta0, alpha) - t_min,
        "impulse": rm * np.sin(2 * alpha) - p * np.cos(2 * alpha),
        "fall_back": fall_back,
    }
    shape = np.broadcast_shapes(*(v.shape for v in out.values()))
    return {k: _out(np.array(np.broadcast_to(v, shape), dtype=float)) for k, v in out.items()}


def viable(theta0, x_st, p, **limits):
    """True where every margin of margins(theta0, x_st, p, **limits) is >= 0.
    limits: p_max, t_min, x_min, x_max (see margins)."""
    m = margins(theta0, x_st, p, **limits)
    return _out(np.logical_and.reduce([np.asarray(v) >= 0 for v in m.values()]))


# --------------------------------------------------------------------------
# stance-1 timing (elliptic integrals)
# --------------------------------------------------------------------------
# t(alpha) = int_0^alpha dth / sqrt(theta0^2 + 4 sin^2(th/2))
#          = (2/theta0) F(alpha/2 | -4/theta0^2).
# The imaginary-modulus transformation (DLMF 19.7.5) gives
#          = (2/s) F(psi0 | m_a),  s = sqrt(theta0^2 + 4),  m_a = 4/s^2,
#   tan psi0 = tan(alpha/2) / k_a',  k_a' = sqrt(1 - m_a) = theta0/s.
# For small theta0, m_a is within theta0^2/4 of 1 and rounding m_a to a double
# costs ~1e-12 relative accuracy, so two descending Landen (Gauss) steps
# (A&S 17.5, DLMF 19.8(ii)) move the parameter away from 1, with all
# complementary moduli computed without cancellation:
#   k_b = (1 - k_a')/(1 + k_a'),  tan(psi1 - psi0) = k_a' tan psi0,
#   F(psi0|k_a^2) = (1 + k_b)/2 F(psi1|k_b^2), and likewise from b to c.
# Here tan(psi1 - psi0) = tan(alpha/2), i.e. psi1 = psi0 + alpha/2.


def _moduli(theta0):
    s = np.hypot(theta0, 2.0)
    kpa = theta0 / s
    kb = 4.0 / (s + theta0) ** 2  # (1 - k_a')/(1 + k_a')
    kpb = 2.0 * np.sqrt(kpa) / (1.0 + kpa)  # sqrt(1 - k_b^2)
    q = np.sqrt(kpa)
    one_minus_q = (1.0 - kpa) / (1.0 + q)
    kc = (one_minus_q / (1.0 + q)) ** 2  # (1 - k_b')/(1 + k_b')
    scale = (2.0 / s) * (1.0 + kb) / 2.0 * (1.0 + kc) / 2.0
    return kpa, kb, kpb, kc, scale


def _landen_amplitude(phi, kp):
    """phi + arctan(kp tan phi), continuous in phi."""
    c, s = np.cos(phi), np.sin(phi)
    return 2.0 * phi - np.arctan((1.0 - kp) * s * c / (c * c + kp * s * s))


def _step_time(theta0, alpha):
    kpa, kb, kpb, kc, scale = _moduli(theta0)
    h = alpha / 2.0
    # psi1 = psi0 + h, from tan psi1 = (1 + k_a') tan h / (k_a' - tan^2 h)
    psi1 = np.arctan2((1.0 + kpa) * np.sin(h) * np.cos(h), kpa * np.cos(h) ** 2 - np.sin(h) ** 2)
    psi2 = _landen_amplitude(psi1, kpb)
    from scipy.special import ellipkinc  # imported when used: scipy is slow to import

    return scale * ellipkinc(psi2, kc * kc)


def step_time(theta0, alpha):
    """Time [sqrt(l/g)] for stance 1 to go from mid-stance (theta = 0, rate
    theta0 > 0) to theta = alpha:
    t = int_0^alpha dtheta / sqrt(theta0^2 + 4 sin^2(theta/2))
      = (2/theta0) F(alpha/2 | m = -4/theta0^2).
    alpha may be anything in [0, pi] here (the model itself needs < pi/2).
    Evaluated with scipy.special.ellipkinc after the imaginary-modulus
    transformation (DLMF 19.7.5) and two descending Landen steps; relative
    accuracy ~1e-15 for theta0 in [1e-3, 3]."""
    theta0 = _theta0(theta0)
    alpha = _check("alpha", alpha, lambda a: (a >= 0) & (a <= np.pi), "in [0, pi]")
    return _out(_step_time(theta0, alpha))


def _angle_at_time(theta0, t):
    kpa, kb, kpb, kc, scale = _moduli(theta0)
    from scipy.special import ellipj

    psi2 = ellipj(t / scale, kc * kc)[3]  # amplitude am(u | m_c)
    psi1 = 0.5 * (psi2 + np.arcsin(kc * np.sin(psi2)))  # inverse Landen step
    # theta = 2 (psi1 - psi0) = psi1 - beta, sin(beta) = k_b sin(psi1),
    # written without cancellation for small psi1
    sp, cp = np.sin(psi1), np.cos(psi1)
    cb = np.sqrt(kpb**2 + (kb * cp) ** 2)  # cos(beta)
    # d = cos(beta) - k_b cos(psi1)
    d = np.where(cp > 0, kpb**2 / (cb + kb * cp), cb - kb * cp)
    theta = np.arctan2(sp * d, cp * cb + kb * sp * sp)
    return np.where(psi1 < np.pi, np.minimum(theta, _BELOW_PI), _BELOW_PI)


def angle_at_time(theta0, t):
    """Stance angle [rad] reached at time t >= 0 [sqrt(l/g)] after mid-stance
    in stance 1 with mid-stance rate theta0 > 0: the inverse of step_time,
    via scipy.special.ellipj after the same transformations.  The free
    pendulum would pass theta = pi at a finite time t_pi; from then on the
    result saturates at the largest float below pi, so it is always in [0, pi)."""
    theta0 = _theta0(theta0)
    t = _check("t", t, lambda a: a >= 0, ">= 0 and finite")
    return _out(_angle_at_time(theta0, t))


def min_step_length(theta0, t_min):
    """Shortest step length [leg lengths] whose stance-1 time is >= t_min >= 0:
    2 sin(angle_at_time(theta0, t_min)).  If that angle is >= pi/2 no step
    length below 2 is long enough, and the result is 2.0 (x_st must be < 2)."""
    theta0 = _theta0(theta0)
    t_min = _check("t_min", t_min, lambda a: a >= 0, ">= 0 and finite")
    ang = _angle_at_time(theta0, t_min)
    return _out(2.0 * np.sin(np.minimum(ang, np.pi / 2)))


# --------------------------------------------------------------------------
# the linear inverted pendulum (LIP, section V): hip height 1, x'' = x
# --------------------------------------------------------------------------
def lip_step(v0, X, T):
    """LIP step from mid-stance speed ``v0`` >= 0 with step length ``X`` >= 0 and step time
    ``T`` > 0 from mid-stance (hip height, g = 1). Orbital energy closed form
    v1^2 = v0^2 + 2 v0 X sinh T - X^2. Returns a dict of arrays: ``v1`` (signed as the C model:
    minus the distance short of mid-stance where the hip turns when the energy is negative;
    the speed at the switch when the foot does not land ahead), ``x_T``, ``v_T`` (hip over the
    old foot and speed at the switch), ``placement`` (X - x_T, > 0: lands ahead of the hip),
    ``energy`` (v1^2 with its sign) and ``viable`` (lands ahead and reaches mid-stance)."""
    # sinh and cosh overflow beyond T ~ 710; the C model caps T at 100
    v0 = _check("v0", v0, lambda a: (a >= 0) & (a <= 1e3), "in [0, 1e3]")
    X = _check("X", X, lambda a: (a >= 0) & (a <= 1e3), "in [0, 1e3]")
    T = _check("T", T, lambda a: (a > 0) & (a <= 100), "in (0, 100]")
    v0, X, T = np.broadcast_arrays(v0, X, T)
    xT, vT = v0 * np.sinh(T), v0 * np.cosh(T)
    E = v0**2 + 2.0 * v0 * X * np.sinh(T) - X**2
    place = X - xT
    v1 = np.where(place <= 0, vT, np.sign(E) * np.sqrt(np.abs(E)))
    return dict(
        v1=_out(v1),
        x_T=_out(xT),
        v_T=_out(vT),
        placement=_out(place),
        energy=_out(E),
        viable=_out((place > 0) & (E > 0)),
    )


def lip_region_bounds(target, n, t_min, x_max):
    """Upper bounds c_1..c_n of the LIP's n-step regions C_k = [0, c_k] for a target
    [0, target] (``target`` = 0: stopping, reached in the limit), step time from mid-stance
    >= ``t_min``, step length in [0, ``x_max``], for target <= x_max (so that every target
    speed is also reachable from below: the largest landing speed from v0 is sqrt(v0^2 +
    x_max^2)). The slowest landing from v0 puts the foot at x_max at t_min:
    v1^2 = v0^2 + 2 v0 x_max sinh t_min - x_max^2, so
    c_k = -x_max sinh t_min + sqrt(x_max^2 cosh^2 t_min + c_{k-1}^2), c_0 = target;
    c_1 = x_max e^{-t_min} for stopping (Koolen et al. 2012, d_1)."""
    target = _scalar("target", target, lambda a: (a >= 0) & (a <= 1e3), "in [0, 1e3]")
    t_min = _scalar("t_min", t_min, lambda a: (a >= 0) & (a <= 100), "in [0, 100]")
    x_max = _scalar(
        "x_max", x_max, lambda a: (a > 0) & (a >= target) & (a <= 1e3), "in (0, 1e3] and >= target"
    )
    if t_min > 0 and target > x_max / (2.0 * np.sinh(t_min)):
        raise ValueError(
            f"target must be <= c_inf = x_max / (2 sinh t_min) = "
            f"{x_max / (2.0 * np.sinh(t_min)):.17g} for this recursion, got {target!r}"
        )
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 0 <= n <= 10**7:
        raise ValueError(f"n must be an int in [0, 10**7], got {n!r}")
    c, out = target, []
    for _ in range(int(n)):
        c = -x_max * np.sinh(t_min) + np.sqrt((x_max * np.cosh(t_min)) ** 2 + c * c)
        out.append(float(c))
    return np.array(out)


def legmass_omega(mass_ratio, b):
    """Time scale of the IP with leg mass under the mirror law (docs/models.md):
    omega = sqrt((M + 2m) / (M + 2m(1 - b))) with M + 2m = 1, m / M = mass_ratio; the model is
    the IP with theta0 / omega, time omega t and push-off omega p."""
    mu = _scalar("mass_ratio", mass_ratio, lambda a: (a >= 0) & (a <= 10), "in [0, 10]")
    b = _scalar("b", b, lambda a: (a >= 0) & (a <= 1), "in [0, 1]")
    M = 1.0 / (1.0 + 2.0 * mu)
    return float(np.sqrt(1.0 / (M + 2.0 * mu * M * (1.0 - b))))
