"""cffi API-mode builder for stepreach's C library.

CMake runs ``python -m cffi.gen_src exec-python bindings/build_ffi.py <out.c>`` and compiles the
generated source into ``stepreach._stepreach_ffi``; include paths and libraries come from CMake
(cffi.gen_src ignores them here). The declarations mirror csrc/stepreach.h; the C compiler
checks them against the header when it builds the module.
"""
import cffi

CDEF = r"""
#define SR_OK ...
#define SR_EINVAL ...
#define SR_ENOMEM ...
#define SR_ESOLVER ...
#define SR_EINTERNAL ...
#define SR_NFAIL ...
static const double SR_UNREACHED;
static const double SR_UNLIMITED;

const char *sr_errmsg(void);
const char *sr_failure_name(int code);
const char *sr_version(void);

typedef struct sr_limits { double p_max; double t_min; double x_min; double x_max; } sr_limits;
typedef struct sr_tolerances { double rtol; double atol; long max_steps; double horizon; } sr_tolerances;
void sr_limits_default(sr_limits *lim);
void sr_tolerances_default(sr_tolerances *tol);

typedef struct sr_model sr_model;
int sr_model_create(sr_model **out, const char *name, const double *params, size_t nparams,
                    const sr_limits *lim, const sr_tolerances *tol);
void sr_model_free(sr_model *m);
typedef struct sr_model_info { const char *name; int nq; int nu; int nout; int ncon; int nprobe;
                               int nphases; int ny; } sr_model_info;
int sr_model_info_get(const sr_model *m, sr_model_info *info);
const char *sr_model_state_name(const sr_model *m, int i);
const char *sr_model_control_name(const sr_model *m, int i);
const char *sr_model_output_name(const sr_model *m, int i);
const char *sr_model_margin_name(const sr_model *m, int i);
const char *sr_model_probe_name(const sr_model *m, int i);

typedef struct sr_work sr_work;
int sr_work_create(const sr_model *m, sr_work **out);
void sr_work_free(sr_work *w);

int sr_step(const sr_model *m, sr_work *w, const double *q0, const double *u, double *q1,
            double *out, double *margins, int32_t *failure);
int sr_step_trajectory(const sr_model *m, sr_work *w, const double *q0, const double *u,
                       size_t cap, double *t, int32_t *phase, double *y, size_t *count);
int sr_model_probe(const sr_model *m, const double *q0, const double *u, int phase,
                   const double *y, double *vals);
int sr_step_batch(const sr_model *m, size_t n, const double *q0, const double *u, int threads,
                  double *q1, double *out, double *margins, int32_t *failure);
int sr_control_bounds(const sr_model *m, sr_work *w, const double *q0, double *lo, double *hi);
int sr_control_bounds_batch(const sr_model *m, size_t n, const double *q0, int threads,
                            double *lo, double *hi);

#define SR_EINTERRUPTED ...
typedef struct sr_region_opts {
  size_t grid; double state_lo; double state_hi; int max_steps; double tol; int threads;
  int scan[2]; int kernel; int kernel_max_steps; int path;
} sr_region_opts;
void sr_region_opts_default(sr_region_opts *o);
typedef struct sr_progress {
  volatile int cancel; volatile int stage; volatile int step; volatile long done;
  volatile long total; volatile long evals;
} sr_progress;
typedef struct sr_regions sr_regions;
int sr_regions_compute(const sr_model *m, const double *target, size_t ntarget,
                       const sr_region_opts *opts, sr_progress *progress, sr_regions **out);
void sr_regions_free(sr_regions *r);
int sr_regions_steps(const sr_regions *r, int *nsteps);
int sr_regions_grid(const sr_regions *r, const double **s, size_t *n);
int sr_regions_C(const sr_regions *r, int n, const double **iv, size_t *count);
int sr_regions_extended(const sr_regions *r, int n, int c, size_t i, const double **iv,
                        size_t *count);
int sr_regions_converged(const sr_regions *r, int converged[3]);
int sr_regions_min_steps(const sr_regions *r, const int32_t **ms);
int sr_regions_kernel(const sr_regions *r, const double **iv, size_t *count, int *iterations);
int sr_regions_stats(const sr_regions *r, long *evals, long *endpoints, long *unconfirmed);
int sr_controls_compute(const sr_model *m, size_t n, const double *states, int fixed_control,
                        const double *fixed, const double *target, size_t ntarget,
                        const sr_region_opts *opts, sr_regions **out);
"""

ffibuilder = cffi.FFI()
ffibuilder.cdef(CDEF)
ffibuilder.set_source("stepreach._stepreach_ffi", '#include "stepreach.h"\n')

if __name__ == "__main__":
    raise SystemExit("run through CMake: python -m cffi.gen_src exec-python build_ffi.py out.c")
