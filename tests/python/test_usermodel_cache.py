"""The user models' build cache: two processes building one model at once both get a
working model and leave one good cache entry; a changed definition is rebuilt, never served
from the cache; a pickled model is rebuilt from the cache in another process."""

import json
import os
import pathlib
import pickle
import subprocess
import sys
import time

import pytest

pytest.importorskip("sympy")

from stepreach import usermodel as um  # noqa: E402
from stepreach.usermodel import build  # noqa: E402

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"

# a process that waits for the go-file, then builds the example IP (renamed, so that no other
# test's cache entry is involved) and prints one step and whether it compiled
WORKER = r"""
import json, os, pathlib, sys
sys.path.insert(0, sys.argv[1])
import ip
from stepreach import usermodel as um
from stepreach.usermodel import build
compiled = []
real = build._compile_into
build._compile_into = lambda *a: (compiled.append(1), real(*a))
d = ip.IP.__class__(**{**ip.IP.__dict__, "name": "ip_race"})
pathlib.Path(sys.argv[2]).touch()  # ready
while not os.path.exists(sys.argv[3]):  # the go-file
    pass
m = um.UserModel(d, p_max=0.25)
print(json.dumps(dict(state=float(m.step(0.42, 0.6, 0.1).state), key=m.key,
                      compiled=bool(compiled))))
"""


def wait_for(paths, procs, timeout=300):
    end = time.monotonic() + timeout
    while not all(p.exists() for p in paths):
        for pr in procs:
            if pr.poll() is not None:
                raise AssertionError(f"worker exited early: {pr.communicate()}")
        if time.monotonic() > end:
            raise AssertionError("workers did not get ready")
        time.sleep(0.01)


def test_two_processes_build_one_model(tmp_path):
    cache = tmp_path / "cache"
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    go = tmp_path / "go"
    env = {**os.environ, "STEPREACH_CACHE": str(cache)}
    ready = [tmp_path / f"ready{i}" for i in range(2)]
    procs = [
        subprocess.Popen(
            [sys.executable, str(script), str(EXAMPLES), str(r), str(go)],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for r in ready
    ]
    wait_for(ready, procs)
    go.touch()
    outs = []
    for pr in procs:
        out, err = pr.communicate(timeout=300)
        assert pr.returncode == 0, err
        outs.append(json.loads(out.strip().splitlines()[-1]))
    # (usually both compiled, and the second rename found the first's entry in place)
    assert outs[0]["state"] == outs[1]["state"] and outs[0]["key"] == outs[1]["key"]
    entries = sorted(p.name for p in cache.iterdir())
    assert entries == [outs[0]["key"]], entries  # one entry, no temporary build left
    assert (cache / entries[0] / "layout.json").is_file()
    # a third process finds it in the cache and does not compile
    pathlib.Path(ready[0]).unlink()
    pr = subprocess.run(
        [sys.executable, str(script), str(EXAMPLES), str(ready[0]), str(go)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert pr.returncode == 0, pr.stderr
    third = json.loads(pr.stdout.strip().splitlines()[-1])
    assert third["state"] == outs[0]["state"] and not third["compiled"]


DEF_FILE = """
import sys
sys.path.insert(0, {examples!r})
import sympy as sp
import ip
from stepreach import usermodel as um
L = um.Lagrangian(ip.rate**2 / 2 - {g} * sp.cos(ip.theta))
P = [p.__class__(**{{**p.__dict__, "dynamics": L}}) for p in ip.IP.phases]
M = ip.IP.__class__(**{{**ip.IP.__dict__, "name": "ip_gravity", "phases": P}})
"""


def test_changed_definition_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("STEPREACH_CACHE", str(tmp_path / "cache"))
    f = tmp_path / "model.py"
    f.write_text(DEF_FILE.format(examples=str(EXAMPLES), g=1))
    a = um.load(f"{f}:M")
    f.write_text(DEF_FILE.format(examples=str(EXAMPLES), g=2))
    b = um.load(f"{f}:M")
    assert a.key != b.key and a != b
    sa, sb = a.step(0.42, 0.6, 0.1).state, b.step(0.42, 0.6, 0.1).state
    assert sa != sb
    # the file as it is now gives the rebuilt model
    ref = um.UserModel(um.load_definition(f"{f}:M"))
    assert ref.step(0.42, 0.6, 0.1).state == sb
    assert len([p for p in (tmp_path / "cache").iterdir() if not p.name.startswith(".")]) == 2


def test_pickled_model_in_another_process(tmp_path, monkeypatch):
    monkeypatch.setenv("STEPREACH_CACHE", str(tmp_path / "cache"))
    sys.path.insert(0, str(EXAMPLES))
    try:
        import ip
    finally:
        sys.path.remove(str(EXAMPLES))
    m = um.UserModel(ip.IP, p_max=0.25, t_min=0.5)
    pk = tmp_path / "m.pickle"
    pk.write_bytes(pickle.dumps(m))
    code = (
        "import pickle, sys; sys.path.insert(0, sys.argv[2]); "
        "m = pickle.loads(open(sys.argv[1], 'rb').read()); "
        "print(repr(float(m.step(0.42, 0.6, 0.1).state)), m.key)"
    )
    r = subprocess.run(
        [sys.executable, "-c", code, str(pk), str(EXAMPLES)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "STEPREACH_CACHE": str(tmp_path / "cache")},
    )
    assert r.returncode == 0, r.stderr
    state, key = r.stdout.split()
    assert float(state) == float(m.step(0.42, 0.6, 0.1).state) and key == m.key
    assert build.cache_root() == tmp_path / "cache"
