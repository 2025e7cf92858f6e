"""The sweep store: one sweep at a time (two at once on one store, also on one not made yet),
damaged stores refused, complete stores only read (also read-only), "." as a store, the
save_regions setting kept, consolidated metadata. Tiny sweeps (2 x 3 points, grid 10,
2 steps, in this process) keep this file fast."""

import builtins
import contextlib
import errno
import io
import json
import math
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

import stepreach
from stepreach import sweeps
from stepreach.sweeps import runners, store

from helpers import tree_digest

pytest.importorskip("zarr")
pytest.importorskip("xarray")

AXES = dict(p_max=[0.1, 0.25], t_min=[0.4, 0.6, 0.8])
SETTINGS = dict(target=0.3, grid=10, max_steps=2, tol=1e-6, scan=(8, 8))
N = 6
CLI = (
    "sweep --p-max 0.1,0.25 --t-min 0.4,0.6,0.8 --target 0.3 --grid 10 --max-steps 2 "
    "--tol 1e-6 --scan 8 --serial"
).split()


def run(path, **kw):
    return stepreach.sweep(
        "ip", store=path, executor="serial", progress=False, **{**AXES, **SETTINGS, **kw}
    )


def partial_store(path, monkeypatch, pending=(0.8,), **kw):
    """A store whose points at the t_min values ``pending`` are left to compute (neither
    computed nor written); the others done."""
    real_summarize, real_write = runners.summarize, store.ZarrStore.write

    def summarize(model, target, options):
        if model.limits["t_min"] in pending:
            return {}, None
        return real_summarize(model, target, options)

    def write(self, idx, res, run):
        if AXES["t_min"][idx[1]] not in pending:
            real_write(self, idx, res, run)

    with monkeypatch.context() as m:
        m.setattr(runners, "summarize", summarize)
        m.setattr(store.ZarrStore, "write", write)
        run(path, **kw)


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    """A finished store of the 6 points."""
    path = str(tmp_path_factory.mktemp("done") / "done.zarr")
    ds = run(path)
    assert (ds.status.values == store.STATUS_DONE).all()
    return path


def copy_of(done, tmp_path, name="copy.zarr"):
    path = str(tmp_path / name)
    shutil.copytree(done, path)
    return path


# ---- one sweep at a time ----

# a `stepreach sweep` whose first point waits for the file "release" (so that the two runs
# overlap, whatever the machine's speed), started when the file "go" appears
GATED = r"""
import os, sys, time
import xarray, zarr
import stepreach.cli
from stepreach.sweeps import runners
d, me = sys.argv[1], sys.argv[2]
real = runners.summarize
def gated(model, target, options):
    flag = os.path.join(d, "computing-" + me)
    if not os.path.exists(flag):
        open(flag, "w").close()
        while not os.path.exists(os.path.join(d, "release")):
            time.sleep(0.005)
    return real(model, target, options)
runners.summarize = gated
open(os.path.join(d, "ready-" + me), "w").close()
while not os.path.exists(os.path.join(d, "go")):
    time.sleep(0.001)
sys.exit(stepreach.cli.main(sys.argv[3:]))
"""


def wait_for(cond, procs, what):
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > 300:  # a guard against a hang, not a measurement
            for p in procs:
                p.kill()
            raise AssertionError(
                f"waited 300 s for {what}: "
                + " | ".join((p.communicate()[1] or "")[-2000:] for p in procs)
            )
        time.sleep(0.005)


def gated_runs(flags, path, count):
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", GATED, str(flags), str(i), *CLI, "--store", path],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(count)
    ]
    f = lambda name: os.path.exists(os.path.join(flags, name))
    wait_for(
        lambda: all(f(f"ready-{i}") or procs[i].poll() is not None for i in range(count)),
        procs,
        "the runs to start",
    )
    open(os.path.join(flags, "go"), "w").close()
    return procs, f


def two_at_once(tmp_path, path):
    flags = tmp_path / "flags"
    flags.mkdir()
    procs, f = gated_runs(flags, path, 2)
    # released when one run has stopped or both are computing: the runs overlap
    wait_for(
        lambda: any(p.poll() is not None for p in procs) or (f("computing-0") and f("computing-1")),
        procs,
        "a run to stop or both to compute",
    )
    open(os.path.join(flags, "release"), "w").close()
    outs = [p.communicate(timeout=600) for p in procs]
    return procs, outs


