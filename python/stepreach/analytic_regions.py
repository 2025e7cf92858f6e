"""Closed-form n-step controllable regions of the inverted-pendulum biped of
"Two steps is enough" (sections II-IV, eqs. 1-9).

This module is an independent reference for the numeric (CVODE/NLopt) engine.
It never integrates an ODE: every quantity comes from the closed forms of
``stepreach.analytic`` (eqs. 1, 2, 5, 6 and the elliptic step time), plus
one-dimensional root finding / maximisation of closed-form functions.

Notation (non-dimensional, m = l = g = 1)
-----------------------------------------
theta0 > 0 is the mid-stance rate, alpha = asin(x_st / 2) the step angle,
c = cos(alpha), c2 = cos(2 alpha), s2 = sin(2 alpha), h = 2 sin(alpha / 2)
(h^2 = 2 - 2c), rm = sqrt(theta0^2 + h^2) the rate before push-off,
rp = rm c2 + p s2 the rate after heel-strike (eq. 1) and
theta1 = sqrt(rp^2 - h^2) the next mid-stance rate (eq. 5).

Limits: ``p_max`` (push-off <= p_max, may be inf), ``t_min`` (stance-1 time
from mid-stance to heel-strike >= t_min), ``x_min <= x_st <= x_max``.

Structure used (derivation)
---------------------------
A step (theta0, alpha, p) is viable (all ``analytic.margins`` >= 0) iff

* alpha-only conditions, giving an interval A(theta0) = [a_lo, a_hi]:
  first-stance compression rm^2 <= c  <=>  theta0^2 <= 3c - 2
  <=> alpha <= 2 asin(sqrt((1 - theta0^2) / 6));  step time
  t(theta0, alpha) >= t_min  <=>  alpha >= angle_at_time(theta0, t_min)
  (t is increasing in alpha);  x_min <= 2 sin(alpha) <= x_max;
* conditions on p for fixed alpha.  Since s2 > 0, rp is strictly increasing
  in p and theta1 is strictly increasing in rp on rp >= h > 0, so theta1 is
  strictly increasing in p.  The p conditions are p >= 0, p <= p_max, the
  heel-strike impulse rm s2 - p c2 >= 0 (an upper bound rm tan 2a when c2 > 0,
  implied by p >= 0 otherwise), the second-stance compression rp^2 <= c and
  reaching mid-stance rp >= h.  In terms of rp they read
      rp_lo = max(rm c2, h) <= rp <= rp_hi = min(rm c2 + p_max s2, rm / c2 [c2 > 0], sqrt(c)),
  an interval, so the reachable theta1 form [L(alpha), U(alpha)] with
  L^2 = rp_lo^2 - h^2 and U^2 = rp_hi^2 - h^2.  On A(theta0) all comparisons
  except rm c2 + p_max s2 >= h hold automatically (rm >= h, rm^2 <= c,
  h^2 <= c), so alpha is feasible iff U2(alpha) := min_k (r_k |r_k|) - h^2 >= 0
  over the three upper pieces r_k.

* U2 pieces: impulse (theta0^2 + h^2 s2^2) / c2^2 (increasing in alpha),
  compression 3c - 2 (decreasing), push-off (rm c2 + p_max s2)^2 - h^2 (any
  shape).  L2 = max(theta0^2 c2^2 - h^2 s2^2, 0) for alpha < pi/4 and 0 beyond;
  it is non-increasing in alpha (both terms move the same way), so
  {alpha : L(alpha) <= b} = [alpha_b, inf) with alpha_b = 0 if theta0 <= b
  and otherwise the unique root of theta0^2 c2^2 - h^2 s2^2 = b^2 in (0, pi/4).

Hence, for a target interval [a, b],

    theta0 in pre([a, b])  <=>  M(theta0) := max_{alpha in [max(a_lo, alpha_b), a_hi]} U2(alpha) >= a^2

(for fixed alpha the reachable theta1 interval meets [a, b] iff L <= b and
U >= a; a > 0 makes U2 >= a^2 imply feasibility).  pre of a union is the
union of the pre's.  M is the maximum of a continuous function over an
interval with continuous end points, hence continuous in theta0 where the
interval is non-empty; the boundaries of pre are roots of M - a^2 or points
where the alpha interval becomes empty, both located by scipy's brentq (a
bracketing method, convergent also at the jump to "empty").

The maximum over alpha of U2 = min_k U2_k (piecewise smooth) is attained at
an end point, at a crossing of two pieces, or at a stationary point of one
piece; ``_max_of_min`` scans a grid, and around every grid local maximum
computes all these candidates (brentq for crossings, bounded Brent for
stationary points) and returns the best *evaluated* value, so the result is
an attained value (never above the true maximum) and equals it up to rounding
when the grid resolves the local maxima.

Exact special cases (used in the tests): the push-off piece obeys
(rm c2 + p_max s2)^2 <= (rm^2 + p_max^2)(c2^2 + s2^2) (Cauchy-Schwarz), so
theta1^2 <= theta0^2 + p_max^2, with equality at tan 2a = p_max / rm, which is
also where the heel-strike impulse vanishes; when that alpha is admissible the
lower end of pre([a, b]) is sqrt(a^2 - p_max^2).  The upper end of pre is
often where alpha_b reaches a_hi (slowest landing: longest step, p = 0) or
where a_lo reaches a_hi (no step left at all, independent of the target).

Numerical caveats: features (intervals of theta0, or of alpha) narrower than
the scan grids (~1e-3 in theta0, ~1e-2 in alpha) can be missed, except pieces
around the target (the theta0 scan holds the target's ends and states 1e-12 to
1e-3 outside them, so the thin pre of a short x_max is found); the state
interval is open, and an interval whose first (last) scan point, 1e-9 from the
state bound, is controllable is reported as reaching the state bound itself.
"""

