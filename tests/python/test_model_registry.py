"""The C registry of models is the one list of model names: stepreach.models.model_names()
reads it, every name makes a model, the CLI offers exactly those names, and the C message
for an unknown name lists them."""

import subprocess
import sys

import pytest

from stepreach import InvalidArgument
from stepreach._stepreach_ffi import ffi, lib
from stepreach.models import Model, model_names


def test_model_names_come_from_the_registry():
    names = model_names()
    assert isinstance(names, tuple) and len(names) == len(set(names))
    assert {"ip", "lip", "legmass"} <= set(names)
    for name in names:  # the C model made from each name calls itself by it
        info = ffi.new("sr_model_info *")
        assert lib.sr_model_info_get(Model(name)._m, info) == lib.SR_OK
        assert ffi.string(info.name).decode() == name


def test_every_registered_name_makes_a_model_and_no_other():
    for name in model_names():
        Model(name)
    with pytest.raises(InvalidArgument) as e:
        Model("no_such_model")
    for name in model_names():
        assert f'"{name}"' in str(e.value)


def test_cli_offers_the_registered_models():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "stepreach.cli",
            "regions",
            "--model",
            "no_such_model",
            "--target",
            "0.3",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert "invalid choice: 'no_such_model'" in r.stderr
    offered = r.stderr.split("choose from", 1)[1]
    for name in model_names():
        assert repr(name) in offered
    assert offered.count("'") == 2 * len(model_names())
