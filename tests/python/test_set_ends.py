"""Certificates of the ends of C_n, C_inf and the kernel (Regions.set_ends): each end's witness
against the IP's closed forms (stepreach.analytic, stepreach.analytic_regions), its bracket
(stepreach.certificates) and the re-check by CVODE's BDF method (stepreach.verify), ends
corrupted on purpose, which each check must catch, and the witnesses in files."""

import copy

import numpy as np
import pytest

import stepreach
from stepreach import analytic
from stepreach import analytic_regions as ar
from stepreach.certificates import brackets, ctol, points
from stepreach.errors import InvalidFile
from stepreach.results import Ends, SetEnds

FIG2 = {}  # the paper's Fig. 2: no limits
FIG3 = dict(p_max=0.25, t_min=0.5)
KW = dict(grid=24, max_steps=3, progress=False)


@pytest.fixture(scope="module")
def fig2():
    return stepreach.compute_regions(stepreach.IP(**FIG2), 0.3, **KW)


@pytest.fixture(scope="module")
def fig3():
    return stepreach.compute_regions(stepreach.IP(**FIG3), 0.3, **KW)


@pytest.fixture(scope="module")
def fig3_band():
    """Fig. 3's limits, the target band [0.25, 0.35]: the feasible controls of a state are a
    2-D set (for the point target 0.3 a curve)."""
    return stepreach.compute_regions(stepreach.IP(**FIG3), [[0.25, 0.35]], **KW)


def _by_closed_form(reg, lim, witness, lands_in):
    """Each witness (rows of state, x_st, p): inside the limits by the closed-form margins
    (eqs. 3, 4, 6; to the engine's ctol) and landing (eq. 5) in lands_in (to ctol)."""
    eps = ctol(reg.tol)
    s, x, p = witness.T
    mg = analytic.margins(s, x, p, **lim)
    for name, v in mg.items():
        assert np.all(v >= -eps), (name, v.min())
    th1 = analytic.step_map(s, x, p)
    iv = np.asarray(lands_in).reshape(-1, 2)
    d = np.min(np.maximum(iv[:, 0] - th1[:, None], th1[:, None] - iv[:, 1]), axis=1)
    assert np.all(d <= eps), d.max()


@pytest.mark.parametrize("which", ["fig2", "fig3"])
def test_every_end_of_C_n_and_of_the_kernel_has_a_witness_by_the_closed_form(which, request):
    """At the paper's limits: C_0's ends are the target's; every end of C_n (n >= 1) and of
    the kernel has a witness at the end itself (its state is the end), a viable step by the
    closed form landing in C_(n-1) (the kernel's: in its previous iterate, which holds the
    kernel); and the ends are those of the closed-form C_n to tol."""
    reg, lim = request.getfixturevalue(which), FIG2 if which == "fig2" else FIG3
    se = reg.set_ends
    assert isinstance(se, SetEnds) and len(se.C) == reg.nsteps + 1
    assert np.all(se.C[0].kind == "target")
    cf, _ = ar.regions(0.3, max_steps=reg.nsteps, **lim)
    for n in range(1, reg.nsteps + 1):
        e = se.C[n]
        assert e.witness.shape == (len(reg.C[n]), 2, 3) and np.all(e.kind == "witness"), n
        assert np.array_equal(e.witness[..., 0], reg.C[n])  # at the end itself
        _by_closed_form(reg, lim, e.witness.reshape(-1, 3), reg.C[n - 1])
        assert np.allclose(reg.C[n], np.asarray(cf[n]), rtol=0, atol=reg.tol), n
    k = se.kernel
    assert k.witness.shape == (len(reg.kernel), 2, 3) and np.all(k.kind == "witness")
    assert np.array_equal(k.witness[..., 0], reg.kernel)
    _by_closed_form(reg, lim, k.witness.reshape(-1, 3), se.kernel_previous)
    for a, b in reg.kernel:
        assert np.any((se.kernel_previous[:, 0] <= a) & (se.kernel_previous[:, 1] >= b))


@pytest.mark.parametrize("which", ["fig2", "fig3", "fig3_band"])
def test_every_bracket_of_the_sets_holds_by_the_model_and_by_bdf(which, request):
    """A bracket per end of every C_n (n >= 1) and of the kernel, next to the extended
    regions'; the outside point is tol beyond the end, and fails."""
    reg = request.getfixturevalue(which)
    b, v = brackets(reg), stepreach.verify(reg)
    assert b.ok and v.ok, (b.format(), v.format())
    p = v.points
    counts = p.counts()
    assert counts["C"] == sum(2 * len(reg.C[n]) for n in range(1, reg.nsteps + 1))
    assert counts["kernel"] == 2 * len(reg.kernel)
    assert counts["extended x_st"] > 50 and counts["extended p"] > 50
    s = np.flatnonzero(p.control < 0)
    assert set(p.set[s]) == {"C", "kernel"}
    assert np.allclose(np.abs(p.outside_state[s] - p.end[s]), reg.tol, rtol=1e-6, atol=0)
    assert f"C {counts['C']}, kernel {counts['kernel']}" in v.format()