import math

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from . import analytic, intervals

__all__ = [
    "reach_interval",
    "pre",
    "regions",
    "extended",
    "witness",
    "merge",
    "total_length",
    "alpha_bounds",
]

_BIG = 1e300
_ALPHA_FLOOR = 1e-10  # alpha (x_st) must be > 0; the limit alpha -> 0 is smooth
_N_THETA = 1000  # theta0 scan points in pre()
_N_ALPHA_SCAN = 256  # alpha points per theta0 in the vectorised scan
_N_ALPHA = 96  # alpha grid of the exact maximisation
_MERGE_TOL = 1e-12  # intervals closer than this are merged
_PHI_TOL = 1e-14  # M - a^2 >= -_PHI_TOL counts as reachable: where the reachable
# theta1 just touches the target over a whole theta0 range (p_max
# = 0: one theta1 per alpha, M = a^2 exactly) rounding (~1e-16)
# would otherwise cut the range into scan-sized fragments
_XTOL = 1e-15


# --------------------------------------------------------------------------
# limits and targets
# --------------------------------------------------------------------------
def _num(name, v) -> float:
    """v as a float, or ValueError naming it."""
    if isinstance(v, (bool, np.bool_)) or not np.isscalar(v) and np.ndim(v) != 0:
        raise ValueError(f"{name} must be a number, got {v!r:.100}")
    try:
        return float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {v!r:.100}") from None


def _state0(theta0) -> float:
    """One mid-stance rate: a number >= 0 and finite."""
    t = _num("theta0", theta0)
    if not (0.0 <= t < np.inf):
        raise ValueError(f"theta0 must be >= 0 and finite, got {t!r}")
    return t


def _state_interval(state):
    """(lo, hi) with 0 <= lo < hi <= 1 (the closed forms' states)."""
    try:
        lo, hi = state
    except (TypeError, ValueError):
        raise ValueError(f"state must be a (lo, hi) pair, got {state!r:.100}") from None
    lo, hi = _num("state[0]", lo), _num("state[1]", hi)
    if not (0.0 <= lo < hi <= 1.0):
        raise ValueError(f"state must satisfy 0 <= lo < hi <= 1, got {state!r}")
    return lo, hi


def _limits(p_max=np.inf, t_min=0.0, x_min=0.0, x_max=2.0):
    p_max, t_min = _num("p_max", p_max), _num("t_min", t_min)
    x_min, x_max = _num("x_min", x_min), _num("x_max", x_max)
    if not (p_max >= 0):
        raise ValueError(f"p_max must be >= 0 (or inf), got {p_max!r}")
    if not (0 <= t_min < np.inf):
        raise ValueError(f"t_min must be >= 0 and finite, got {t_min!r}")
    if not (0.0 <= x_min < x_max <= 2.0):
        raise ValueError(
            f"x_min and x_max must satisfy 0 <= x_min < x_max <= 2, got {x_min!r} and {x_max!r}"
        )
    return p_max, t_min, x_min, x_max


