"""stepreach.sweep over a user model ("path/to/file.py:NAME"): an axis of the definition's own
parameter, serial and on a 2-worker dask LocalCluster (the model pickles as its definition and
is rebuilt, or found in the cache, on each worker), the values bitwise the same."""

import json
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
