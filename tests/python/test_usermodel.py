"""Models from Python (stepreach.usermodel): the examples' IP and LIP against the built-in C
models (step maps, controls, regions), pickling, and the definition errors raised before any
C is generated."""

import pathlib
import pickle

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

import stepreach  # noqa: E402
from helpers import example  # noqa: E402
from stepreach import usermodel as um  # noqa: E402

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"


pytestmark = pytest.mark.usefixtures("user_model_cache")


@pytest.fixture(scope="module")
def ip_ex():
    return example("ip")


@pytest.fixture(scope="module")
def lip_ex():
    return example("lip")


def assert_steps_equal(a, b, tol=1e-10):
    assert np.array_equal(a.failure_code, b.failure_code)
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=tol)
    for k in b.outputs:
        np.testing.assert_allclose(a.outputs[k], b.outputs[k], rtol=0, atol=tol, err_msg=k)
    for k in b.margins:
        x, y = a.margins[k], b.margins[k]
        assert np.array_equal(np.isfinite(x), np.isfinite(y)), k
        f = np.isfinite(y)
        np.testing.assert_allclose(x[f], y[f], rtol=0, atol=tol, err_msg=k)
        assert np.array_equal(x[~f], y[~f]), k


def test_ip_step_map_matches_builtin(ip_ex):
    rng = np.random.default_rng(7)
    n = 400
    q, x, p = rng.uniform(0, 1.3, n), rng.uniform(1e-3, 1.99, n), rng.uniform(-0.2, 1.2, n)
    for lim in ({}, dict(p_max=0.25, t_min=0.5, x_min=0.1, x_max=1.5)):
        m, b = um.UserModel(ip_ex.IP, **lim), stepreach.IP(**lim)
        r, s = m.step(q, x, p), b.step(q, x, p)
        assert len(set(s.failure_code)) >= 4  # viable steps and several failures
        assert_steps_equal(r, s)
        tm, tb = m.trajectory(0.4, 0.6, 0.1), b.trajectory(0.4, 0.6, 0.1)
        np.testing.assert_allclose(tm["y"], tb["y"], rtol=0, atol=1e-10)


def test_lip_step_map_matches_builtin(lip_ex):
    rng = np.random.default_rng(8)
    n = 400
    q, x, t = rng.uniform(0, 1.3, n), rng.uniform(0, 0.8, n), rng.uniform(0.3, 3.0, n)
    m, b = um.UserModel(lip_ex.LIP, t_min=0.3, x_max=0.8), stepreach.LIP(t_min=0.3, x_max=0.8)
    r, s = m.step(q, x, t), b.step(q, x, t)
    assert {0, 6, 8} <= set(s.failure_code)
    assert_steps_equal(r, s)
    lo, hi = m.control_bounds(q[:20])
    lo2, hi2 = b.control_bounds(q[:20])
    np.testing.assert_allclose(lo, lo2, atol=1e-12)
    np.testing.assert_allclose(hi, hi2, atol=1e-12)


def assert_regions_close(a, b, tol=1e-9):
    assert a.nsteps == b.nsteps and a.converged_at.C == b.converged_at.C
    for n in range(a.nsteps + 1):
        assert a.C[n].shape == b.C[n].shape, n
        np.testing.assert_allclose(a.C[n], b.C[n], rtol=0, atol=tol)
    np.testing.assert_allclose(a.kernel, b.kernel, rtol=0, atol=tol)
    for u in b.extended:
        for n in range(1, a.nsteps + 1):
            for i in range(a.grid.size):
                x, y = a.extended[u][n][i], b.extended[u][n][i]
                assert x.shape == y.shape, (u, n, i)
                np.testing.assert_allclose(x, y, rtol=0, atol=tol, err_msg=f"{u} {n} {i}")


def test_ip_example_regions_match_builtin(ip_ex, capsys, tmp_path):
    reg = ip_ex.main(["--grid", "3", "--plot", str(tmp_path / "ip.png")])
    assert "C_1:" in capsys.readouterr().out
    assert (tmp_path / "ip.png").read_bytes()[:4] == b"\x89PNG"
    ref = stepreach.compute_regions(stepreach.IP(p_max=0.25, t_min=0.5), 0.3, grid=3, state=(0, 1))
    assert_regions_close(reg, ref)


def test_lip_example_regions_match_builtin(lip_ex, capsys):
    reg = lip_ex.main(["--grid", "3"])
    assert "C_1:" in capsys.readouterr().out
    ref = stepreach.compute_regions(
        stepreach.LIP(t_min=0.3, x_max=0.8), 0.0, grid=3, state=(0, 1), max_steps=8
    )
    assert_regions_close(reg, ref)


def test_controls_and_pickle(ip_ex):
    m = um.UserModel(ip_ex.IP, p_max=0.25, t_min=0.5)
    m2 = pickle.loads(pickle.dumps(m))
    assert m2 == m and m2.spec == m.spec
    assert_steps_equal(m2.step(0.42, 0.6, 0.1), m.step(0.42, 0.6, 0.1), tol=0)
    b = stepreach.IP(p_max=0.25, t_min=0.5)
    c, d = (
        stepreach.controls(m, [0.42, 0.5], [[0.3, 0.3]]),
        stepreach.controls(b, [0.42, 0.5], [[0.3, 0.3]]),
    )
    for u in d:
        for x, y in zip(c[u], d[u]):
            np.testing.assert_allclose(x, y, atol=1e-9)


def test_parameters_by_name(ip_ex, tmp_path):
    """A parameter of a definition: default, named value, range; from_spec via its file."""
    d = ip_ex.IP
    src = tmp_path / "grav.py"
    # a definition file built from the example by substitution (theta -> the same function)
    src.write_text(
        "import sys\nsys.path.insert(0, %r)\nimport ip\nimport sympy as sp\n"
        "from stepreach import usermodel as um\n"
        "g = sp.Symbol('g', positive=True)\n"
        "th = ip.theta\n"
        "ph = [p.__class__(**{**p.__dict__, 'dynamics': um.Lagrangian(th.diff(um.t)**2"
        " / 2 - g * sp.cos(th))}) for p in ip.IP.phases]\n"
        "G = ip.IP.__class__(**{**ip.IP.__dict__, 'name': 'ip_g', 'phases': ph,"
        " 'params': [um.Param(g, 1.0, (0.5, 2.0))]})\n" % str(EXAMPLES)
    )
    m1 = um.load(f"{src}:G")
    m2 = um.load(f"{src}:G", g=1.5)
    assert m1.param_values == {"g": 1.0} and m2.param_values == {"g": 1.5}
    assert_steps_equal(m1.step(0.4, 0.5, 0.1), um.UserModel(d).step(0.4, 0.5, 0.1))
    assert m2.step(0.4, 0.5, 0.1).state != m1.step(0.4, 0.5, 0.1).state
    with pytest.raises(stepreach.InvalidArgument, match=r"g must be finite and in \[0.5, 2\]"):
        um.load(f"{src}:G", g=3.0)
    with pytest.raises(stepreach.InvalidArgument, match="has no parameter h"):
        um.load(f"{src}:G", h=1.0)
    assert stepreach.Model.from_spec(m2.spec) == m2


def test_cli_user_model(capsys, tmp_path):
    from stepreach import cli

    out = tmp_path / "r.json"
    rc = cli.main(
        [
            "regions",
            "--model",
            f"{EXAMPLES / 'ip.py'}:IP",
            "--target",
            "0.3",
            "--grid",
            "2",
            "--max-steps",
            "2",
            "--p-max",
            "0.25",
            "--t-min",
            "0.5",
            "--threads",
            "1",
            "--json",
            str(out),
        ]
    )
    assert rc == 0 and "C_1" in capsys.readouterr().out
    reg = stepreach.Regions.load(out)
    assert reg.model == "ip_user" and reg.rebuild_model() == um.load(
        f"{EXAMPLES / 'ip.py'}:IP", p_max=0.25, t_min=0.5
    )
    assert (
        cli.main(
            [
                "regions",
                "--model",
                f"{EXAMPLES / 'ip.py'}:IP",
                "--target",
                "0.3",
                "--mass-ratio",
                "0.2",
            ]
        )
        != 0
    )
    assert "--mass-ratio applies to the registry's models only" in capsys.readouterr().err
    assert cli.main(["regions", "--model", f"{tmp_path / 'none.py'}:IP", "--target", "0.3"]) != 0
    assert "does not exist" in capsys.readouterr().err
    assert cli.main(["regions", "--model", f"{EXAMPLES / 'ip.py'}:NOPE", "--target", "0.3"]) != 0
    assert "has no Definition named 'NOPE'" in capsys.readouterr().err