def _intervals(target):
    """Target -> sorted, merged list of (lo, hi) floats.  A number is a point
    target [t, t]; otherwise an iterable whose items are numbers (points) or
    (lo, hi) pairs."""
    try:
        if np.isscalar(target):
            items = [(_num("target", target),) * 2]
        else:
            items = []
            for it in target:
                if np.isscalar(it):
                    items.append((_num("target", it),) * 2)
                else:
                    lo, hi = it
                    items.append((_num("target", lo), _num("target", hi)))
    except (TypeError, ValueError) as e:
        raise ValueError(
            f"target must be a number or a list of numbers and (lo, hi) pairs, "
            f"got {target!r:.100} ({e})"
        ) from None
    for lo, hi in items:
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            raise ValueError(f"bad target interval ({lo!r}, {hi!r})")
        if lo < 0:
            raise ValueError(f"target must be >= 0, got ({lo!r}, {hi!r})")
    return merge(items)


def merge(ivs, tol=_MERGE_TOL):
    """Union of closed intervals as a sorted list of disjoint (lo, hi): intervals overlapping
    or closer than ``tol`` (default 1e-12) are joined (:func:`stepreach.intervals.union`)."""
    return intervals.union(ivs, tol)


#: total length of a list of disjoint intervals (:func:`stepreach.intervals.measure`)
total_length = intervals.measure


# --------------------------------------------------------------------------
# closed-form pieces
# --------------------------------------------------------------------------
def alpha_bounds(theta0, p_max=np.inf, t_min=0.0, x_min=0.0, x_max=2.0):
    """Interval [a_lo, a_hi] of step angles allowed by the alpha-only
    constraints at mid-stance rate theta0: first-stance compression
    alpha <= 2 asin(sqrt((1 - theta0^2)/6)) (i.e. theta0^2 <= 3 cos a - 2),
    x_min <= 2 sin a <= x_max, step time >= t_min (alpha >= angle_at_time),
    and alpha >= 1e-10 (x_st > 0).  Empty where a_lo > a_hi.  Vectorised."""
    p_max, t_min, x_min, x_max = _limits(p_max, t_min, x_min, x_max)
    return _alpha_bounds(np.asarray(theta0, dtype=float), t_min, x_min, x_max)


def _alpha_bounds(theta0, t_min, x_min, x_max):
    theta0 = np.asarray(theta0, dtype=float)
    with np.errstate(invalid="ignore"):
        q = (1.0 - theta0 * theta0) / 6.0
        a_hi = np.where(q > 0, 2.0 * np.arcsin(np.sqrt(np.maximum(q, 0.0))), -1.0)
    if x_max < 2.0:
        a_hi = np.minimum(a_hi, np.arcsin(x_max / 2.0) if x_max > 0 else -1.0)
    a_lo = np.full_like(theta0, _ALPHA_FLOOR)
    if x_min > 0:
        a_lo = np.maximum(a_lo, np.arcsin(x_min / 2.0) if x_min < 2 else np.pi / 2)
    if t_min > 0:
        a_lo = np.maximum(a_lo, analytic.angle_at_time(np.maximum(theta0, 1e-300), t_min))
    return a_lo, a_hi


def _geom(alpha):
    s = np.sin(0.5 * alpha)
    return 2.0 * s, 4.0 * s * s, np.cos(2.0 * alpha), np.sin(2.0 * alpha)


def _u2_impulse(theta0, alpha):
    h, h2, c2, s2 = _geom(alpha)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = (theta0 * theta0 + h2 * s2 * s2) / (c2 * c2)
    return np.where(c2 > 0, v, _BIG)


def _u2_compression(theta0, alpha):
    h, h2, c2, s2 = _geom(alpha)
    return 1.0 - 1.5 * h2 + 0.0 * theta0  # 3 cos(alpha) - 2


def _u2_push(theta0, alpha, p_max):
    h, h2, c2, s2 = _geom(alpha)
    rp = np.sqrt(theta0 * theta0 + h2) * c2 + p_max * s2
    return np.where(rp >= 0, (rp - h) * (rp + h), -(rp * rp) - h2)


