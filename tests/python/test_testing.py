"""stepreach.testing: the step-map and region assertions against the closed forms (the IP's
eq. 5 and analytic_regions, the LIP's orbital energy), and their reports for deliberately wrong
closed forms."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import stepreach
from stepreach import analytic, analytic_regions as AR
from stepreach import testing as T

LIM = dict(p_max=0.25, t_min=0.5)  # the paper's Fig. 3


def off_by(fn, delta):
    """``fn`` with its result moved by ``delta`` (a deliberately wrong closed form)."""
    return lambda *a: fn(*a) + delta


# ---------------------------------------------------------------- step maps
def test_ip_closed_form_matches_on_drawn_points():
    rep = T.assert_step_map_matches(stepreach.IP(), analytic.step_map, examples=60, atol=1e-10)
    assert rep.compared >= 10 and rep.worst < 1e-10
    assert rep.ok and len(rep.rows) == 60


def test_map_off_by_1e6_fails_with_a_table_of_the_worst_points():
    ip = stepreach.IP()
    with pytest.raises(T.StepMapMismatch) as info:
        T.assert_step_map_matches(ip, off_by(analytic.step_map, 1e-6), examples=40)
    rep = info.value.report
    msg = str(info.value)
    assert isinstance(info.value, AssertionError)
    assert len(rep.failures) == rep.compared > 0
    worst = rep.failures[0]
    assert worst.kind == "compared" and worst.quantity == "theta1"
    assert abs(worst.difference - 1e-6) < 1e-9
    assert worst.claimed["theta1"] - worst.numeric["theta1"] == pytest.approx(1e-6, abs=1e-9)
    # the table: a header of the model's names, the worst point's state and controls as given
    assert "points off (atol 1e-08" in msg and "worst points:" in msg
    assert "theta0" in msg and "x_st" in msg and "numeric step" in msg
    assert repr(worst.state[0]) in msg and repr(worst.controls[0]) in msg
    assert "1e-06" in msg and "viable" in msg


def test_explicit_points_dict_or_sequence_and_broadcast():
    ip = stepreach.IP()
    th = np.linspace(0.2, 0.9, 8)
    a = T.assert_step_map_matches(ip, analytic.step_map, {"theta0": th, "x_st": 0.4, "p": 0.05})
    b = T.assert_step_map_matches(ip, analytic.step_map, (th, 0.4, 0.05))
    assert a.compared == b.compared == 8 and a.worst == b.worst < 1e-10


def test_outputs_are_compared_too():
    ip = stepreach.IP()
    th, x, p = np.linspace(0.2, 0.9, 8), 0.4, 0.05

    def with_rate_minus(theta0, x_st, p, wrong=0.0):
        alpha = analytic.step_angle(x_st)
        return analytic.step_map(theta0, x_st, p), {
            "rate_minus": analytic.rate_minus(theta0, alpha) + wrong
        }

    rep = T.assert_step_map_matches(ip, with_rate_minus, (th, x, p))
    assert rep.worst < 1e-10
    with pytest.raises(T.StepMapMismatch, match="rate_minus") as info:
        T.assert_step_map_matches(ip, lambda *a: with_rate_minus(*a, wrong=1e-7), (th, x, p))
    assert info.value.report.failures[0].quantity == "rate_minus"


def test_lip_closed_form_dict_with_viable_claim():
    lip = stepreach.LIP()
    rep = T.assert_step_map_matches(lip, analytic.lip_step, examples=60)
    assert rep.compared > 5 and rep.worst < 1e-9
    # lip_step's "viable" claim agrees with the numeric step's everywhere but the borderline
    assert not rep.nonviable
    with pytest.raises(T.StepMapMismatch, match="x_T"):
        T.assert_step_map_matches(
            lip,
            lambda v0, X, T_: {
                **analytic.lip_step(v0, X, T_),
                "x_T": analytic.lip_step(v0, X, T_)["x_T"] * (1 + 1e-6),
            },
            examples=30,
        )


def test_nonviable_steps_report_fail_or_compare():
    ip = stepreach.IP(**LIM)  # analytic.step_map ignores the limits: p = 0.3 > p_max
    pts = (np.array([0.4, 0.5, 0.6]), 0.7, np.array([0.1, 0.3, 0.3]))
    rep = T.assert_step_map_matches(ip, analytic.step_map, pts)  # nonviable="report"
    assert rep.compared == 1 and len(rep.nonviable) == 2
    assert {r.failure for r in rep.nonviable} == {"push_off"}
    assert {r.margin_name for r in rep.nonviable} == {"push_off_max"}
    assert all(r.margin == pytest.approx(-0.05) for r in rep.nonviable)
    with pytest.raises(T.StepMapMismatch) as info:
        T.assert_step_map_matches(ip, analytic.step_map, pts, nonviable="fail")
    msg = str(info.value)
    assert "2 of 3 points off" in msg and "fails push_off, push_off_max = -0.05" in msg
    # "compare": the numeric step's value beyond the limit is compared too (it is the map's)
    rep = T.assert_step_map_matches(ip, analytic.step_map, pts, nonviable="compare")
    assert rep.compared == 3 and rep.worst < 1e-10


def test_a_map_that_gives_no_step_where_the_numeric_one_is_viable_fails():
    ip = stepreach.IP()
    pts = (np.array([0.3, 0.5]), 0.4, 0.05)
    none_at_05 = lambda th, x, p: np.where(th > 0.4, np.nan, analytic.step_map(th, x, p))
    with pytest.raises(T.StepMapMismatch) as info:
        T.assert_step_map_matches(ip, none_at_05, pts)
    bad = info.value.report.failures
    assert len(bad) == 1 and bad[0].kind == "no claim" and bad[0].state == (0.5,)


def test_borderline_viability_does_not_fail_but_a_box_bound_does():
    ip = stepreach.IP()

    def just_reaching(theta0, x_st, theta1=1e-7):  # the push-off of eq. 5 for this theta1
        a = analytic.step_angle(x_st)
        h, rm = 2 * np.sin(a / 2), analytic.rate_minus(theta0, a)
        return (np.sqrt(theta1**2 + h**2) - rm * np.cos(2 * a)) / np.sin(2 * a)

    # numerically it just reaches mid-stance (fall_back margin theta1^2 ~ 5e-14), the map
    # below says it does not
    pts = (np.array([0.2, 0.5]), np.array([0.8, 0.4]), np.array([just_reaching(0.2, 0.8), 0.0]))
    strict = lambda th, x, pp: np.where(
        analytic.step_map(th, x, pp) < 1e-6, np.nan, analytic.step_map(th, x, pp)
    )
    rep = T.assert_step_map_matches(ip, strict, pts)
    row = next(r for r in rep.rows if r.state == (0.2,))
    assert row.kind == "borderline" and row.margin_name == "fall_back"
    assert 0 < row.margin <= 1e-12 and row.ok
    with pytest.raises(T.StepMapMismatch, match="no claim"):
        T.assert_step_map_matches(ip, strict, pts, margin_tol=0.0)
    # the other way round: eq. 5 reaches (theta1 = 1e-7), the numeric step falls back by a
    # margin of ~-1.5e-13; with nonviable="fail" that is borderline too
    near = (0.3, 0.8, just_reaching(0.3, 0.8))
    rep = T.assert_step_map_matches(ip, analytic.step_map, near, nonviable="fail")
    assert rep.rows[0].kind == "borderline" and rep.rows[0].failure == "fall_back"
    with pytest.raises(T.StepMapMismatch, match="fails fall_back"):
        T.assert_step_map_matches(ip, analytic.step_map, near, nonviable="fail", margin_tol=0.0)
    # p = 0 puts push_off_min at 0: that is no close call, a map without a step there fails
    no_zero = lambda th, x, pp: np.where(pp == 0, np.nan, analytic.step_map(th, x, pp))
    with pytest.raises(T.StepMapMismatch) as info:
        T.assert_step_map_matches(ip, no_zero, (0.5, 0.4, 0.0))
    (bad,) = info.value.report.failures
    assert bad.kind == "no claim" and bad.controls == (0.4, 0.0)
    assert bad.margins["push_off_min"] == 0.0 and bad.margin_name != "push_off_min"


def test_lip_fall_back_extension_compared():
    lip = stepreach.LIP()
    v0, X, T_ = np.full(5, 0.3), np.linspace(0.5, 0.9, 5), 0.2  # energy < 0: it falls back
    ref = analytic.lip_step(v0, X, T_)
    assert not ref["viable"].any() and (ref["placement"] > 0).all()
    ext = lambda v0, X, T_: {"v1": analytic.lip_step(v0, X, T_)["v1"]}  # no viable claim
    rep = T.assert_step_map_matches(lip, ext, (v0, X, T_), nonviable="compare")
    assert rep.compared == 5 and rep.worst < 1e-9
    assert {r.failure for r in rep.rows} == {"fall_back"}
    with pytest.raises(T.StepMapMismatch):
        T.assert_step_map_matches(
            lip, lambda *a: {"v1": ext(*a)["v1"] * 1.001}, (v0, X, T_), nonviable="compare"
        )


def test_rtol_and_atol():
    ip = stepreach.IP()
    pts = (np.linspace(0.3, 0.9, 5), 0.4, 0.05)
    scaled = lambda *a: analytic.step_map(*a) * (1 + 1e-7)
    with pytest.raises(T.StepMapMismatch):
        T.assert_step_map_matches(ip, scaled, pts)
    T.assert_step_map_matches(ip, scaled, pts, rtol=2e-7)
    T.assert_step_map_matches(ip, scaled, pts, atol=1e-6)


def test_bad_arguments_are_named():
    ip = stepreach.IP()
    with pytest.raises(stepreach.InvalidArgument, match="missing \\['p'\\]"):
        T.assert_step_map_matches(ip, analytic.step_map, {"theta0": 0.3, "x_st": 0.4})
    with pytest.raises(stepreach.InvalidArgument, match="nonviable"):
        T.assert_step_map_matches(ip, analytic.step_map, (0.3, 0.4, 0.1), nonviable="skip")
    with pytest.raises(stepreach.InvalidArgument, match="atol"):
        T.assert_step_map_matches(ip, analytic.step_map, (0.3, 0.4, 0.1), atol=-1)
    with pytest.raises(stepreach.InvalidArgument, match="theta1"):
        T.assert_step_map_matches(ip, lambda *a: {"x": 1.0}, (0.3, 0.4, 0.1))
    with pytest.raises(stepreach.InvalidArgument, match=r"shape \(2,\) for 2 points"):
        T.assert_step_map_matches(ip, lambda *a: {"theta1": [0.1, 0.2, 0.3]}, (0.3, 0.4, [0, 0.1]))
    with pytest.raises(stepreach.InvalidArgument, match="tol"):
        T.set_default_tol(0)


@settings(max_examples=20, deadline=None)
@given(st.data())
def test_strategies_stay_in_the_states_and_the_control_box(data):
    ip = stepreach.IP(**LIM)
    s = data.draw(T.states(ip))
    assert 1e-3 <= s <= 1.0
    u = data.draw(T.controls(ip, s))
    lo, hi = ip.control_bounds(np.array([s]))
    a, b = sorted((lo[0, 0], hi[0, 0]))  # an empty box (no viable step) is turned round
    assert a <= u[0] <= b and 0.0 <= u[1] <= 0.25
    pt = data.draw(T.steps(stepreach.LIP(), lo=0.1, hi=0.5))
    assert len(pt) == 3 and 0.1 <= pt[0] <= 0.5


def test_draws_are_reproducible_by_seed():
    ip = stepreach.IP()
    a = T.step_map_differences(ip, analytic.step_map, examples=10, seed=3)
    b = T.step_map_differences(ip, analytic.step_map, examples=10, seed=3)
    assert [r.state + r.controls for r in a.rows] == [r.state + r.controls for r in b.rows]


def test_imports_and_works_without_pytest_and_hypothesis():
    code = textwrap.dedent("""
        import sys
        sys.modules["pytest"] = None
        sys.modules["hypothesis"] = None
        import stepreach, stepreach.testing as T
        from stepreach import analytic
        T.assert_step_map_matches(stepreach.IP(), analytic.step_map, (0.3, 0.4, 0.05))
        try:
            T.states(stepreach.IP())
        except ImportError as e:
            print(e)
        """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "need hypothesis" in out.stdout and "pip install 'stepreach[test]'" in out.stdout


def test_checks_are_recorded_while_recording():
    rec = T.start_recording()
    try:
        T.step_map_differences(stepreach.IP(), off_by(analytic.step_map, 1e-6), (0.3, 0.4, 0.05))
    finally:
        T.stop_recording(rec)
    T.step_map_differences(stepreach.IP(), analytic.step_map, (0.3, 0.4, 0.05))
    assert len(rec) == 1
    r = rec[0]
    assert r.kind == "step_map" and r.compared == 1 and r.failed == 1
    assert abs(r.worst - 1e-6) < 1e-9 and "ip" in r.subject


# ---------------------------------------------------------------- regions
@pytest.fixture(scope="module")
def fig3():
    """The IP with the paper's limits, target 0.3 (grid 30, 3 steps), and its closed form."""
    reg = stepreach.compute_regions(stepreach.IP(**LIM), 0.3, grid=30, max_steps=3, kernel=False)
    C, _ = AR.regions(0.3, max_steps=4, **LIM)
    return reg, C