# ---- errors before compiling ----

theta = sp.Function("theta")(um.t)
rate = theta.diff(um.t)
q0, u1, u2 = sp.symbols("q0 u1 u2", real=True)


def tiny(**kw):
    """A small valid definition (a pendulum step), with fields replaced by ``kw``."""
    ph = dict(
        dynamics=um.Lagrangian(rate**2 / 2 - sp.cos(theta)),
        end=um.Event(theta - u1, 1),
        map=um.Map({theta: -u1, rate: rate + u2}),
        on_fail=um.End(0),
    )
    last = dict(
        dynamics=um.Lagrangian(rate**2 / 2 - sp.cos(theta)),
        end=um.Event(theta, 1),
        finish=um.End(rate),
        on_fail=um.End(-sp.Abs(theta)),
    )
    ph.update(kw.pop("phase0", {}))
    last.update(kw.pop("phase1", {}))
    d = dict(
        name="tiny",
        coordinates=[theta],
        state=um.State(q0, (0, 10)),
        controls=[um.Control(u1, (0.01, 1), (0.01, 1)), um.Control(u2, (0, 1), (0, 1))],
        start={theta: 0, rate: q0},
        phases=[um.Phase(**ph), um.Phase(**last)],
    )
    d.update(kw)
    return um.Definition(**d)


def test_tiny_builds():
    m = um.UserModel(tiny())
    assert m.step(0.5, 0.3, 0.1).viable
    s = um.UserModel(tiny(name="tiny_s", structured=True))  # its claim holds
    assert s.step(0.5, 0.3, 0.1).state == m.step(0.5, 0.3, 0.1).state


@pytest.mark.parametrize(
    "kw, match",
    [
        (
            dict(start={theta: 0, rate: q0 + sp.Symbol("k")}),
            r"start\[1\]: the symbol k is not declared",
        ),
        (
            dict(phase0=dict(end=um.Event(theta - sp.Symbol("zz"), 1))),
            r"phases\[0\]\.end: the symbol zz is not declared",
        ),
        (dict(start=[0, q0, 1]), r"start must have 2 values"),
        (
            dict(phase0=dict(dynamics=um.MassMatrix([[1, 0], [0, 1]], [sp.sin(theta)]))),
            r"mass matrix M must be 1 x 1",
        ),
        (
            dict(phase0=dict(end=um.Event(sp.Matrix([theta, rate]), 1))),
            r"phases\[0\]\.end must be a scalar expression",
        ),
        (dict(controls=[]), r"controls: a model has 1 or 2 controls, got 0"),
        (
            dict(controls=[um.Control(s, (0, 1), (0, 1)) for s in (u1, u2, q0)]),
            r"controls: a model has 1 or 2 controls, got 3",
        ),
        (
            dict(phase0=dict(dynamics=um.MassMatrix([[theta - theta]], [sp.sin(theta)]))),
            r"phases\[0\] rhs: the mass matrix is singular",
        ),
        (
            dict(phase0=dict(map=um.Map({theta: -u1, rate: 1 / (u1 - sp.Rational(101, 200))}))),
            r"phases\[0\] map value 1 is not finite at the test point",
        ),
        (dict(structured="yes"), r"structured must be True or False, got 'yes'"),
        (
            dict(
                structured=True,
                phase0=dict(dynamics=um.Lagrangian(rate**2 / 2 - sp.cos(theta) + u2 * theta)),
            ),
            r"structured: phase 0 must not use the controls; it uses u2",
        ),
        (
            dict(structured=True, phase0=dict(end=um.Event(theta - u1 - u2, 1))),
            r"structured: phases\[0\]\.end must depend on one control .*\['u1', 'u2'\]",
        ),
        (
            dict(
                structured=True,
                controls=[um.Control(u1, (0.01, 1), (0.01, 1))],
                phase0=dict(map=um.Map({theta: -u1, rate: rate})),
            ),
            r"structured: the structured path takes two phases, one coordinate and two "
            r"controls; this definition has 2 phases, an ODE state of 2 values and 1 controls",
        ),  # fmt: skip
        (
            dict(structured=True, phase1=dict(finish=um.End(2 * rate))),
            r"structured: phases\[1\]\.finish's result must be the rate",
        ),
        (
            dict(structured=True, phase1=dict(end=um.Event(theta + 0.1, 1))),
            r"structured: phases\[1\]\.end must be the configuration rising through 0",
        ),
        (
            dict(
                structured=True,
                phase1=dict(dynamics=um.Lagrangian(rate**2 / 2 - q0 * sp.cos(theta))),
            ),
            r"structured: phase 1 must not use t, the section state, .*; it uses q0",
        ),  # fmt: skip
        (
            dict(structured=True, phase0=dict(map=um.Map({theta: -u1 - theta, rate: rate}))),
            r"structured: phase 1's start configuration .* give config_min",
        ),
        (dict(structured=True, config_min=0.5), r"config_min must be a finite number < 0"),
        (
            dict(phase0=dict(fails=[um.Event(rate, -1, "tumble")])),
            r"phases\[0\]\.fails\[0\]: failure must be one of",
        ),
    ],
)
def test_definition_errors(kw, match):
    with pytest.raises(um.DefinitionError, match=match):
        um.UserModel(tiny(**kw))


