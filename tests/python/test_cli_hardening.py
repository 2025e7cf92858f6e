"""The command line: output paths are checked before computing, files are written
before stdout (closed or full stdout exits quietly), --version, flags that do not apply to the
model are refused, '--target 0.3:' is refused, `paper --grid 1` leaves no empty folder, the
study writes valid JSON only (null for undefined ratios), out-of-range --threads."""

import json
import os
import subprocess
import sys

import pytest

import stepreach
from stepreach import cli, study


@pytest.fixture
def no_compute(monkeypatch):
    """stepreach.compute_regions (and the runs `paper` starts) failing the test if reached."""

    def compute_regions(*a, **k):
        raise AssertionError("computed before checking the arguments")

    monkeypatch.setattr(stepreach, "compute_regions", compute_regions)
    monkeypatch.setattr(stepreach.compute, "RegionRun", compute_regions)  # what `paper` starts


def _run(capsys, argv):
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


BASE = ["regions", "--target", "0.3", "--grid", "4", "--max-steps", "1"]
TINY_SWEEP = "sweep --p-max 0.1,0.2 --target 0.3 --grid 4 --max-steps 1 --serial".split()


@pytest.mark.parametrize(
    "where, word",
    [
        ("nonexist/x.json", "does not exist"),
        ("adir", "folder"),
        ("x.txt", r".json or .npz"),
        ("noext", r".json or .npz"),
        ("afile/x.json", "Not a directory"),
    ],
)
def test_bad_json_paths_fail_before_computing(tmp_path, capsys, no_compute, where, word):
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("")
    target = tmp_path / where
    if where == "adir":
        target = tmp_path / "adir"
        os.rename(target, tmp_path / "adir.json")
        target = tmp_path / "adir.json"
    rc, out, err = _run(capsys, BASE + ["--json", str(target)])
    assert rc == 2 and "--json" in err and word in err and "Traceback" not in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_folder_fails_before_computing(tmp_path, capsys, no_compute):
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o500)
    try:
        rc, out, err = _run(capsys, BASE + ["--json", str(ro / "x.json")])
    finally:
        os.chmod(ro, 0o700)
    assert rc == 2 and "--json" in err


def test_bad_plot_path_fails_before_computing(tmp_path, capsys, no_compute):
    rc, out, err = _run(capsys, BASE + ["--plot", str(tmp_path / "x.jpg")])
    assert rc == 2 and "--plot" in err
    rc, out, err = _run(capsys, BASE + ["--plot", str(tmp_path / "no" / "x.png")])
    assert rc == 2 and "--plot" in err


def test_paper_and_study_check_out_before_computing(tmp_path, capsys, no_compute, monkeypatch):
    (tmp_path / "file").write_text("")
    rc, out, err = _run(capsys, ["paper", "--out", str(tmp_path / "file" / "sub")])
    assert rc == 2 and "--out" in err
    monkeypatch.setattr(study, "leg_mass", lambda **k: pytest.fail("computed"))
    rc, out, err = _run(capsys, ["study", "leg-mass", "--out", str(tmp_path / "file" / "sub")])
    assert rc == 2 and "--out" in err
    (tmp_path / "paper").mkdir()
    (tmp_path / "paper" / "fig2.json").mkdir()  # an output name taken by a folder
    rc, out, err = _run(capsys, ["paper", "--out", str(tmp_path / "paper")])
    assert rc == 2 and "fig2.json" in err


def test_paper_grid_1_leaves_no_folder(tmp_path, capsys):
    out_dir = tmp_path / "out"
    rc, out, err = _run(capsys, ["paper", "--out", str(out_dir), "--grid", "1"])
    assert rc == 2 and "grid" in err
    assert not out_dir.exists()


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"stepreach {stepreach.__version__}"


@pytest.mark.parametrize(
    "flags, word",
    [
        (["--model", "lip", "--p-max", "0.2"], "--p-max"),
        (["--model", "ip", "--mass-ratio", "0.2"], "--mass-ratio"),
        (["--model", "lip", "--law", "lead"], "--law"),
        (["--tau-max", "1", "--b", "0.3"], "--b, --tau-max"),
        (["--model", "ip", "--gyration", "0.3"], "--gyration"),
    ],
)
def test_flags_that_do_not_apply_are_refused(capsys, no_compute, flags, word):
    rc, out, err = _run(capsys, BASE + flags)
    assert rc == 2 and word in err and "Traceback" not in err