def check_one_computed_the_other_refused(procs, outs, path):
    rcs = [p.returncode for p in procs]
    assert sorted(rcs) == [0, 2], outs
    win, lose = (0, 1) if rcs[0] == 0 else (1, 0)
    assert f"{N} computed, 0 already in the store" in outs[win][0], outs[win]
    assert (
        f"stepreach: error: --store {path!r} is in use by another sweep (pid {procs[win].pid})"
    ) in outs[lose][1], outs[lose][1]
    log = sweeps.read_log(path)
    assert len(log) == N and sorted(tuple(l["index"]) for l in log) == sorted(np.ndindex(2, 3))
    assert (stepreach.open_sweep(path).status.values == store.STATUS_DONE).all()


def test_two_sweeps_at_once_on_a_pending_store_compute_each_point_once(tmp_path, monkeypatch):
    path = str(tmp_path / "pending.zarr")
    partial_store(path, monkeypatch, pending=tuple(AXES["t_min"]))
    assert (stepreach.open_sweep(path).status.values == store.STATUS_PENDING).all()
    procs, outs = two_at_once(tmp_path, path)
    check_one_computed_the_other_refused(procs, outs, path)


@pytest.mark.parametrize("where", ["absent", "an empty folder"])
def test_two_sweeps_at_once_on_a_store_not_made_yet(tmp_path, where):
    path = str(tmp_path / "new.zarr")
    if where != "absent":
        os.mkdir(path)
    procs, outs = two_at_once(tmp_path, path)
    check_one_computed_the_other_refused(procs, outs, path)
    assert [n for n in os.listdir(tmp_path) if n.endswith(".partial")] == []


def test_losing_the_race_to_make_the_store_opens_the_winners(done, tmp_path, monkeypatch):
    # another sweep renames its new store into place between our check and our rename
    path = str(tmp_path / "race.zarr")
    real_rename = os.rename

    def rename(src, dst, *a, **k):
        if os.fspath(dst) == os.path.abspath(path) and not os.path.exists(path):
            shutil.copytree(done, path)  # the other sweep's store, finished
        return real_rename(src, dst, *a, **k)

    monkeypatch.setattr(os, "rename", rename)
    ds = run(path)
    assert ds.attrs["points_computed"] == 0 and ds.attrs["points_skipped"] == N
    assert [n for n in os.listdir(tmp_path) if n.endswith(".partial")] == []


def test_a_store_in_use_is_refused_naming_the_pid_and_the_lock_goes_with_the_process(
    tmp_path, monkeypatch
):
    path = str(tmp_path / "held.zarr")
    partial_store(path, monkeypatch, pending=tuple(AXES["t_min"]))
    # held here, through another open file (flock locks of two opens exclude each other)
    held = store.Lock(os.path.join(path, store.LOCK), path)
    before = tree_digest(path)
    with pytest.raises(
        store.StoreInUse, match=rf"is in use by another sweep \(pid {os.getpid()}\)"
    ):
        run(path)
    assert tree_digest(path) == before  # nothing written
    held.release()
    # a sweep killed with SIGKILL while it holds the lock does not block the store
    flags = tmp_path / "flags"
    flags.mkdir()
    procs, f = gated_runs(flags, path, 1)
    wait_for(lambda: f("computing-0") or procs[0].poll() is not None, procs, "the run to compute")
    assert procs[0].poll() is None, procs[0].communicate()
    with pytest.raises(stepreach.StepreachError, match=rf"\(pid {procs[0].pid}\)"):
        run(path)
    os.kill(procs[0].pid, signal.SIGKILL)
    procs[0].communicate(timeout=60)
    ds = run(path)
    assert ds.attrs["points_computed"] == N and (ds.status.values == store.STATUS_DONE).all()
    with open(os.path.join(path, store.LOCK)) as fh:
        assert fh.read() == ""  # let go: no pid left in it


# ---- damaged stores ----


def _set_chunk(path, name, data):
    with open(os.path.join(path, name, "c", "1", "1"), "wb") as fh:
        fh.write(data)


def _edit_meta(path, name, key, value):
    meta = os.path.join(path, name, "zarr.json")
    with open(meta) as fh:
        m = json.load(fh)
    m[key] = value
    with open(meta, "w") as fh:
        json.dump(m, fh)


