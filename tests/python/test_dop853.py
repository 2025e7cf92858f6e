"""A user model's step driven in Python and integrated by scipy's DOP853
(stepreach.usermodel.pystep), and the re-check of certificates with it
(stepreach.verify(..., integrator="dop853")).

Checks: the Python step against the C step of every example (IP, LIP, leg-mass under both
swing laws, SLIP) on random states and controls; against what neither computes: the IP's
closed form (stepreach.analytic, eq. 5) and the SLIP's energy; ends of a user model's
result corrupted on purpose, which the DOP853 re-check must catch; bad arguments."""

import pathlib

import numpy as np
import pytest

pytest.importorskip("sympy")
pytest.importorskip("scipy")

import stepreach  # noqa: E402
from helpers import corrupt_extended_end, example  # noqa: E402
from stepreach import analytic, cli  # noqa: E402
from stepreach import usermodel as um  # noqa: E402
from stepreach.errors import InvalidArgument  # noqa: E402
from stepreach.usermodel.pystep import DOP853Model  # noqa: E402

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"
FIG3 = dict(p_max=0.25, t_min=0.5)
NEAR = 1e-8  # a margin this close to 0 may decide viability either way


pytestmark = pytest.mark.usefixtures("user_model_cache")


def _ip():
    return um.UserModel(example("ip").IP, **FIG3)


def _lip():
    return um.UserModel(example("lip").LIP, t_min=0.3, x_max=0.8)


_EXAMPLES = {}


def _example(name):
    """examples/<name>.py, imported once (the leg-mass definitions take seconds)."""
    if name not in _EXAMPLES:
        _EXAMPLES[name] = example(name)
    return _EXAMPLES[name]


def _legmass(law):
    ex = _example("legmass")
    return um.UserModel(ex.MIRROR if law == "mirror" else ex.LEAD, mass_ratio=0.3, b=0.4, **FIG3)


def _slip():
    return um.UserModel(example("slip").SLIP)


# (model, the random states' and controls' ranges)
CASES = {
    "ip": (_ip, [(0, 1.3), (0.05, 1.6), (-0.05, 0.3)]),
    "lip": (_lip, [(0, 1.3), (0, 0.8), (0.3, 3.0)]),
    "legmass-mirror": (lambda: _legmass("mirror"), [(0, 1.4), (0.05, 1.6), (-0.05, 0.3)]),
    "legmass-lead": (lambda: _legmass("lead"), [(0, 1.4), (0.05, 1.6), (-0.05, 0.3)]),
    "slip": (_slip, [(0.1, 0.999), (-0.3, 1.4)]),
}


def _assert_same_steps(m, ranges, seed=31, n=200):
    """n random steps (fixed seed) of user model m in C and in Python: the same failure where
    no margin is within 1e-8 of 0, and there the next state, the outputs and every margin
    within 1e-8 (relative above 1; the same margins reached). Returns the C failure codes."""
    py = DOP853Model(m)
    rng = np.random.default_rng(seed)
    v = [rng.uniform(lo, hi, n) for lo, hi in ranges]
    u = np.stack(v[1:], axis=-1)
    c, p = m.step_arrays(v[0], u), py.step_arrays(v[0], u)
    near = np.zeros(n, dtype=bool)
    for k in m.margin_names:
        near |= np.abs(c.margins[k]) <= NEAR
    far = ~near
    assert far.sum() >= 0.9 * n
    np.testing.assert_array_equal(p.failure_code[far], c.failure_code[far])
    tol = lambda x: NEAR * np.maximum(1.0, np.abs(x))  # noqa: E731 (the SLIP is in SI units)
    assert np.all(np.abs(p.state[far] - c.state[far]) <= tol(c.state[far]))
    for k in m.output_names:
        a, b = p.outputs[k][far], c.outputs[k][far]
        assert np.all(np.abs(a - b) <= tol(b)), k
    for k in m.margin_names:
        a, b = p.margins[k][far], c.margins[k][far]
        f = np.isfinite(b)
        assert np.array_equal(np.isfinite(a), f) and np.array_equal(a[~f], b[~f]), k
        assert np.all(np.abs(a[f] - b[f]) <= tol(b[f])), k
    lo, hi = m.control_bounds(v[0])
    plo, phi = py.control_bounds(v[0])
    np.testing.assert_allclose(plo, lo, rtol=0, atol=1e-12)
    np.testing.assert_allclose(phi, hi, rtol=0, atol=1e-12)
    return c.failure_code