def _corrupt_end(reg, which, side, shift):
    """A copy of reg with end `side` of the last interval of the last C_n (C_inf; no step
    lands in it) or of the kernel moved by `shift`, its witness's state with it."""
    bad = copy.deepcopy(reg)
    se = bad.set_ends
    ends = se.C[-1] if which == "C" else se.kernel
    ivs = np.array(bad.C[-1] if which == "C" else bad.kernel)
    ivs[-1, side] += shift
    w = ends.witness.copy()
    w[-1, side, 0] += shift
    moved = Ends(w, ends.kind)
    if which == "C":
        bad.C = bad.C[:-1] + [ivs]
        bad.C_inf = ivs
        bad.set_ends = SetEnds(se.C[:-1] + (moved,), se.kernel, se.kernel_previous)
    else:
        bad.kernel = ivs
        bad.set_ends = SetEnds(se.C, moved, se.kernel_previous)
    return bad


@pytest.mark.parametrize("target", ["point", "band"])
@pytest.mark.parametrize("which", ["C", "kernel"])
@pytest.mark.parametrize("direction", [+1, -1], ids=["outward", "inward"])
def test_a_corrupted_set_end_is_caught_by_each_check(fig3, fig3_band, target, which, direction):
    """The upper end of C_inf (the last C_n) or of the kernel moved 10 tol outward, its
    witness with it: the witness is no viable step into the set before (the inside point
    fails). Moved 10 tol inward: its step no longer lands on the point target (the inside
    fails), or on the band a step tol beyond the moved end still works (the outside point).
    Both the model's own steps and the BDF re-check catch it, for that bracket alone."""
    reg = fig3 if target == "point" else fig3_band
    side = 1  # the upper end: its outside point is inside the state interval
    bad = _corrupt_end(reg, which, side, direction * 10 * reg.tol)
    for check in (brackets(bad), stepreach.verify(bad)):
        assert not check.ok
        f = check.failed
        p = check.points
        assert f.size == 1, check.format()
        r = f[0]
        assert p.set[r] == which and p.side[r] == side
        assert p.end[r] == (bad.C[-1] if which == "C" else bad.kernel)[-1, side]
        if which == "C":
            assert p.n[r] == reg.nsteps  # C_inf's bracket is the last C_n's
        if direction > 0:
            assert not check.inside_ok[r]
        else:
            assert not (check.inside_ok[r] and check.outside_ok[r])
        assert "do not hold" in check.format() and which in check.format()


def test_a_set_end_without_its_witness_does_not_hold(fig3):
    """The end moved 1e-3 outward, its witness not: no bracket of that end (the inside fails)."""
    bad = copy.deepcopy(fig3)
    ivs = np.array(bad.C[-1])
    ivs[-1, 1] += 1e-3
    bad.C = bad.C[:-1] + [ivs]
    v = stepreach.verify(bad)
    assert v.failed.size == 1 and not v.inside_ok[v.failed[0]]
    assert v.points.set[v.failed[0]] == "C"


def test_the_ends_that_need_no_bracket_are_counted(fig3):
    """An end at the state interval's bound, or an end of the target, takes no bracket and
    is counted as such; an end with no witness kept is a bracket that does not hold."""
    reg = copy.deepcopy(fig3)
    se = reg.set_ends
    kind = se.C[1].kind.copy()
    kind[0, 0] = "target"
    kind[0, 1] = "none"
    w = se.C[1].witness.copy()
    w[0, 1] = np.nan
    reg.set_ends = SetEnds((se.C[0], Ends(w, kind)) + se.C[2:], se.kernel, se.kernel_previous)
    p = points(reg)
    assert p.unbracketed == {"bound": 0, "target": 1}
    assert p.counts()["C"] == points(fig3).counts()["C"] - 1
    b = brackets(reg)
    r = np.flatnonzero((p.set == "C") & (p.n == 1))
    assert r.size == 1 and not b.holds[r[0]] and b.outside_fails[r[0]] == "no witness"


@pytest.mark.parametrize("fmt", ["json", "npz"])
def test_set_witnesses_are_kept_in_files(fig3, tmp_path, fmt):
    path = tmp_path / f"r.{fmt}"
    fig3.save(path)
    back = stepreach.Regions.load(path)
    assert back.set_ends == fig3.set_ends and back.set_ends is not fig3.set_ends
    v = stepreach.verify(back)
    assert v.ok and v.points.counts()["kernel"] == 2


