"""Certificates: the witness of every extended region end (Regions.extended_ends), its bracket
(stepreach.certificates) and the re-check by CVODE's BDF method (stepreach.verify).

Independent checks: the witnesses against the closed-form step map of the IP (eq. 5) and its
constraints (eqs. 3, 4, 6); the re-check model against the model on random steps; and ends
corrupted on purpose, which each check must catch."""

import copy
import pathlib
from dataclasses import replace

import numpy as np
import pytest

import stepreach
from stepreach import analytic, cli
from stepreach.certificates import brackets, points
from stepreach.errors import InvalidArgument, InvalidFile
from stepreach.models import RecheckModel

from helpers import corrupt_extended_end, regions_only

LIMITS = dict(p_max=0.25, t_min=0.5)


@pytest.fixture(scope="module")
def fig3():
    return regions_only(stepreach.IP(**LIMITS), 0.3, grid=24, max_steps=3)


def test_every_witness_is_a_viable_step_onto_the_previous_set_by_the_closed_form(fig3):
    """Each witness, by the closed form: at the end of its interval, inside the limits, and
    landing in C_(n-1) (the witnesses of ends whose landing is theta = 0, a step that only
    just reaches mid-stance, within 1e-6 of it: theta1 ~ sqrt of the energy there)."""
    p = points(fig3)
    ext = np.flatnonzero(p.control >= 0)  # the extended regions' ends (C_n's: below)
    assert ext.size > 100
    assert np.array_equal(p.witness[ext, p.control[ext]], p.end[ext])
    x, pp = p.witness[ext, 0], p.witness[ext, 1]
    p = replace(p, n=p.n[ext], state=p.state[ext])
    mg = analytic.margins(p.state, x, pp, **LIMITS)
    for name in ("push_off_min", "push_off_max", "step_length_min", "step_length_max"):
        assert np.all(mg[name] >= -1e-12), name
    assert np.all(mg["step_time"] >= -1e-9)
    th1 = np.nan_to_num(analytic.step_map(p.state, x, pp), nan=0.0)
    for n in range(1, fig3.nsteps + 1):
        sel = p.n == n
        iv = fig3.C[n - 1]
        d = np.min(np.maximum(iv[:, 0] - th1[sel, None], th1[sel, None] - iv[:, 1]), axis=1)
        assert np.all(d <= 1e-6), (n, d.max())


def test_every_bracket_holds_by_the_model_and_by_bdf(fig3):
    b = brackets(fig3)
    v = stepreach.verify(fig3)
    assert b.ok and v.ok, (b.format(), v.format())
    p = v.points
    ext = np.flatnonzero(p.control >= 0)
    gap = np.abs(p.outside[ext, p.control[ext]] - p.witness[ext, p.control[ext]])
    assert np.allclose(gap, fig3.tol, rtol=1e-6, atol=0)  # the two points tol apart
    # every distinct step is taken once: at least the distinct inside points
    distinct = np.unique(np.column_stack([p.state, p.witness]), axis=0)
    assert len(distinct) <= v.step_maps < 10 * len(p) and "BDF" in v.integrator
    why = {"control box", "state interval", "landing", *stepreach.FAILURE_NAMES}
    assert set(v.outside_fails) <= why


@pytest.mark.parametrize(
    "model, target, kw",
    [
        (stepreach.IP(t_min=0.7907), [[0.2, 0.3], [0.5, 0.6]], dict(grid=30)),
        (stepreach.LIP(t_min=0.3, x_max=0.8), 0.0, dict(grid=20, state=(0, 3))),
        (stepreach.LegMass(0.3, **LIMITS), 0.3, dict(grid=12, state=(0, 1.5))),
    ],
    ids=["ip-two-piece-target", "lip-stopping", "legmass"],
)
def test_brackets_hold_for_other_models_and_targets(model, target, kw):
    r = regions_only(model, target, max_steps=3, **kw)
    v = stepreach.verify(r, threads=2)
    assert v.ok, v.format()