@pytest.mark.parametrize(
    "damage, msg",
    [
        (
            "status 3",
            r"status holds 3 at index \[1, 1\] \(1 of 6 values are no status; the codes "
            r"are 0 \(not computed\), 1 \(done\), 2 \(failed\)\)",
        ),
        ("status 7", r"status holds 7 at index \[1, 1\]"),
        ("no p_max", r"coordinate 'p_max' \(the values of axis p_max\) is missing"),
        ("no t_min", r"coordinate 't_min' \(the values of axis t_min\) is missing"),
        ("p_max value", r"coordinate 'p_max' holds \[0.15, 0.25\], the sweep's axis \[0.1, 0.25\]"),
        ("dtype", r"variable 'evals' has dtype int32, a sweep's is int64"),
        ("dims", r"variable 'ratio_2' has dimensions \['t_min', 'p_max'\], the axes are"),
        ("no status", r"variable 'status' is missing"),
    ],
)
def test_a_damaged_store_is_refused_naming_the_damage(done, tmp_path, damage, msg):
    import zarr

    path = copy_of(done, tmp_path)
    if damage.startswith("status "):
        _set_chunk(path, "status", bytes([int(damage.split()[1])]))
    elif damage.startswith("no "):
        shutil.rmtree(os.path.join(path, damage.split()[1]))
    elif damage == "p_max value":
        zarr.open_array(os.path.join(path, "p_max"), mode="r+", zarr_format=3)[0] = 0.15
    elif damage == "dtype":
        _edit_meta(path, "evals", "data_type", "int32")
    else:
        _edit_meta(path, "ratio_2", "dimension_names", ["t_min", "p_max"])
    before = tree_digest(path)
    with pytest.raises(stepreach.InvalidFile, match=rf"store {path!r} is corrupt: {msg}.*refused"):
        run(path)
    with pytest.raises(stepreach.InvalidFile, match=msg):
        stepreach.open_sweep(path)
    assert tree_digest(path) == before


def test_a_missing_log_on_a_complete_store_is_no_error(done, tmp_path):
    path = copy_of(done, tmp_path)
    shutil.rmtree(os.path.join(path, "log"))
    before = tree_digest(path)
    ds = run(path)
    assert ds.attrs["points_computed"] == 0 and ds.attrs["points_skipped"] == N
    assert tree_digest(path) == before  # only read
    with pytest.raises(stepreach.InvalidFile, match=r"has no log \(log/points.jsonl\)"):
        sweeps.read_log(path)


def test_a_missing_log_is_begun_anew_when_points_are_left(tmp_path, monkeypatch):
    path = str(tmp_path / "nolog.zarr")
    partial_store(path, monkeypatch)
    assert (stepreach.open_sweep(path).status.values == store.STATUS_DONE).sum() == 4
    shutil.rmtree(os.path.join(path, "log"))
    with pytest.warns(
        RuntimeWarning,
        match=r"stepreach: store .* had no log/points.jsonl: a new "
        r"log is begun \(the lines of the 4 points",
    ):
        ds = run(path)
    assert ds.attrs["points_computed"] == 2 and (ds.status.values == store.STATUS_DONE).all()
    assert sorted(tuple(l["index"]) for l in sweeps.read_log(path)) == [(0, 2), (1, 2)]


# ---- complete and special stores ----


def _forbid_writes(monkeypatch, root):
    """Every write under ``root`` fails as on a read-only mount (for a root user, whom
    chmod does not stop)."""
    root = os.path.realpath(root)

    def inside(p):
        if isinstance(p, int):
            return False
        q = os.path.realpath(os.fsdecode(os.fspath(p)))
        return q == root or q.startswith(root + os.sep)

    def refuse(p):
        raise OSError(errno.EROFS, "Read-only file system", os.fsdecode(os.fspath(p)))

    real_open, real_os_open = builtins.open, os.open

    def fake_open(file, mode="r", *a, **k):
        if inside(file) and any(c in mode for c in "wax+"):
            refuse(file)
        return real_open(file, mode, *a, **k)

    writing = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND

    def fake_os_open(path, flags, *a, **k):
        if inside(path) and flags & writing:
            refuse(path)
        return real_os_open(path, flags, *a, **k)

    monkeypatch.setattr(builtins, "open", fake_open)
    monkeypatch.setattr(io, "open", fake_open)
    monkeypatch.setattr(os, "open", fake_os_open)
    for name in ("mkdir", "rmdir", "remove", "unlink", "rename", "replace"):
        real = getattr(os, name)

        def fake(*a, _real=real, **k):
            if any(inside(p) for p in a[:2] if isinstance(p, (str, bytes, os.PathLike))):
                refuse(a[0])
            return _real(*a, **k)

        monkeypatch.setattr(os, name, fake)