def _extended(reg, n, control):
    k = ("x_st", "p").index(control)
    return lambda s: AR.extended(s, reg.C[n - 1], **LIM)[k] if s > 0 else []


def test_closed_form_regions_match_as_intervals(fig3):
    reg, C = fig3
    claimed = {
        "C": {0: 0.3, 1: C[1], 2: C[2], 4: C[4], "inf": C[4]},
        "x_st": {n: _extended(reg, n, "x_st") for n in (1, 2)},
        "p": {2: {5: AR.extended(reg.grid[5], reg.C[1], **LIM)[1]}},
    }
    rows = T.assert_regions_match(claimed, reg)
    ends = [r for r in rows if r.kind.endswith("end")]
    assert all(r.ok for r in rows) and len(ends) > 60
    assert max(abs(r.difference) for r in ends) < 1e-8
    assert {r.set for r in rows} == {"C_0", "C_1", "C_2", "C_4", "C_inf", "x_st_1", "x_st_2", "p_2"}


def test_an_end_moved_by_10_tol_is_reported_end_by_end(fig3):
    reg, C = fig3
    tol = 1e-8
    lo, hi = C[1][0]
    with pytest.raises(T.RegionMismatch) as info:
        T.assert_regions_match({"C": {1: [(lo, hi + 10 * tol)]}}, reg, tol)
    bad = [r for r in info.value.rows if not r.ok]
    assert len(bad) == 1 and bad[0].set == "C_1" and bad[0].kind == "hi end"
    assert bad[0].difference == pytest.approx(-10 * tol, abs=1e-9)
    msg = str(info.value)
    assert "1 of 2 rows off" in msg and "C_1:\n  hi end" in msg and "difference -1e-07" in msg


