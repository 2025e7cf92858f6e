"""The region engine with one control: the IP with its push-off held at a parameter p0 (a user
model with the step length as its only control) against the closed forms of
stepreach.analytic and stepreach.analytic_regions (p0 = 0 is the IP with p_max = 0), and a
one-control result through files, figures, the CLI summary and the C accessors."""

import dataclasses
import importlib.util
import pathlib
import sys

import numpy as np
import pytest

sp = pytest.importorskip("sympy")
EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"

import stepreach  # noqa: E402
from stepreach import analytic  # noqa: E402
from stepreach import analytic_regions as ar  # noqa: E402
from stepreach.usermodel import Param, UserModel, load  # noqa: E402


def _subs(obj, rep):
    """A definition's part (dataclasses, lists, tuples, dicts, SymPy expressions) with the
    symbols of ``rep`` replaced."""
    if dataclasses.is_dataclass(obj):
        fields = {f.name: _subs(getattr(obj, f.name), rep) for f in dataclasses.fields(obj)}
        return dataclasses.replace(obj, **fields)
    if isinstance(obj, dict):
        return {_subs(k, rep): _subs(v, rep) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_subs(v, rep) for v in obj)
    return obj.xreplace(rep) if isinstance(obj, sp.Basic) else obj


def _ip_fixed_push():
    """The IP of examples/ip.py with its push-off p replaced by a parameter p0: one control,
    x_st (the push-off's box margins dropped)."""
    spec = importlib.util.spec_from_file_location("example_ip_one_control", EXAMPLES / "ip.py")
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(EXAMPLES))  # for the module beside it (examples/biped.py)
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(EXAMPLES))
    p0 = sp.Symbol("p0", real=True)
    d = _subs(mod.IP, {sp.Symbol("p", real=True): p0})
    keep = lambda name: not name.startswith("push_off")
    return dataclasses.replace(
        d,
        name="ip_fixed_push",
        controls=d.controls[:1],
        params=[Param(p0, 0.0, (0.0, 1.0))],
        margins=[m for m in d.margins if keep(m.name)],
        static={k: v for k, v in d.static.items() if keep(k)},
        structured=False,  # the structured path takes two controls
    )


IP_FIXED_PUSH = _ip_fixed_push()  # loaded from this file as "...:IP_FIXED_PUSH" (files)


@pytest.fixture(scope="module")
def ip1():
    return IP_FIXED_PUSH


@pytest.fixture(scope="module")
def reg0():
    """p0 = 0, target 0.3, grid 8, four steps and the kernel (the model loaded from this
    file, so that a saved result can rebuild it)."""
    m = load(f"{__file__}:IP_FIXED_PUSH", p0=0.0)
    return stepreach.compute_regions(m, 0.3, grid=8, max_steps=4, state=(0, 1), progress=False)


def _closed_form_x_set(theta0, p, target, t_min=0.0):
    """{x_st : the step with push-off p is viable and lands in the target (k, 2)} from the
    closed form: a fine grid of x_st, each change of membership (for a point piece: each sign
    change of the landing's difference) bisected to 1e-13."""

    def landing(x):
        with np.errstate(invalid="ignore"):
            return analytic.step_map(theta0, np.asarray(x, dtype=float), p)

    def viable(x):
        return analytic.viable(theta0, np.asarray(x, dtype=float), p, t_min=t_min)

    def bisect(f, lo, hi):  # f(lo) != f(hi)
        flo = f(lo)
        while hi - lo > 1e-13:
            mid = 0.5 * (lo + hi)
            if f(mid) == flo:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    xs = np.linspace(1e-6, 2 - 1e-6, 20001)
    pieces = []
    for a, b in np.asarray(target, dtype=float).reshape(-1, 2):
        if a == b:  # a point: the roots of landing - a where the step is viable
            q = landing(xs) > a
            for k in np.nonzero(q[1:] != q[:-1])[0]:
                r = bisect(lambda x, a=a: bool(landing(x) > a), xs[k], xs[k + 1])
                if viable(r) and abs(float(landing(r)) - a) < 1e-9:
                    pieces.append((r, r))
            continue
        member = lambda x, a=a, b=b: viable(x) & (landing(x) >= a) & (landing(x) <= b)  # noqa: E731
        m = member(xs)
        ends = [
            bisect(lambda x: bool(member(x)), xs[k], xs[k + 1])
            for k in np.nonzero(m[1:] != m[:-1])[0]
        ]
        ends = [1e-9] * bool(m[0]) + ends + [2.0] * bool(m[-1])  # the box's ends
        pieces += list(zip(ends[::2], ends[1::2]))
    return np.asarray(ar.merge(sorted(pieces), 1e-9), dtype=float).reshape(-1, 2)


