/* The projections of a grid state's feasible set (csrc/regions/sr_project.c) on the IP,
 * against its closed form (tests/c/closed_forms.h, paper eqs 1, 2, 5): theta1 falls as the step
 * length x grows and rises with the push-off p, so the steps from theta0 landing in [a, b]
 * with p in [0, p_max] have x from x(theta1(x, 0) = b) to x(theta1(x, p_max) = a), and (here)
 * every p; with p_max = 0 a target with a gap gives two pieces of x. Each end's confirmed
 * controls and the witness, run again with sr_step, land in the target; each end the
 * projection decides is counted once. Also by hand: the per-state result's pieces
 * (sre_po_push merges touching ones and keeps the outer ends' controls, sre_po_copy), and a
 * line solve (sre_project_line, p held) against the closed form. */
#include "check.h"
#include "closed_forms.h"
#include "engine_fixture.h"
#include "sr_project.h"

static sr_work *w2;

static sr_model *ip_with(double p_max) {
  sr_limits lim;
  sr_limits_default(&lim);
  lim.p_max = p_max;
  return model_with_or_exit("ip", &lim);
}

static void po_by_hand(void) {
  point_out_t o = {0}, c = {0};
  double u1[2] = {1, 1}, u2[2] = {2, 2}, u3[2] = {3, 3}, u4[2] = {4, 4};
  CHECK(!sre_po_push(&o, 0, 0.0, 1.0, u1, u2, 0, 1), "push");
  CHECK(!sre_po_push(&o, 0, 0.5, 2.0, u3, u4, 2, 3), "push"); /* meets [0, 1]: merged */
  CHECK(!sre_po_push(&o, 0, 3.0, 4.0, u3, u4, 4, 5), "push");
  CHECK(o.X[0].n == 2 && o.X[0].v[0].lo == 0.0 && o.X[0].v[0].hi == 2.0, "merged: %d pieces",
        o.X[0].n);
  /* the merged piece keeps [0, 1]'s lower end and [0.5, 2]'s upper end */
  CHECK(o.eu[0][0] == 1 && o.eu[0][2] == 4 && o.ej[0][0] == 0 && o.ej[0][1] == 3, "end controls");
  CHECK(o.eu[0][4] == 3 && o.eu[0][6] == 4 && o.ej[0][2] == 4 && o.ej[0][3] == 5, "second piece");
  o.wit = (witness_t){.u = {7, 8}, .j = 1, .ok = 1};
  CHECK(!sre_po_copy(&o, &c), "copy");
  CHECK(c.X[0].n == 2 && c.X[1].n == 0 && c.wit.ok && c.wit.u[1] == 8 &&
            !memcmp(c.eu[0], o.eu[0], sizeof(double) * 8) &&
            !memcmp(c.ej[0], o.ej[0], sizeof(int) * 4),
        "copy differs");
  sre_po_free(&o);
  sre_po_free(&c);
}

