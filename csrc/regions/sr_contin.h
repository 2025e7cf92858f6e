/* Internal: continuation in blocks on the generic path (sr_contin.c; docs/regions.md,
 * "Continuation in blocks"). The grid states are cut into blocks of K by index; the states at
 * the blocks' ends (the anchors: i % K == 0 and the last one) are scanned and projected in
 * full, and the states between two anchors are projected by continuation from the state before
 * them: each end of each piece of its projections is searched from the controls confirmed at
 * that end there. The block's continued results stand only when every search confirmed its end,
 * no piece vanished or met another, and the continuation carried on to the block's last anchor
 * gives the anchor's own (full) result there to tol; else the block's states are scanned and
 * projected in full. */
#ifndef SR_CONTIN_H
#define SR_CONTIN_H

#include "sr_project.h"

#define SRE_CONTIN_BLOCK 32 /* grid states per block at most (the default K) */
#define SRE_CONTIN_SPAN  32 /* a block spans at most 1/SRE_CONTIN_SPAN of the state interval */

/* The default block of a grid of N states: SRE_CONTIN_BLOCK grid states, fewer where that
 * would span more than 1/SRE_CONTIN_SPAN of the state interval. What continuation can miss (a
 * feature strictly inside a block) is then narrower than that fraction at every N, the
 * resolution of the probes of coarse grids (docs/regions.md, "Continuation in blocks"). */
int sre_contin_block(size_t N);

/* Whether continuation in blocks of k grid states applies to engine E (the generic path, two
 * controls, no held control, at least two blocks). */
int sre_contin_applies(const engine_t *E, int k);
/* Whether grid state i is an anchor (scanned and projected in full) for blocks of E->contin_k. */
int sre_contin_anchor(const engine_t *E, size_t i);

/* The projection stage with continuation: the anchors projected in full (a grid pass), then
 * every block on one worker, its states in index order. pouts and Tp: the previous step's
 * results and target (NULL at step 1), whose join the continuation starts from. */
int sre_contin_project(engine_t *E, const sre_project_args *pa, const point_out_t *pouts,
                       const ivset *Tp, long *evals, long *endpoints, long *unconfirmed);

/* sr_regions_compute (sr_regions.c) with blocks of contin_k grid states (0: no continuation;
 * < 0: sre_contin_block(N), which sr_regions_compute takes), for the tests that compare
 * block sizes. */
int sre_regions_compute_k(const sr_model *m, const double *target, size_t ntarget,
                          const sr_region_opts *opts, sr_progress *prog, int contin_k,
                          sr_regions **out);
/* Of result r: the blocks whose continued results stood and those scanned in full instead,
 * summed over the steps (the tests' view). */
void sre_regions_contin(const sr_regions *r, long *continued, long *full);

/* The constraints' slopes along the free control of the line searches of one state's ends
 * (sre_secant_end), each with its control c, the free control jv and the end's confirmed
 * controls u: the next state's search of the end that starts from the same u (bitwise: not
 * replaced by the join) starts from them instead of forward differences. */
#define SRE_SLOPES 16
typedef struct {
  int n, c[SRE_SLOPES], jv[SRE_SLOPES];
  double u[SRE_SLOPES][2], g[SRE_SLOPES][SR_MAX_CON + 2];
} sre_slopes_t;

/* One state's continuation from its neighbour's result nb (and nb2, state i - 2's, or NULL:
 * the ends' trend, sre_contin_predict; prev, or NULL: the slopes of nb's line searches, into
 * cur, or NULL, this state's): into o, 1 if every end of nb's
 * pieces was confirmed at grid state i (wk's kept step maps: the caller's) and the pieces keep
 * their order with gaps over tol, 0 if not (the structure did not persist), < 0 on an error. */
int sre_contin_state(worker_t *wk, size_t i, const ivset *T, const point_out_t *nb,
                     const point_out_t *nb2, const sre_slopes_t *prev, sre_slopes_t *cur,
                     int need_p, point_out_t *o);
/* The trend of end (c, k, side) at grid state i: nb's (state i - 1) confirmed controls there,
 * moved on linearly in the state from nb2's (state i - 2, or NULL) when nb2 has as many pieces,
 * that end lands in the same target interval and neither control moved by more than
 * 1/SRE_CONTIN_SPAN of the box from i - 2 to i - 1. Into up; 1 if moved on, 0 if nb's own.
 * The searches held on a bound or the box edge start from it (their one free control). */
int sre_contin_predict(const engine_t *E, size_t i, const point_out_t *nb, const point_out_t *nb2,
                       int c, int k, int side, double *up);
/* Whether the ends of a (grid state i - 1) and b (state i) change their active sets between
 * the two states (an end on the box edge or not; off the edge, the other control at the end on
 * its lower or upper bound or neither, within 10 tol; the target interval it lands in), or
 * their number (the first nc controls). */
int sre_contin_kinds_change(const engine_t *E, size_t i, const point_out_t *a, const point_out_t *b,
                            int nc);
/* A continued end whose neighbour's end has the other control q on a bound is searched with q
 * held on this state's bound first (sr_contin.c, docs/regions.md, "Continuation in blocks").
 * Its answer is taken when the bound stays active for the search over the whole box: at the
 * point, with constraint values cv (ncon + 2, NLopt's c <= 0 form; point: the target is a point,
 * whose landing is one equality, constraint ncon) and gradients g (g[3 k + j]), the constraints
 * near active there (above -margin; the point target's landing always), linearised with their
 * slack, let a step of q off its bound (at 0: the lower one) by step gain at most
 * -rate * step in the objective (side 1: control c's largest), or let no such step be
 * feasible. 1 if so, 0 if not (then the whole box is searched). */
#define SRE_CONTIN_RATE 1e-3
int sre_contin_bound_holds(const double *cv, const double *g, int ncon, int point, int c, int side,
                           int q, int at, double margin, double step, double rate);
/* Whether a and b have the same pieces, their ends within tol, in the first nc controls. */
int sre_contin_same(const point_out_t *a, const point_out_t *b, int nc, double tol);

#endif
