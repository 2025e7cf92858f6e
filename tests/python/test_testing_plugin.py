"""The stepreach pytest plugin (entry point pytest11 "stepreach"), run in inner pytest sessions
by pytester: fixtures, --stepreach-tol, the stepreach_slow marker, the summary and the report
of a failing assertion."""

from importlib.metadata import entry_points

import pytest

import stepreach
from stepreach import testing as T

CLOSED_FORM_TESTS = """
    import numpy as np
    from stepreach import analytic
    from stepreach.testing import assert_step_map_matches

    PTS = (np.linspace(0.3, 0.9, 7), 0.5, 0.05)

    def test_closed_form(ip_model):
        assert_step_map_matches(ip_model, analytic.step_map, PTS)

    def test_off_by_1e6(ip_model):
        assert_step_map_matches(ip_model, lambda *a: analytic.step_map(*a) + 1e-6, PTS)
"""


def test_registered_as_the_stepreach_pytest11_entry_point():
    eps = [e for e in entry_points(group="pytest11") if e.name == "stepreach"]
    assert [e.value for e in eps] == ["stepreach.testing.pytest_plugin"]


def test_fixtures_give_the_built_in_models(pytester):
    pytester.makepyfile("""
        import stepreach

        def test_models(ip_model, ip_paper_model, lip_model, legmass_model, stepreach_tol):
            assert ip_model == stepreach.IP()
            assert ip_paper_model == stepreach.IP(p_max=0.25, t_min=0.5)
            assert lip_model == stepreach.LIP()
            assert legmass_model == stepreach.LegMass(mass_ratio=0.3)
            assert stepreach_tol == 1e-8
    """)
    res = pytester.runpytest("-p", "no:cacheprovider")
    res.assert_outcomes(passed=1)


def test_a_failing_assertion_reports_its_table_and_the_summary_counts_it(pytester):
    pytester.makepyfile(CLOSED_FORM_TESTS)
    res = pytester.runpytest("-p", "no:cacheprovider")
    res.assert_outcomes(passed=1, failed=1)
    out = res.stdout.str()
    # the assertion's report in the failure
    res.stdout.fnmatch_lines(
        [
            "*StepMapMismatch: step map * against <stepreach model 'ip' "
            "p_max=inf*: 7 of 7 points off (atol 1e-08, rtol 0)*",
            "*worst points:*",
            "*theta0*x_st*p*quantity*numeric step*",
        ]
    )
    assert "1e-06" in out
    # the summary: both checks, 14 points compared, the worst difference 1e-06
    res.stdout.fnmatch_lines(
        [
            "*= stepreach =*",
            "stepreach: default tol 1e-08",
            "stepreach: 2 step-map checks, 14 points compared, 7 off, worst |difference| 1e-06",
            "stepreach:   stepreach.analytic.step_map vs <stepreach model 'ip'*"
            ": 1 check, 7 compared, 0 off, worst *e-1*",
        ]
    )


def test_stepreach_tol_option_sets_the_default_tolerance(pytester):
    pytester.makepyfile(
        CLOSED_FORM_TESTS
        + """
    def test_tol(stepreach_tol):
        assert stepreach_tol == 1e-5
    """
    )
    res = pytester.runpytest("-p", "no:cacheprovider", "--stepreach-tol", "1e-5")
    res.assert_outcomes(passed=3)  # 1e-6 off is within 1e-5
    res.stdout.fnmatch_lines(["stepreach: default tol 1e-05"])
    # the outer session's default is back
    assert T.default_tol() == T.DEFAULT_TOL


@pytest.mark.parametrize("bad", ["-1", "x"])
def test_bad_stepreach_tol_is_a_usage_error(pytester, bad):
    pytester.makepyfile("def test_x():\n    pass\n")
    res = pytester.runpytest("-p", "no:cacheprovider", f"--stepreach-tol={bad}")
    assert res.ret == pytest.ExitCode.USAGE_ERROR
    assert "--stepreach-tol must be a number > 0 and finite" in res.stderr.str()


def test_region_assertion_report_and_summary(pytester):
    pytester.makepyfile("""
        import pytest
        import stepreach
        from stepreach import analytic
        from stepreach.testing import assert_regions_match

        @pytest.fixture(scope="module")
        def lip_regions():
            return stepreach.compute_regions(stepreach.LIP(t_min=0.3, x_max=0.8), 0, grid=10,
                                             max_steps=2, kernel=False)

        @pytest.mark.stepreach_slow
        def test_c1(lip_regions):
            c = analytic.lip_region_bounds(0, 2, 0.3, 0.8)
            assert_regions_match({"C": {1: (0.0, c[0]), 2: (0.0, c[1])}}, lip_regions)

        def test_moved(lip_regions, stepreach_tol):
            c = analytic.lip_region_bounds(0, 1, 0.3, 0.8)
            assert_regions_match({"C": {1: (0.0, c[0] + 10 * stepreach_tol)}}, lip_regions)
    """)
    res = pytester.runpytest("-p", "no:cacheprovider", "--strict-markers")
    res.assert_outcomes(passed=1, failed=1)
    res.stdout.fnmatch_lines(
        [
            "*RegionMismatch: claimed regions differ from the computed ones:"
            " 1 of 2 rows off by more than tol = 1e-08*",
            "*C_1:",
            "*hi end*difference -1e-07",
        ]
    )
    res.stdout.fnmatch_lines(
        [
            "stepreach: 2 region checks, 6 ends compared, 1 off, worst |difference| 1e-07",
            "stepreach:   claimed regions vs regions of <stepreach model "
            "'lip' p_max=inf, t_min=0.3*: 2 checks*",
        ]
    )
    # the marker is registered (--strict-markers passed) and --stepreach-skip-slow skips it
    res = pytester.runpytest(
        "-p", "no:cacheprovider", "--strict-markers", "--stepreach-skip-slow", "-rs"
    )
    res.assert_outcomes(skipped=1, failed=1)
    res.stdout.fnmatch_lines(["*stepreach_slow (--stepreach-skip-slow)*"])


def test_no_summary_without_checks_and_plugin_can_be_disabled(pytester):
    pytester.makepyfile("def test_x():\n    pass\n")
    res = pytester.runpytest("-p", "no:cacheprovider")
    res.assert_outcomes(passed=1)
    assert "= stepreach =" not in res.stdout.str() and "stepreach:" not in res.stdout.str()
    pytester.makepyfile(test_fixture="def test_y(ip_model):\n    pass\n")
    res = pytester.runpytest("-p", "no:cacheprovider", "-p", "no:stepreach", "test_fixture.py")
    res.assert_outcomes(errors=1)
    res.stdout.fnmatch_lines(["*fixture 'ip_model' not found*"])


def test_inner_session_checks_stay_out_of_the_outer_record(pytester):
    rec = T.start_recording()
    try:
        pytester.makepyfile(CLOSED_FORM_TESTS)
        pytester.runpytest("-p", "no:cacheprovider").assert_outcomes(passed=1, failed=1)
        T.step_map_differences(stepreach.IP(), stepreach.analytic.step_map, (0.3, 0.5, 0.05))
    finally:
        T.stop_recording(rec)
    assert len(rec) == 1 and rec[0].points == 1
