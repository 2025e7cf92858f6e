"""stepreach.registry is the one table of the models' names, classes, parameters (defaults,
units, ranges), controls and state intervals: the model classes, `stepreach regions`,
`stepreach sweep` and stepreach.sweep agree with it, and its ranges are the ones the C library
checks, at every bound."""

import inspect
import math
import warnings

import numpy as np
import pytest

import stepreach
from stepreach import cli, registry
from stepreach.models import Model, model_names
from stepreach.sweeps import params as sweep_params


def test_every_entry_is_a_c_model_with_its_class_state_and_controls():
    assert set(registry.MODELS) <= set(model_names())
    for name, e in registry.MODELS.items():
        cls = registry.model_class(name)
        m = registry.make_model(name)
        assert type(m) is cls and m.name == name
        assert m.state_names == (e.state[0],)
        assert m.control_names == tuple(c for c, _ in e.controls)
        assert Model.from_spec(m.spec) == m


def test_the_classes_defaults_are_the_registry_s():
    for name in registry.MODELS:
        sig = inspect.signature(registry.model_class(name))
        for k in registry.parameters(name):
            assert sig.parameters[k].default == registry.default(name, k), (name, k)
        for k, p in registry.TOLERANCES.items():
            assert sig.parameters[k].default == p.default, (name, k)


def test_one_leg_mass_default_everywhere(monkeypatch, capsys):
    mu = registry.default("legmass", "mass_ratio")
    assert mu == 0.3
    with pytest.warns(
        FutureWarning,
        match=r"stepreach: LegMass\(\) without mass_ratio uses "
        r"mass_ratio = 0.3.*used 0",
    ):
        implicit = stepreach.LegMass()
    assert implicit.mass_ratio == mu
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        explicit = stepreach.LegMass(mu)  # passed, even the same value: no warning
        assert stepreach.LegMass(mass_ratio=0.0).mass_ratio == 0.0
    assert implicit == explicit
    assert sweep_params.DEFAULTS["mass_ratio"] == mu
    assert sweep_params.make_model("legmass", {**sweep_params.DEFAULTS}) == explicit
    # the command line's default
    seen = {}

    class Stop(Exception):
        pass

    def compute_regions(model, *a, **k):
        seen["model"], seen["state"] = model, k["state"]
        raise Stop

    monkeypatch.setattr(stepreach, "compute_regions", compute_regions)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(Stop):
            cli.main(["regions", "--model", "legmass", "--target", "0.3"])
    assert seen["model"] == explicit
    assert seen["state"] == registry.MODELS["legmass"].default_state


def _bounds(p):
    """(value, accepted) pairs at and just beyond each end of a parameter's range."""
    out = []
    if p.lo is not None:
        out += [(p.lo, not p.lo_open), (np.nextafter(p.lo, -np.inf), False)]
        if p.lo_open:
            out.append((np.nextafter(p.lo, np.inf), True))
    if p.hi is not None:
        out += [(p.hi, not p.hi_open), (np.nextafter(p.hi, np.inf), False)]
        if p.hi_open:
            out.append((np.nextafter(p.hi, -np.inf), True))
    else:
        out.append((1e300, True))
    if p.inf_ok:
        out.append((math.inf, True))
    out.append((math.nan, False))
    return out


@pytest.mark.parametrize("model", list(registry.MODELS))
def test_the_ranges_are_the_ones_c_checks(model):
    names = [k for k in registry.parameters(model) if not registry.param(model, k).choices]
    for k in names:
        p = registry.param(model, k)
        for v, ok in _bounds(p):
            if ok:
                m = registry.make_model(model, **{k: float(v)})
                got = m.limits[k] if k in m.limits else getattr(m, k)
                assert got == v, (model, k, v)
            else:
                with pytest.raises(stepreach.InvalidArgument, match=k):
                    registry.make_model(model, **{k: float(v)})
    for k, p in registry.TOLERANCES.items():
        for v, ok in _bounds(p):
            if p.kind == "int":
                if not math.isfinite(v) or v != int(v):
                    continue
                v = int(v)
            if ok:
                assert registry.make_model(model, **{k: v}).tolerances[k] == v
            else:
                with pytest.raises(stepreach.InvalidArgument, match=k):
                    registry.make_model(model, **{k: v})


def test_a_law_outside_the_choices_is_refused():
    p = registry.param("legmass", "law")
    for law in p.choices:
        assert registry.make_model("legmass", law=law).law == law
    with pytest.raises(stepreach.InvalidArgument, match=r"law must be one of \['lead', 'mirror'\]"):
        registry.make_model("legmass", law="swing")


def test_sweep_tables_are_read_from_the_registry():
    for m in registry.MODELS:
        assert sweep_params.MODEL_PARAMS[m] == registry.parameters(m)
        assert sweep_params.DEFAULT_STATE[m] == registry.MODELS[m].default_state
        for k in registry.parameters(m):
            assert sweep_params.DEFAULTS[k] == registry.default(m, k)
            assert sweep_params.UNITS[k] == registry.param(m, k).unit
    for k in ("grid", "max_steps", "tol"):
        assert sweep_params.DEFAULTS[k] == registry.REGION[k].default


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--model", "lip", "--law", "lead"], "--law applies to --model legmass only"),
        (
            ["--model", "ip", "--b", "0.3", "--tau-max", "1"],
            "--b, --tau-max apply to --model legmass only",
        ),
        (["--model", "lip", "--p-max", "0.2"], "--p-max applies to --model ip or legmass only"),
    ],
)
def test_flags_of_other_models_are_refused_in_words_that_agree(capsys, flags, message):
    rc = cli.main(["regions", "--target", "0.3"] + flags)
    err = capsys.readouterr().err
    assert rc == 2 and message in err, err


def test_regions_help_shows_the_registry_s_defaults_and_ranges(capsys):
    with pytest.raises(SystemExit):
        cli.main(["regions", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "default 0.3" in out and "[0, 10]" in out  # --mass-ratio
    assert "lip [0, 100]" in out  # --t-min: narrower for the LIP


def test_the_region_settings_ranges_are_the_ones_compute_regions_takes():
    ip = stepreach.IP(p_max=0.25, t_min=0.5)
    base = dict(grid=2, max_steps=1, tol=1e-6, kernel=False, scan=(8, 8), progress=False)
    for k in ("grid", "max_steps", "tol"):
        p = registry.REGION[k]
        inside = [p.lo] + ([p.hi] if k != "grid" else [])  # the largest grid is costly
        outside = [
            p.hi + 1 if p.kind == "int" else p.hi * 2,
            p.lo - 1 if p.kind == "int" else p.lo / 2,
        ]
        for v in inside:
            stepreach.compute_regions(ip, 0.3, **{**base, k: v})
        for v in outside:
            with pytest.raises(stepreach.InvalidArgument, match=k):
                stepreach.compute_regions(ip, 0.3, **{**base, k: v})


def test_the_c_models_defaults_are_the_registrys():
    """A model made by name with no parameters (the C library's own defaults) steps exactly as
    the one made with the registry's defaults given."""
    for name in registry.MODELS:
        cls = registry.model_class(name)
        given = cls(**{k: registry.default(name, k) for k in registry.parameters(name)})
        bare = stepreach.Model(name)
        q0, u = np.array([0.3, 0.6]), np.array([[0.5, 0.05], [0.7, 0.3]])
        a, b = given.step_arrays(q0, u), bare.step_arrays(q0, u)
        for k in a.outputs:
            assert a.outputs[k].tobytes() == b.outputs[k].tobytes(), (name, k)