def test_legmass_flags_reach_the_model(capsys, monkeypatch):
    seen = {}

    class Stop(Exception):
        pass

    def compute_regions(model, *a, **k):
        seen["model"] = model
        raise Stop

    monkeypatch.setattr(stepreach, "compute_regions", compute_regions)
    with pytest.raises(Stop):
        cli.main(
            BASE + ["--model", "legmass", "--mass-ratio", "0.2", "--law", "lead", "--p-max", "0.3"]
        )
    assert seen["model"] == stepreach.LegMass(0.2, law="lead", p_max=0.3)
    with pytest.raises(Stop):
        cli.main(BASE + ["--model", "ip"])
    assert seen["model"] == stepreach.IP()


def test_half_open_targets_are_refused(capsys, no_compute):
    assert cli._parse_target(["0.3", "0.2:0.4,0.5"]) == [(0.3, 0.3), (0.2, 0.4), (0.5, 0.5)]
    for target in ("0.3:", "0.5,0.3:"):
        rc, out, err = _run(capsys, ["regions", "--target", target])
        assert rc == 2 and "--target" in err and "Traceback" not in err


@pytest.mark.parametrize("threads", ["99999999999", "0", "-3", "257"])
@pytest.mark.parametrize("cmd", ["regions", "paper", "study"])
def test_out_of_range_threads(tmp_path, capsys, threads, cmd):
    """Every command refuses them before computing (paper ran on one thread with -7)."""
    args = {
        "regions": BASE,
        "paper": ["paper", "--grid", "3", "--max-steps", "1"],
        "study": ["study", "leg-mass", "--grid", "3", "--max-steps", "1"],
    }[cmd]
    if cmd != "regions":
        args = args + ["--out", str(tmp_path / "out")]
    rc, out, err = _run(capsys, args + ["--threads", threads])
    assert rc == 2 and "threads must be an int in [1, 256]" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def _child(args, stdout, cwd):
    return subprocess.Popen(
        [sys.executable, "-u", "-m", "stepreach.cli"] + args,
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
    )


def test_closed_stdout_files_first_then_a_quiet_exit(tmp_path):
    p = _child(BASE + ["--json", "r.json"], subprocess.PIPE, tmp_path)
    p.stdout.close()  # the reader is gone before anything is printed (as `| head -0`)
    err = p.stderr.read()
    p.wait(timeout=120)
    assert p.returncode == 141, err
    assert err == ""
    assert stepreach.Regions.load(tmp_path / "r.json").nsteps == 1


def test_full_stdout_files_first_then_an_error(tmp_path):
    with open("/dev/full", "w") as full:
        p = _child(BASE + ["--json", "r.json"], full, tmp_path)
        err = p.stderr.read()
        p.wait(timeout=120)
    assert p.returncode == 1
    assert "No space left" in err and "Traceback" not in err and "Exception ignored" not in err
    assert stepreach.Regions.load(tmp_path / "r.json").nsteps == 1


# ---- the study ----
def test_study_rows_with_empty_C_inf_or_one_step_have_null_ratios():
    rows = study.lip(t_mins=(0.5,), x_maxs=(), grid=4, max_steps=25)
    # no step lasts 50: C_inf is the point target, of length 0
    reg0 = stepreach.compute_regions(
        stepreach.IP(t_min=50.0),
        0.3,
        grid=4,
        max_steps=3,
        kernel=False,
        scan=(6, 6),
        progress=False,
    )
    row0 = study._row(reg0, "ip", "", "t_min", 50.0, "t_min=50", 0.0)
    assert row0.C_inf_length == 0.0 and row0.ratio_1 is None and row0.ratio_2 is None
    reg = stepreach.compute_regions(
        stepreach.IP(), 0.3, grid=4, max_steps=1, kernel=False, scan=(6, 6)
    )
    row = study._row(reg, "ip", "", "x", 0.0, "none", 0.0)
    assert row.ratio_1 == 1.0 and row.ratio_2 is None  # C_2 not computed
    json.dumps(study.rows_to_json(rows + [row, row0]), allow_nan=False)
    study.figure_leg_mass([row, row0], rows)  # draws the undefined ratios as gaps


def _strict(text):
    def constant(name):
        raise AssertionError(f"{name} in the JSON")

    return json.loads(text, parse_constant=constant)


