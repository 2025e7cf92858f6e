"""`stepreach paper`: both figures computed at once (each on part of the threads) and their
PNGs rendered at once (Fig. 2 in a forked process) give the files of one-thread
compute_regions runs; without fork (or when the child fails) the parent writes the PNG itself;
a child that hangs is killed after a timeout; a failing computation raises its error and
writes nothing."""

import json

import numpy as np
import pytest

import stepreach
from stepreach import cli, compute

ARGS = ["--grid", "12", "--max-steps", "3", "--tol", "1e-7"]


def _reference():
    kw = dict(grid=12, max_steps=3, tol=1e-7, threads=1)
    return (
        stepreach.compute_regions(stepreach.IP(), 0.3, **kw),
        stepreach.compute_regions(stepreach.IP(p_max=0.25, t_min=0.5), 0.3, **kw),
    )


def _same(a, b):
    assert a.nsteps == b.nsteps
    for x, y in zip(a.C, b.C):
        np.testing.assert_array_equal(x, y)
    for name in a.control_names:
        for sa, sb in zip(a.extended[name], b.extended[name]):
            for x, y in zip(sa, sb):
                np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a.kernel, b.kernel)


@pytest.mark.parametrize("threads", ["1", "2", "3"])
def test_paper_files_equal_one_thread_runs(tmp_path, capsys, threads):
    out = tmp_path / "p"
    assert cli.main(["paper", "--out", str(out), "--threads", threads] + ARGS) == 0
    ref2, ref3 = _reference()
    _same(stepreach.Regions.load(out / "fig2.json"), ref2)
    _same(stepreach.Regions.load(out / "fig3.json"), ref3)
    for name in ("fig2.png", "fig3.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    assert "Fig. 2: no limits" in text and "Fig. 3: p_max = 0.25" in text


def test_paper_without_fork_writes_fig2_itself(tmp_path, capsys, monkeypatch):
    calls = []

    def failing_child(job):
        calls.append(job)
        return None  # no fork: the parent renders

    monkeypatch.setattr(cli, "_render_forked", failing_child)
    out = tmp_path / "p"
    assert cli.main(["paper", "--out", str(out), "--threads", "2"] + ARGS) == 0
    assert calls and (out / "fig2.png").read_bytes()[:4] == b"\x89PNG"
    json.loads((out / "fig2.json").read_text())


def test_paper_child_failure_is_redone(tmp_path, capsys, monkeypatch):
    real = cli._render_forked
    monkeypatch.setattr(cli, "_render_forked", lambda job: real(lambda: 1 / 0))
    out = tmp_path / "p"
    assert cli.main(["paper", "--out", str(out), "--threads", "2"] + ARGS) == 0
    assert (out / "fig2.png").read_bytes()[:4] == b"\x89PNG"
    _same(stepreach.Regions.load(out / "fig2.json"), _reference()[0])


def test_a_failing_run_writes_nothing(tmp_path, capsys, monkeypatch):
    real = compute.RegionRun.result

    def result(self):
        if self.model.limits.get("p_max") == 0.25:
            raise stepreach.SolverError("injected")
        return real(self)

    monkeypatch.setattr(compute.RegionRun, "result", result)
    out = tmp_path / "p"
    with pytest.raises(stepreach.SolverError, match="injected"):
        cli._paper(cli_args(out))
    assert not out.exists()


def cli_args(out):
    import argparse

    return argparse.Namespace(out=str(out), grid=40, max_steps=20, tol=1e-9, threads=2)


def test_a_hung_child_is_killed_and_the_parent_renders(tmp_path, capsys, monkeypatch):
    import os
    import time

    real_render, real_join, real_kill = cli._render_forked, cli._join_forked, cli._kill
    forked, killed = [], []

    def render(job):
        pid = real_render(lambda: time.sleep(600))  # hangs (far longer than the test runs)
        forked.append(pid)
        return pid

    def kill(pid):
        killed.append(pid)
        real_kill(pid)

    monkeypatch.setattr(cli, "_render_forked", render)
    monkeypatch.setattr(cli, "_join_forked", lambda pid: real_join(pid, timeout=0.5))
    monkeypatch.setattr(cli, "_kill", kill)
    out = tmp_path / "p"
    assert cli.main(["paper", "--out", str(out), "--threads", "2"] + ARGS) == 0
    assert forked and killed == forked  # the hung child was killed, not waited for ...
    for pid in forked:  # ... and reaped
        try:
            os.kill(pid, 0)  # signal 0: does it exist?
            raise AssertionError(f"child {pid} still exists")
        except ProcessLookupError:
            pass
    assert (out / "fig2.png").read_bytes()[:4] == b"\x89PNG"