def _free_end(reg, control):
    """(n, i, k, side) of an end of `control` whose outside point is not off the control box
    (an end the search decided, not a bound)."""
    v = stepreach.verify(reg)
    p = v.points
    sel = np.flatnonzero((p.control == control) & (v.outside_fails != "control box"))
    assert sel.size
    r = sel[sel.size // 2]
    step = reg.extended[reg.control_names[control]][int(p.n[r])][int(p.index[r])]
    k = int(np.flatnonzero(step[:, p.side[r]] == p.end[r])[0])
    return int(p.n[r]), int(p.index[r]), k, int(p.side[r])


@pytest.fixture(scope="module")
def fig3_band():
    """Fig. 3's limits with the target band [0.25, 0.35]: the feasible controls of a state are
    a 2-D set (for the point target 0.3 a curve)."""
    return regions_only(stepreach.IP(**LIMITS), [[0.25, 0.35]], grid=24, max_steps=3)


@pytest.mark.parametrize("target", ["point", "band"])
@pytest.mark.parametrize("control", [0, 1], ids=["x_st", "p"])
@pytest.mark.parametrize("direction", [+1, -1], ids=["outward", "inward"])
def test_a_corrupted_end_is_caught_by_each_check(fig3, fig3_band, target, control, direction):
    """An end moved 10 tol outward: its witness moved with it is no viable step onto C_(n-1)
    (the inside point fails). Moved 10 tol inward: a step tol beyond it still works (the
    other control held, or on the point target, where the feasible controls are a curve,
    solved to land on the target again), or the moved witness is no step of the set
    either. Both the model's own steps and the BDF re-check catch it, for that bracket
    alone."""
    reg = fig3 if target == "point" else fig3_band
    n, i, k, side = _free_end(reg, control)
    sign = 1 if side == 1 else -1
    bad = corrupt_extended_end(reg, n, control, i, k, side, direction * sign * 10 * reg.tol)
    for check in (brackets(bad), stepreach.verify(bad)):
        assert not check.ok
        f = check.failed
        assert f.size == 1, check.format()
        p = check.points
        assert (p.n[f[0]], p.control[f[0]], p.index[f[0]]) == (n, control, i)
        if direction > 0:  # beyond the extreme of the control: no step there
            assert not check.inside_ok[f[0]]
        elif check.outside_ok[f[0]]:  # the moved witness left the set another way
            assert not check.inside_ok[f[0]]
        else:
            assert check.outside_fails[f[0]] == ""


def test_an_end_whose_witness_is_elsewhere_does_not_hold(fig3):
    n, i, k, side = _free_end(fig3, 0)
    bad = copy.deepcopy(fig3)
    iv = np.array(bad.extended["x_st"][n][i])
    iv[k, side] += (1 if side else -1) * 1e-3  # the end moved, its witness not
    ext = {m: [list(s) for s in bad.extended[m]] for m in bad.control_names}
    ext["x_st"][n - 1][i] = iv
    bad.extended = ext
    v = stepreach.verify(bad)
    assert v.failed.size == 1 and not v.inside_ok[v.failed[0]]


@pytest.mark.parametrize("fmt", ["json", "npz"])
def test_witnesses_are_kept_in_files(fig3, tmp_path, fmt):
    path = tmp_path / f"r.{fmt}"
    fig3.save(path)
    back = stepreach.Regions.load(path)
    assert back.extended_ends == fig3.extended_ends
    assert stepreach.verify(back).ok


def test_a_file_with_a_witness_off_its_end_or_of_the_wrong_shape_is_refused(fig3):
    doc = fig3.to_json_dict()
    n, i, k, side = _free_end(fig3, 1)
    bad = copy.deepcopy(doc)
    bad["extended_ends"]["p"][n - 1][i][k][side][1] += 1e-6
    with pytest.raises(InvalidFile, match=r"extended_ends\.p\["):
        stepreach.Regions.from_json_dict(bad)
    bad = copy.deepcopy(doc)
    bad["extended_ends"]["p"][n - 1][i][k][side] = [0.5]
    with pytest.raises(InvalidFile, match=r"extended_ends\.p\["):
        stepreach.Regions.from_json_dict(bad)
    bad = copy.deepcopy(doc)
    bad["extended_ends"]["p"][n - 1][i][k][side][0] = True  # numpy would read 1.0
    with pytest.raises(InvalidFile, match=r"extended_ends\.p\[.*not true or false"):
        stepreach.Regions.from_json_dict(bad)
    bad = copy.deepcopy(doc)
    del bad["extended_ends"]["x_st"]
    with pytest.raises(InvalidFile, match="extended_ends"):
        stepreach.Regions.from_json_dict(bad)
    old = copy.deepcopy(doc)
    del old["extended_ends"], old["set_ends"]  # a file without certificates loads,
    back = stepreach.Regions.from_json_dict(old)  # and cannot be verified
    assert back.extended_ends == {} and back.set_ends is None
    with pytest.raises(InvalidArgument, match="no certificates"):
        stepreach.verify(back)


def test_the_recheck_model_integrates_the_same_steps_another_way():
    ip = stepreach.IP(**LIMITS)
    chk = RecheckModel(ip, 0.01)
    assert chk != ip and chk.limits == ip.limits
    assert chk.tolerances["rtol"] == pytest.approx(1e-15) and "BDF" in repr(chk)
    rng = np.random.default_rng(5)
    th0, x, p = rng.uniform(0.2, 0.8, 200), rng.uniform(0.3, 1.2, 200), rng.uniform(0, 0.25, 200)
    u = np.stack([x, p], axis=-1)
    a, b = ip.step_arrays(th0, u), chk.step_arrays(th0, u)
    cf = analytic.step_map(th0, x, p)
    ok = a.viable & b.viable
    assert ok.sum() > 50 and np.array_equal(a.viable, b.viable)
    assert np.max(np.abs(b.state[ok] - cf[ok])) < 1e-11
    assert np.max(np.abs(a.state[ok] - b.state[ok])) < 1e-11
    for bad in (0.0, 2.0, float("nan")):
        with pytest.raises(InvalidArgument, match="tol_factor"):
            RecheckModel(ip, bad)


def test_regions_verify_on_the_command_line(capsys):
    rc = cli.main(
        ["regions", "--target", "0.3", "--p-max", "0.25", "--t-min", "0.5", "--grid", "8"]
        + ["--max-steps", "2", "--verify"]
    )
    out = capsys.readouterr().out
    assert rc == 0 and "verify:" in out and "every bracket holds" in out, out


def test_a_short_end_whose_step_beyond_lands_on_the_set_s_end_to_rounding_is_caught():
    """One rule for every step of a bracket: the step tol beyond a short end that lands on
    the end of C_(n-1) to rounding (0.9 + 5e-15 from theta0 = 0.9, C_2's upper end, with a
    tiny step) works, as the engine's search would count it, though it lands beyond the end
    by a few ulp. With one control there is no landing to follow past the end: the held step
    alone must say so."""
    pytest.importorskip("sympy")
    from stepreach.usermodel import load

    here = pathlib.Path(__file__).resolve().parent
    m = load(f"{here / 'test_one_control.py'}:IP_FIXED_PUSH", p0=0.0)  # the IP, p = 0
    reg = regions_only(m, 0.3, grid=8, max_steps=3, state=(0, 0.9))
    i = len(reg.grid) - 1  # the state 0.9, C_2's upper end
    assert reg.grid[i] == reg.C[2][-1, 1] == 0.9 and brackets(reg).ok
    assert reg.extended["x_st"][3][i][0, 0] < 1e-8  # steps from 0.9 down to the box's end
    bad = corrupt_extended_end(reg, 3, 0, i, 0, 0, 100 * reg.tol)
    b = brackets(bad)
    f = b.failed
    assert f.size == 1, b.format()
    p = b.points
    assert (p.n[f[0]], p.index[f[0]], p.side[f[0]]) == (3, i, 0)
    assert b.inside_ok[f[0]] and b.outside_fails[f[0]] == ""
    assert 0.9 < b.outside_landing[f[0]] < 0.9 + 1e-13  # beyond C_2, by rounding only


def test_an_end_at_the_box_s_edge_next_to_the_target_s_end_holds():
    """theta0 = 0.9 is C_2's upper end: every step from it with p = 0 and x_st from the box's
    lower end up to past 1e-7 lands on 0.9 to rounding (0.9 + 1e-15), so the scan's samples on
    the box's edge line miss the target and the search's optimum stops anywhere in the bracket
    (it stopped at 1.4e-8). The edge is tried from the best ("The box edge beyond a search's
    best"), and every bracket holds."""
    reg = stepreach.compute_regions(stepreach.IP(), 0.3, grid=20, state=(0, 0.9), progress=False)
    b = brackets(reg)
    assert b.ok, b.format()


@pytest.mark.parametrize("path", ["auto", "generic"])
def test_an_end_next_to_a_degenerate_step_at_the_box_s_edge_holds(path):
    """The LIP from grid state 0.30000000000000004 onto the point target 0.3: steps of length
    and time near 0 land on 0.3 to rounding, the step at the box's edge (length 0) is not
    confirmed, and the lower end of the step lengths stopped at 7.6e-9 (structured) or 6.6e-8
    (generic), its outside point working. Both paths now end within tol of each other and
    every bracket holds."""
    reg = stepreach.compute_regions(
        stepreach.LIP(), 0.3, grid=10, state=(0, 0.9), max_steps=3, path=path, progress=False
    )
    b = brackets(reg)
    assert b.ok, b.format()
    assert reg.grid[3] == pytest.approx(0.3, abs=1e-15) and reg.extended["X"][1][3][0][0] < 1e-9


def test_the_recheck_takes_each_distinct_step_once_whatever_the_threads():
    """Fig. 2 converges in many steps: an end of step n often has the same witness as step
    n + 1's, and the re-check takes that step once. Its verdicts and landings do not depend
    on the threads (each step is its own), and its tolerances are the engine's."""
    reg = regions_only(stepreach.IP(), 0.3, grid=16)
    one, two = stepreach.verify(reg, threads=1), stepreach.verify(reg, threads=2)
    p = one.points
    distinct = np.unique(np.column_stack([p.state, p.witness]), axis=0)
    assert reg.nsteps > 10 and len(distinct) < len(p) / 2
    assert one.ok and len(distinct) <= one.step_maps < len(p)
    assert one.step_maps == two.step_maps
    for k in ("inside_ok", "outside_ok", "inside_landing", "outside_landing", "outside_fails"):
        assert np.array_equal(getattr(one, k), getattr(two, k), equal_nan=k.endswith("landing"))
    eps = stepreach.certificates.ctol(reg.tol)
    assert stepreach.certificates.search_ctol(reg.tol) == pytest.approx(eps / 100, rel=1e-15)
    assert stepreach.certificates.search_ctol(reg.tol, True) == pytest.approx(eps / 10, rel=1e-15)


def test_the_control_that_decides_phase_0_is_the_model_s_end_control():
    """sr_model_phase0_control, by which the re-check orders its steps: x_st for the IP (its
    heel-strike ends phase 0), T for the LIP (phase 0 ends at the step time); a NULL model
    is refused."""
    from stepreach._stepreach_ffi import ffi, lib

    out = ffi.new("int *")
    for model, control in ((stepreach.IP(), "x_st"), (stepreach.LIP(), "T")):
        assert lib.sr_model_phase0_control(model.handle, out) == 0
        assert model.control_names[out[0]] == control
    assert lib.sr_model_phase0_control(ffi.NULL, out) < 0
