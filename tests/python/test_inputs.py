"""Inputs and messages: complex and bool inputs are refused (not cast), huge ints get
the usual range message (no OverflowError), errors name the parameter and report the value the
user gave, controls() takes a state interval like regions(), a mis-shaped `fixed` gets a clear
message. The property-based tests (hypothesis) are in test_inputs_fuzz.py."""

import math

import numpy as np
import pytest

import stepreach
from stepreach import IP, LIP, InvalidArgument, LegMass

ip = IP()


@pytest.mark.parametrize(
    "bad",
    [
        np.array([0.3 + 1j]),
        np.array([0.3 + 0j]),
        np.complex64(0.3),
        True,
        np.bool_(False),
        np.array([True, False]),
        [0.3, True],
        "0.3",
        ["0.3"],
        np.array(["0.3"]),
    ],
)
@pytest.mark.parametrize("where", [0, 1, 2])
def test_step_refuses_complex_bool_and_strings(bad, where):
    args = [0.3, 0.6, 0.1]
    args[where] = bad
    name = ("theta0", "x_st", "p")[where]
    with pytest.raises(InvalidArgument, match=name):
        ip.step(*args)
    with pytest.raises(InvalidArgument, match=("v0", "X", "T")[where]):
        LIP().step(*[0.3, 0.6, 0.5][:where], bad, *[0.3, 0.6, 0.5][where + 1 :])


def test_step_arrays_and_bounds_refuse_complex():
    with pytest.raises(InvalidArgument, match="q0"):
        ip.step_arrays(np.array([0.3 + 1j]), np.array([[0.6, 0.1]]))
    with pytest.raises(InvalidArgument, match="u"):
        ip.step_arrays(np.array([0.3]), np.array([[0.6, 0.1j]]))
    with pytest.raises(InvalidArgument, match="theta0"):
        ip.min_step_length(np.array([0.3 + 1j]))


@pytest.mark.parametrize(
    "call",
    [
        lambda t: ip.step(0.3, 0.6, 0.1, threads=t),
        lambda t: ip.min_step_length(0.3, threads=t),
        lambda t: stepreach.compute_regions(ip, 0.3, threads=t),
        lambda t: stepreach.controls(ip, [0.3], 0.3, threads=t),
    ],
)
@pytest.mark.parametrize("threads", [2**40, 2**31, -(2**63), 10**100, 257, 0])
def test_out_of_range_threads_get_the_range_message(call, threads):
    with pytest.raises(InvalidArgument, match=r"threads must be an int in \[1, 256\]"):
        call(threads)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(tol=10**400), "tol"),
        (dict(state=(0, 10**400)), "state"),
        (dict(scan=(10**400, 8)), "scan"),
    ],
)
def test_huge_ints_in_regions_get_range_messages(kwargs, word):
    with pytest.raises(InvalidArgument, match=word):
        stepreach.compute_regions(ip, 0.3, **kwargs)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(t_min=10**400), "t_min"),
        (dict(x_max=10**400), "x_max"),
        (dict(rtol=-(10**400)), "rtol"),
        (dict(horizon=10**309), "horizon"),
        (dict(p_max=True), "p_max"),
    ],
)
def test_huge_ints_and_bools_in_models_get_range_messages(kwargs, word):
    with pytest.raises(InvalidArgument, match=word):
        IP(**kwargs)


@pytest.mark.parametrize("target", ["abc", "0.3", 0.3 + 1j, [0.2, 0.4j], True, [(0.2, "x")]])
def test_bad_targets_name_target(target):
    with pytest.raises(InvalidArgument, match="target"):
        stepreach.compute_regions(ip, target, grid=4)
    with pytest.raises(InvalidArgument, match="target"):
        stepreach.controls(ip, [0.3], target)


def test_state_error_reports_the_users_value():
    with pytest.raises(InvalidArgument) as e:
        stepreach.compute_regions(ip, 0.3, state=(0, 50), grid=5)
    msg = str(e.value)
    assert "state=(0, 50)" in msg and "got 50" in msg and "12.5" not in msg
    with pytest.raises(InvalidArgument, match="state"):
        stepreach.compute_regions(ip, 0.3, state=(0, "x"))
    with pytest.raises(InvalidArgument, match="state"):
        stepreach.compute_regions(ip, 0.3, state=0.5)


