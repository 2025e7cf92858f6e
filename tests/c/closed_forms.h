/* Closed forms the C unit tests check the engine against, transcribed from
 * python/stepreach/analytic.py (paper /work/shared/paper/two-steps-is-enough.md, eqs 1, 2, 5;
 * non-dimensional, m = l = g = 1). */
#ifndef SR_TEST_CLOSED_FORMS_H
#define SR_TEST_CLOSED_FORMS_H
#include <math.h>

/* IP: step angle alpha = asin(x / 2) (eq. 2), the stance rate just before heel-strike from
 * mid-stance speed th0 (energy), just after it with push-off p (eq. 1), and the next mid-stance
 * rate (eq. 5; NAN if the step falls back). */
static inline double ip_alpha(double x) {
  return asin(0.5 * x);
}
static inline double ip_rate_minus(double th0, double x) {
  double h = 2.0 * sin(0.5 * ip_alpha(x));
  return sqrt(th0 * th0 + h * h);
}
static inline double ip_rate_plus(double th0, double x, double p) {
  double a = ip_alpha(x);
  return ip_rate_minus(th0, x) * cos(2.0 * a) + p * sin(2.0 * a);
}
static inline double ip_theta1(double th0, double x, double p) {
  double h = 2.0 * sin(0.5 * ip_alpha(x)), rp = ip_rate_plus(th0, x, p);
  if (!(rp > 0.0 && rp >= h)) return NAN;
  return sqrt((rp - h) * (rp + h));
}
/* The rate at stance angle x < 0 on the way to mid-stance with speed q there (energy). */
static inline double ip_rate_at(double q, double x) {
  return sqrt(q * q + 2.0 - 2.0 * cos(x));
}
/* theta1, -1 for a step that falls back (slower than any that lands) */
static inline double ip_theta1_or_back(double th0, double x, double p) {
  double t = ip_theta1(th0, x, p);
  return isnan(t) ? -1.0 : t;
}
/* The step length in [x0, x1] at which ip_theta1(th0, ., p) = q (it falls as x grows), by
 * bisection; NAN if q is not between its values at the ends. */
static inline double ip_x_landing(double th0, double p, double q, double x0, double x1) {
  double f0 = ip_theta1_or_back(th0, x0, p) - q, f1 = ip_theta1_or_back(th0, x1, p) - q;
  if (!(f0 >= 0.0 && f1 <= 0.0)) return NAN;
  for (int it = 0; it < 200 && x1 - x0 > 1e-15; ++it) {
    double xm = 0.5 * (x0 + x1);
    if (ip_theta1_or_back(th0, xm, p) - q >= 0.0)
      x0 = xm;
    else
      x1 = xm;
  }
  return 0.5 * (x0 + x1);
}

/* LIP (analytic.lip_region_bounds): the upper end c_k of C_k = [0, c_k] from c_{k-1}, step time
 * >= t_min, step length in [0, x_max]. */
static inline double lip_c_next(double c, double t_min, double x_max) {
  return -x_max * sinh(t_min) + sqrt(pow(x_max * cosh(t_min), 2) + c * c);
}
#endif
