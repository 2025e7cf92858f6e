"""stepreach.sweep: serial and Dask runs agree bitwise, the store survives a killed worker and
Ctrl-C, refuses what is not its sweep, and the command line runs. Tiny sweeps (3 x 3 points,
grid 10, 3 steps) keep this file fast."""

import concurrent.futures
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import stepreach
from stepreach import plot, sweeps
from stepreach.sweeps import runners, store

from helpers import TINY_SWEEP, tree_digest

pytest.importorskip("distributed")
pytest.importorskip("zarr")

AXES = dict(p_max=[0.1, 0.25, 0.4], t_min=[0.4, 0.6, 0.8])
SETTINGS = dict(target=0.3, grid=10, max_steps=3, tol=1e-6, scan=(8, 8))
N = 9
VALUES = [k for k in store.variables(("x_st", "p")) if k != "seconds"]  # timing aside


def run(store=None, **kw):
    return stepreach.sweep("ip", store=store, progress=False, **AXES, **SETTINGS, **kw)


def same(a, b):
    for k in VALUES:
        assert np.array_equal(a[k].values, b[k].values, equal_nan=True), k
        assert a[k].dtype == b[k].dtype, k
    for d in AXES:
        assert np.array_equal(a[d].values, b[d].values), d


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The serial loop: a sweep in this process, written to a store."""
    path = str(tmp_path_factory.mktemp("serial") / "serial.zarr")
    ds = run(path, executor="serial")
    return ds, path


def test_serial_sweep_is_the_region_function_point_by_point(serial):
    ds, _ = serial
    assert ds.attrs["points_computed"] == N and (ds["status"].values == 1).all()
    length = lambda iv: float(np.sum(np.asarray(iv)[:, 1] - np.asarray(iv)[:, 0]))
    for i, j in ((0, 0), (1, 1), (2, 2)):  # the diagonal: one point of each row and column
        pm, tm = AXES["p_max"][i], AXES["t_min"][j]
        r = stepreach.compute_regions(
            stepreach.IP(p_max=pm, t_min=tm),
            0.3,
            grid=10,
            max_steps=3,
            tol=1e-6,
            scan=(8, 8),
            progress=False,
        )
        inf = length(r.C_inf)
        assert ds.ratio_2.values[i, j] == length(r.C[min(2, r.nsteps)]) / inf
        assert ds.ratio_1.values[i, j] == length(r.C[1]) / inf
        assert ds.C_inf_lo.values[i, j] == r.C_inf[0, 0]
        assert ds.C_inf_hi.values[i, j] == r.C_inf[-1, 1]
        assert ds.kernel_length.values[i, j] == length(r.kernel)
        assert ds.evals.values[i, j] == r.stats["evals"]
        conv = r.converged_at.as_dict()
        for k, name in (("C", "converged_C"), ("x_st", "converged_x_st"), ("p", "converged_p")):
            assert ds[name].values[i, j] == (-1 if conv[k] is None else conv[k])
    # the map has both kinds of points: two steps enough, and not
    assert (ds.ratio_2.values >= 0.99).any() and (ds.ratio_2.values < 0.99).any()


def test_local_cluster_two_workers_equals_serial_bitwise(serial, tmp_path):
    ds = run(str(tmp_path / "dask.zarr"), workers=2)
    assert ds.attrs["points_computed"] == N
    same(ds, serial[0])
    log = sweeps.read_log(tmp_path / "dask.zarr")
    assert len({l["worker"] for l in log}) >= 1 and len(log) == N


def test_any_executor_and_the_in_memory_result(serial):
    with concurrent.futures.ThreadPoolExecutor(2) as ex:
        ds = stepreach.sweep(
            "ip", executor=ex, progress=False, p_max=[0.25], t_min=AXES["t_min"], **SETTINGS
        )
    for k in VALUES:
        assert np.array_equal(ds[k].values[0], serial[0][k].values[1], equal_nan=True), k
    assert len(json.loads(ds.attrs["log"])) == 3


def test_rerun_skips_every_finished_point(serial, tmp_path):
    path = str(tmp_path / "copy.zarr")
    shutil.copytree(serial[1], path)
    before = tree_digest(path)
    ds = run(path, executor="serial")
    assert ds.attrs["points_computed"] == 0 and ds.attrs["points_skipped"] == N
    same(ds, serial[0])
    assert tree_digest(path) == before


def test_killed_worker_sweep_completes_every_point_once(serial, tmp_path):
    import distributed

    path = str(tmp_path / "killed.zarr")
    with (
        runners.local_cluster(2) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = list(client.run(os.getpid).values())
        assert len(pids) == 2
        killed = []

        def kill_one(done, total):  # after the first point: 8 are queued or running
            if not killed:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(done)

        ds = stepreach.sweep(
            "ip",
            store=path,
            scheduler=cluster.scheduler_address,
            progress=kill_one,
            **AXES,
            **SETTINGS,
        )
    assert killed == [1]
    assert ds.attrs["points_computed"] == N
    same(ds, serial[0])
    log = sweeps.read_log(path)
    assert sorted(tuple(l["index"]) for l in log) == sorted(np.ndindex(3, 3))  # each once
    assert pids[0] not in {l["worker"] for l in log[1:]}  # the killed worker wrote no later point


def test_a_result_the_cluster_loses_is_computed_again(serial, tmp_path, monkeypatch):
    """A worker killed while its result is gathered can make the client's Future.result
    raise (distributed: "Couldn't gather keys ... rescheduling", then a RuntimeError from its
    event loop): the point is submitted again, not the sweep failed; a point's own error is
    still raised (test_failed_point_is_recorded_not_retried_and_other_errors_stop)."""
    import distributed

    real, lost = distributed.Future.result, []

    def result(self, *a, **kw):
        if not lost:
            lost.append(self.key)
            raise RuntimeError("bound to a different event loop")
        return real(self, *a, **kw)

    monkeypatch.setattr(distributed.Future, "result", result)
    path = str(tmp_path / "lost.zarr")
    ds = run(path, workers=2)
    assert len(lost) == 1 and ds.attrs["points_computed"] == N
    same(ds, serial[0])
    log = sweeps.read_log(path)
    assert sorted(tuple(l["index"]) for l in log) == sorted(np.ndindex(3, 3))  # each once


def _cli_sweep(store, *extra):
    args = "--p-max 0.1,0.25,0.4 --t-min 0.4,0.6,0.8 --target 0.3 --grid 10 --max-steps 3"
    args += " --tol 1e-6 --scan 8"
    return [sys.executable, "-m", "stepreach.cli", "sweep", *args.split(), "--store", store, *extra]


def test_sigint_then_rerun_equals_an_uninterrupted_run(serial, tmp_path):
    path = str(tmp_path / "int.zarr")
    # SIGINT as in a terminal, also when the suite runs as a background job (which ignores it)
    p = subprocess.Popen(
        _cli_sweep(path, "--workers", "2"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    log = os.path.join(path, "log", "points.jsonl")
    t0 = time.monotonic()
    while time.monotonic() - t0 < 300:
        if os.path.exists(log) and os.path.getsize(log) > 0:
            break
        if p.poll() is not None:
            break
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGINT)  # as Ctrl-C on a terminal: the whole process group
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "interrupted" in err
    first = sweeps.read_log(path)
    st = stepreach.open_sweep(path)["status"].values
    assert 1 <= len(first) < N, "the interrupt must fall inside the sweep"
    assert int((st == 1).sum()) == len(first)  # every point written is logged, and only those
    r = subprocess.run(
        _cli_sweep(path, "--workers", "2"), capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr
    assert f"{N - len(first)} computed, {len(first)} already in the store" in r.stdout
    log2 = sweeps.read_log(path)
    assert sorted(tuple(l["index"]) for l in log2) == sorted(np.ndindex(3, 3))  # none twice
    assert len({l["run"] for l in log2}) == 2
    ds = stepreach.open_sweep(path)
    assert (ds["status"].values == 1).all()
    same(ds, serial[0])  # the uninterrupted run


def test_store_made_for_another_sweep_is_refused(serial, tmp_path):
    path = str(tmp_path / "other.zarr")
    shutil.copytree(serial[1], path)
    before = tree_digest(path)
    with pytest.raises(
        ValueError, match=r"axis t_min: \[0.4, 0.6, 0.8\] in the store, \[0.4, 0.6\] here"
    ):
        stepreach.sweep(
            "ip", store=path, executor="serial", p_max=AXES["p_max"], t_min=[0.4, 0.6], **SETTINGS
        )
    with pytest.raises(ValueError, match=r"grid: 10 in the store, 12 here"):
        stepreach.sweep("ip", store=path, executor="serial", **AXES, **{**SETTINGS, "grid": 12})
    with pytest.raises(
        ValueError, match=r"axes: \['p_max', 't_min'\] in the store, \['t_min', 'p_max'\]"
    ):
        stepreach.sweep(
            "ip",
            store=path,
            executor="serial",
            t_min=AXES["t_min"],
            p_max=AXES["p_max"],
            **SETTINGS,
        )
    with pytest.raises(ValueError, match=r"scan: "):
        stepreach.sweep(
            "ip", store=path, executor="serial", **AXES, **{**SETTINGS, "scan": (10, 10)}
        )
    with pytest.raises(ValueError, match=r"model: 'ip' in the store, 'lip' here"):
        stepreach.sweep(
            "lip",
            store=path,
            executor="serial",
            t_min=AXES["t_min"],
            target=0.0,
            grid=10,
            max_steps=3,
            tol=1e-6,
            scan=(8, 8),
        )
    assert tree_digest(path) == before


def test_corrupt_store_and_paths_that_are_not_stores(serial, tmp_path):
    # a plain file
    f = tmp_path / "file.zarr"
    f.write_bytes(b"not a store")
    with pytest.raises(ValueError, match="is not a folder"):
        run(str(f), executor="serial")
    assert f.read_bytes() == b"not a store"
    # a folder with other things in it
    d = tmp_path / "folder"
    d.mkdir()
    (d / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not a Zarr store"):
        run(str(d), executor="serial")
    assert os.listdir(d) == ["notes.txt"]
    # a Zarr store that is not a sweep
    import zarr

    z = str(tmp_path / "plain.zarr")
    zarr.open_group(z, mode="w", zarr_format=3)
    before = tree_digest(z)
    with pytest.raises(ValueError, match="not a stepreach sweep"):
        run(z, executor="serial")
    assert tree_digest(z) == before
    # corrupt: the group metadata, a missing variable, a status chunk that is not Zarr data
    # and a sweep description whose axes are not [name, values] pairs
    for damage, msg in (
        ("meta", "metadata cannot be read"),
        ("var", "variable 'ratio_2' is missing"),
        ("chunk", "status unreadable"),
        ("axes 5", "axes must be a list"),
        ("axes [[1]]", "axes must be a list"),
    ):
        c = str(tmp_path / f"corrupt-{damage.replace(' ', '')}.zarr")
        shutil.copytree(serial[1], c)
        if damage.startswith("axes"):
            meta = os.path.join(c, "zarr.json")
            with open(meta) as fh:
                top = json.load(fh)
            doc = json.loads(top["attributes"]["stepreach_sweep"])
            doc["axes"] = json.loads(damage.split(" ", 1)[1])
            top["attributes"]["stepreach_sweep"] = json.dumps(doc)
            with open(meta, "w") as fh:
                json.dump(top, fh)
        elif damage == "meta":
            with open(os.path.join(c, "zarr.json"), "r+b") as fh:
                fh.write(b"{{{{")
        elif damage == "var":
            shutil.rmtree(os.path.join(c, "ratio_2"))
        else:
            with open(os.path.join(c, "status", "c", "1", "1"), "wb") as fh:
                fh.write(b"\x01\x02\x03")
        before = tree_digest(c)
        with pytest.raises(stepreach.InvalidFile, match=msg):
            run(c, executor="serial")
        assert tree_digest(c) == before, damage
    # an empty folder is made into the store
    e = tmp_path / "empty.zarr"
    e.mkdir()
    ds = stepreach.sweep(
        "ip", store=str(e), executor="serial", progress=False, p_max=[0.25], t_min=0.5, **SETTINGS
    )
    assert (ds.status.values == 1).all()


@pytest.mark.parametrize(
    "kw, msg",
    [
        (dict(p_max=[0.1, -1.0]), r"p_max = -1.0.*p_max must be >= 0"),
        (dict(t_min=[0.1, 2000.0]), r"t_min must be finite and in \[0, 1000\]"),
        (dict(x_max=[0.5, 3.0]), r"x_max must be finite and in"),
        (dict(grid=1), r"grid must be an int in \[2, 1000000\], got 1"),
        (dict(max_steps=[2, 0]), r"max_steps must be an int in \[1, 1000\], got 0"),
        (dict(tol=1.0), r"tol must be in \[1e-11, 1e-2\], got 1.0"),
        (dict(target=1.5), r"target must be in the state interval \[0, 1\]"),
        (dict(p_max=[0.1, 0.1]), r"p_max values must be distinct"),
        (dict(p_max=[]), r"p_max must hold at least one value"),
        (dict(p_max="0.1"), r"p_max must be a number"),
        (dict(mass_ratio=0.3), r"model 'ip' has no parameter mass_ratio"),
        (dict(scan=2), r"scan must be an int in \[3, 1000\]"),
        (dict(workers=0), r"workers must be an int in \[1, 1024\], got 0"),
        (dict(executor=object()), r"executor must be a concurrent.futures.Executor"),
        (dict(save_regions=True), r"save_regions needs a store"),
    ],
)
def test_bad_input_names_the_parameter_and_its_range(kw, msg):
    base = dict(target=0.3, grid=10, max_steps=3, tol=1e-6, p_max=[0.25], t_min=0.5)
    base.update(kw)
    with pytest.raises(ValueError, match=msg):
        stepreach.sweep("ip", progress=False, **base)


def test_bad_law_and_model():
    with pytest.raises(ValueError, match=r"law must be one of \['lead', 'mirror'\], got 'swing'"):
        stepreach.sweep("legmass", law=["mirror", "swing"], target=0.3)
    with pytest.raises(ValueError, match=r"model must be one of \['ip', 'legmass', 'lip'\]"):
        stepreach.sweep("slip", target=0.3)


def test_failed_point_is_recorded_not_retried_and_other_errors_stop(serial, tmp_path, monkeypatch):
    real = runners.summarize
    calls = []

    def flaky(model, target, options):
        calls.append(model.limits["p_max"])
        if model.limits["p_max"] == 0.25 and model.limits["t_min"] == 0.6:
            raise stepreach.SolverError("CVODE failed (test)")
        return real(model, target, options)

    monkeypatch.setattr(runners, "summarize", flaky)
    path = str(tmp_path / "fail.zarr")
    small = dict(p_max=[0.25], t_min=[0.4, 0.6], **SETTINGS)
    ds = stepreach.sweep("ip", store=path, executor="serial", progress=False, **small)
    assert ds.status.values.tolist() == [[1, 2]]
    assert (
        np.isnan(ds.ratio_2.values[0, 1])
        and ds.ratio_2.values[0, 0] == serial[0].ratio_2.values[1, 0]
    )
    err = [l for l in sweeps.read_log(path) if l["status"] == 2]
    assert len(err) == 1 and "CVODE failed (test)" in err[0]["error"]
    calls.clear()
    ds = stepreach.sweep("ip", store=path, executor="serial", progress=False, **small)
    assert calls == [] and ds.attrs["points_computed"] == 0

    # an error that is not the computation's (here: any other exception) stops the sweep and
    # marks nothing: the points stay to be computed
    def broken(model, target, options):
        raise RuntimeError("lost")

    monkeypatch.setattr(runners, "summarize", broken)
    path2 = str(tmp_path / "broken.zarr")
    with pytest.raises(RuntimeError, match="lost"):
        stepreach.sweep("ip", store=path2, executor="serial", progress=False, **small)
    assert (stepreach.open_sweep(path2).status.values == 0).all()


def test_save_regions_beside_the_store(tmp_path):
    path = str(tmp_path / "reg.zarr")
    ds = stepreach.sweep(
        "ip",
        store=path,
        executor="serial",
        progress=False,
        save_regions=True,
        p_max=[0.25],
        t_min=[0.5, 0.8],
        **SETTINGS,
    )
    r = stepreach.Regions.load(os.path.join(path, "regions", "0_1.npz"))
    assert r.limits["t_min"] == 0.8 and r.limits["p_max"] == 0.25
    assert ds.C_inf_hi.values[0, 1] == r.C_inf[-1, 1]
    assert stepreach.open_sweep(path).status.values.tolist() == [[1, 1]]


def test_cli_smoke_plot_summary_and_errors(serial, tmp_path):
    path = str(tmp_path / "cli.zarr")
    shutil.copytree(serial[1], path)  # the CLI continues the finished store: nothing computed
    png, js = str(tmp_path / "map.png"), str(tmp_path / "s.json")
    cmd = _cli_sweep(path, "--plot", png, "--summary", js, "--serial")
    r = subprocess.run(
        cmd[: cmd.index("--scan")] + cmd[cmd.index("--scan") + 2 :],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2 and "scan: [8, 8] in the store, [32, 32] here" in r.stderr
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "sweep of 9 points over p_max (3), t_min (3): 0 computed, 9 already" in r.stdout
    with open(png, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    s = json.load(open(js))
    assert s["dims"] == ["p_max", "t_min"] and s["done"] == 9
    assert s["variables"]["ratio_2"] == serial[0].ratio_2.values.tolist()
    # a new store, one axis given as a range: computed here
    path2 = str(tmp_path / "cli2.zarr")
    cmd[cmd.index(path)] = path2
    cmd[cmd.index("0.1,0.25,0.4")] = "0.25"
    cmd[cmd.index("0.4,0.6,0.8")] = "0.5:0.8:2"
    cmd = cmd[: cmd.index("--plot")] + cmd[cmd.index("--plot") + 2 :]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "sweep of 2 points over t_min (2): 2 computed, 0 already" in r.stdout
    s = json.load(open(js))
    assert s["dims"] == ["t_min"] and s["axes"]["t_min"] == [0.5, 0.8] and s["done"] == 2
    assert s["variables"]["ratio_2"][1] == serial[0].ratio_2.values[1, 2]  # p_max 0.25, t_min 0.8
    bad = subprocess.run(
        [sys.executable, "-m", "stepreach.cli", "sweep", "--p-max", "0.1:0.5", "--target", "0.3"],
        capture_output=True,
        text=True,
    )
    assert (
        bad.returncode == 2
        and "--p-max must be a value (0.3), a range START:STOP:COUNT" in bad.stderr
    )


def test_figure_with_the_leg_mass_panel(serial):
    ds = serial[0]
    # a leg-mass sweep's Dataset, built in memory (computing one takes minutes)
    mem = store.MemoryStore((3, 2), store.variables(("x_st", "p")))
    mem.arrays["status"][:] = 1
    mem.arrays["ratio_2"][:] = [[0.95, 0.95], [0.96, 0.97], [0.97, 0.98]]
    mem.arrays["ratio_1"][:] = 0.7
    axes = [("mass_ratio", [0.0, 0.25, 0.5]), ("law", ["mirror", "lead"])]
    doc = store.document(
        "legmass",
        axes,
        dict(target=0.3, grid=40, p_max=None, t_min=0.0),
        (0, 1.5),
        True,
        ("x_st", "p"),
    )
    lm = store.memory_dataset(mem, axes, doc, store.variables(("x_st", "p")))
    fig = plot.sweep_figure(ds, legmass=lm)
    assert len(fig.axes) >= 3
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("Fig. 3" in t for t in labels)  # (0.25, 0.5) lies on this map
    with pytest.raises(ValueError, match="not an axis"):
        plot.sweep_figure(ds, x="grid", y="t_min")


def test_benchmark_quick_prints_its_figures():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run(
        [sys.executable, os.path.join(root, "benchmarks", "sweep.py"), "--quick"],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    ).stdout
    assert "speed-up 2 workers over 1:" in out and "executor overhead per point:" in out


def test_ratio_2_is_not_made_up_when_C_2_was_not_computed():
    # max_steps 1: C_2 is not computed; it is C_inf only if C_1 already was (converged)
    ds = stepreach.sweep("ip", p_max=[0.1, 0.25], target=0.3, **{**TINY_SWEEP, "grid": 8})
    for i in range(2):
        conv = int(ds["converged_C"].values[i])
        r2 = float(ds["ratio_2"].values[i])
        assert math.isnan(r2) if conv < 0 else r2 == 1.0, (conv, r2)
    assert (ds["converged_C"].values < 0).any()  # a case where ratio_2 is NaN, not 1.0


@pytest.mark.parametrize(
    "extra, word",
    [
        (["--target", "0.3", "--target", "0.5"], "--target was given 2 times"),
        (["--target", "0.3", "--grid", "1e3"], "--grid takes integers"),
        (["--target", "0.3", "--plot", "x.png"], "--plot maps two numeric axes"),
        (
            ["--model", "legmass", "--law", "mirror,lead", "--target", "0.3", "--plot", "x.png"],
            "a law axis is not mapped",
        ),
    ],
)
def test_cli_refuses_before_sweeping(tmp_path, extra, word):
    # each is refused before any point is computed (no store, no file made)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "stepreach.cli",
            "sweep",
            "--p-max",
            "0.1,0.2",
            "--max-steps",
            "1",
            "--serial",
            "--store",
            "s.zarr",
        ]
        + extra,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert r.returncode == 2 and word in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []
