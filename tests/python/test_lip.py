"""The LIP through the same model interface: the CVODE step map against the orbital-energy
closed form, and its regions against the closed-form region bounds (stopping and walking)."""

import math

import numpy as np
import pytest

import stepreach as sr
from stepreach import analytic


def test_step_map_matches_closed_form_on_10000_viable_pairs():
    rng = np.random.default_rng(7)
    n = 40_000
    v0 = rng.uniform(0.02, 1.5, n)
    X = rng.uniform(0.0, 1.8, n)
    T = rng.uniform(0.01, 2.0, n)
    ref = analytic.lip_step(v0, X, T)
    # clearly viable: away from the placement and fall-back boundaries
    ok = ref["viable"] & (ref["placement"] > 1e-6) & (ref["energy"] > 1e-6)
    v0, X, T = v0[ok][:10_000], X[ok][:10_000], T[ok][:10_000]
    assert v0.size == 10_000
    r = sr.LIP().step(v0, X, T, threads=2)
    ref = analytic.lip_step(v0, X, T)
    assert r.viable.all()
    err = np.max(np.abs(r.v1 - ref["v1"]))
    err_x = np.max(np.abs(r.x_T - ref["x_T"]) / np.maximum(1.0, np.abs(ref["x_T"])))
    print(f"\n10000 viable LIP pairs: max|dv1| = {err:.2e}, max rel|dx_T| = {err_x:.2e}")
    assert err < 1e-9
    assert err_x < 1e-9


def test_failures_and_continuous_extension():
    lip = sr.LIP()
    rng = np.random.default_rng(8)
    v0, X, T = (
        rng.uniform(0.05, 1.0, 3000),
        rng.uniform(0.0, 1.8, 3000),
        rng.uniform(0.01, 2.0, 3000),
    )
    ref = analytic.lip_step(v0, X, T)
    far = (np.abs(ref["placement"]) > 1e-6) & (np.abs(ref["energy"]) > 1e-6)
    r = lip.step(v0[far], X[far], T[far])
    assert np.array_equal(r.viable, ref["viable"][far])
    fell = ref["energy"][far] < 0
    placed = ref["placement"][far] > 0
    assert set(r.failure[fell & placed]) <= {"fall_back"}
    assert set(r.failure[~placed]) <= {"placement"}
    # the signed extension is the closed form's on both sides of the fall-back boundary
    assert np.max(np.abs(r.v1[placed] - ref["v1"][far][placed])) < 1e-8


def test_limits_are_enforced():
    lip = sr.LIP(t_min=0.4, x_max=0.7, x_min=0.1)
    r = lip.step([0.5, 0.5, 0.5, 0.5], [0.6, 0.75, 0.05, 0.6], [0.5, 0.5, 0.5, 0.3])
    assert list(r.failure) == ["none", "step_length", "step_length", "step_time"]
    lo, hi = lip.control_bounds(np.array([0.5]))
    assert lo[0, 1] == pytest.approx(0.4) and hi[0, 1] == pytest.approx(math.asinh(0.7 / 0.5))


@pytest.mark.parametrize("t_min,x_max", [(0.3, 0.8), (0.1, 0.5), (0.6, 1.2)])
def test_stopping_regions_match_closed_form(t_min, x_max):
    """1-step stopping region v0 <= x_max e^{-t_min} (Koolen et al. 2012, d_1; the step time
    counted from mid-stance), and C_2..C_4 against the closed-form recursion."""
    lip = sr.LIP(t_min=t_min, x_max=x_max)
    K = 8  # a coarse grid: later boundaries move within one grid cell (a case that once
    # stalled the refinement at a point SLSQP left short of the optimum)
    R = sr.compute_regions(
        lip, 0.0, grid=20, max_steps=K, state=(0.0, 3.0), kernel=False, threads=2
    )
    ref = analytic.lip_region_bounds(0.0, K, t_min, x_max)
    assert ref[0] == pytest.approx(x_max * math.exp(-t_min), rel=1e-15)
    for n in range(1, R.nsteps + 1):
        C = R.C[n]
        assert C[0, 0] <= 1e-9, C  # reaches down to standing
        hi = C[-1, 1]
        expect = min(ref[n - 1], 3.0)
        print(f"t_min {t_min} x_max {x_max} n {n}: hi {hi:.12f} closed form {expect:.12f}")
        assert abs(hi - expect) < 1e-8
        # no interior gap wider than the tolerance
        if len(C) > 1:
            assert np.max(C[1:, 0] - C[:-1, 1]) < 1e-9
    for n in range(1, R.nsteps + 1):  # nesting
        assert (
            R.C[n][0, 0] <= R.C[n - 1][0, 0] + 1e-12 and R.C[n][-1, 1] >= R.C[n - 1][-1, 1] - 1e-12
        )


def test_walking_target_regions_match_closed_form():
    t_min, x_max, v_t = 0.4, 0.9, 0.5
    lip = sr.LIP(t_min=t_min, x_max=x_max)
    # from rest (v0 = 0) the LIP cannot move, and the lower boundary of C_n is the open end 0+,
    # reached only with ever longer step times: the state interval starts just above it
    R = sr.compute_regions(
        lip, v_t, grid=40, max_steps=3, state=(0.02, 2.0), kernel=False, threads=2
    )
    ref = analytic.lip_region_bounds(v_t, 3, t_min, x_max)
    for n in range(1, R.nsteps + 1):
        assert R.C[n].shape == (1, 2) and R.C[n][0, 0] == 0.02
        assert abs(R.C[n][-1, 1] - ref[n - 1]) < 1e-8, (n, R.C[n], ref)


@pytest.mark.parametrize("path", ["auto", "generic"])
def test_walking_target_lower_end_reaches_rest_on_both_paths(path):
    """Every v0 > 0 reaches the target 0.2 with a long enough step time (x(T) = v0 sinh T <=
    x_max, v1 = v0 cosh T with the foot placed at the hip), so C_1 reaches down to 0: its lower
    end is refined by probes that halve towards the grid state 0, and where the refinement
    stalls they go on alone (docs/regions.md, "A refinement that stalls"), on the generic path
    from the previous probe's witness, beyond the 6 probes that a scan each would cost."""
    lip = sr.LIP(t_min=0.3, x_max=0.8)
    R = sr.compute_regions(
        lip, 0.2, grid=8, state=(0.0, 1.0), max_steps=1, path=path, kernel=False, progress=False
    )
    assert R.C[1][0, 0] <= 1e-8, R.C[1]
    assert R.stats["unconfirmed"] == 0


def test_edge_cases_are_consistent():
    lip = sr.LIP()
    r = lip.step(0.0, 0.0, 1.0)  # foot exactly under the hip: not ahead of it
    assert r.failure == "placement" and r.margins["placement"] < 0
    r = sr.LIP(x_max=1.0, horizon=0.5).step(0.5, 0.9, 0.3)  # horizon before mid-stance
    assert not r.viable and r.v1 < 0
    with pytest.raises(ValueError, match="t_min"):
        sr.LIP(t_min=200.0)


def test_trajectory_is_the_steps_integration_and_keeps_the_orbital_energy():
    """LIP.trajectory: phase 0 ends at the switch time T, phase 1 at the next mid-stance with
    step()'s v1, and x'^2 - x^2 is constant in each stance (x'' = x)."""
    lip = sr.LIP()
    v0, X, T = 0.5, 0.6, 0.5
    tr = lip.trajectory(v0, X, T)
    r = lip.step(v0, X, T)
    t, y, ph = tr["t"], tr["y"], tr["phase"]
    assert set(ph.tolist()) == {0, 1}
    assert t[ph == 0][-1] == pytest.approx(T, abs=1e-12)
    assert abs(y[-1, 0]) < 1e-12 and y[-1, 1] == pytest.approx(float(r.v1), abs=1e-14)
    assert t[-1] == pytest.approx(T + float(r.outputs["t_2"]), abs=1e-12)
    for k in (0, 1):
        e = y[ph == k, 1] ** 2 - y[ph == k, 0] ** 2
        assert np.ptp(e) < 1e-11, (k, np.ptp(e))