def test_missing_and_extra_pieces(fig3):
    reg, C = fig3
    with pytest.raises(T.RegionMismatch) as info:  # a piece the computed C_2 lacks
        T.assert_regions_match({"C": {2: list(C[2]) + [(0.9, 0.95)]}}, reg)
    bad = [r for r in info.value.rows if not r.ok]
    assert [(r.kind, r.claimed) for r in bad] == [("missing piece", (0.9, 0.95))]
    assert "missing piece claimed [0.9, 0.95]" in str(info.value)
    with pytest.raises(T.RegionMismatch) as info:  # the claim lacks C_0's point
        T.assert_regions_match({"C": {0: []}}, reg)
    assert [r.kind for r in info.value.rows] == ["extra piece"]


def test_membership_callables_bracket_search(fig3):
    reg, C = fig3
    tol = 1e-8
    (lo1, hi1), (lo2, hi2) = C[1][0], C[2][0]
    inside = lambda lo, hi: lambda s: (s >= lo) & (s <= hi)
    rows = T.assert_regions_match({"C": {1: inside(lo1, hi1), 2: inside(lo2, hi2)}}, reg, tol)
    assert [r.kind for r in rows] == ["lo end", "hi end"] * 2
    assert max(abs(r.difference) for r in rows) <= tol
    with pytest.raises(T.RegionMismatch) as info:  # an end moved by 10 tol, either way
        T.assert_regions_match(
            {"C": {1: inside(lo1 - 10 * tol, hi1), 2: inside(lo2, hi2 - 10 * tol)}}, reg, tol
        )
    bad = [r for r in info.value.rows if not r.ok]
    assert [(r.set, r.kind) for r in bad] == [("C_1", "lo end"), ("C_2", "hi end")]
    # the bracket search places the claimed ends to tol / 64
    assert bad[0].claimed == pytest.approx(lo1 - 10 * tol, abs=tol / 32)
    assert bad[1].claimed == pytest.approx(hi2 - 10 * tol, abs=tol / 32)
    # a claimed piece in the computed gap, a computed piece not claimed, a gap in the claim
    two = lambda s: inside(lo1, hi1)(s) | inside(0.9, 0.95)(s)
    holed = lambda s: inside(lo2, hi2)(s) & ~inside(0.4, 0.5)(s)
    with pytest.raises(T.RegionMismatch) as info:
        T.assert_regions_match({"C": {1: two, 0: lambda s: s < 0, 2: holed}}, reg, tol)
    kinds = {(r.set, r.kind) for r in info.value.rows if not r.ok}
    assert kinds == {("C_1", "missing piece"), ("C_0", "extra piece"), ("C_2", "missing gap")}