def test_controls_takes_a_state_interval_for_targets_above_1():
    lm = LegMass(0.3)
    with pytest.raises(InvalidArgument, match=r"state interval \[0, 1\]"):
        stepreach.controls(lm, [1.05], 1.02, scan=8)
    res = stepreach.controls(lm, [1.05], 1.02, scan=8, state=(0.0, 1.5))
    assert set(res) == {"x_st", "p"} and len(res["x_st"]) == 1
    with pytest.raises(InvalidArgument, match=r"state=\(0, 50\)"):
        stepreach.controls(ip, [0.3], 0.3, state=(0, 50))


def test_controls_states_limit_names_states():
    with pytest.raises(
        InvalidArgument, match=r"states must hold 1 to 10000000 values, got 10000001"
    ):
        stepreach.controls(ip, np.zeros(10_000_001), 0.3)
    with pytest.raises(InvalidArgument, match="states"):
        stepreach.controls(ip, [], 0.3)
    with pytest.raises(InvalidArgument, match="states"):
        stepreach.controls(ip, [0.3 + 1j], 0.3)


@pytest.mark.parametrize(
    "fixed, word",
    [
        (
            {"x_st": [0.5, 0.6, 0.7]},
            r"fixed\['x_st'\] must be one value or one per state \(2 values\)",
        ),
        ({"x_st": np.ones((2, 2))}, r"fixed\['x_st'\]"),
        ({"x_st": [0.5, 1j]}, r"fixed\['x_st'\]"),
        ({"p": "a"}, r"fixed\['p'\]"),
        ({"q": 0.5}, "fixed must be a dict naming one control"),
        ({"x_st": 0.5, "p": 0.1}, "fixed must be a dict naming one control"),
        ([("x_st", 0.5)], "fixed must be a dict"),
    ],
)
def test_misshaped_fixed_gets_a_clear_message(fixed, word):
    with pytest.raises(InvalidArgument, match=word):
        stepreach.controls(ip, [0.3, 0.4], 0.3, fixed=fixed)


@pytest.mark.parametrize(
    "bad, word",
    [
        ([(0.0, math.nan)], "NaN"),
        ([(1.0, 0.0)], "lo <= hi"),
        ([[1.0]], "pairs"),
        ([(0.0, 1.0, 2.0)], "pairs"),
        ("ab", "pairs of numbers"),
        ([[None, 1.0]], "NaN"),
    ],
)
def test_interval_helpers_refuse_what_is_not_a_set_of_intervals(bad, word):
    """measure and union gave NaN for [(0, nan)] and -1 for [(1, 0)]."""
    from stepreach import intervals

    for f in (intervals.measure, intervals.union):
        with pytest.raises(InvalidArgument, match=word):
            f(bad)


def test_interval_helpers_on_good_input():
    from stepreach import intervals

    assert intervals.measure([(0.0, 1.0), (2.0, 4.5)]) == 3.5
    assert intervals.measure(np.empty((0, 2))) == 0.0 and intervals.measure([]) == 0.0
    assert intervals.union([(2.0, 3.0), (0.0, 1.0), (0.9, 1.5)]) == [(0.0, 1.5), (2.0, 3.0)]
    assert intervals.union([(0.0, 1.0), (1.1, 2.0)], tol=0.2) == [(0.0, 2.0)]
    assert intervals.union([(0.0, math.inf)]) == [(0.0, math.inf)]
    with pytest.raises(InvalidArgument, match="tol"):
        intervals.union([(0.0, 1.0)], tol=-1.0)


@pytest.mark.parametrize("n", [1e300, math.inf, math.nan, "a", -1, True, 10**12, 2.0])
def test_lip_region_bounds_needs_a_bounded_int_n(n):
    """It looped without end for n = 1e300 (and 10**12)."""
    from stepreach import analytic

    with pytest.raises(ValueError, match="n must be an int"):
        analytic.lip_region_bounds(0.1, n, 0.3, 1.0)
    assert analytic.lip_region_bounds(0.0, 2, 0.3, 1.0).shape == (2,)


def test_model_names_with_nul_are_refused():
    """The C side read 'ip\\x00garbage' as 'ip'."""
    with pytest.raises(InvalidArgument, match="name"):
        stepreach.Model("ip\x00garbage")


