/* The IP biped with leg mass (docs/models.md): hip point mass M and two rigid legs of length 1,
 * each of mass m with its centre of mass at distance b from the hip and moment of inertia
 * I = m k^2 about it; point feet, no ankle torque. Non-dimensional: g = l = 1 and total mass
 * M + 2m = 1 (so push-off impulses are per unit total mass, as the IP's).
 *
 * Coordinates (stance foot at the origin, x forward, y up): theta, the stance leg angle from
 * vertical (hip at (sin theta, cos theta)); phi, the swing leg's orientation, the unit vector
 * from its foot to the hip being (sin phi, cos phi). The hip actuator (torque tau on the swing
 * leg, -tau on the stance leg) enforces the virtual constraint phi = h(theta), chosen per step
 * from the step angle alpha = asin(x_st / 2):
 *   mirror: h = -theta (the swing foot slides on the ground, height exactly 0);
 *   lead:   h = -theta - a theta (alpha - theta) / alpha   from mid-stance to heel-strike,
 *           h = -theta - a theta (theta + alpha) / alpha   from heel-strike to mid-stance,
 *           which lags the mirror before mid-stance and leads it after (the foot is above the
 *           ground in between, on it at mid-stance and at heel-strike).
 * Both put the swing leg at phi = 0 at mid-stance and phi = -alpha at heel-strike, so the
 * section state stays the stance rate theta0.
 *
 * Stance: the full two-leg Lagrange equations D(q) q'' + C(q, q') + G(q) = (-tau, tau) with
 * phi'' = h' theta'' + h'' theta'^2; their sum (tau cancels) is the rate of the angular
 * momentum about the stance foot, which gives theta''; the phi equation then gives tau.
 * ODE state y = (theta, theta'). Heel-strike at theta = alpha: push-off impulse p along the
 * trailing leg at the trailing foot, then the whole system's angular momentum about the new
 * contact is conserved (an impulsive hip torque keeps the constraint), legs swap roles:
 * new theta = -alpha, phi = alpha. Constraints: ground normal force >= 0 in stance (no
 * flight), vertical heel-strike impulse >= 0, |tau| <= tau_max, t_st >= t_min, and the limits
 * on p and x_st as for the IP. */
#include <math.h>
#include <stdio.h>

#include "sr_ipfamily.h"

enum {
  M_P_LO = SR_IPF_M_P_LO,
  M_P_HI,
  M_X_LO,
  M_X_HI,
  M_NORMAL1,
  M_TORQUE1,
  M_TIME,
  M_IMPULSE,
  M_NORMAL2,
  M_TORQUE2,
  M_FALL,
  M_N
};
enum { O_TST, O_T2, O_RMINUS, O_RPLUS, O_TAU, O_N };
enum {
  P_THDD,
  P_PHI,
  P_PHID,
  P_PHIDD,
  P_TAU,
  P_NORMAL,
  P_L,
  P_LRATE,
  P_GRAV,
  P_SWINGH,
  P_NRATE,
  P_TRATE,
  P_N
};

static const char *const state_names[] = {"theta0"};
static const char *const control_names[] = {"x_st", "p"};
static const char *const output_names[] = {"t_st", "t_2", "rate_minus", "rate_plus", "tau_peak"};
static const char *const margin_names[] = {"push_off_min",    "push_off_max",   "step_length_min",
                                           "step_length_max", "normal_force_1", "torque_1",
                                           "step_time",       "impulse",        "normal_force_2",
                                           "torque_2",        "fall_back"};
static const unsigned char margin_box[] = {1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0};
static const unsigned char margin_landing[] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1}; /* fall_back */
static const int margin_codes[] = {SR_FAIL_PUSH_OFF,    SR_FAIL_PUSH_OFF, SR_FAIL_STEP_LENGTH,
                                   SR_FAIL_STEP_LENGTH, SR_FAIL_FLIGHT,   SR_FAIL_TORQUE,
                                   SR_FAIL_STEP_TIME,   SR_FAIL_IMPULSE,  SR_FAIL_FLIGHT,
                                   SR_FAIL_TORQUE,      SR_FAIL_FALL_BACK};