def test_no_push_off_regions_match_the_closed_form(reg0):
    """C_n (analytic_regions with p_max = 0) and the extended regions of x_st (the closed-form
    step map) within 1e-8, the kernel [0, 1] to 1e-8."""
    assert reg0.control_names == ("x_st",) and list(reg0.extended) == ["x_st"]
    C, _ = ar.regions(0.3, max_steps=reg0.nsteps, p_max=0.0)
    assert reg0.nsteps == 4
    for n in range(1, 5):
        c = np.asarray(C[n])
        assert reg0.C[n].shape == c.shape, n
        np.testing.assert_allclose(reg0.C[n], c, rtol=0, atol=1e-8, err_msg=f"C_{n}")
    nonempty = 0
    for n in range(1, 5):
        for i, th in enumerate(reg0.grid):
            got = reg0.extended["x_st"][n][i]
            if th <= 0:  # at rest: no step
                assert got.size == 0
                continue
            ref = _closed_form_x_set(th, 0.0, reg0.C[n - 1])
            assert got.shape == ref.shape, (n, i, got, ref)
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8, err_msg=f"{n} {i}")
            nonempty += ref.shape[0]
    assert nonempty >= 10
    np.testing.assert_allclose(reg0.kernel, [[0.0, 1.0]], rtol=0, atol=1e-8)


@pytest.mark.parametrize("target", [[[0.2, 0.5]], [[0.3, 0.4], [0.6, 0.7]]])
def test_fixed_push_off_feasible_step_lengths_match_the_closed_form(ip1, target):
    """p0 = 0.1 with t_min = 0.5: the feasible step lengths into the target at four states
    (the one-control engine's 1-D preimage, refined to tol; none from 0.85) equal the closed
    form's within 1e-8."""
    m = UserModel(ip1, p0=0.1, t_min=0.5)
    states = [0.3, 0.6, 0.75, 0.85]
    got = stepreach.controls(m, states, target)["x_st"]
    refs = [_closed_form_x_set(th, 0.1, target, t_min=0.5) for th in states]
    assert [r.shape[0] for r in refs] == [1, 1, 1, 0]
    for g, r in zip(got, refs):
        assert g.shape == r.shape, (g, r)
        np.testing.assert_allclose(g, r, rtol=0, atol=1e-8)


def test_one_control_result_through_files_figures_and_cli(reg0, tmp_path, capsys):
    from stepreach import cli, plot

    for name in ("r.json", "r.npz"):
        reg0.save(tmp_path / name)
        back = stepreach.Regions.load(tmp_path / name)
        assert back.control_names == ("x_st",)
        for n in range(reg0.nsteps + 1):
            np.testing.assert_array_equal(back.C[n], reg0.C[n])
        for i in range(reg0.grid.size):
            np.testing.assert_array_equal(back.extended["x_st"][2][i], reg0.extended["x_st"][2][i])
        assert back.converged_at.as_dict() == reg0.converged_at.as_dict()
        assert back.set_ends == reg0.set_ends  # the witnesses of C_n's ends: (state, x_st)
    assert reg0.set_ends.C[1].witness.shape[-1] == 2
    v = stepreach.verify(reg0)  # a bracket per end of C_n and of the kernel too
    assert v.ok and v.points.counts()["C"] > 0, v.format()
    fig = plot.regions_figure(reg0)
    assert len(fig.axes) == 3  # (a), its share axis, (b): one panel of extended regions
    plot.save(fig, tmp_path / "r.png")
    plot.save(plot.state_action_figure(reg0, n=2), tmp_path / "sa.png")
    assert (tmp_path / "sa.png").read_bytes()[:4] == b"\x89PNG"
    cli.print_table(reg0)
    out = capsys.readouterr().out
    assert "extended x_st" in out and "extended p" not in out


def test_one_control_refuses_what_needs_a_second(ip1):
    m = UserModel(ip1, p0=0.0)
    with pytest.raises(stepreach.InvalidArgument, match="fixed must be None .* one control"):
        stepreach.controls(m, [0.5], 0.3, fixed={"x_st": 0.5})
    from stepreach._stepreach_ffi import ffi, lib
    from stepreach.errors import check

    out = ffi.new("sr_regions **")
    o = ffi.new("sr_region_opts *")
    lib.sr_region_opts_default(o)
    s, tg, fv = (
        ffi.new("double[]", [0.5]),
        ffi.new("double[]", [0.3, 0.3]),
        ffi.new("double[]", [0.5]),
    )
    with pytest.raises(stepreach.InvalidArgument, match="fixed_control must be -1"):
        check(lib.sr_controls_compute(m._m, 1, s, 0, fv, tg, 1, o, out))
    check(lib.sr_controls_compute(m._m, 1, s, -1, ffi.NULL, tg, 1, o, out))
    r = ffi.gc(out[0], lib.sr_regions_free)
    iv, cnt = ffi.new("double **"), ffi.new("size_t *")
    check(lib.sr_regions_extended(r, 1, 0, 0, ffi.cast("const double **", iv), cnt))
    with pytest.raises(stepreach.InvalidArgument, match=r"control must be in \[0, 0\]"):
        check(lib.sr_regions_extended(r, 1, 1, 0, ffi.cast("const double **", iv), cnt))
