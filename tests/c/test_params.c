/* The parameter tables (limits, tolerances, the leg-mass model's parameters, the LIP's narrowed
 * limits): the defaults are what sr_limits_default / sr_tolerances_default give and what
 * sr_model_create accepts; a value just outside either end of a row's range is refused with a
 * message naming the row; an end that is included is accepted; unknown tables and rows are
 * refused. */
#include "check.h"
#include "stepreach.h"

/* create the model of table `table` with row `name` set to v; returns the status */
static int create_with(const char *table, const char *name, double v) {
  sr_limits lim;
  sr_tolerances tol;
  sr_limits_default(&lim);
  sr_tolerances_default(&tol);
  const char *model = strncmp(table, "lip", 3) == 0 ? "lip" : "ip";
  double par[6];
  size_t np = 0;
  if (!strcmp(table, "legmass")) {
    model = "legmass";
    int n = 0;
    sr_param_count("legmass", &n);
    for (int i = 0; i < n; ++i) {
      sr_param_info p;
      sr_param_info_at("legmass", i, &p);
      par[i] = strcmp(p.name, name) ? p.default_value : v;
    }
    np = (size_t)n;
  } else if (!strcmp(name, "max_steps")) {
    tol.max_steps = (long)v;
  } else {
    double *row = NULL; /* the double-valued rows of the limits and tolerances */
    const char *names[] = {"p_max", "t_min", "x_min", "x_max", "rtol", "atol", "horizon"};
    double *slots[] = {&lim.p_max, &lim.t_min, &lim.x_min,  &lim.x_max,
                       &tol.rtol,  &tol.atol,  &tol.horizon};
    for (int k = 0; k < 7; ++k)
      if (!strcmp(name, names[k])) row = slots[k];
    CHECK(row != NULL, "the table names a row '%s' the test does not know", name);
    if (row) *row = v;
  }
  sr_model *m = NULL;
  int st = sr_model_create(&m, model, np ? par : NULL, np, &lim, &tol);
  sr_model_free(m);
  return st;
}

static void check_table(const char *table) {
  int n = -1;
  CHECK(sr_param_count(table, &n) == SR_OK && n > 0, "%s: %s", table, sr_errmsg());
  for (int i = 0; i < n; ++i) {
    sr_param_info p;
    CHECK(sr_param_info_at(table, i, &p) == SR_OK, "%s", sr_errmsg());
    CHECK(create_with(table, p.name, p.default_value) == SR_OK, "%s.%s default %g: %s", table,
          p.name, p.default_value, sr_errmsg());
    double below =
        p.lo_open ? p.lo : (p.kind == SR_PARAM_REAL ? nextafter(p.lo, -INFINITY) : p.lo - 1.0);
    CHECK(create_with(table, p.name, below) == SR_EINVAL && strstr(sr_errmsg(), p.name),
          "%s.%s = %.17g accepted or not named: %s", table, p.name, below, sr_errmsg());
    if (!p.lo_open)
      CHECK(create_with(table, p.name, p.lo) == SR_OK, "%s.%s = its lower end %g refused: %s",
            table, p.name, p.lo, sr_errmsg());
    if (p.kind == SR_PARAM_REAL_OR_INF) {
      CHECK(create_with(table, p.name, INFINITY) == SR_OK, "%s.%s = inf: %s", table, p.name,
            sr_errmsg());
    } else {
      double above =
          p.hi_open ? p.hi : (p.kind == SR_PARAM_REAL ? nextafter(p.hi, INFINITY) : p.hi + 1.0);
      CHECK(create_with(table, p.name, above) == SR_EINVAL && strstr(sr_errmsg(), p.name),
            "%s.%s = %.17g accepted or not named: %s", table, p.name, above, sr_errmsg());
    }
    CHECK(create_with(table, p.name, NAN) == SR_EINVAL && strstr(sr_errmsg(), p.name),
          "%s.%s = NaN accepted: %s", table, p.name, sr_errmsg());
  }
  CHECK(sr_param_info_at(table, n, &(sr_param_info){0}) == SR_EINVAL, "row %d of %s", n, table);
  CHECK(sr_param_info_at(table, -1, &(sr_param_info){0}) == SR_EINVAL, "row -1 of %s", table);
}

int main(void) {
  check_table("limits");
  check_table("tolerances");
  check_table("legmass");
  check_table("lip.limits");
  /* the defaults functions give the tables' defaults */
  sr_limits lim;
  sr_tolerances tol;
  sr_limits_default(&lim);
  sr_tolerances_default(&tol);
  const double lv[4] = {lim.p_max, lim.t_min, lim.x_min, lim.x_max};
  const double tv[4] = {tol.rtol, tol.atol, (double)tol.max_steps, tol.horizon};
  for (int i = 0; i < 4; ++i) {
    sr_param_info a, b;
    sr_param_info_at("limits", i, &a);
    sr_param_info_at("tolerances", i, &b);
    CHECK(lv[i] == a.default_value, "limits row %s", a.name);
    CHECK(tv[i] == b.default_value, "tolerances row %s", b.name);
  }
  /* the LIP narrows t_min (its step times are at most 100), the IP does not */
  sr_param_info t_ip, t_lip;
  sr_param_info_at("ip.limits", 1, &t_ip);
  sr_param_info_at("lip.limits", 1, &t_lip);
  CHECK(!strcmp(t_lip.name, "t_min") && t_lip.hi < t_ip.hi, "lip t_min %g, ip %g", t_lip.hi,
        t_ip.hi);
  CHECK(create_with("lip.limits", "t_min", t_lip.hi + 1.0) == SR_EINVAL, "lip t_min beyond");
  CHECK(create_with("limits", "t_min", t_lip.hi + 1.0) == SR_OK, "ip t_min %s", sr_errmsg());
  int n;
  REFUSED(sr_param_count("nope", &n), "no parameter table 'nope'");
  REFUSED(sr_param_count("ip.nope", &n), "no parameter table");
  REFUSED(sr_param_count(NULL, &n), "must not be NULL");
  CHECK(sr_param_count("ip", &n) == SR_OK && n == 0, "the IP has no parameters: %d", n);
  DONE();
}
