"""`stepreach sweep` and stepreach.sweep on hard input: p_max = inf on the
map, a third axis, a scheduler that never answers or answers HTTP, --workers with
--scheduler, a range of one value, a 2-D axis, a full stdout, SIGTERM on a Dask sweep, and
point targets that could be read as an interval."""

import os
import signal
import socket
import subprocess
import sys
import threading

import numpy as np
import pytest

import stepreach

from helpers import TINY_SWEEP
from stepreach import cli, cli_sweep, plot
from stepreach.sweeps import store

pytest.importorskip("xarray")

TINY = ["--target", "0.3", "--grid", "6", "--max-steps", "1", "--tol", "1e-6", "--scan", "8"]


def _cli(*args, cwd=None, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "stepreach.cli", "sweep", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
    )


def _dataset(axes, ratio_2):
    """A finished sweep's Dataset over ``axes``, built in memory (no computation)."""
    var = store.variables(("x_st", "p"))
    shape = tuple(len(v) for _, v in axes)
    mem = store.MemoryStore(shape, var)
    mem.arrays["status"][:] = store.STATUS_DONE
    mem.arrays["ratio_2"][:] = ratio_2
    mem.arrays["ratio_1"][:] = 0.5
    mem.arrays["converged_C"][:] = 2
    doc = store.document(
        "ip", axes, dict(target=0.3, grid=6, max_steps=3), (0.0, 1.0), True, ("x_st", "p")
    )
    return store.memory_dataset(mem, axes, doc, var)


# ---- item 8: p_max = inf ----
def test_p_max_inf_is_a_labelled_column_after_the_finite_ones():
    ds = _dataset(
        [("p_max", [0.25, np.inf, 0.1]), ("t_min", [0.0, 0.5])],
        [[0.97, 0.98], [0.99, 1.0], [0.9, 0.95]],
    )
    fig = plot.sweep_figure(ds)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels[-1] == "$\\infty$" and labels[:-1] == ["0.1", "0.25"]
    ticks = ax.get_xticks()
    assert np.all(np.isfinite(ticks)) and ticks[-1] > 0.25  # a column of its own, at the end
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("Fig. 2" in t for t in legend)  # (inf, 0) is on this map
    assert any("Fig. 3" in t for t in legend)