def test_extended_sets_by_index_state_or_callable_and_wrong_pieces(fig3):
    reg, C = fig3
    i = 20
    X = AR.extended(reg.grid[i], reg.C[0], **LIM)[0]
    same = T.region_differences({"x_st": {1: {i: X}}}, reg)
    by_state = T.region_differences({"x_st": {1: {float(reg.grid[i]): X}}}, reg)
    assert same == by_state and all(r.ok and r.index == i for r in same)
    assert all(r.state == reg.grid[i] for r in same)
    moved = [(a, b + 1e-7) for a, b in X]
    rows = T.region_differences({"x_st": {1: {i: moved}}}, reg, 1e-8)
    bad = [r for r in rows if not r.ok]
    assert bad and all(r.kind == "hi end" and r.set == "x_st_1" for r in bad)
    with pytest.raises(T.RegionMismatch, match=r"x_st_1 at grid\[20\]"):
        T.assert_regions_match({"x_st": {1: {i: moved}}}, reg, 1e-8)
    with pytest.raises(stepreach.InvalidArgument, match="no grid state"):
        T.region_differences({"x_st": {1: {0.123456: X}}}, reg)
    with pytest.raises(stepreach.InvalidArgument, match="unknown keys"):
        T.region_differences({"X": {}}, reg)