int main(void) {
  po_by_hand();
  sr_model *models[2] = {ip_with(0.0), ip_with(0.2)};
  CHECK(!sr_work_create(models[0], &w2), "%s", sr_errmsg());
  for (int path = 0; path < 2; ++path)
    for (int mi = 0; mi < 2; ++mi) {
      sr_model *m = models[mi];
      double pm = mi ? 0.2 : 0.0;
      sr_region_opts o;
      sr_region_opts_default(&o);
      o.path = path;
      fixture_t F;
      CHECK(!fixture_open(&F, m, &o, 2, 0.5, 0.6, 21, 9, 1e-9), "%s", sr_errmsg());
      ivset T = {0};
      sr_ivs_push(&T, 0.3, 0.4);
      CHECK(!sre_se_target(&F.E, &T), "%s", sr_errmsg());
      for (size_t i = 0; i < F.E.N; ++i) {
        double s = F.s[i];
        fixture_at(&F, i);
        sre_state_t g = sre_grid_state(&F.E, i);
        point_out_t po = {0};
        po.wit.ok = 0;
        long ep = F.wk.endpoints;
        CHECK(!sre_project(&F.wk, &g, &T, 0, NULL, &po, &po.wit, 1), "%s", sr_errmsg());
        CHECK(!sre_project(&F.wk, &g, &T, 1, NULL, &po, NULL, 1), "%s", sr_errmsg());
        double xlo = ip_x_landing(s, 0.0, 0.4, 0.01, 1.5),
               xhi = ip_x_landing(s, pm, 0.3, 0.01, 1.5);
        CHECK(po.X[0].n == 1 && fabs(po.X[0].v[0].lo - xlo) < 1e-8 &&
                  fabs(po.X[0].v[0].hi - xhi) < 1e-8,
              "path %d p_max %g s %g: x [%.12g, %.12g], closed form [%.12g, %.12g]", path, pm, s,
              po.X[0].n ? po.X[0].v[0].lo : NAN, po.X[0].n ? po.X[0].v[0].hi : NAN, xlo, xhi);
        CHECK(po.X[1].n == 1 && fabs(po.X[1].v[0].lo) < 1e-9 && fabs(po.X[1].v[0].hi - pm) < 1e-9,
              "p [%.12g, %.12g], want [0, %g]", po.X[1].n ? po.X[1].v[0].lo : NAN,
              po.X[1].n ? po.X[1].v[0].hi : NAN, pm);
        int conf = fixture_ends_land(m, w2, s, &po, &T);
        CHECK(conf, "the witness and the ends' controls land in T at s %g", s);
        CHECK(F.wk.endpoints - ep == 4 && F.wk.unconfirmed == 0,
              "ends counted: %ld, unconfirmed %ld", F.wk.endpoints - ep, F.wk.unconfirmed);

        /* a target with a gap narrower (in x) than the scan's spacing, no push-off: two
         * pieces of x, though neighbouring scan lines meet both */
        if (mi == 0) {
          ivset G = {0};
          sr_ivs_push(&G, 0.3, 0.345);
          sr_ivs_push(&G, 0.355, 0.4);
          CHECK(!sre_se_target(&F.E, &G), "%s", sr_errmsg());
          CHECK(!sre_project(&F.wk, &g, &G, 0, NULL, &po, NULL, 0), "%s", sr_errmsg());
          double want[4] = {xlo, ip_x_landing(s, 0.0, 0.355, 0.01, 1.5),
                            ip_x_landing(s, 0.0, 0.345, 0.01, 1.5), xhi};
          CHECK(want[2] - want[1] < 0.5 * (g.box[1] - g.box[0]) / (F.E.M0 - 1.0),
                "the gap is narrower than the scan's spacing");
          int two = po.X[0].n == 2;
          for (int k = 0; k < 2 && two; ++k)
            two = fabs(po.X[0].v[k].lo - want[2 * k]) < 1e-8 &&
                  fabs(po.X[0].v[k].hi - want[2 * k + 1]) < 1e-8;
          CHECK(two, "gap: %d pieces at s %g", po.X[0].n, s);
          sr_ivs_free(&G);
        }
        sre_po_free(&po);
      }

      /* a line solve: p held at 0.1 (p_max 0.2), one sample across it; x from the closed form */
      if (mi == 1) {
        double fixed[2] = {0.1, 0.1};
        fixture_t L;
        o.scan[1] = 1;
        CHECK(!fixture_open(&L, m, &o, 2, 0.5, 0.6, 21, 1, 1e-9), "%s", sr_errmsg());
        L.E.fixed_c = 1;
        L.E.fixed = fixed;
        long ev = 0, ep = 0, un = 0;
        sre_pass_t scan = {.state = sre_scan_state, .scan_model = 1};
        CHECK(!sre_run_grid(&L.E, &scan, &ev, &ep, &un), "%s", sr_errmsg());
        CHECK(!sre_se_target(&L.E, &T), "%s", sr_errmsg());
        for (size_t i = 0; i < 2; ++i) {
          fixture_at(&L, i);
          sre_state_t g = sre_grid_state(&L.E, i);
          ivset X = {0};
          CHECK(!sre_project_line(&L.wk, &g, &T, 0, &X), "%s", sr_errmsg());
          double lo = ip_x_landing(L.s[i], 0.1, 0.4, 0.01, 1.5);
          double hi = ip_x_landing(L.s[i], 0.1, 0.3, 0.01, 1.5);
          CHECK(X.n == 1 && fabs(X.v[0].lo - lo) < 1e-8 && fabs(X.v[0].hi - hi) < 1e-8,
                "line: [%.12g, %.12g] vs [%.12g, %.12g]", X.n ? X.v[0].lo : NAN,
                X.n ? X.v[0].hi : NAN, lo, hi);
          sr_ivs_free(&X);
        }
        fixture_close(&L);
        o.scan[1] = 9;
      }
      sr_ivs_free(&T);
      fixture_close(&F);
    }
  sr_work_free(w2);
  sr_model_free(models[0]);
  sr_model_free(models[1]);
  DONE();
}