def _u2_pieces(theta0, p_max):
    """Upper-bound pieces U2_k(alpha) (squared theta1 at the largest viable
    push-off for each constraint); U2 = min_k U2_k."""
    pieces = [lambda a: _u2_impulse(theta0, a), lambda a: _u2_compression(theta0, a)]
    if np.isfinite(p_max):
        pieces.append(lambda a: _u2_push(theta0, a, p_max))
    return pieces


def _u2(theta0, alpha, p_max):
    v = np.minimum(_u2_impulse(theta0, alpha), _u2_compression(theta0, alpha))
    if np.isfinite(p_max):
        v = np.minimum(v, _u2_push(theta0, alpha, p_max))
    return v


def _l2_excess(theta0, alpha, b):
    """theta0^2 c2^2 - h^2 s2^2 - b^2: L(alpha)^2 - b^2 where L > 0; strictly
    decreasing in alpha on (0, pi/4)."""
    h, h2, c2, s2 = _geom(alpha)
    return theta0 * theta0 * c2 * c2 - h2 * s2 * s2 - b * b


def _alpha_slow(theta0, b):
    """alpha_b: smallest alpha with L(alpha) <= b (0 if theta0 <= b), by
    vectorised bisection of the monotone _l2_excess on (0, pi/4) to full
    double precision.  Vectorised in theta0."""
    theta0 = np.asarray(theta0, dtype=float)
    lo = np.zeros_like(theta0)
    hi = np.full_like(theta0, np.pi / 4)
    need = theta0 > b
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        pos = _l2_excess(theta0, mid, b) > 0
        lo = np.where(pos, mid, lo)
        hi = np.where(pos, hi, mid)
    return np.where(need, hi, 0.0)


# --------------------------------------------------------------------------
# one-dimensional maximisation of a minimum of smooth pieces
# --------------------------------------------------------------------------
def _max_of_min(funcs, lo, hi, n=_N_ALPHA, cap=np.inf):
    """max over alpha in [lo, hi] of F = min_k funcs[k](alpha), each piece
    smooth.  Returns (value, argmax).  Candidates: end points, grid points,
    and around every grid local maximum (within the grid's Lipschitz slack of
    the best grid value) the crossings of pieces (brentq) and the stationary
    points of the pieces active there (bounded Brent).  The value returned is
    F evaluated at the best candidate, so it is attained.  ``cap``: a constant
    that one of the pieces equals everywhere (F <= cap): a grid point where F
    attains it is the maximum, and nothing is refined."""
    if hi <= lo:
        return float(min(f(lo) for f in funcs)), lo
    g = np.linspace(lo, hi, n)
    V = np.array([np.broadcast_to(f(g), g.shape) for f in funcs])
    F = V.min(axis=0)
    best = F.max()
    if best >= cap:
        i = int(np.argmax(F))
        return float(F[i]), float(g[i])
    slack = 2.0 * np.max(np.abs(np.diff(F))) + 1e-15
    cands = [(F[i], g[i]) for i in (0, n - 1, int(np.argmax(F)))]
    left = np.r_[True, F[1:] >= F[:-1]]
    right = np.r_[F[:-1] >= F[1:], True]
    for i in np.nonzero(left & right & (F >= best - slack))[0]:
        a, b = g[max(i - 1, 0)], g[min(i + 1, n - 1)]
        sub = np.linspace(a, b, 17)
        Vs = np.array([np.broadcast_to(f(sub), sub.shape) for f in funcs])
        active = sorted(set(np.argmin(Vs, axis=0).tolist()))
        points = []
        for k in active:
            r = minimize_scalar(
                lambda x, f=funcs[k]: -float(f(x)),
                bounds=(a, b),
                method="bounded",
                options={"xatol": 1e-13},
            )
            points.append(float(r.x))
        for j in range(len(active)):
            for k in range(j + 1, len(active)):
                fj, fk = funcs[active[j]], funcs[active[k]]
                d = Vs[active[j]] - Vs[active[k]]
                for m in np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) <= 0)[0]:
                    if d[m] == 0:
                        points.append(float(sub[m]))
                        continue
                    if d[m + 1] == 0:
                        continue
                    points.append(
                        brentq(
                            lambda x: float(fj(x) - fk(x)),
                            sub[m],
                            sub[m + 1],
                            xtol=_XTOL,
                            rtol=4 * np.finfo(float).eps,
                        )
                    )
        # and F itself, maximised over the two grid cells on either side (F is unimodal
        # there; a crossing of two pieces just beyond the sub-grid's active set is found so)
        # (not on a plateau, where a grid point already attains the maximum: p = p_max)
        if F[max(i - 1, 0)] < F[i] and F[min(i + 1, n - 1)] < F[i]:
            a2, b2 = g[max(i - 2, 0)], g[min(i + 2, n - 1)]
            r = minimize_scalar(
                lambda x: -float(min(f(x) for f in funcs)),
                bounds=(a2, b2),
                method="bounded",
                options={"xatol": 1e-14},
            )
            points.append(float(r.x))
        for x in points:
            cands.append((float(min(f(x) for f in funcs)), x))
    v, x = max(cands, key=lambda c: c[0])
    return float(v), float(x)


