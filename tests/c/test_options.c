/* The region options' table: every row's default passes the checks of sr_regions_compute
 * (and sr_region_opts_default sets it), a value just outside either end of a row's range is
 * refused with a message naming the option, and the rows are the fields of sr_region_opts. */
#include "check.h"
#include "stepreach.h"

static sr_model *ip;
static const double target[2] = {0.3, 0.3};

/* set value k of the field of o that row info names */
static void set_value(sr_region_opts *o, const sr_option_info *info, int k, double v) {
  const char *n = info->name;
  if (!strcmp(n, "grid"))
    o->grid = (size_t)v;
  else if (!strcmp(n, "state_lo"))
    o->state_lo = v;
  else if (!strcmp(n, "state_hi"))
    o->state_hi = v;
  else if (!strcmp(n, "max_steps"))
    o->max_steps = (int)v;
  else if (!strcmp(n, "tol"))
    o->tol = v;
  else if (!strcmp(n, "threads"))
    o->threads = (int)v;
  else if (!strcmp(n, "scan"))
    o->scan[k] = (int)v;
  else if (!strcmp(n, "kernel"))
    o->kernel = (int)v;
  else if (!strcmp(n, "kernel_max_steps"))
    o->kernel_max_steps = (int)v;
  else if (!strcmp(n, "path"))
    o->path = (int)v;
  else
    CHECK(0, "the table names a field '%s' the test does not know", n);
}

static double get_value(const sr_region_opts *o, const sr_option_info *info, int k) {
  const char *n = info->name;
  if (!strcmp(n, "grid")) return (double)o->grid;
  if (!strcmp(n, "state_lo")) return o->state_lo;
  if (!strcmp(n, "state_hi")) return o->state_hi;
  if (!strcmp(n, "max_steps")) return o->max_steps;
  if (!strcmp(n, "tol")) return o->tol;
  if (!strcmp(n, "threads")) return o->threads;
  if (!strcmp(n, "scan")) return o->scan[k];
  if (!strcmp(n, "kernel")) return o->kernel;
  if (!strcmp(n, "kernel_max_steps")) return o->kernel_max_steps;
  if (!strcmp(n, "path")) return o->path;
  return NAN;
}

/* sr_controls_compute at one state: the options checked, then one small scan */
static int check_only(const sr_region_opts *o) {
  sr_regions *r = NULL;
  int st = sr_controls_compute(ip, 1, &target[0], -1, NULL, target, 1, o, &r);
  sr_regions_free(r);
  return st;
}