def test_compile_failure_shows_message_and_file(monkeypatch, tmp_path):
    from stepreach.usermodel import build, codegen

    real = codegen.source
    monkeypatch.setattr(build, "source", lambda low: (real(low)[0] + "\nint broken(", real(low)[1]))
    monkeypatch.setenv("STEPREACH_CACHE", str(tmp_path))
    d = tiny(name="tiny_broken")
    with pytest.raises(um.BuildError) as e:
        um.UserModel(d)
    msg = str(e.value)
    assert "error" in msg and "generated file:" in msg
    path = pathlib.Path(msg.rsplit("generated file: ", 1)[1].rstrip(")"))
    assert path.is_file() and "int broken(" in path.read_text()
    assert not [p for p in tmp_path.iterdir() if (p / "layout.json").exists()]  # no entry


def test_no_compiler(monkeypatch):
    import sysconfig

    monkeypatch.setattr(
        sysconfig, "get_config_var", lambda k: "no-such-compiler-xyz" if k == "CC" else None
    )
    with pytest.raises(um.BuildError, match="no C compiler.*install"):
        um.UserModel(tiny(name="tiny_nocc"))


@pytest.fixture(scope="module")
def legmass_ex():
    return example("legmass")


@pytest.mark.parametrize("law", ["mirror", "lead"])
def test_legmass_step_map_matches_builtin(law, legmass_ex):
    ex = legmass_ex
    rng = np.random.default_rng(9)
    n = 200
    q, x, p = rng.uniform(0, 1.4, n), rng.uniform(1e-3, 1.99, n), rng.uniform(-0.2, 1.0, n)
    m = um.UserModel(ex.MIRROR if law == "mirror" else ex.LEAD, mass_ratio=0.3, b=0.4)
    b = stepreach.LegMass(mass_ratio=0.3, b=0.4, law=law)
    r, s = m.step(q, x, p), b.step(q, x, p)
    assert len(set(s.failure_code)) >= 4
    assert np.array_equal(r.failure_code, s.failure_code)
    np.testing.assert_allclose(r.state, s.state, rtol=0, atol=1e-10)
    for k in r.margins:  # the user definition has no torque limit (no torque margins)
        f = np.isfinite(s.margins[k])
        assert np.array_equal(np.isfinite(r.margins[k]), f), k
        np.testing.assert_allclose(r.margins[k][f], s.margins[k][f], rtol=0, atol=1e-10)
    for k in r.outputs:
        np.testing.assert_allclose(r.outputs[k], s.outputs[k], rtol=0, atol=1e-10)


def slip_scipy(s, a, m=80.0, k=8200.0, L0=1.0, g=9.81, E=1877.08):
    """The SLIP's apex map by scipy's DOP853 with event location (None if it fails)."""
    from scipy.integrate import solve_ivp

    y0 = s * E / (m * g)
    st = [0.0, y0, np.sqrt(2 * E * (1 - s) / m), 0.0]
    fl = lambda t, u: [u[2], u[3], 0.0, -g]

    def ev(f, d):
        f.terminal, f.direction = True, d
        return f

    kw = dict(method="DOP853", rtol=1e-12, atol=1e-12)
    r = solve_ivp(fl, (0, 100), st, events=ev(lambda t, u: u[1] - L0 * np.cos(a), -1), **kw)
    u = r.y_events[0][0]
    u = [-L0 * np.sin(a), u[1], u[2], u[3]]

    def sta(t, u):
        leg = np.hypot(u[0], u[1])
        f = k * (L0 - leg) / leg / m
        return [u[2], u[3], f * u[0], f * u[1] - g]

    r = solve_ivp(sta, (0, 100), u, events=ev(lambda t, u: np.hypot(u[0], u[1]) - L0, 1), **kw)
    u = r.y_events[0][0]
    r = solve_ivp(fl, (0, 100), u, events=ev(lambda t, u: u[3], -1), **kw)
    return m * g * r.y_events[0][0][1] / E