static const char *const probe_names[] = {
    "theta_dd",          "phi",     "phi_d",       "phi_dd",         "tau",
    "normal_force",      "L_foot",  "L_foot_rate", "gravity_moment", "swing_height",
    "normal_force_rate", "tau_rate"};

typedef struct {
  double mu, b, k, law, lead, tau_max; /* user values */
  double M, m, I;                      /* derived */
  /* the constant parts of the mass matrix (D12 = -m b cos(theta - phi) varies) and the
   * coefficient of sin(theta) in the gravity moment, M + m (2 - b) */
  double D11, D22, gth;
  double
      omega; /* rate of the second stance's linearisation at the upright: theta'' = omega^2 theta */
} lm_params;

/* aux[0] = alpha, aux[1] = a (0 for the mirror law) */

/* The parameters, in the order sr_model_create takes them: ranges and defaults. */
#define LM_NPARAMS 6
static const sr_param_info lm_params_table[LM_NPARAMS] = {
    {"mass_ratio", SR_PARAM_REAL, 0.3, 0.0, 10.0, 0, 0, "leg mass over hip mass, m / M"},
    {"b", SR_PARAM_REAL, 0.5, 0.0, 1.0, 0, 0, "leg centre of mass from the hip"},
    {"gyration", SR_PARAM_REAL, 0.28867513459481287, 0.0, 1.0, 0, 0,
     "gyration radius of a leg about its centre of mass"},
    {"law", SR_PARAM_CHOICE, 0.0, 0.0, 1.0, 0, 0, "0 (mirror) or 1 (lead)"},
    {"lead", SR_PARAM_REAL, 0.5, 0.0, 1.0, 0, 0, "lead of the lead law"},
    {"tau_max", SR_PARAM_REAL_OR_INF, INFINITY, 0.0, INFINITY, 1, 0, "hip torque limit"},
};

static int lm_init(void *pp, const double *v, size_t n, char *msg) {
  lm_params *P = pp;
  double def[LM_NPARAMS];
  if (n > LM_NPARAMS) {
    snprintf(msg, SR_MSG,
             "model 'legmass' takes at most 6 parameters (mass_ratio, b, gyration, "
             "law, lead, tau_max), got %zu",
             n);
    return SR_EINVAL;
  }
  for (size_t i = 0; i < LM_NPARAMS; ++i) {
    def[i] = i < n ? v[i] : lm_params_table[i].default_value;
    if (sr_param_check(&lm_params_table[i], def[i], msg)) return SR_EINVAL;
  }
  P->mu = def[0];
  P->b = def[1];
  P->k = def[2];
  P->law = def[3];
  P->lead = def[4];
  P->tau_max = def[5];
  P->M = 1.0 / (1.0 + 2.0 * P->mu);
  P->m = P->mu * P->M;
  P->I = P->m * P->k * P->k;
  /* the lead law's reduced inertia must stay positive: a (m (b + b^2) + I) <= 0.9 sigma with
   * sigma = M + 2 m (1 - b), the mirror law's (a sufficient condition) */
  double sigma = P->M + 2.0 * P->m * (1.0 - P->b);
  double need = P->m * (P->b + P->b * P->b) + P->I;
  if (P->law == 1.0 && P->lead * need > 0.9 * sigma) {
    snprintf(msg, SR_MSG,
             "lead must be in [0, %.6g] for these mass parameters (the reduced "
             "inertia of the stance dynamics must stay positive), got %.17g",
             0.9 * sigma / need, P->lead);
    return SR_EINVAL;
  }
  /* dyn() of phase 1 to first order in (theta, theta') at 0, where h = -(1 + a) theta:
   * theta'' = omega^2 theta with omega^2 = (M + m (2 - b) + m b (1 + a)) / (D11 - m b
   * - (1 + a) (D22 - m b)); 1 / sigma for the mirror law (a = 0) */
  double a = P->law == 1.0 ? P->lead : 0.0, M = P->M, m = P->m, b = P->b, I = P->I;
  P->D11 = M + m * (1.0 - b) * (1.0 - b) + m + I;
  P->D22 = m * b * b + I;
  P->gth = M + m * (2.0 - b);
  P->omega = sqrt((P->gth + m * b * (1.0 + a)) / (P->D11 - m * b - (1.0 + a) * (P->D22 - m * b)));
  return 0;
}