int main(void) {
  CHECK(sr_model_create(&ip, "ip", NULL, 0, NULL, NULL) == SR_OK, "%s", sr_errmsg());
  int n = sr_region_option_count();
  CHECK(n == 10, "%d rows: one per field of sr_region_opts", n);
  sr_option_info info;
  REFUSED(sr_region_option_info(-1, &info), "i must be in");
  REFUSED(sr_region_option_info(n, &info), "i must be in");
  REFUSED(sr_region_option_info(0, NULL), "out");

  sr_region_opts d;
  memset(&d, 0xff, sizeof d);
  sr_region_opts_default(&d);
  for (int i = 0; i < n; ++i) {
    CHECK(sr_region_option_info(i, &info) == SR_OK, "%s", sr_errmsg());
    CHECK(info.name && info.doc && *info.doc, "row %d has a name and a doc", i);
    CHECK(
        info.kind == SR_OPTION_INT || info.kind == SR_OPTION_DOUBLE || info.kind == SR_OPTION_BOOL,
        "%s: kind %d", info.name, info.kind);
    CHECK(info.lo <= info.default_value && info.default_value <= info.hi,
          "%s: default %g outside [%g, %g]", info.name, info.default_value, info.lo, info.hi);
    for (int k = 0; k < info.count; ++k)
      CHECK(get_value(&d, &info, k) == info.default_value,
            "%s[%d]: sr_region_opts_default "
            "set %g, the table says %g",
            info.name, k, get_value(&d, &info, k), info.default_value);
  }
  /* the defaults pass the checks (controls ignore grid, max_steps and kernel; regions are
   * checked on a call that fails past the options: a target outside the state interval) */
  CHECK(check_only(&d) == SR_OK, "the defaults: %s", sr_errmsg());
  {
    sr_regions *r = NULL;
    double far[2] = {5.0, 5.0};
    int st = sr_regions_compute(ip, far, 1, &d, NULL, &r);
    CHECK(st == SR_EINVAL && strstr(sr_errmsg(), "target interval"),
          "the defaults pass every option check: %s", sr_errmsg());
    sr_regions_free(r);
  }

  /* just outside each end of each row: refused, naming the option */
  for (int i = 0; i < n; ++i) {
    sr_region_option_info(i, &info);
    for (int k = 0; k < info.count; ++k)
      for (int end = 0; end < 2; ++end) {
        double edge = end ? info.hi : info.lo;
        double step = info.kind == SR_OPTION_DOUBLE ? fmax(fabs(edge) * 1e-3, 1e-300) : 1.0;
        double v = end ? edge + step : edge - step;
        if (!strcmp(info.name, "state_hi") && !end) continue; /* its lower end is state_lo */
        if (!strcmp(info.name, "grid") && v < 0) continue;    /* a size_t */
        sr_region_opts o = d;
        set_value(&o, &info, k, v);
        if (!strcmp(info.name, "state_lo") && end) o.state_hi = v + 1.0;
        if (!strcmp(info.name, "state_hi")) o.state_lo = 0.0;
        sr_regions *r = NULL;
        char name[40], want[80];
        if (info.count > 1)
          snprintf(name, sizeof name, "%s[%d]", info.name, k);
        else
          snprintf(name, sizeof name, "%s", info.name);
        snprintf(want, sizeof want, "%s must be %s", name,
                 info.kind == SR_OPTION_DOUBLE  ? "finite and in"
                 : info.lo == 0 && info.hi == 1 ? "0"
                                                : "in [");
        REFUSED(sr_regions_compute(ip, target, 1, &o, NULL, &r), want);
        CHECK(r == NULL, "%s: no result", info.name);
        /* and just inside: not refused for this option */
        set_value(&o, &info, k, edge);
        int st = sr_regions_compute(ip, (const double[2]){1e9, 1e9}, 1, &o, NULL, &r);
        CHECK(st == SR_EINVAL && !strstr(sr_errmsg(), want),
              "%s = %g (its range's end) "
              "refused: %s",
              info.name, edge, sr_errmsg());
        sr_regions_free(r);
      }
  }
  /* state_hi's lower end is state_lo (open) */
  {
    sr_region_opts o = d;
    o.state_hi = o.state_lo;
    sr_regions *r = NULL;
    REFUSED(sr_regions_compute(ip, target, 1, &o, NULL, &r), "state_hi");
  }
  /* kernel_max_steps is checked only with the kernel on */
  {
    sr_region_opts o = d;
    o.kernel = 0;
    o.kernel_max_steps = 0;
    sr_regions *r = NULL;
    int st = sr_regions_compute(ip, (const double[2]){1e9, 1e9}, 1, &o, NULL, &r);
    CHECK(st == SR_EINVAL && strstr(sr_errmsg(), "target interval"), "%s", sr_errmsg());
  }
  /* the scan's memory limit */
  {
    sr_region_opts o = d;
    o.grid = SR_MAX_SCAN_CELLS / (100 * 100) + 1;
    o.scan[0] = o.scan[1] = 100;
    sr_regions *r = NULL;
    REFUSED(sr_regions_compute(ip, target, 1, &o, NULL, &r), "grid * scan[0] * scan[1]");
    o.grid = SR_MAX_SCAN_CELLS / (100 * 100);
    int st = sr_regions_compute(ip, (const double[2]){1e9, 1e9}, 1, &o, NULL, &r);
    CHECK(st == SR_EINVAL && strstr(sr_errmsg(), "target interval"), "%s", sr_errmsg());
    REFUSED(sr_controls_compute(ip, SR_MAX_CONTROL_STATES + 1, target, -1, NULL, target, 1, &d, &r),
            "n (the number of states)");
  }
  sr_model_free(ip);
  DONE();
}