@pytest.mark.parametrize(
    "state, word",
    [((0.0, math.inf), "finite"), ((-1.0, 1.0), "outside"), ((0.0, 1e300), "outside")],
)
def test_sweep_checks_the_state_interval_before_running(state, word):
    """Every point failed (status 2, NaN results) and the sweep returned normally."""
    from stepreach import sweeps

    with pytest.raises(InvalidArgument, match=word):
        sweeps.sweep(
            "ip", executor="serial", progress=False, target=0.3, grid=3, max_steps=1, state=state
        )


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(limit_sets=("bogus",)), "limit_sets"),
        (dict(limit_sets="none"), "limit_sets"),
        (dict(laws="mirror"), "laws"),
    ],
)
def test_study_refuses_unknown_limit_sets(kwargs, word):
    """leg_mass refuses an unknown limit set, or a string for a tuple, naming the argument."""
    from stepreach import study

    with pytest.raises(InvalidArgument, match=word):
        study.leg_mass(mass_ratios=(0.0,), grid=3, max_steps=1, **{"laws": ("mirror",), **kwargs})


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda A, ar: A.step_time(1e-40, 1.0), "theta0 must be in"),
        (lambda A, ar: A.margins(1e-300, 0.5, 0.1), "theta0"),
        (lambda A, ar: A.rate_minus(1e200, 0.3), "theta0"),  # theta0**2 overflows
        (lambda A, ar: A.step_map("a", 0.5, 0.1), "theta0"),
        (lambda A, ar: A.lip_step(0.5, 1.0, 800.0), "T must be in"),
        (lambda A, ar: A.lip_region_bounds(0.0, 3, 800.0, 1.0), "t_min"),
        (lambda A, ar: A.lip_region_bounds(0.0, 3, 0.3, 1e300), "x_max"),
        (lambda A, ar: A.legmass_omega(1e308, 0.5), "mass_ratio"),
        (lambda A, ar: A.legmass_omega([0.1, 0.2], 0.5), "mass_ratio must be a number"),
        (lambda A, ar: ar.witness(-0.5, 0.3), "theta0"),
        (lambda A, ar: ar.extended(math.inf, 0.3), "theta0"),
        (lambda A, ar: ar.regions(0.3, max_steps=2, tol=math.nan), "tol"),
        (lambda A, ar: ar.regions(0.3, max_steps="a"), "max_steps"),
        (lambda A, ar: ar.pre(0.3, x_min=1.5, x_max=0.5), "x_min and x_max"),
        (lambda A, ar: ar.pre(0.3, state=(0,)), "state"),
        (lambda A, ar: ar.pre(0.3, state=None), "state"),
        (lambda A, ar: ar.pre(0.3, p_max="a"), "p_max"),
        (lambda A, ar: ar.pre([(0.1, 0.2, 0.3)]), "target"),
    ],
)
def test_closed_forms_refuse_what_they_cannot_compute(call, word):
    """The closed-form helpers refuse what they cannot compute with a ValueError naming the
    argument, never an inf, a NaN or numpy's and Python's own errors."""
    from stepreach import analytic, analytic_regions

    with pytest.raises(ValueError, match=word):
        call(analytic, analytic_regions)


def test_none_kernel_arrays_and_max_bytes_get_their_own_messages(tmp_path):
    """None, an array kernel and a string max_bytes each get a message of their own that names
    the argument."""
    with pytest.raises(InvalidArgument, match="theta0 must be real numbers, got a None"):
        ip.step(None, 0.5, 0.1)
    with pytest.raises(InvalidArgument, match="kernel must be True or False"):
        stepreach.compute_regions(ip, 0.3, grid=3, max_steps=1, kernel=np.array([1, 2]))
    r = stepreach.compute_regions(ip, 0.3, grid=3, max_steps=1, kernel=False, scan=(8, 8))
    r.save(tmp_path / "r.json")
    with pytest.raises(InvalidArgument, match="max_bytes"):
        stepreach.Regions.load(tmp_path / "r.json", max_bytes="a")
    assert stepreach.Regions.load(tmp_path / "r.json", max_bytes=10**6).nsteps == r.nsteps