@pytest.mark.parametrize("case", list(CASES))
def test_the_python_step_is_the_c_step(case):
    """Every example: viable steps and several failures (failure events, maps that refuse)
    alike in C and in Python."""
    make, ranges = CASES[case]
    codes = _assert_same_steps(make(), ranges)
    assert len(set(codes)) >= 3 and (codes == 0).sum() >= 10


def test_the_python_step_is_the_c_step_at_the_horizon():
    """A horizon (0.6) shorter than many stances: the steps that reach it fail as "stall"
    in both, with the same state, outputs and margins."""
    m = um.UserModel(_example("ip").IP, horizon=0.6, **FIG3)
    codes = _assert_same_steps(m, [(0.05, 1.3), (0.3, 1.6), (0.0, 0.25)], seed=3, n=100)
    assert (codes == stepreach.FAILURE_NAMES.index("stall")).sum() >= 10


def test_the_python_step_of_the_ip_is_its_closed_form():
    """Viable IP steps by the Python driver against eq. 5 (energy conserved in each stance,
    the push-off and plastic heel strike between): within 1e-10; and its failures against
    the closed form's constraints."""
    py = DOP853Model(_ip())
    rng = np.random.default_rng(5)
    n = 200
    th0, x, p = rng.uniform(0.2, 0.8, n), rng.uniform(0.3, 1.2, n), rng.uniform(0, 0.25, n)
    r = py.step(th0, x, p)
    ok = r.viable
    assert ok.sum() > 40
    cf = analytic.step_map(th0, x, p)
    assert np.max(np.abs(r.state[ok] - cf[ok])) < 1e-10
    mg = analytic.margins(th0, x, p, **FIG3)
    clear = np.ones(n, dtype=bool)
    for k in mg:
        clear &= np.abs(np.asarray(mg[k])) > 1e-6
    assert clear.sum() > 100
    np.testing.assert_array_equal(
        r.viable[clear], np.asarray(analytic.viable(th0, x, p, **FIG3))[clear]
    )


def test_the_python_step_of_the_slip_keeps_its_energy():
    """The SLIP's energy at the next apex (its output "energy", from the Python step's state
    there) is E = 1877.08 J to 1e-7 J on every viable step."""
    py = DOP853Model(_slip())
    s, a = np.meshgrid(np.linspace(0.3, 0.9, 7), np.linspace(0.2, 0.7, 6))
    r = py.step(s.ravel(), a.ravel())
    assert r.viable.sum() >= 15
    assert np.max(np.abs(r.outputs["energy"][r.viable] - 1877.08)) < 1e-7


@pytest.fixture(scope="module")
def ip_result():
    """The user IP's result at a small grid and its DOP853 re-check."""
    m = _ip()
    reg = stepreach.compute_regions(m, 0.3, grid=8, max_steps=2, state=(0, 1), progress=False)
    return m, reg, stepreach.verify(reg, model=m, integrator="dop853")


def test_every_bracket_of_a_user_model_holds_under_dop853(ip_result):
    m, reg, v = ip_result
    assert v.ok, v.format()
    assert "DOP853" in v.integrator and v.step_maps >= len(v) > 20
    assert set(v.outside_fails) >= {"control box"}