# --------------------------------------------------------------------------
# 1. reach interval
# --------------------------------------------------------------------------
def reach_interval(theta0, x_st, p_max=np.inf, t_min=0.0, x_min=0.0, x_max=2.0):
    """Interval (lo, hi) of next mid-stance rates theta1 reachable by a viable
    step from mid-stance rate theta0 > 0 with step length x_st in (0, 2),
    over all push-offs p; (NaN, NaN) where no p gives a viable step.

    lo = theta1(p_lo), hi = theta1(p_hi) with rp_lo = max(rm c2, h) and
    rp_hi = min(rm c2 + p_max s2, rm / c2 [if c2 > 0], sqrt(cos alpha))
    (theta1 is increasing in p; see the module docstring).  The alpha-only
    conditions use the same quantities as analytic.margins (step_time,
    compression, x bounds).  Vectorised (broadcasts theta0 and x_st)."""
    p_max, t_min, x_min, x_max = _limits(p_max, t_min, x_min, x_max)
    theta0 = np.asarray(theta0, dtype=float)
    x_st = np.asarray(x_st, dtype=float)
    alpha = analytic.step_angle(x_st)
    theta0, alpha, x_st = np.broadcast_arrays(theta0, alpha, x_st)
    h, h2, c2, s2 = _geom(alpha)
    c = np.cos(alpha)
    rm = np.asarray(analytic.rate_minus(theta0, alpha))
    ok = (c - rm * rm >= 0) & (x_st >= x_min) & (x_st <= x_max)
    if t_min > 0:
        ok &= np.asarray(analytic.step_time(theta0, alpha)) - t_min >= 0
    rp_lo = np.maximum(rm * c2, h)
    with np.errstate(divide="ignore", invalid="ignore"):
        rp_hi = np.minimum(np.where(c2 > 0, rm / c2, np.inf), np.sqrt(c))
    if np.isfinite(p_max):
        rp_hi = np.minimum(rp_hi, rm * c2 + p_max * s2)
    ok &= rp_hi >= rp_lo
    with np.errstate(invalid="ignore"):
        lo = np.sqrt(np.maximum((rp_lo - h) * (rp_lo + h), 0.0))
        hi = np.sqrt(np.maximum((rp_hi - h) * (rp_hi + h), 0.0))
    lo = np.where(ok, lo, np.nan)
    hi = np.where(ok, hi, np.nan)
    return lo[()], hi[()]


# --------------------------------------------------------------------------
# 2. predecessor set
# --------------------------------------------------------------------------
def _alpha_window(theta0, b, lim):
    """[max(a_lo, alpha_b), a_hi] for scalar or array theta0."""
    p_max, t_min, x_min, x_max = lim
    a_lo, a_hi = _alpha_bounds(theta0, t_min, x_min, x_max)
    return np.maximum(a_lo, _alpha_slow(theta0, b)), a_hi


def _phi_exact(theta0, a, b, lim):
    """M(theta0) - a^2 (>= 0 iff theta0 in pre([a, b])); -1 if the alpha
    window is empty."""
    lo, hi = _alpha_window(theta0, b, lim)
    lo, hi = float(lo), float(hi)
    if not lo <= hi:
        return -1.0
    return _max_of_min(_u2_pieces(theta0, lim[0]), lo, hi)[0] - a * a


def _phi_scan(theta, a, b, lim):
    """Vectorised lower bound of M - a^2 on a theta0 grid, and its slack
    (bound on M - grid max from the grid's Lipschitz estimate)."""
    lo, hi = _alpha_window(theta, b, lim)
    empty = ~(lo <= hi)
    t = np.linspace(0.0, 1.0, _N_ALPHA_SCAN)
    width = np.where(empty, 0.0, hi - lo)
    A = lo[:, None] + width[:, None] * t[None, :]
    U = _u2(theta[:, None], A, lim[0])
    phi = U.max(axis=1) - a * a
    slack = 2.0 * np.max(np.abs(np.diff(U, axis=1)), axis=1) + 1e-14
    return np.where(empty, -1.0, phi), np.where(empty, 0.0, slack), empty