/* The swing law h(theta) and its derivatives in phase k. */
static void law(const sr_step_ctx *c, int k, double th, double *h, double *h1, double *h2) {
  double a = c->aux[1], al = c->aux[0];
  if (a == 0.0) {
    *h = -th;
    *h1 = -1.0;
    *h2 = 0.0;
  } else if (k == 0) {
    *h = -th - a * th * (al - th) / al;
    *h1 = -1.0 - a * (al - 2.0 * th) / al;
    *h2 = 2.0 * a / al;
  } else {
    *h = -th - a * th * (th + al) / al;
    *h1 = -1.0 - a * (2.0 * th + al) / al;
    *h2 = -2.0 * a / al;
  }
}

typedef struct {
  double thdd, phi, phid, phidd, tau, normal;
} dyn_t;

/* Stance dynamics at (theta, theta') in phase k; returns nonzero if the reduced inertia
 * vanishes (cannot happen for valid parameters). */
static int dyn(const sr_step_ctx *c, int k, double th, double thd, dyn_t *o) {
  const lm_params *P = c->params;
  double m = P->m, b = P->b;
  double h, h1, h2;
  law(c, k, th, &h, &h1, &h2);
  double ph = h, phd = h1 * thd;
  double s = sin(th - ph), cs = cos(th - ph);
  double D11 = P->D11, D22 = P->D22, D12 = -m * b * cs, gth = P->gth;
  double num = gth * sin(th) - m * b * sin(ph) - m * b * s * (thd * thd - phd * phd) -
               (D12 + D22) * h2 * thd * thd;
  double den = D11 + D12 + (D12 + D22) * h1;
  if (!(fabs(den) > 1e-12)) return 1;
  o->thdd = num / den;
  o->phi = ph;
  o->phid = phd;
  o->phidd = h1 * o->thdd + h2 * thd * thd;
  o->tau = D22 * o->phidd + D12 * o->thdd + m * b * s * thd * thd + m * b * sin(ph);
  /* vertical ground force: total weight plus sum of m_i y_i'' */
  double yH = -sin(th) * o->thdd - cos(th) * thd * thd;
  o->normal = 1.0 + gth * yH + m * b * (sin(ph) * o->phidd + cos(ph) * phd * phd);
  return 0;
}

static int lm_rhs(const sr_step_ctx *c, int k, double t, const double *y, double *yd) {
  (void)t;
  dyn_t o;
  if (dyn(c, k, y[0], y[1], &o)) return 1;
  yd[0] = y[1];
  yd[1] = o.thdd;
  return 0;
}

/* Numbers with their rate along the flow (forward-mode differentiation): v and d = dv/dt. */
typedef struct {
  double v, d;
} dl;
static dl dl_c(double v) {
  return (dl){v, 0.0};
}
static dl dl_add(dl a, dl b) {
  return (dl){a.v + b.v, a.d + b.d};
}
static dl dl_sub(dl a, dl b) {
  return (dl){a.v - b.v, a.d - b.d};
}
static dl dl_mul(dl a, dl b) {
  return (dl){a.v * b.v, a.d * b.v + a.v * b.d};
}
static dl dl_scale(double s, dl a) {
  return (dl){s * a.v, s * a.d};
}
static dl dl_div(dl a, dl b) {
  return (dl){a.v / b.v, (a.d * b.v - a.v * b.d) / (b.v * b.v)};
}
static dl dl_sin(dl a) {
  return (dl){sin(a.v), cos(a.v) * a.d};
}
static dl dl_cos(dl a) {
  return (dl){cos(a.v), -sin(a.v) * a.d};
}