@pytest.mark.parametrize("control", [0, 1], ids=["x_st", "p"])
@pytest.mark.parametrize("direction", [+1, -1], ids=["outward", "inward"])
def test_a_corrupted_end_is_caught_by_dop853(ip_result, control, direction):
    """An end of the user IP's result (one the search decided, not a box bound) moved 10 tol
    outward (its witness with it: no viable step there) or inward (a step tol beyond it still
    works, or the moved witness leaves the set): the DOP853 re-check reports that bracket,
    and it alone."""
    m, reg, v = ip_result
    p = v.points
    sel = np.flatnonzero((p.control == control) & (v.outside_fails != "control box"))
    assert sel.size
    r = sel[sel.size // 2]
    n, i, side = int(p.n[r]), int(p.index[r]), int(p.side[r])
    step = reg.extended[reg.control_names[control]][n][i]
    k = int(np.flatnonzero(step[:, side] == p.end[r])[0])
    sign = 1 if side == 1 else -1
    bad = corrupt_extended_end(reg, n, control, i, k, side, direction * sign * 10 * reg.tol)
    chk = stepreach.verify(bad, model=m, integrator="dop853")
    assert not chk.ok
    f = chk.failed
    assert f.size == 1, chk.format()
    assert (chk.points.n[f[0]], chk.points.control[f[0]], chk.points.index[f[0]]) == (
        n,
        control,
        i,
    )
    if direction > 0:
        assert not chk.inside_ok[f[0]]
    else:
        assert not chk.inside_ok[f[0]] or not chk.outside_ok[f[0]]


def test_the_integrator_is_checked(ip_result):
    m, reg, _ = ip_result
    with pytest.raises(InvalidArgument, match=r"integrator must be one of 'bdf', 'dop853'"):
        stepreach.verify(reg, model=m, integrator="rk45")
    ref = stepreach.compute_regions(stepreach.IP(**FIG3), 0.3, grid=4, max_steps=1, progress=False)
    with pytest.raises(InvalidArgument, match=r"integrator 'dop853'.*built in"):
        stepreach.verify(ref, integrator="dop853")
    with pytest.raises(InvalidArgument, match="base must be a user model"):
        DOP853Model(stepreach.IP())
    with pytest.raises(InvalidArgument, match="rtol must be in"):
        DOP853Model(m, rtol=0.0)


def test_the_python_step_refuses_what_the_c_step_refuses():
    m = _ip()
    py = DOP853Model(m)
    for q, x, p, name in ((-0.1, 0.5, 0.1, "theta0"), (0.4, 2.5, 0.1, "x_st")):
        with pytest.raises(InvalidArgument, match=name):
            m.step(q, x, p)
        with pytest.raises(InvalidArgument, match=name):
            py.step(q, x, p)


def test_regions_verify_of_a_user_model_runs_dop853_too(capsys):
    rc = cli.main(
        ["regions", "--model", f"{EXAMPLES / 'ip.py'}:IP", "--target", "0.3"]
        + ["--p-max", "0.25", "--t-min", "0.5", "--grid", "5", "--max-steps", "1", "--verify"]
    )
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.startswith("verify:")]
    assert rc == 0 and len(lines) == 2, out
    assert "BDF" in lines[0] and "DOP853" in lines[1]
    assert all("every bracket holds" in ln for ln in lines)


def test_the_slip_brackets_hold_under_dop853_and_a_corrupted_end_is_caught():
    """One control (the SLIP's angle of attack): every bracket of a small result holds under
    the DOP853 re-check, and an end the search decided, moved 10 tol outward with its
    witness, is reported (its inside point fails), alone."""
    m = _slip()
    pv = m.param_values
    target = pv["m"] * pv["g"] * 0.85 / pv["E"]  # the apex height 0.85 m
    reg = stepreach.compute_regions(
        m, target, grid=5, max_steps=2, state=m.state_interval, progress=False
    )
    v = stepreach.verify(reg, model=m, integrator="dop853")
    assert v.ok and len(v) >= 6, v.format()
    p = v.points
    sel = np.flatnonzero(v.outside_fails != "control box")
    assert sel.size
    r = sel[0]
    n, i, side = int(p.n[r]), int(p.index[r]), int(p.side[r])
    k = int(np.flatnonzero(reg.extended["alpha"][n][i][:, side] == p.end[r])[0])
    bad = corrupt_extended_end(reg, n, 0, i, k, side, (1 if side == 1 else -1) * 10 * reg.tol)
    chk = stepreach.verify(bad, model=m, integrator="dop853")
    assert chk.failed.size == 1 and not chk.inside_ok[chk.failed[0]], chk.format()
