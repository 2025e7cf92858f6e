"""Saving files: SIGTERM cleans up like SIGINT, a SIGKILL's leftovers are removed by
the next save to the same path, symlinks are written through, anything that is not a regular
file is refused, and the format follows a known extension (either case)."""

import json
import os
import signal
import subprocess
import sys
import zipfile

import pytest

import stepreach
from stepreach import InvalidArgument, Regions
from stepreach._io import atomic_write


@pytest.fixture(scope="module")
def reg():
    return stepreach.compute_regions(
        stepreach.IP(), 0.3, grid=5, max_steps=2, kernel=False, scan=(8, 8)
    )


_SLOW_WRITER = """
import sys, time
from stepreach._io import atomic_write
def writer(f):
    f.write(b"x" * 100000)
    f.flush()
    print("writing", flush=True)
    time.sleep(60)
atomic_write(sys.argv[1], writer)
print("done", flush=True)
"""


def _start_slow_save(path):
    # SIGINT as in a terminal, also when the suite runs as a background job (which ignores it)
    p = subprocess.Popen(
        [sys.executable, "-c", _SLOW_WRITER, str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert p.stdout.readline().strip() == "writing"
    return p


def _tmp_files(folder):
    return sorted(n for n in os.listdir(folder) if n.startswith(".tmp-"))


def test_sigterm_during_a_save_removes_the_temporary_file_as_sigint_does(tmp_path):
    path = tmp_path / "r.json"
    path.write_text('{"old": true}')
    for sig in (signal.SIGTERM, signal.SIGINT):
        p = _start_slow_save(path)
        assert len(_tmp_files(tmp_path)) == 1  # the write is in progress
        p.send_signal(sig)
        out, err = p.communicate(timeout=30)
        if sig == signal.SIGTERM:
            assert p.returncode == -signal.SIGTERM, (p.returncode, err)  # still dies of it
            assert "Traceback" not in err
        else:
            assert p.returncode != 0
        assert _tmp_files(tmp_path) == []
        assert json.loads(path.read_text()) == {"old": True}


def test_the_next_save_removes_what_a_sigkill_left(tmp_path, reg):
    path = tmp_path / "r.json"
    p = _start_slow_save(path)
    p.kill()
    p.wait(timeout=30)
    left = _tmp_files(tmp_path)
    assert len(left) == 1
    # a temporary file of a live process writing the same path, and an unrelated one: kept
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        host = left[0].split("-")[1]
        busy = tmp_path / f".tmp-{host}-{live.pid}-abcd1234-r.json"
        busy.write_bytes(b"in progress")
        other = tmp_path / f".tmp-{host}-999999999-abcd1234-other.json"
        other.write_bytes(b"another file's")
        reg.save(path)
        assert sorted(_tmp_files(tmp_path)) == sorted([busy.name, other.name])
    finally:
        live.kill()
        live.wait()
    assert Regions.load(path).C[1].tolist() == reg.C[1].tolist()


def test_save_writes_through_a_symlink(tmp_path, reg):
    real = tmp_path / "real.json"
    real.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    reg.save(link)
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert json.loads(real.read_text())["model"] == "ip"
    assert _tmp_files(tmp_path) == []
    # a dangling symlink: the file it names is made
    dangling = tmp_path / "dangling.npz"
    dangling.symlink_to(tmp_path / "made.npz")
    reg.save(dangling)
    assert dangling.is_symlink() and zipfile.is_zipfile(tmp_path / "made.npz")


def test_save_keeps_the_mode_of_the_file_it_replaces(tmp_path, reg):
    path = tmp_path / "r.json"
    path.write_text("{}")
    os.chmod(path, 0o640)
    reg.save(path)
    assert os.stat(path).st_mode & 0o777 == 0o640


@pytest.mark.parametrize("kind", ["folder", "fifo", "device", "link to device"])
def test_save_refuses_what_is_not_a_regular_file(tmp_path, reg, kind):
    import stat

    path = tmp_path / "out.json"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "device":
        try:
            os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # as /dev/null
        except OSError as e:  # making device files needs CAP_MKNOD (root, outside containers)
            pytest.skip(
                f"os.mknod cannot make a character device here ({e.strerror}); "
                f"test_atomic_write_refuses_dev_null checks a device without it"
            )
    else:
        path.symlink_to("/dev/null")
    before = os.lstat(path).st_mode
    with pytest.raises(InvalidArgument, match="regular file"):
        reg.save(path)
    with pytest.raises(InvalidArgument, match="regular file"):
        atomic_write(path, lambda f: f.write(b"x"))
    assert os.lstat(path).st_mode == before  # not replaced
    assert _tmp_files(tmp_path) == []
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_atomic_write_refuses_dev_null(tmp_path):
    """A device that exists on every machine (no privilege needed): refused, left as it is,
    no temporary file made beside it."""
    import stat

    before = os.stat("/dev/null")
    with pytest.raises(InvalidArgument, match="regular file"):
        atomic_write("/dev/null", lambda f: f.write(b"x"))
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and (after.st_rdev, after.st_ino) == (
        before.st_rdev,
        before.st_ino,
    )
    assert not [n for n in os.listdir("/dev") if n.startswith(".tmp-")]


def test_format_follows_the_extension_in_either_case(tmp_path, reg):
    for name, fmt in (
        ("up.JSON", "json"),
        ("a.Json", "json"),
        ("x.NPZ", "npz"),
        ("x.npz", "npz"),
        ("x.json", "json"),
    ):
        path = tmp_path / name
        reg.save(path)
        head = path.read_bytes()[:2]
        assert (head == b"PK") == (fmt == "npz"), name
        assert Regions.load(path).C[1].tolist() == reg.C[1].tolist()


@pytest.mark.parametrize("name", ["noext", "x.txt", "x.json.bak", "x.", "x.jsonl"])
def test_unknown_extensions_are_refused(tmp_path, reg, name):
    with pytest.raises(InvalidArgument, match=r"\.json or \.npz"):
        reg.save(tmp_path / name)
    assert os.listdir(tmp_path) == []


def test_saved_json_is_strict_json(tmp_path, reg):
    path = tmp_path / "r.json"
    reg.save(path)

    def no_constants(name):
        raise AssertionError(f"{name} in the file")

    doc = json.loads(path.read_text(), parse_constant=no_constants)
    assert doc["limits"]["p_max"] is None  # +inf is written as null
    bad = Regions(**{**reg.__dict__, "tol": float("nan")})
    with pytest.raises(InvalidArgument, match="NaN"):
        bad.save(tmp_path / "bad.json")


_LOAD_LIMITED = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
import stepreach
print(stepreach.Regions.load(sys.argv[1]).nsteps)
"""


@pytest.mark.parametrize("name", ["r.json", "r.npz"])
def test_load_works_under_an_address_space_limit(tmp_path, reg, name):
    """A file is read in bounded pieces: one read of max_bytes + 1 (256 MiB by default) reserves
    that much memory first, and a process limited to 3 GB could not load even a tiny file."""
    if "asan" in os.environ.get("LD_PRELOAD", ""):
        pytest.skip("the sanitizers' runtime maps more address space than the limit")
    path = tmp_path / name
    reg.save(path)
    out = subprocess.run(
        [sys.executable, "-c", _LOAD_LIMITED, str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert int(out.stdout) == reg.nsteps