/* The normal force and the torque of dyn() at (theta, theta') of phase k with their exact
 * rates along the flow, given theta'' there. The rates place the path constraints' interior
 * minima: a difference quotient cannot (next to the upright equilibrium the normal force is
 * 1 to within 1e-30 and its quotient is round-off noise, whose random sign CVODE took for
 * thousands of minima: 45 ms for one step from theta0 = 1e-17). */
static int path_rates(const sr_step_ctx *c, int k, double th_, double thd_, double thdd_,
                      dl *normal, dl *tau) {
  const lm_params *P = c->params;
  double m = P->m, b = P->b, a = c->aux[1], al = c->aux[0];
  dl th = {th_, thd_}, thd = {thd_, thdd_};
  dl h, h1;
  double h2;
  if (a == 0.0) {
    h = dl_scale(-1.0, th);
    h1 = dl_c(-1.0);
    h2 = 0.0;
  } else {
    double sg = k == 0 ? -1.0 : 1.0; /* (al - th) before heel-strike, (th + al) after */
    dl f = dl_add(dl_c(al), dl_scale(sg, th));
    h = dl_sub(dl_scale(-1.0, th), dl_scale(a / al, dl_mul(th, f)));
    h1 = dl_sub(dl_c(-1.0), dl_scale(a / al, dl_add(dl_c(al), dl_scale(2.0 * sg, th))));
    h2 = -2.0 * sg * a / al;
  }
  dl ph = h, phd = dl_mul(h1, thd);
  dl s = dl_sin(dl_sub(th, ph)), cs = dl_cos(dl_sub(th, ph));
  double D11 = P->D11, D22 = P->D22, gth = P->gth;
  dl D12 = dl_scale(-m * b, cs);
  dl thd2 = dl_mul(thd, thd);
  dl num = dl_sub(dl_sub(dl_sub(dl_scale(gth, dl_sin(th)), dl_scale(m * b, dl_sin(ph))),
                         dl_scale(m * b, dl_mul(s, dl_sub(thd2, dl_mul(phd, phd))))),
                  dl_scale(h2, dl_mul(dl_add(D12, dl_c(D22)), thd2)));
  dl den = dl_add(dl_add(dl_c(D11), D12), dl_mul(dl_add(D12, dl_c(D22)), h1));
  if (!(fabs(den.v) > 1e-12)) return 1;
  dl thdd = dl_div(num, den);
  thdd.v = thdd_; /* the same value as dyn()'s, whatever the rounding */
  dl phidd = dl_add(dl_mul(h1, thdd), dl_scale(h2, thd2));
  *tau = dl_add(dl_add(dl_scale(D22, phidd), dl_mul(D12, thdd)),
                dl_add(dl_scale(m * b, dl_mul(s, thd2)), dl_scale(m * b, dl_sin(ph))));
  dl yH = dl_sub(dl_scale(-1.0, dl_mul(dl_sin(th), thdd)), dl_mul(dl_cos(th), thd2));
  *normal = dl_add(
      dl_add(dl_c(1.0), dl_scale(gth, yH)),
      dl_scale(m * b, dl_add(dl_mul(dl_sin(ph), phidd), dl_mul(dl_cos(ph), dl_mul(phd, phd)))));
  return 0;
}

/* Path constraints (normal force, torque) and their exact rates along the flow (they only
 * place the interior minima; the margins are the constraint values there). */
static int path_values(const sr_step_ctx *c, int k, const double *y, double *cn, double *ct,
                       double *dn, double *dt_) {
  dyn_t o;
  dl N, T;
  if (dyn(c, k, y[0], y[1], &o) || path_rates(c, k, y[0], y[1], o.thdd, &N, &T)) return 1;
  *cn = o.normal;
  *ct = -o.tau * o.tau; /* its minimum is minus the squared peak (no cancellation) */
  *dn = N.d;
  *dt_ = -2.0 * o.tau * T.d;
  return 0;
}