def _read_only(path, monkeypatch):
    for root, dirs, files in os.walk(path):
        for n in dirs + files + ["."]:
            p = os.path.join(root, n)
            os.chmod(p, os.stat(p).st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    if os.geteuid() == 0:
        _forbid_writes(monkeypatch, path)


def _writable(path):
    for root, dirs, files in os.walk(path):
        for n in dirs + files + ["."]:
            p = os.path.join(root, n)
            os.chmod(p, os.stat(p).st_mode | stat.S_IWUSR)


def test_a_complete_store_reads_on_a_read_only_mount(done, tmp_path, monkeypatch):
    path = copy_of(done, tmp_path)
    before = tree_digest(path)
    _read_only(path, monkeypatch)
    try:
        ds = run(path)
    finally:
        monkeypatch.undo()
        _writable(path)
    assert ds.attrs["points_computed"] == 0 and ds.attrs["points_skipped"] == N
    assert (ds.status.values == store.STATUS_DONE).all()
    same = stepreach.open_sweep(done)
    assert np.array_equal(ds.ratio_2.values, same.ratio_2.values, equal_nan=True)
    assert tree_digest(path) == before


def test_a_read_only_store_with_points_left_is_refused_clearly(tmp_path, monkeypatch):
    path = str(tmp_path / "ro.zarr")
    partial_store(path, monkeypatch)
    before = tree_digest(path)
    _read_only(path, monkeypatch)
    try:
        with pytest.raises(
            stepreach.InvalidArgument,
            match=rf"store {path!r} cannot be written \(.*\): 2 points are left",
        ):
            run(path)
    finally:
        monkeypatch.undo()
        _writable(path)
    assert tree_digest(path) == before


def test_dot_and_a_trailing_separator_name_the_folder(tmp_path, monkeypatch):
    here = tmp_path / "here"
    here.mkdir()
    r = subprocess.run(
        [sys.executable, "-m", "stepreach.cli", *CLI, "--store", "."],
        capture_output=True,
        text=True,
        cwd=here,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert f"{N} computed, 0 already in the store" in r.stdout
    assert os.path.isfile(here / "zarr.json") and len(sweeps.read_log(here)) == N
    monkeypatch.chdir(here)
    for name in (".", "./", str(here) + os.sep):
        ds = run(name)
        assert ds.attrs["points_computed"] == 0, name
    monkeypatch.chdir(tmp_path)
    ds = run("here/")
    assert ds.attrs["points_computed"] == 0
    # a folder not made yet, named with a separator at its end
    ds = run("sub.zarr" + os.sep, p_max=[0.25], t_min=[0.5])
    assert ds.attrs["points_computed"] == 1 and os.path.isfile(tmp_path / "sub.zarr" / "zarr.json")
    assert [n for n in os.listdir(tmp_path) if n.endswith(".partial")] == []
    # "..": a folder with other things in it, refused
    monkeypatch.chdir(here)
    with pytest.raises(stepreach.InvalidArgument, match=r"store '\.\.' is a folder but not a Zarr"):
        run("..")


# ---- save_regions kept ----


def test_save_regions_is_kept_and_a_resume_without_it_refused(tmp_path, monkeypatch):
    path = str(tmp_path / "reg.zarr")
    partial_store(path, monkeypatch, save_regions=True)
    before = tree_digest(path)
    with pytest.raises(
        stepreach.InvalidArgument,
        match=r"save_regions: True in the store, False here \(the store keeps",
    ):
        run(path)
    assert tree_digest(path) == before
    r = subprocess.run(
        [sys.executable, "-m", "stepreach.cli", *CLI, "--store", path],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 2 and "save_regions: True in the store, False here" in r.stderr
    ds = run(path, save_regions=True)
    assert ds.attrs["points_computed"] == 2
    names = sorted(os.listdir(os.path.join(path, store.REGIONS_DIR)))
    assert [n for n in names if n.endswith(".npz")] == sorted(
        store.regions_name(i) for i in np.ndindex(2, 3)
    )
    # a saved result lost: the store is damaged
    os.remove(os.path.join(path, store.REGIONS_DIR, "1_0.npz"))
    with pytest.raises(
        stepreach.InvalidFile,
        match=r"regions/ lacks the saved result of 1 "
        r"point\(s\) done \(first: 1_0.npz\)",
    ):
        run(path, save_regions=True)
    # and the other way: a store without saved results is not continued with them
    plain = str(tmp_path / "plain.zarr")
    partial_store(plain, monkeypatch)
    with pytest.raises(
        stepreach.InvalidArgument,
        match=r"save_regions: False in the store, "
        r"True here",
    ):
        run(plain, save_regions=True)


# ---- consolidated metadata ----


def test_a_finished_store_opens_without_a_warning(done):
    import xarray as xr

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = xr.open_zarr(done)  # as the docs say: xarray's defaults
        assert set(ds.data_vars) == set(store.variables(("x_st", "p")))
        assert (ds.status.values == store.STATUS_DONE).all()
        stepreach.open_sweep(done)
        store.check_store(done)


def test_checks_pass_a_law_axis_and_infinite_values(tmp_path):
    # stores of axes that are strings or hold inf (None in the document), made without a
    # point computed: the checks of a store's coordinates take them
    var = store.variables(("x_st", "p"))
    for axes in (
        [("law", ["mirror", "lead"]), ("mass_ratio", [0.0, 0.3])],
        [("p_max", [0.25, math.inf]), ("x_min", [-math.inf, 0.0])],
    ):
        doc = store.document("legmass", axes, dict(target=0.3), (0.0, 1.5), True, ("x_st", "p"))
        path = str(tmp_path / f"{axes[0][0]}.zarr")
        s = store.open_store(path, doc, axes, var)
        s.close()
        assert store.check_store(path, doc) == doc
        assert stepreach.open_sweep(path).status.shape == (2, 2)


FORKER = r"""
import os, sys, time
from stepreach.sweeps import store
lock = store.Lock(sys.argv[1], "s")
child = os.fork()
if child == 0:  # as a worker forked by a process pool: it outlives its parent here
    with open(sys.argv[2] + ".tmp", "w") as f:
        f.write(str(os.getpid()))
    os.rename(sys.argv[2] + ".tmp", sys.argv[2])
    while True:
        time.sleep(1)
while True:
    time.sleep(1)
"""


def test_a_process_forked_by_the_sweep_does_not_keep_its_lock(tmp_path):
    file, ready = str(tmp_path / "lock"), str(tmp_path / "child")
    p = subprocess.Popen(
        [sys.executable, "-c", FORKER, file, ready],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # no pipe that the child would hold open
    wait_for(lambda: os.path.exists(ready) or p.poll() is not None, [p], "the fork")
    with open(ready) as fh:
        child = int(fh.read())
    try:
        with pytest.raises(store.StoreInUse, match=rf"\(pid {p.pid}\)"):
            store.Lock(file, "s")
        os.kill(p.pid, signal.SIGKILL)  # the sweep dies; its forked worker lives on
        p.wait(timeout=60)
        os.kill(child, 0)  # still there
        store.Lock(file, "s").release()
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.kill(child, signal.SIGKILL)


def test_a_store_without_consolidated_metadata_is_read_and_given_it_when_continued(
    tmp_path, monkeypatch
):
    import xarray as xr

    path = str(tmp_path / "older.zarr")
    partial_store(path, monkeypatch)
    meta = os.path.join(path, "zarr.json")
    with open(meta) as fh:
        top = json.load(fh)
    top.pop("consolidated_metadata")
    with open(meta, "w") as fh:
        json.dump(top, fh)
    assert not store.has_consolidated(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert (stepreach.open_sweep(path).status.values == store.STATUS_DONE).sum() == 4
        ds = run(path)
        assert ds.attrs["points_computed"] == 2
        assert store.has_consolidated(path)
        assert (xr.open_zarr(path).status.values == store.STATUS_DONE).all()


def test_a_store_another_sweep_is_making_in_its_folder_is_in_use_not_damaged(done, tmp_path):
    # the state of a folder while another sweep makes the store in it: the lock held, the
    # top metadata written, the arrays not yet
    path = tmp_path / "making.zarr"
    (path / "log").mkdir(parents=True)
    shutil.copy(os.path.join(done, "zarr.json"), path / "zarr.json")
    held = store.Lock(str(path / store.LOCK), str(path))
    try:
        with pytest.raises(store.StoreInUse, match=rf"\(pid {os.getpid()}\)"):
            run(str(path))
    finally:
        held.release()
    with pytest.raises(stepreach.InvalidFile, match=r"variable '.*' is missing"):  # left so
        run(str(path))