def _scan_states(a, b, s_lo, s_hi):
    """The theta0 scan of pre([a, b]): _N_THETA equal steps over the state interval, plus the
    target's ends, its middle and states at 1e-12 .. 1e-3 outside each end. A short step
    changes the rate little, so with a short x_max pre([a, b]) is a piece around [a, b] that
    can be far narrower than the equal steps; the added states fall inside it."""
    d = 1e-9 * (s_hi - s_lo)
    theta = np.linspace(s_lo + d, s_hi - d, _N_THETA)
    off = np.geomspace(1e-12, 1e-3, 19) * max(1.0, abs(b))
    extra = np.concatenate(([a, b, 0.5 * (a + b)], a - off, b + off))
    extra = extra[(extra > s_lo + d) & (extra < s_hi - d)]
    return np.unique(np.concatenate((theta, extra)))


def _pre_one(a, b, lim, state):
    s_lo, s_hi = state
    theta = _scan_states(a, b, s_lo, s_hi)
    phi, slack, empty = _phi_scan(theta, a, b, lim)
    phi = phi + _PHI_TOL
    inside = phi >= 0
    unsure = ~inside & ~empty & (phi > -slack)
    for i in np.nonzero(unsure)[0]:
        # the scan value is attained, hence also a lower bound of M
        phi[i] = max(phi[i], _phi_exact(theta[i], a, b, lim) + _PHI_TOL)
        inside[i] = phi[i] >= 0

    def f(x):
        return _phi_exact(x, a, b, lim) + _PHI_TOL

    out = []
    start = s_lo if inside[0] else None
    for i in np.nonzero(inside[:-1] != inside[1:])[0]:
        fa, fb = f(theta[i]), f(theta[i + 1])
        if (fa >= 0) != bool(inside[i]) or (fb >= 0) != bool(inside[i + 1]):
            raise RuntimeError(  # pragma: no cover - would be a bug
                f"exact maximisation below the scan near theta0 = {theta[i]!r}"
            )
        if fa == 0:
            x = theta[i]
        elif fb == 0:
            x = theta[i + 1]
        else:
            x = brentq(f, theta[i], theta[i + 1], xtol=_XTOL, rtol=4 * np.finfo(float).eps)
        if inside[i]:
            out.append((start, float(x)))
            start = None
        else:
            start = float(x)
    if start is not None:
        out.append((start, s_hi))
    return out


def pre(target, p_max=np.inf, t_min=0.0, x_min=0.0, x_max=2.0, state=(0.0, 1.0)):
    """One-step predecessor set: the theta0 in the state interval from which
    some viable step (x_st, p) lands at theta1 in ``target`` (a number = point
    target, or a list of (lo, hi) intervals / points).  Returns a sorted list
    of disjoint (lo, hi) intervals of theta0, boundaries to ~1e-13.

    Method (see module docstring): for each target interval [a, b],
    theta0 is in pre iff M(theta0) = max of U2 over alpha in
    [max(a_lo, alpha_b), a_hi] is >= a^2.  A vectorised scan (1000 theta0 x
    256 alpha) gives a lower bound of M with a Lipschitz slack; undecided scan
    points are decided with the exact maximisation; each change of
    membership between neighbouring scan points is located by brentq on the
    exact M - a^2 (xtol 1e-15)."""
    lim = _limits(p_max, t_min, x_min, x_max)
    s_lo, s_hi = _state_interval(state)
    out = []
    for a, b in _intervals(target):
        out.extend(_pre_one(a, b, lim, (s_lo, s_hi)))
    return merge(out)


# --------------------------------------------------------------------------
# 3. n-step regions
# --------------------------------------------------------------------------
def _same(c1, c2, tol):
    return len(c1) == len(c2) and all(
        abs(x[0] - y[0]) <= tol and abs(x[1] - y[1]) <= tol for x, y in zip(c1, c2)
    )