static double lm_end_root(const sr_step_ctx *c, double t, const double *y) {
  (void)t;
  return y[0] - c->aux[0];
}

static int lm_roots(const sr_step_ctx *c, int k, double t, const double *y, double *g) {
  g[0] = k == 0 ? lm_end_root(c, t, y) : y[0];
  if (path_values(c, k, y, &g[1], &g[3], &g[2], &g[4])) return 1;
  g[5] = y[1]; /* falls back (phase 0: before heel-strike, phase 1: before mid-stance) */
  return 0;
}

static int lm_begin(sr_step_ctx *c, double *y0, double *out, double *mg) {
  const lm_params *P = c->params;
  (void)out;
  sr_ipf_begin(c, y0, mg);
  c->aux[1] = P->law == 1.0 ? P->lead : 0.0;
  return 0;
}

/* Linear momentum and angular momentum about the stance foot (clockwise, the sense of
 * increasing theta) at (theta, theta') of phase k. */
static void momenta(const sr_step_ctx *c, int k, double th, double thd, double *Px, double *Py,
                    double *L) {
  const lm_params *P = c->params;
  double m = P->m, b = P->b;
  double h, h1, h2;
  law(c, k, th, &h, &h1, &h2);
  double phd = h1 * thd, cs = cos(th - h);
  double D11 = P->D11, D22 = P->D22, D12 = -m * b * cs;
  double mh = P->gth; /* mass moving with the hip velocity, lumped */
  *Px = mh * thd * cos(th) - m * b * phd * cos(h);
  *Py = -mh * thd * sin(th) + m * b * phd * sin(h);
  *L = (D11 + D12) * thd + (D12 + D22) * phd;
}

static int lm_transition(sr_step_ctx *c, int k, double t, const double *y, double *yn, double *out,
                         double *mg) {
  (void)k;
  double a = c->aux[0], p = c->u[1], rm = y[1];
  double Px, Py, Lo;
  momenta(c, 0, a, rm, &Px, &Py, &Lo);
  /* about the new contact (2 sin a, 0): L_c = L_o + 2 sin a P_y; push-off p (sin a, cos a) at
   * the old foot adds p sin 2a */
  double Lc = Lo + 2.0 * sin(a) * Py + p * sin(2.0 * a);
  double Px1, Py1, L1;
  momenta(c, 1, -a, 1.0, &Px1, &Py1, &L1); /* per unit rate after the collision */
  double rp = Lc / L1;
  out[O_TST] = t;
  out[O_RMINUS] = rm;
  out[O_RPLUS] = rp;
  mg[M_TIME] = t - c->lim->t_min;
  /* ground impulse at the new contact: the momentum change less the push-off; its vertical
   * component must be >= 0 (the ground only pushes) */
  mg[M_IMPULSE] = rp * Py1 - Py - p * cos(a);
  yn[0] = -a;
  yn[1] = rp;
  if (!(rp > 0.0)) {
    dyn_t o;
    if (dyn(c, 1, -a, rp, &o)) return -1;
    mg[M_NORMAL2] = o.normal;
    return SR_FAIL_FALL_BACK;
  }
  return 0;
}

/* The torque path constraints track min(-tau^2), minus the squared peak per phase; the
 * margins are tau_max^2 - peak^2, factored. */
static void lm_path_margins(const sr_step_ctx *c, double *mg) {
  const lm_params *P = c->params;
  for (int j = 0; j < 2; ++j) {
    double *mt = &mg[j ? M_TORQUE2 : M_TORQUE1];
    if (isnan(*mt)) continue;
    double pk = sqrt(fmax(0.0, -*mt));
    *mt = isinf(P->tau_max) ? SR_UNLIMITED : (P->tau_max - pk) * (P->tau_max + pk);
  }
}