def test_interval_groups_gaps_on_either_side():
    """Pieces and gaps one side has only, on a result made by hand (no computation)."""
    reg = stepreach.Regions(
        model="ip",
        target=np.array([[0.3, 0.3]]),
        limits={},
        tol=1e-9,
        grid=np.linspace(0, 1, 3),
        C=[np.array([[0.3, 0.3]]), np.array([[0.1, 0.4], [0.6, 0.8]])],
        C_inf=np.array([[0.1, 0.4], [0.6, 0.8]]),
        converged_at={"C": None, "x_st": None, "p": None},
        extended={"x_st": [[np.empty((0, 2))] * 3], "p": [[np.empty((0, 2))] * 3]},
        min_steps=np.array([-1, -1, -1]),
        kernel=np.empty((0, 2)),
        kernel_iterations=None,
    )
    tol = 1e-8
    kinds = lambda claimed: [(r.kind, r.ok) for r in T.region_differences(claimed, reg, tol)]
    # the claim fills the computed gap (0.4, 0.6)
    assert kinds({"C": {1: [(0.1, 0.8)]}}) == [
        ("lo end", True),
        ("extra gap", False),
        ("hi end", True),
    ]
    # the claim has a gap inside the computed piece (0.1, 0.4)
    assert kinds({"C": {1: [(0.1, 0.2), (0.25, 0.4), (0.6, 0.8)]}}) == [
        ("lo end", True),
        ("missing gap", False),
        ("hi end", True),
        ("lo end", True),
        ("hi end", True),
    ]
    # the claim lacks the second piece, or has a third one
    assert kinds({"C": {1: [(0.1, 0.4)]}}) == [
        ("lo end", True),
        ("hi end", True),
        ("extra piece", False),
    ]
    assert kinds({"C": {1: [(0.1, 0.4), (0.6, 0.8), (0.9, 0.9)]}})[-1] == ("missing piece", False)
    # the same as membership callables
    mem = lambda s: (s >= 0.1) & (s <= 0.8)
    assert ("extra gap", False) in kinds({"C": {1: mem}})
    # C_2 is not computed and C did not converge; kernel compared as a set
    with pytest.raises(stepreach.InvalidArgument, match="did not converge"):
        T.region_differences({"C": {2: []}}, reg)
    with pytest.raises(stepreach.InvalidArgument, match=r"\['x_st'\]\['inf'\].*did not converge"):
        T.region_differences({"x_st": {"inf": {0: []}}}, reg)
    with pytest.raises(stepreach.InvalidArgument, match="claimed C_1: intervals must be"):
        T.region_differences({"C": {1: [(0.1, 0.2), (0.3,)]}}, reg)
    assert kinds({"kernel": []}) == []
    assert kinds({"kernel": [(0.2, 0.3)]}) == [("missing piece", False)]


