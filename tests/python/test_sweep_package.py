"""stepreach.sweeps as a package of modules of one concern: the public names of the module it
was stay importable from it, those that moved (the figure to stepreach.plot, the subcommand to
stepreach.cli_sweep) warn and do what their new names do, and no module of it imports another
module's private name."""

import argparse
import os

import pytest

import stepreach

from helpers import TINY_SWEEP
from stepreach import cli_sweep, plot, sweeps

pytest.importorskip("xarray")


def test_public_names_stay_importable():
    old_names = (
        "sweep open_sweep read_log summary sweep_document check_store MODEL_PARAMS REGION_PARAMS "
        "DEFAULTS DEFAULT_STATE UNITS MAX_POINTS FORMAT ATTR LOG REGIONS_DIR STATUS_PENDING "
        "STATUS_DONE STATUS_FAILED"
    )
    for name in old_names.split():
        assert hasattr(sweeps, name), name
    assert stepreach.sweep is sweeps.sweep and stepreach.open_sweep is sweeps.open_sweep
    assert {"params", "store", "runners"} <= {
        os.path.splitext(f)[0] for f in os.listdir(os.path.dirname(sweeps.__file__))
    }


def test_moved_names_warn_and_work():
    with pytest.warns(DeprecationWarning, match=r"stepreach\.sweeps\.parse_axis.*cli_sweep"):
        assert sweeps.parse_axis("0.1,0.2", "--p-max") == cli_sweep.parse_axis("0.1,0.2", "--p-max")
    sub = argparse.ArgumentParser().add_subparsers()
    with pytest.warns(DeprecationWarning, match=r"stepreach\.sweeps\.add_cli.*cli_sweep"):
        sweeps.add_cli(sub)
    assert "sweep" in sub.choices
    ds = stepreach.sweep(
        "ip", p_max=[0.1, 0.25], t_min=[0.4, 0.6], target=0.3, **{**TINY_SWEEP, "max_steps": 2}
    )
    with pytest.warns(DeprecationWarning, match=r"stepreach\.sweeps\.figure.*plot\.sweep_figure"):
        old = sweeps.figure(ds)
    new = plot.sweep_figure(ds)
    assert len(old.axes) == len(new.axes) >= 2
