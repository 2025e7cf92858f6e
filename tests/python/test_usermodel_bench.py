"""benchmarks/usermodel.py at tiny sizes: its figures (written with --json) are positive and
finite (no timing asserts: absolute times on a shared machine mean nothing)."""

import json
import math
import pathlib
import subprocess
import sys

import pytest

pytest.importorskip("sympy")

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_usermodel_benchmark_quick(tmp_path):
    out = tmp_path / "f.json"
    subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "usermodel.py"), "--quick", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    f = json.loads(out.read_text())
    for k in (
        "rate_builtin",
        "rate_user",
        "step_cost_ratio",
        "first_build_s",
        "cache_load_s",
        "import_s",
    ):
        assert isinstance(f[k], float) and math.isfinite(f[k]) and f[k] > 0, k
    assert f["n"] == 200
    for k in ("regions_ratio_structured", "regions_ratio_generic"):
        assert isinstance(f[k], float) and math.isfinite(f[k]) and f[k] > 0, k
    # the example's regions (structured claim) are the built-in IP's
    assert f["regions_grid"] == 10 and f["regions_max_difference"] <= 1e-9
    assert f["evals_structured"] < f["evals_generic"]