def regions(target, max_steps=6, tol=1e-10, state=(0.0, 1.0), **limits):
    """n-step controllable regions C_0 .. C_max_steps:
    C_0 = target, C_n = C_{n-1} U pre(C_{n-1}).

    Returns (C, n_stop): C is a list of interval lists, n_stop the smallest n
    with C_{n+1} equal to C_n within tol (then C_m = C_n for all m >= n, as
    the recursion is autonomous), or None if that does not happen up to
    max_steps.  limits: p_max, t_min, x_min, x_max."""
    lim = _limits(**limits)
    kw = dict(zip(("p_max", "t_min", "x_min", "x_max"), lim))
    if (
        isinstance(max_steps, bool)
        or not isinstance(max_steps, (int, np.integer))
        or not 1 <= max_steps <= 1000
    ):
        raise ValueError(f"max_steps must be an int in [1, 1000], got {max_steps!r}")
    tol = _num("tol", tol)
    if not (0.0 < tol < np.inf):
        raise ValueError(f"tol must be > 0 and finite, got {tol!r}")
    _state_interval(state)
    C = [_intervals(target)]
    n_stop = None
    for n in range(1, max_steps + 1):
        C.append(merge(C[-1] + pre(C[-1], state=state, **kw)))
        if n_stop is None and _same(C[-1], C[-2], tol):
            n_stop = n - 1
    return C, n_stop


# --------------------------------------------------------------------------
# 4. extended regions at one state
# --------------------------------------------------------------------------
def _p_of(theta0, alpha, theta1):
    """Push-off giving next mid-stance rate theta1 (eq. 5 inverted):
    (sqrt(theta1^2 + h^2) - rm c2) / s2."""
    h, h2, c2, s2 = _geom(alpha)
    return (np.sqrt(theta1 * theta1 + h2) - np.sqrt(theta0 * theta0 + h2) * c2) / s2


def _p_impulse(theta0, alpha):
    h, h2, c2, s2 = _geom(alpha)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.sqrt(theta0 * theta0 + h2) * s2 / c2
    return np.where(c2 > 0, v, _BIG)


def _p_compression(theta0, alpha):
    c = np.cos(alpha)
    return _p_of(theta0, alpha, np.sqrt(np.maximum(3.0 * c - 2.0, 0.0)))


def _alpha_set(theta0, a, b, lim):
    """Components [(lo, hi), ...] of {alpha in window : U2(alpha) >= a^2}."""
    lo, hi = _alpha_window(theta0, b, lim)
    lo, hi = float(lo), float(hi)
    if not lo <= hi:
        return []
    p_max = lim[0]
    g = np.linspace(lo, hi, 2001)
    d = _u2(theta0, g, p_max) - a * a
    f = lambda x: float(_u2(theta0, x, p_max) - a * a)
    out, start = [], (lo if d[0] >= 0 else None)
    for i in np.nonzero((d[:-1] >= 0) != (d[1:] >= 0))[0]:
        x = brentq(f, g[i], g[i + 1], xtol=_XTOL, rtol=4 * np.finfo(float).eps)
        if d[i] >= 0:
            out.append((start, x))
            start = None
        else:
            start = x
    if start is not None:
        out.append((start, hi))
    if not out:
        # a single touching maximum between grid points
        v, x = _max_of_min(_u2_pieces(theta0, p_max), lo, hi)
        if v >= a * a:
            out.append((x, x))
    return out


def extended(theta0, target_intervals, p_max=np.inf, t_min=0.0, x_min=0.0, x_max=2.0):
    """Extended regions at one state theta0: (X, P), each a list of (lo, hi)
    intervals, X = {x_st : some p gives a viable step landing in the target},
    P = {p : some x_st gives ...}.  With target_intervals = C_{n-1} these are
    the sections of the paper's extended regions C-bar_n^{x_st}, C-bar_n^p.

    For each target interval [a, b] the admissible alphas are the components
    J of {alpha in [max(a_lo, alpha_b), a_hi] : U2(alpha) >= a^2}; on each J
    the p giving theta1 in [a, b] form [plow(alpha), phigh(alpha)] with
    plow = max(0, P(alpha, a)) and phigh = min(p_max, rm tan 2a [c2 > 0],
    P(alpha, sqrt(3c - 2)), P(alpha, b)), P the closed-form inverse of eq. 5,
    so the p-set of J is [min_J plow, max_J phigh] (a continuous family of
    non-empty intervals over a connected set has a connected union).  An X
    interval that starts at the alpha floor (no t_min or x_min) is reported
    from x_st = 0."""
    lim = _limits(p_max, t_min, x_min, x_max)
    theta0 = _state0(theta0)
    if not 0 < theta0:
        raise ValueError(f"theta0 must be > 0, got {theta0!r}")
    X, P = [], []
    for a, b in _intervals(target_intervals):
        for lo, hi in _alpha_set(theta0, a, b, lim):
            x_lo = 0.0 if lo <= _ALPHA_FLOOR else 2.0 * math.sin(lo)
            X.append((x_lo, 2.0 * math.sin(hi)))
            pa = _max_of_min([lambda al: -_p_of(theta0, al, a)], lo, hi)[0]
            pieces = [
                lambda al: _p_impulse(theta0, al),
                lambda al: _p_compression(theta0, al),
                lambda al: _p_of(theta0, al, b),
            ]
            if np.isfinite(lim[0]):
                pieces.append(lambda al: np.full_like(np.asarray(al, dtype=float), lim[0]))
            ph = _max_of_min(pieces, lo, hi, cap=lim[0])[0]
            P.append((max(0.0, -pa), ph))
    return merge(X), merge(P)