def test_study_cli_writes_valid_json_only(tmp_path, capsys, monkeypatch):
    lrows = study.lip(t_mins=(0.5,), x_maxs=(), grid=4, max_steps=25)
    reg = stepreach.compute_regions(
        stepreach.IP(), 0.3, grid=4, max_steps=1, kernel=False, scan=(6, 6)
    )
    row = study._row(reg, "legmass", "mirror", "mass_ratio", 0.0, "none", 0.1)
    row.closed_form_ratio_1 = float("nan")  # any non-finite value must not reach the file
    lrows[0].ratio_1 = None  # an undefined ratio (|C_inf| = 0)
    monkeypatch.setattr(study, "leg_mass", lambda **k: [row])
    monkeypatch.setattr(study, "lip", lambda **k: lrows)
    out_dir = tmp_path / "study"
    rc, out, err = _run(
        capsys,
        ["study", "leg-mass", "--quick", "--grid", "4", "--max-steps", "1", "--out", str(out_dir)],
    )
    assert rc == 0, err
    doc = _strict((out_dir / "leg-mass-study.json").read_text())
    assert doc["leg_mass"][0]["ratio_2"] is None and doc["lip"][0]["ratio_1"] is None
    assert doc["leg_mass"][0]["closed_form_ratio_1"] is None
    assert (out_dir / "leg-mass-study.png").stat().st_size > 0


def test_write_json_refuses_nan(tmp_path):
    with pytest.raises(ValueError):
        study.write_json(tmp_path / "x.json", {"a": float("nan")})
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["regions", "--target", "0.3", "--json", ""],
        ["regions", "--target", "0.3", "--plot", ""],
        ["paper", "--out", ""],
        ["study", "leg-mass", "--out", ""],
    ],
)
def test_empty_output_names_fail_before_computing(capsys, no_compute, argv):
    rc, out, err = _run(capsys, argv)
    assert rc == 2 and "must be a" in err and "name" in err, err


@pytest.mark.parametrize("flag", ["--store", "--summary", "--plot"])
def test_sweep_empty_output_names_are_refused(capsys, flag):
    rc, out, err = _run(capsys, TINY_SWEEP + [flag, ""])
    assert rc == 2 and flag in err, err


def test_sweep_store_through_a_symlink_is_refused(tmp_path, capsys):
    (tmp_path / "e").mkdir()
    os.symlink(tmp_path / "e", tmp_path / "le")
    for store in (str(tmp_path / "le"), str(tmp_path / "le") + "/"):
        rc, out, err = _run(capsys, TINY_SWEEP + ["--store", store])
        assert rc == 2 and "symbolic link" in err, (store, err)
    assert list((tmp_path / "e").iterdir()) == []


def test_stdout_closed_at_start_runs_and_writes(tmp_path):
    # started with fd 1 closed (`>&-`): Python has no sys.stdout; the files are written, exit 0
    p = subprocess.run(
        [sys.executable, "-m", "stepreach.cli"] + BASE + ["--json", "r.json"],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        text=True,
        timeout=120,
        preexec_fn=lambda: os.close(1),
    )
    assert p.returncode == 0, p.stderr
    assert stepreach.Regions.load(tmp_path / "r.json").nsteps == 1


def test_table_limits_and_an_unconverged_kernel(capsys):
    rc, out, err = _run(
        capsys,
        [
            "regions",
            "--model",
            "lip",
            "--target",
            "0",
            "--t-min",
            "0.3",
            "--x-max",
            "0.8",
            "--state",
            "0",
            "3",
            "--grid",
            "8",
            "--max-steps",
            "2",
            "--kernel-max-steps",
            "2",
        ],
    )
    assert rc == 0, err
    assert "p_max" not in out  # the LIP has no push-off
    assert "not converged in 2 iterations" in out, out
    rc, out, err = _run(
        capsys,
        [
            "regions",
            "--model",
            "legmass",
            "--tau-max",
            "0.4",
            "--target",
            "0.3",
            "--grid",
            "4",
            "--max-steps",
            "1",
        ],
    )
    assert rc == 0 and "tau_max=0.4" in out, (err, out)


@pytest.mark.parametrize(
    "args, flag",
    [
        (["paper", "--max-steps", "0"], "--max-steps must be an int in [1, 1000], got 0"),
        (["paper", "--grid", "1"], "--grid must be an int in [2, 1000000], got 1"),
        (["study", "leg-mass", "--tol", "1"], "--tol must be"),
        (BASE + ["--p-max", "-1"], "--p-max must be >= 0"),
        (BASE + ["--kernel-max-steps", "0"], "--kernel-max-steps must be"),
        (BASE + ["--state", "0", "-1"], "--state must be a finite interval"),
    ],
)
def test_messages_name_the_flag(tmp_path, capsys, args, flag):
    """A value out of range is reported with the flag the user typed, not the Python name."""
    if args[0] != "regions":
        args = args + ["--out", str(tmp_path / "out")]
    rc, out, err = _run(capsys, args)
    assert rc == 2 and flag in err and "Traceback" not in err, err