def test_slip_one_control_matches_scipy_and_keeps_energy():
    ex = example("slip")
    slip = um.UserModel(ex.SLIP)
    assert slip.nu == 1 and slip.control_names == ("alpha",)
    s, a = np.meshgrid([0.5, 0.6, 0.7], [0.35, 0.45, 0.55])
    r = slip.step(s.ravel(), a.ravel())
    assert r.viable.sum() >= 5 and (~r.viable).sum() >= 1  # some fall, too
    for si, ai, s1, e, ok in zip(s.ravel(), a.ravel(), r.state, r.outputs["energy"], r.viable):
        if ok:
            assert abs(s1 - slip_scipy(si, ai)) < 1e-8
            assert abs(e - 1877.08) < 1e-6
    lo, hi = slip.control_bounds([0.5])
    np.testing.assert_allclose([lo[0, 0], hi[0, 0]], [-np.pi / 18, 7 * np.pi / 18])


def test_c_refuses_a_bad_description():
    """sr_user_def_create checks the description it is given (the Python side fills it)."""
    from stepreach._stepreach_ffi import ffi, lib
    from stepreach.errors import check

    s = ffi.new("sr_user_model *")
    name, state = ffi.new("char[]", b"bad"), ffi.new("char[]", b"q")
    s.name, s.state_name, s.ny, s.nphases = name, state, 2, 1
    out = ffi.new("sr_user_def **")
    for nu, match in ((3, "nu must be 1 or 2"), (1, "nkernels must be 15, got 0")):
        s.nu = nu
        with pytest.raises(stepreach.InvalidArgument, match=match):
            check(lib.sr_user_def_create(s, out))
    s.nkernels = 15
    with pytest.raises(stepreach.InvalidArgument, match="an array of the description is NULL"):
        check(lib.sr_user_def_create(s, out))
    with pytest.raises(stepreach.InvalidArgument, match="definition must not be NULL"):
        check(
            lib.sr_user_model_create(
                ffi.new("sr_model **"), ffi.NULL, ffi.NULL, 0, ffi.NULL, ffi.NULL
            )
        )


@pytest.mark.parametrize("law", ["mirror", "lead"])
def test_legmass_example_regions_match_builtin(legmass_ex, capsys, law):
    """examples/legmass.py as a script (grid 3; the lead law on the generic path, about 20 s):
    its regions (C_n, extended regions, kernel) equal the built-in leg-mass model's within
    1e-9, for either swing law."""
    reg = legmass_ex.main(["--law", law, "--grid", "3"])
    assert "C_1:" in capsys.readouterr().out
    ref = stepreach.compute_regions(
        stepreach.LegMass(mass_ratio=0.3, law=law, p_max=0.25, t_min=0.5),
        0.3,
        grid=3,
        state=(0, 1.5),
    )
    assert_regions_close(reg, ref)


def test_slip_example_runs_a_viable_step_that_keeps_the_energy(capsys):
    """examples/slip.py as a script (grid 3): one apex-to-apex step from s = 0.6, alpha = 0.5
    rad, viable, its energy kept to 1e-6 J (E = 1877.08 J); then its regions (checked against
    scipy in test_slip_regions.py)."""
    ns = example("slip").main(["--grid", "3"])
    out = capsys.readouterr().out
    assert "apex state after one step" in out and "viability kernel:" in out
    assert ns.regions.kernel.shape == (1, 2) and ns.keep.control_names == ("alpha",)
    r = ns.step
    assert r.failure == "none" and bool(r.viable)
    assert abs(float(r.outputs["energy"]) - 1877.08) < 1e-6
    assert 0.0 < float(r.state) < 1.0