# --------------------------------------------------------------------------
# witness step
# --------------------------------------------------------------------------
def witness(theta0, target, p_max=np.inf, t_min=0.0, x_min=0.0, x_max=2.0):
    """A viable step into the target from theta0, or None: returns
    (x_st, p, theta1) where x_st = 2 sin(alpha*) at the maximiser alpha* of
    U2 over the alpha window of the first target interval that is reachable,
    theta1 the midpoint of [max(a, L), min(b, U)] at alpha* and p its
    push-off (eq. 5 inverted).  At a boundary of pre() constraints are
    active, so analytic.margins may be ~-1e-16 there."""
    lim = _limits(p_max, t_min, x_min, x_max)
    theta0 = _state0(theta0)
    for a, b in _intervals(target):
        lo, hi = _alpha_window(theta0, b, lim)
        lo, hi = float(lo), float(hi)
        if not lo <= hi:
            continue
        v, al = _max_of_min(_u2_pieces(theta0, lim[0]), lo, hi)
        if v < a * a:
            continue
        l2 = max(float(_l2_excess(theta0, al, 0.0)), 0.0) if al < np.pi / 4 else 0.0
        t1 = 0.5 * (max(a, math.sqrt(l2)) + min(b, math.sqrt(v)))
        p = max(float(_p_of(theta0, al, t1)), 0.0)
        if np.isfinite(lim[0]):
            p = min(p, lim[0])
        return 2.0 * math.sin(al), p, t1
    return None


def extended_differences(regions, p_max=np.inf, t_min=0.0, x_min=0.0, x_max=2.0, tol=1e-8):
    """Compare a numeric ``stepreach.Regions`` result for the IP with :func:`extended` at every
    grid state (theta0 > 0) and every step n = 1..regions.nsteps, for both controls (the
    numeric ``regions.extended[name][n]`` against the closed form towards ``regions.C[n - 1]``).

    Returns ``(worst, off, total)``: the largest endpoint difference over the interval sets
    with the same number of pieces, the list of ``(control, n, i, difference)`` that differ by
    more than ``tol`` (difference ``inf`` when the numbers of pieces differ), and the number of
    sets compared. A closed-form end at 0 is the model's smallest control there (x_st >= 1e-9,
    moved inside the box by 1e-12 of its width), so it gets 1.1e-9 of slack."""
    worst, off, total = 0.0, [], 0
    lim = dict(p_max=p_max, t_min=t_min, x_min=x_min, x_max=x_max)
    for n in range(1, regions.nsteps + 1):
        for i, s in enumerate(regions.grid):
            if s <= 0:
                continue
            X, P = extended(s, regions.C[n - 1], **lim)
            for name, cf in (("x_st", X), ("p", P)):
                cf = np.asarray(cf, dtype=float).reshape(-1, 2)
                num = regions.extended[name][n][i]
                total += 1
                if num.shape != cf.shape:
                    off.append((name, n, i, math.inf))
                    continue
                if num.size == 0:
                    continue
                e = np.abs(num - cf)
                e[cf == 0.0] = np.maximum(e[cf == 0.0] - 1.1e-9, 0.0)
                worst = max(worst, float(e.max()))
                if e.max() > tol:
                    off.append((name, n, i, float(e.max())))
    return worst, off, total
