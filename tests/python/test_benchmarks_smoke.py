"""The benchmark scripts run at tiny sizes and their figures (written with --json) are sane:
rates and ratios positive and finite, step-map counts > 0, closed-form checks exact (no timing
asserts: absolute times on a shared machine mean nothing)."""

import json
import math
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def figures(tmp_path, script, *args, timeout=600):
    """Run benchmarks/<script> with ``args`` and ``--json``; the figures it wrote."""
    out = tmp_path / (script + ".json")
    subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *args, "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=True,
    )
    return json.loads(out.read_text())


def positive(v):
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0


def test_stepmap_benchmark_quick(tmp_path):
    f = figures(tmp_path, "stepmap.py", "--quick")
    c_rows = {k: r for k, r in f["rows"].items() if k.startswith("C/CVODE")}
    assert len(c_rows) == 8 and "closed form (numpy, theta1 and t_st)" in f["rows"]
    for r in f["rows"].values():
        assert positive(r["rate"]) and positive(r["vs_scipy"]) and 0 <= r["err"] < 1e-6
    # the C map at rtol 1e-13 agrees with the closed form far below scipy's rtol 1e-10
    assert c_rows["C/CVODE rtol 1e-13, 1 thread(s)"]["err"] < 1e-10
    assert set(f["equal_accuracy"]) == {"DOP853", "RK45"}
    assert all(positive(v) for v in f["equal_accuracy"].values())
    assert positive(f["threads_2_over_1"]) and positive(f["closed_form_over_c"])


def test_regions_benchmark_quick(tmp_path):
    f = figures(tmp_path, "regions.py", "--quick")
    assert len(f["closed_form"]) == 2 and all(v["steps"] == 3 for v in f["closed_form"].values())
    assert len(f["rows"]) == 4  # 2 cases x grid 12 x threads 1, 2
    for r in f["rows"]:
        assert r["N"] == 12 and r["threads"] in (1, 2) and r["steps"] >= 1
        assert r["evals"] > 0 and positive(r["wall"]) and positive(r["x_cf"])
        assert r["C_error"] < 1e-6 and r["ext_sets_off"] == 0
    for case, by_n in f["speedup_2_over_1"].items():
        assert set(by_n) == {"12"} and positive(by_n["12"]), case
    # threads change nothing but the time: the same step maps with 1 and 2 threads
    for case in f["closed_form"]:
        assert len({r["evals"] for r in f["rows"] if r["case"] == case}) == 1


def test_memory_benchmark_quick(tmp_path):
    f = figures(tmp_path, "memory.py", "--grid", "10", "20", timeout=300)
    assert positive(f["import_mb"]) and [r["N"] for r in f["rows"]] == [10, 20]
    assert all(r["peak_mb"] >= f["import_mb"] for r in f["rows"])
    assert math.isfinite(f["slope_kb_per_state"])


def test_models_benchmark_quick(tmp_path):
    f = figures(tmp_path, "models.py", "--quick")
    assert set(f["step_maps"]) == {"IP", "leg mass, mirror", "leg mass, lead", "LIP"}
    assert f["step_maps"]["IP"]["time_over_ip"] == 1.0
    assert all(positive(v["rate"]) and positive(v["time_over_ip"]) for v in f["step_maps"].values())
    assert len(f["regions"]) == 6  # 2 cases x 3 models
    for r in f["regions"]:
        assert r["evals"] > 0 and positive(r["time_over_ip"])
        assert set(r["converged_at"]) == {"C", "x_st", "p"}
    lip = f["lip_stop"]
    assert lip["evals"] > 0 and lip["nsteps"] >= 1
    # the LIP's stopping target: C_n = [0, c_n] with c_n > 0
    ((lo, hi),) = lip["C_last"]
    assert lo == 0.0 and hi > 0.0


def test_closed_form_benchmark_quick(tmp_path):
    f = figures(tmp_path, "closed_form.py", "--quick", timeout=300)
    assert len(f["rows"]) == 2
    for r in f["rows"]:
        assert r["N"] == 12 and r["evals"] > 0 and r["sets"] > 0
        assert r["sets_off"] == 0 and r["max_d"] < 1e-8
    assert f["sets_off_in_all"] == 0


def test_interrupt_benchmark_quick(tmp_path):
    f = figures(tmp_path, "interrupt.py", "--repeat", "1", timeout=300)
    assert len(f["rows"]) == 3 and all(positive(r["stop_s"]) for r in f["rows"])
    assert f["worst_s"] == max(r["stop_s"] for r in f["rows"])


def test_goals_benchmark_quick(tmp_path):
    f = figures(tmp_path, "goals.py", "--quick", timeout=600)
    g = f["generic"]
    assert g["N"] == 12 and positive(g["maps_per_state_generic"])
    assert positive(g["maps_per_state_structured"]) and positive(g["wall_ratio"])
    assert positive(f["closed_form"]["ratio"]) and positive(f["lead"]["wall"])
    assert f["paper_wall"] is None and f["study_wall"] is None
    assert [r["N"] for r in f["memory"]] == [12, 24] and all(
        positive(r["peak_mb"]) for r in f["memory"]
    )


def test_builds_benchmark_tiny(tmp_path):
    # the generic path on 1 and 2 threads: saved, compared, bitwise the same
    runs = []
    for t in (1, 2):
        npz = tmp_path / f"t{t}.npz"
        args = f"run fig3 4 --path generic --threads {t} --max-steps 2 --save {npz}".split()
        f = figures(tmp_path, "builds.py", *args)
        assert f["N"] == 4 and f["evals"] > 0 and positive(f["maps_per_state"])
        runs.append(f)
    assert runs[0]["evals"] == runs[1]["evals"]
    c = figures(tmp_path, "builds.py", *f"compare {tmp_path}/t1.npz {tmp_path}/t2.npz".split())
    assert c == dict(max_diff=0.0, other_shape=0, bitwise=True)


def test_verify_benchmark_tiny(tmp_path):
    f = figures(tmp_path, "verify.py", "--grid", "12", "--threads", "1", timeout=300)
    assert [r["case"] for r in f["rows"]] == ["fig2", "fig3"]
    for r in f["rows"]:
        assert r["holds"] and r["own_holds"] and r["ends"] > 0 and r["verify_maps"] > 0
        assert positive(r["verify_over_compute"]) and positive(r["own_over_compute"])


def test_verify_benchmark_user_model_tiny(tmp_path):
    args = ["--cases", "fig3", "--grid", "8", "--threads", "1", "--user-grid", "6"]
    f = figures(tmp_path, "verify.py", *args, timeout=300)
    u = f["user"]
    assert u["case"] == "ip_user" and u["N"] == 6 and u["holds"] and u["ends"] > 0
    assert u["dop853_maps"] > 0 and positive(u["dop853_over_compute"])
    assert positive(u["dop853_over_bdf"])