static int lm_finish(sr_step_ctx *c, int k, int fail, double t, const double *y, double *q1,
                     double *out, double *mg) {
  double peak = 0.0;
  for (int j = 0; j < 2; ++j) {
    double mt = mg[j ? M_TORQUE2 : M_TORQUE1];
    if (!isnan(mt)) peak = fmax(peak, sqrt(fmax(0.0, -mt)));
  }
  out[O_TAU] = peak;
  lm_path_margins(c, mg);
  if (k == 0) { /* stalled or turned back before heel-strike */
    out[O_TST] = t;
    mg[M_TIME] = t - c->lim->t_min;
    /* short of heel-strike: below any landing (q1 < 0 iff the section is not reached) */
    q1[0] = -(2.0 * c->aux[0] - y[0]);
    if (fail == SR_FAIL_FALL_BACK) mg[M_FALL] = -(c->aux[0] - y[0]) * (c->aux[0] - y[0]);
    return 0;
  }
  out[O_T2] = t;
  sr_ipf_land(fail, y, q1, &mg[M_FALL]);
  if (fail) {
    /* short of mid-stance: the angle scaled by omega, so that q1 |q1| is about twice the
     * energy surplus over the summit on both sides, as for the IP (where omega = 1), and
     * continuously differentiable across q1 = 0 (docs/models.md, section 4) */
    const lm_params *P = c->params;
    q1[0] *= P->omega;
    if (fail == SR_FAIL_FALL_BACK) mg[M_FALL] *= P->omega * P->omega;
  }
  return 0;
}

static int lm_control_bounds(sr_step_ctx *c, sr_work *w, double *lo, double *hi) {
  const lm_params *P = c->params;
  double xt = 0.0;
  if (P->law == 0.0) {
    /* the mirror law's stance does not depend on the step length: the shortest step the
     * time limit allows is the stance angle at t = t_min, integrated to that stop time */
    double y0[2] = {0.0, c->q0[0]}, y[2], t;
    int hit = 0;
    c->aux[0] = 0.5 * SR_PI;
    c->aux[1] = 0.0;
    int st = sr_integrate_to(w, c, 0, y0, c->lim->t_min, y, &t, &hit);
    if (st) return st;
    xt = hit ? 2.0 : 2.0 * sin(y[0]);
  } /* lead law: the stance depends on the step length; t_min is left to the step_time margin */
  lo[0] = fmax(fmax(c->lim->x_min, xt), SR_IPF_X_MIN);
  hi[0] = c->lim->x_max;
  lo[1] = 0.0;
  hi[1] = c->lim->p_max;
  return 0;
}

/* The structured path's promises hold for the mirror law without a torque limit: its stance
 * ODE theta'' = omega^2 sin theta (docs/models.md, section 5) does not depend on the controls,
 * heel-strike comes at theta = alpha(x_st), later for a longer step, and the second stance is
 * planar and autonomous. Its normal force is cos(theta) (cos(theta) - sigma theta'^2), both
 * factors growing from theta = -alpha to mid-stance while theta' > 0 (sigma theta'^2 / 2 +
 * cos theta is conserved), so its margin is smallest at the start. The torque peak after
 * impact has no such property: with a torque limit the generic path is used. Without leg mass
 * (m = 0) either law is the IP itself (the swing leg carries no mass: no torque, and the
 * stance does not depend on the swing law). */
static int lm_has_structure(const void *pp, const sr_limits *lim) {
  const lm_params *P = pp;
  (void)lim;
  return (P->law == 0.0 && isinf(P->tau_max)) || P->m == 0.0;
}

/* The states on the section; for q = 0 a point on the upright equilibrium's stable manifold,
 * theta' = -omega theta (1 + O(theta^2)), omega^2 = 1 / sigma (the mirror law). */
static int lm_section_start(const sr_step_ctx *c, double q, double *y) {
  const lm_params *P = c->params;
  sr_ipf_section_point(q, 1e-6 / sqrt(P->M + 2.0 * P->m * (1.0 - P->b)), y);
  return 0;
}

