"""Provenance and immutable models: a saved result records everything needed to
recompute it and rebuilds its model; models are immutable in fact, picklable and
deep-copyable, and a copy computes bitwise the same results."""

import copy
import json
import math
import pickle

import numpy as np
import pytest

import stepreach
from stepreach import IP, LIP, LegMass, Model, Regions

MODELS = [
    IP(),
    IP(
        p_max=0.25,
        t_min=0.5,
        x_min=0.1,
        x_max=1.5,
        rtol=1e-10,
        atol=1e-12,
        max_steps=5000,
        horizon=50.0,
    ),
    LIP(t_min=0.5, x_max=1.0),
    LegMass(0.3, b=0.4, gyration=0.25, law="lead", lead=0.3, tau_max=0.8, p_max=0.3, t_min=0.2),
    LegMass(0.1),
]

SMALL = dict(grid=4, max_steps=2, tol=1e-6)  # a result made in a moment


@pytest.mark.parametrize("model", MODELS, ids=repr)
def test_pickle_and_deepcopy_give_equal_models_with_bitwise_equal_steps(model):
    th = np.linspace(0.05, 0.9, 41)
    u0 = np.linspace(0.2, 1.2, 41)
    u1 = np.linspace(0.0, 0.3, 41) if model.name != "lip" else np.linspace(0.3, 2.0, 41)
    ref = model.step(th, u0, u1)
    for other in (pickle.loads(pickle.dumps(model)), copy.deepcopy(model), copy.copy(model)):
        assert other == model and hash(other) == hash(model) and type(other) is type(model)
        assert other.spec == model.spec and other._m != model._m  # its own C model
        r = other.step(th, u0, u1)
        assert r.state.tobytes() == ref.state.tobytes()
        for k in ref.outputs:
            assert r.outputs[k].tobytes() == ref.outputs[k].tobytes()


def test_models_with_other_arguments_differ():
    assert IP() != IP(p_max=0.25) and IP() != LIP() and LegMass(0.1) != LegMass(0.2)
    assert IP(p_max=0.25) == IP(p_max=0.25) and len({IP(), IP(), LIP()}) == 2


def test_models_are_immutable():
    ip = IP()
    with pytest.raises(TypeError):
        ip.limits["p_max"] = 0.25
    with pytest.raises(TypeError):
        ip.tolerances["rtol"] = 1e-3
    with pytest.raises(AttributeError, match="immutable"):
        ip.limits = {"p_max": 0.25}
    with pytest.raises(AttributeError, match="immutable"):
        ip.name = "lip"
    with pytest.raises(AttributeError, match="immutable"):
        del ip.params
    lm = LegMass(0.2)
    with pytest.raises(AttributeError, match="immutable"):
        lm.mass_ratio = 0.5
    assert ip.limits["p_max"] == math.inf and lm.mass_ratio == 0.2


def test_a_result_records_the_models_limits_not_a_changed_dict():
    ip = IP()
    try:
        ip.limits["p_max"] = 0.25
    except TypeError:
        pass
    reg = stepreach.compute_regions(ip, 0.3, grid=4, max_steps=1, kernel=False, scan=(6, 6))
    assert reg.limits["p_max"] == math.inf and reg.model_spec["p_max"] == math.inf


@pytest.mark.parametrize("model", MODELS, ids=repr)
def test_from_spec_rebuilds_every_model(model):
    assert Model.from_spec(model.spec) == model
    # and through JSON (inf written as null)
    text = json.dumps(
        {k: (None if v == math.inf else v) for k, v in model.spec.items()}, allow_nan=False
    )
    assert Model.from_spec(json.loads(text)) == model


def test_legmass_spec_holds_every_leg_mass_parameter():
    spec = MODELS[3].spec
    for k, v in dict(
        mass_ratio=0.3,
        b=0.4,
        gyration=0.25,
        law="lead",
        lead=0.3,
        tau_max=0.8,
        p_max=0.3,
        t_min=0.2,
    ).items():
        assert spec[k] == v
    for k in ("x_min", "x_max", "rtol", "atol", "max_steps", "horizon"):
        assert k in spec


@pytest.mark.parametrize("fmt", ["json", "npz"])
def test_saved_result_records_how_it_was_made_and_recomputes_bitwise(tmp_path, fmt):
    model = LegMass(0.2, b=0.45, law="lead", lead=0.4, tau_max=2.0, p_max=0.3)
    kw = dict(SMALL, state=(0.0, 1.5), scan=(6, 5), kernel=True, kernel_max_steps=2)
    reg = stepreach.compute_regions(model, 0.3, threads=2, **kw)
    path = tmp_path / f"r.{fmt}"
    reg.save(path)
    back = Regions.load(path)
    assert back.version == stepreach.__version__
    for k, v in kw.items():
        assert back.options[k] == v
    assert back.options["path"] == "auto"
    assert back.model_spec == model.spec
    assert back.rebuild_model() == model
    again = back.recompute(threads=1)
    assert again.to_json_dict() == reg.to_json_dict()


def test_lip_result_rebuilds_its_model(tmp_path):
    lip = LIP(t_min=0.5, x_max=1.0)
    reg = stepreach.compute_regions(lip, 0.0, **SMALL, state=(0.0, 3.0), scan=(6, 6), kernel=False)
    reg.save(tmp_path / "r.json")
    back = Regions.load(tmp_path / "r.json")
    assert back.rebuild_model() == LIP(t_min=0.5, x_max=1.0)
    assert "p_max" not in back.model_spec
