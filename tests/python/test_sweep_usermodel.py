"""stepreach.sweep over a user model ("path/to/file.py:NAME"): an axis of the definition's own
parameter, serial and on a 2-worker dask LocalCluster (the model pickles as its definition and
is rebuilt, or found in the cache, on each worker), the values bitwise the same."""

import json
import re
import os
import pathlib

import numpy as np
import pytest

pytest.importorskip("sympy")
pytest.importorskip("distributed")

import stepreach  # noqa: E402
from stepreach.sweeps import store  # noqa: E402

# the IP with its push-off held at the parameter p0 (one control, x_st)
MODEL = str(pathlib.Path(__file__).with_name("test_one_control.py")) + ":IP_FIXED_PUSH"
KW = dict(target=0.3, p0=[0.0, 0.1], t_min=0.5, grid=20, max_steps=3, tol=1e-6, scan=(8, 8))
VALUES = [k for k in store.variables(("x_st",)) if k != "seconds"]  # timing aside

SMALL = {k: KW[k] for k in ("grid", "max_steps", "tol", "scan")}  # one sweep point's options


def test_local_cluster_sweep_of_a_user_model_equals_serial_bitwise():
    serial = stepreach.sweep(MODEL, executor="serial", progress=False, **KW)
    assert (serial["status"].values == 1).all() and list(serial["p0"].values) == [0.0, 0.1]
    assert "converged_x_st" in serial and "converged_p" not in serial
    dask = stepreach.sweep(MODEL, workers=2, progress=False, **KW)
    assert dask.attrs["points_computed"] == 2
    workers = {e["worker"] for e in json.loads(dask.attrs["log"])}
    assert workers and os.getpid() not in workers  # computed in the cluster's processes
    for k in VALUES:
        assert np.array_equal(dask[k].values, serial[k].values, equal_nan=True), k
        assert dask[k].dtype == serial[k].dtype, k
    # a point is the region function of that model
    model = stepreach.usermodel.load(MODEL, p0=0.1, t_min=0.5)
    r = stepreach.compute_regions(model, 0.3, **SMALL, progress=False)
    assert serial["C_inf_hi"].values[1] == r.C_inf[-1, 1]
    assert serial["evals"].values[1] == r.stats["evals"]


def test_user_model_sweep_checks_its_parameters():
    with pytest.raises(stepreach.InvalidArgument, match=r"p0 must be in \[0, 1\], got 2"):
        stepreach.sweep(MODEL, executor="serial", progress=False, **{**KW, "p0": [0.0, 2.0]})
    with pytest.raises(stepreach.InvalidArgument, match="has no parameter mass_ratio"):
        stepreach.sweep(MODEL, executor="serial", progress=False, mass_ratio=0.3, **KW)


def _cli_sweep(*args, cwd):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "stepreach.cli", "sweep", "--model", MODEL, *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def test_cli_sweep_of_a_user_model_on_a_local_cluster_equals_the_serial_sweep(tmp_path):
    """`stepreach sweep --model file.py:NAME --param p0=...` on a 2-worker local cluster: the
    store holds the values of stepreach.sweep run serially, bitwise."""
    r = _cli_sweep(
        "--param", "p0=0,0.1", "--t-min", "0.5", "--target", "0.3", "--grid", "20",
        "--max-steps", "3", "--tol", "1e-6", "--scan", "8", "--workers", "2",
        "--store", "s.zarr", cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "sweep of 2 points over p0 (2): 2 computed" in r.stdout
    ds = stepreach.open_sweep(str(tmp_path / "s.zarr"))
    serial = stepreach.sweep(MODEL, executor="serial", progress=False, **KW)
    assert list(ds["p0"].values) == [0.0, 0.1]
    for k in VALUES:
        assert np.array_equal(ds[k].values, serial[k].values, equal_nan=True), k


@pytest.mark.parametrize(
    "args, message",
    [
        (["--param", "p0"], "--param takes NAME=VALUE"),
        (["--param", "p0=2"], r"p0 must be in \[0, 1\], got 2"),
        (["--param", "p0=0", "--param", "p0=0.1"], "--param p0 was given twice"),
        (["--param", "t_min=0.5", "--t-min", "0.5"], "--param t_min sets what a flag"),
        (["--mass-ratio", "0.3"], "has no parameter mass_ratio"),
    ],
)
def test_cli_sweep_of_a_user_model_refuses_bad_parameters(tmp_path, args, message):
    r = _cli_sweep(*args, "--target", "0.3", "--serial", cwd=tmp_path)
    assert r.returncode == 2 and re.search(message, r.stderr), r.stderr