static int lm_probe(const sr_step_ctx *c, int k, const double *y, double *v) {
  const lm_params *P = c->params;
  double M = P->M, m = P->m, b = P->b, I = P->I;
  double th = y[0], thd = y[1];
  dyn_t o;
  if (dyn(c, k, th, thd, &o)) return 1;
  double Px, Py, L;
  momenta(c, k, th, thd, &Px, &Py, &L);
  v[P_THDD] = o.thdd;
  v[P_PHI] = o.phi;
  v[P_PHID] = o.phid;
  v[P_PHIDD] = o.phidd;
  v[P_TAU] = o.tau;
  v[P_NORMAL] = o.normal;
  v[P_L] = L;
  /* Newton-Euler: sum of r x m a (clockwise: y a_x - x a_y) plus I times the spin rates */
  double sh = sin(th), ch = cos(th), sp = sin(o.phi), cp = cos(o.phi);
  double aHx = o.thdd * ch - thd * thd * sh, aHy = -o.thdd * sh - thd * thd * ch;
  double rHxa = ch * aHx - sh * aHy;
  double a2x = aHx - b * (o.phidd * cp - o.phid * o.phid * sp);
  double a2y = aHy - b * (-o.phidd * sp - o.phid * o.phid * cp);
  double r2x = sh - b * sp, r2y = ch - b * cp;
  v[P_LRATE] =
      (M + m * (1.0 - b) * (1.0 - b)) * rHxa + m * (r2y * a2x - r2x * a2y) + I * (o.thdd + o.phidd);
  v[P_GRAV] = (M + m * (2.0 - b)) * sh - m * b * sp;
  v[P_SWINGH] = ch - cp;
  dl Nr, Tr; /* the rates the path constraints' minima are placed with */
  if (path_rates(c, k, th, thd, o.thdd, &Nr, &Tr)) return 1;
  v[P_NRATE] = Nr.d;
  v[P_TRATE] = Tr.d;
  return 0;
}

/* A stance phase's events: its end, the normal force and the torque limit (path constraints:
 * two root slots each, c then dc/dt), and the fall back. */
#define LM_STANCE(normal, torque)              \
  {                                            \
    .nevents = 6, .events = {                  \
      {SR_EV_END, +1, 0, 0},                   \
      {SR_EV_PATH, 0, SR_FAIL_FLIGHT, normal}, \
      {0},                                     \
      {SR_EV_PATH, 0, SR_FAIL_TORQUE, torque}, \
      {0},                                     \
      {SR_EV_FAIL, -1, SR_FAIL_FALL_BACK, 0}   \
    }                                          \
  }

const sr_model_def sr_model_legmass = {
    .name = "legmass",
    SR_IPF_DEF(lm),
    .phases = {LM_STANCE(M_NORMAL1, M_TORQUE1), LM_STANCE(M_NORMAL2, M_TORQUE2)},
    .params_size = sizeof(lm_params),
    .init_params = lm_init,
    .nparam_table = LM_NPARAMS,
    .param_table = lm_params_table,
    /* theta0 = 0 or in [1e-200, 10]; x_st in [1e-9, 2) */
    .check_control = sr_ipf_check_control,
    /* x_st < 2 by geometry; for the mirror law p <= 1.12 / omega <= 1.12 as for the IP (the
     * time-rescaled IP, docs/models.md); the lead law is scanned a little further */
    .scan_cap = {2.0, 1.5},
    .nprobe = P_N,
    .probe_names = probe_names,
    .probe = lm_probe,
    .structured = 1, /* for the instances lm_has_structure accepts */
    .phase0_proven = 1,
    .end_root = lm_end_root,
    .end_control = 0,
    .phase0_by_end_control = 1,
    .curve_config_min = -1.571,
    .section_start = lm_section_start,
    .has_structure = lm_has_structure,
    .path_margins = lm_path_margins,
};