def test_cli_plot_with_p_max_inf_writes_the_figure(tmp_path):
    r = _cli(
        "--p-max",
        "0.25,inf",
        "--t-min",
        "0.4,0.6",
        *TINY,
        "--serial",
        "--plot",
        "m.png",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "m.png", "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


# ---- item 9: a third axis ----
def test_a_third_axis_draws_a_row_of_panels_per_value():
    axes = [("p_max", [0.1, 0.25]), ("t_min", [0.4, 0.6]), ("x_max", [0.5, 2.0])]
    ds = _dataset(axes, np.full((2, 2, 2), 0.97))
    fig = plot.sweep_figure(ds)
    titles = [a.get_title() for a in fig.axes]
    assert sum("x_max = 0.5" in t for t in titles) == 2  # the map and the convergence panel
    assert sum("x_max = 2" in t for t in titles) == 2


def test_too_many_rows_are_refused_before_computing(tmp_path):
    axes = "--p-max 0.1,0.2 --t-min 0.4,0.6 --x-max 0.5:2:13".split()
    r = _cli(*axes, *TINY, *"--serial --store s.zarr --plot m.png".split(), cwd=tmp_path)
    assert r.returncode == 2 and "--plot:" in r.stderr and "13 rows, at most 12" in r.stderr
    assert list(tmp_path.iterdir()) == []


# ---- item 10: a scheduler that is not one ----
class _Server:
    """A local TCP server on a thread: "silent" accepts and never answers, "http" answers
    every connection with an HTTP 200. ``accepted`` is set at the first connection."""

    def __init__(self, mode):
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.mode, self.accepted, self.conns = mode, threading.Event(), []
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        while True:
            try:
                c, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(c)
            self.accepted.set()
            if self.mode == "http":
                try:
                    c.recv(65536)
                    c.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 2\r\n\r\nok")
                except OSError:
                    pass

    def close(self):
        self.sock.close()
        for c in self.conns:
            c.close()


@pytest.mark.parametrize(
    "mode, word",
    [("silent", "did not answer within 2 s"), ("http", "did not answer as a dask scheduler")],
)
def test_a_scheduler_that_is_not_one_is_an_error_within_the_timeout(tmp_path, mode, word):
    pytest.importorskip("distributed")
    srv = _Server(mode)
    try:
        r = _cli(
            "--p-max",
            "0.1,0.2",
            *TINY,
            "--scheduler",
            f"tcp://127.0.0.1:{srv.port}",
            "--scheduler-timeout",
            "2",
            "--store",
            "s.zarr",
            cwd=tmp_path,
            timeout=120,
        )
    finally:
        srv.close()
    assert srv.accepted.is_set()
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("stepreach: error: --scheduler") and word in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    # the store was made, no point in it computed
    assert (stepreach.open_sweep(tmp_path / "s.zarr")["status"].values == 0).all()


def test_scheduler_timeout_is_checked():
    r = _cli(
        "--p-max", "0.1,0.2", *TINY, "--scheduler", "tcp://127.0.0.1:1", "--scheduler-timeout", "0"
    )
    assert (
        r.returncode == 2
        and "--scheduler-timeout must be a number of seconds in (0, 3600]" in r.stderr
    )


# ---- item 11: --workers with --scheduler ----
def test_workers_with_a_scheduler_is_refused(tmp_path):
    where = "--scheduler tcp://127.0.0.1:1 --workers 2 --store s.zarr".split()
    r = _cli("--p-max", "0.1,0.2", *TINY, *where, cwd=tmp_path)
    assert r.returncode == 2 and "--workers" in r.stderr and "--scheduler" in r.stderr
    assert list(tmp_path.iterdir()) == []
    base = dict(p_max=[0.1, 0.2], target=0.3, grid=6, max_steps=1, progress=False)
    with pytest.raises(stepreach.InvalidArgument, match="workers .* not with a scheduler"):
        stepreach.sweep("ip", scheduler="tcp://127.0.0.1:1", workers=2, **base)
    import concurrent.futures

    with concurrent.futures.ThreadPoolExecutor(1) as ex:
        with pytest.raises(stepreach.InvalidArgument, match="workers .* not with an executor"):
            stepreach.sweep("ip", executor=ex, workers=2, **base)


# ---- item 12 ----
def test_a_range_of_one_value_is_refused():
    with pytest.raises(stepreach.InvalidArgument, match=r"COUNT an int in \[2, "):
        cli_sweep.parse_axis("0.1:0.5:1", "--p-max")
    assert cli_sweep.parse_axis("0.1:0.5:2", "--p-max") == [0.1, 0.5]
    r = _cli("--p-max", "0.1:0.5:1", *TINY, "--serial")
    assert r.returncode == 2 and "--p-max must be a value" in r.stderr


def test_a_2d_array_axis_is_refused_naming_it():
    with pytest.raises(
        stepreach.InvalidArgument, match=r"p_max must be a 1-D axis .* shape \(2, 2\)"
    ):
        stepreach.sweep(
            "ip",
            p_max=np.array([[0.1, 0.2], [0.3, 0.4]]),
            target=0.3,
            grid=6,
            max_steps=1,
            executor="serial",
            progress=False,
        )
    # a 0-d array is a fixed value, a 1-D one an axis
    ds = stepreach.sweep(
        "ip", p_max=np.array([0.1, 0.25]), t_min=np.array(0.5), target=0.3, **TINY_SWEEP
    )
    assert list(ds["status"].dims) == ["p_max"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
@pytest.mark.parametrize(
    "args",
    [
        ["--version"],
        ["--help"],
        ["sweep", "--help"],
        ["regions", "--help"],
        ["demo"],
        ["regions", "--target", "0.3", "--grid", "4", "--max-steps", "1"],
        ["sweep", "--p-max", "0.1,0.2", *TINY, "--serial"],
    ],
)
def test_a_full_stdout_is_an_error(args):
    with open("/dev/full", "w") as full:
        r = subprocess.run(
            [sys.executable, "-m", "stepreach.cli", *args],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    assert r.returncode == 1 and "stepreach: error: cannot write to stdout" in r.stderr, r.stderr


def test_sigterm_shuts_the_local_cluster_down(tmp_path):
    pytest.importorskip("distributed")
    path = str(tmp_path / "t.zarr")
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "stepreach.cli",
            "sweep",
            "--p-max",
            "0.1,0.25",
            "--t-min",
            "0.4,0.6",
            "--target",
            "0.3",
            "--grid",
            "20",
            "--tol",
            "1e-6",
            "--workers",
            "2",
            "--store",
            path,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    log = os.path.join(path, "log", "points.jsonl")
    import time

    while p.poll() is None and not (os.path.exists(log) and os.path.getsize(log) > 0):
        time.sleep(0.02)  # waiting for the first point (an event: the log's first line)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=180)
    assert p.returncode == 143, err
    assert "terminated" in err and "leaked" not in err, err
    st = stepreach.open_sweep(path)["status"].values
    assert 1 <= int((st == 1).sum()) < 4
    assert int((st == 1).sum()) == len(stepreach.sweeps.read_log(path))


def test_targets_is_the_axis_and_a_target_list_is_deprecated():
    kw = dict(
        p_max=0.25, grid=6, max_steps=1, tol=1e-6, scan=(8, 8), executor="serial", progress=False
    )
    new = stepreach.sweep("ip", targets=[0.2, 0.3], **kw)
    assert list(new["status"].dims) == ["target"] and new["target"].values.tolist() == [0.2, 0.3]
    with pytest.warns(DeprecationWarning, match=r"stepreach: sweep\(target=\[\.\.\.\]\).*targets="):
        old = stepreach.sweep("ip", target=(0.2, 0.3), **kw)
    for k in ("ratio_1", "C_inf_lo", "C_inf_hi", "evals", "status"):
        assert np.array_equal(old[k].values, new[k].values, equal_nan=True), k
    with pytest.raises(stepreach.InvalidArgument, match="not both"):
        stepreach.sweep("ip", target=0.3, targets=[0.2], **kw)
    with pytest.raises(stepreach.InvalidArgument, match="targets is an axis of point targets"):
        stepreach.sweep("ip", targets=0.3, **kw)


def test_cli_target_list_is_an_axis_without_a_warning(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-W",
            "error::DeprecationWarning",
            "-m",
            "stepreach.cli",
            "sweep",
            "--p-max",
            "0.25",
            "--target",
            "0.2,0.3",
            "--grid",
            "6",
            "--max-steps",
            "1",
            "--tol",
            "1e-6",
            "--scan",
            "8",
            "--serial",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "sweep of 2 points over target (2)" in r.stdout


def test_cli_main_version_still_exits_zero(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.startswith("stepreach ")


def test_an_interval_target_in_a_sweep_points_to_regions():
    with pytest.raises(
        stepreach.InvalidArgument,
        match=r"--target takes point targets.*"
        r"stepreach regions --target LO:HI",
    ):
        cli_sweep.parse_axis("0.2:0.4", "--target")
    assert cli_sweep.parse_axis("0.2:0.4:3", "--target") == pytest.approx([0.2, 0.3, 0.4])