def test_lip_stopping_regions_against_closed_form_bounds():
    lip = stepreach.LIP(t_min=0.3, x_max=0.8)
    reg = stepreach.compute_regions(lip, 0, grid=20, max_steps=3, kernel=False)
    c = analytic.lip_region_bounds(0, 3, 0.3, 0.8)
    claimed = {"C": {n: [(0.0, c[n - 1])] for n in (1, 2, 3)}}
    rows = T.assert_regions_match(claimed, reg)
    assert max(abs(r.difference) for r in rows) < 1e-8
    wrong = {"C": {2: [(0.0, c[1] * (1 + 1e-6))]}}
    with pytest.raises(T.RegionMismatch, match="C_2:\n  hi end"):
        T.assert_regions_match(wrong, reg)


def test_leg_mass_model_against_the_rescaled_ip_closed_form():
    """Any model through the same interface: the leg-mass IP with the mirror law is the IP
    with time scaled by omega (docs/models.md), so its step map is omega * eq. 5 at
    (theta0 / omega, x_st, omega p)."""
    lm = stepreach.LegMass(mass_ratio=0.2)
    w = analytic.legmass_omega(0.2, lm.b)
    scaled = lambda theta0, x_st, p: w * analytic.step_map(theta0 / w, x_st, w * p)
    rep = T.assert_step_map_matches(lm, scaled, examples=40)
    assert rep.compared > 5 and rep.worst < 1e-9
    with pytest.raises(T.StepMapMismatch, match="torque_1 = inf"):  # its own margins
        T.assert_step_map_matches(lm, off_by(scaled, 1e-6), examples=10)


def test_a_generic_model_by_name():
    lip = stepreach.Model("lip")
    assert lip.control_names == ("X", "T")
    rep = T.assert_step_map_matches(lip, analytic.lip_step, examples=20)
    assert rep.compared > 0 and rep.worst < 1e-9


def test_a_membership_callable_must_return_bools(fig3):
    reg, _ = fig3
    with pytest.raises(stepreach.InvalidArgument, match="membership callable must return bools"):
        T.region_differences({"C": {1: lambda s: 0.5 * s}}, reg)