def test_a_file_with_a_wrong_set_end_is_refused(fig3):
    doc = fig3.to_json_dict()
    n = fig3.nsteps

    def refused(edit, match):
        bad = copy.deepcopy(doc)
        edit(bad["set_ends"])
        with pytest.raises(InvalidFile, match=match):
            stepreach.Regions.from_json_dict(bad)

    def off_end(se):
        se["C"][n][0][1][0] += 1e-6

    def bogus(se):
        se["C"][n][0][0] = "somewhere"

    def bound(se):  # the end of C_n is no end of the state interval
        se["C"][n][0][1] = "bound"

    def target_inside(se):  # C_0's ends are the target's
        se["C"][0][0][0] = [0.3, 0.5, 0.1]

    def short(se):
        se["kernel"][0][0] = se["kernel"][0][0][:2]

    def nan(se):
        se["C"][1][0][0][1] = "x"

    def prev(se):  # the kernel's previous iterate must hold it
        se["kernel_previous"] = [[0.5, 0.6]]

    def intervals(se):
        se["C"][1].append(se["C"][1][0])

    refused(off_end, rf"set_ends\.C\[{n}\]\[0\]\[1\]: the witness's state must be the end")
    refused(bogus, rf"set_ends\.C\[{n}\]\[0\]\[0\]")
    refused(bound, rf"set_ends\.C\[{n}\]\[0\]\[1\].*state interval")
    refused(target_inside, r"set_ends\.C\[0\]\[0\]\[0\]")
    refused(short, r"set_ends\.kernel\[0\]\[0\]")
    refused(nan, r"set_ends\.C\[1\]\[0\]\[0\]\[1\]")
    refused(prev, r"set_ends\.kernel_previous")
    refused(intervals, r"set_ends\.C\[1\]")
    refused(lambda se: se.pop("kernel"), r"set_ends")
    old = copy.deepcopy(doc)
    del old["set_ends"]  # a file without them loads; its extended regions are still bracketed
    back = stepreach.Regions.from_json_dict(old)
    assert back.set_ends is None
    assert points(back).counts()["C"] == 0


def test_an_end_at_the_state_interval_s_bound_is_said_so_and_takes_no_bracket():
    """The LIP stopping at 0 (target 0): C_n reaches down to the state interval's own bound 0,
    a grid state the engine does not refine: "bound", no witness; the other ends are
    bracketed and hold."""
    lip = stepreach.LIP(t_min=0.3, x_max=0.8)
    reg = stepreach.compute_regions(lip, 0.0, grid=20, max_steps=3, state=(0, 3), progress=False)
    se = reg.set_ends
    bounds = 0
    for n in range(1, reg.nsteps + 1):
        lo = reg.C[n][0, 0]
        assert lo == 0.0 and se.C[n].kind[0, 0] == "bound", n
        assert np.all(np.isnan(se.C[n].witness[0, 0]))
        bounds += int(np.count_nonzero(se.C[n].kind == "bound"))
    bounds += int(np.count_nonzero(se.kernel.kind == "bound"))
    v = stepreach.verify(reg)
    assert v.ok, v.format()
    assert v.points.unbracketed == {"bound": bounds, "target": 0}
    assert f"{bounds} at the state interval's bounds" in v.format()


def test_a_short_end_with_a_true_witness_is_caught_by_following_the_landing():
    """C_1 onto the point target 0.3 (Fig. 3's limits), its upper end moved 10 tol inward with
    a true witness there: the witness's step length, the push-off solved by the closed form
    (eq. 5) to land on 0.3 again. Its inside holds; from the state tol beyond it the same
    controls miss the point, but with the push-off solved to land on it again the step is
    viable: the end is short, and both checks say so."""
    from scipy.optimize import brentq

    reg = stepreach.compute_regions(stepreach.IP(**FIG3), 0.3, grid=12, max_steps=1, progress=False)
    assert reg.nsteps == 1 and brackets(reg).ok  # C_1 is the last set: nothing lands in it
    se = reg.set_ends
    w = se.C[1].witness.copy()
    e = reg.C[1][-1, 1] - 10 * reg.tol
    x = w[-1, 1, 1]
    p = brentq(lambda q: analytic.step_map(e, x, q) - 0.3, 0.0, 0.25, xtol=1e-15)
    w[-1, 1] = e, x, p
    bad = copy.deepcopy(reg)
    ivs = np.array(reg.C[1])
    ivs[-1, 1] = e
    bad.C = [reg.C[0], ivs]
    bad.C_inf = ivs
    bad.set_ends = SetEnds((se.C[0], Ends(w, se.C[1].kind)), se.kernel, se.kernel_previous)
    for check in (brackets(bad), stepreach.verify(bad)):
        f = check.failed
        assert f.size == 1, check.format()
        r = f[0]
        assert check.points.set[r] == "C" and check.points.end[r] == e
        assert check.inside_ok[r] and not check.outside_ok[r] and check.outside_fails[r] == ""
