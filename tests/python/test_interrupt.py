"""Ctrl-C: `stepreach paper` and `stepreach study` in a subprocess stop inside the region engine
(the engine's call returns SR_EINTERRUPTED, it does not run to its end) with exit code 130 and no
traceback, and no output file is torn: each is the old file or a complete new one.

The signal is sent when the child reports that the region engine has been entered (the child
wraps the engine's entry point to write a marker to stderr first, and the status the call
returned after it), so the test waits on events and does not depend on how fast the machine is;
how long a stop takes is measured in benchmarks/interrupt.py."""

import json
import os
import re
import signal
import subprocess
import sys
import time

from stepreach._stepreach_ffi import lib

MARKER = b"<engine entered>"

# the default handler, as in a terminal (a background job of a shell would ignore SIGINT); the
# region engine's entry point writes MARKER to stderr and then runs as usual
CHILD = f"""
import os, signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
import stepreach.compute as rs

class Lib:
    def __getattr__(self, name):
        return getattr(REAL, name)

    def sr_regions_compute(self, *args):
        os.write(2, {MARKER!r} + b"\\n")
        rc = REAL.sr_regions_compute(*args)
        os.write(2, b"<engine returned %d>\\n" % rc)
        return rc

REAL, rs.lib = rs.lib, Lib()
from stepreach.cli import main
raise SystemExit(main(["paper", "--out", sys.argv[1], "--grid", "60"]))
"""


def _read_until(fd, marker, timeout, count=1):
    """Bytes read from ``fd`` up to and including the count-th ``marker`` (AssertionError after
    timeout)."""
    import select

    buf = b""
    end = time.monotonic() + timeout
    while buf.count(marker) < count:
        left = end - time.monotonic()
        assert left > 0, f"no {marker!r} within {timeout} s; stderr so far: {buf!r}"
        if select.select([fd], [], [], left)[0]:
            chunk = os.read(fd, 4096)
            assert chunk, f"stderr closed before {marker!r}: {buf!r}"
            buf += chunk
    return buf


def _interrupt(child, out, runs=1):
    """Start ``child`` (writing into ``out``), send SIGINT once the region engine has been
    entered ``runs`` times, and check that every engine call running then returns
    SR_EINTERRUPTED (it stops inside, it does not finish its computation) and that the child
    exits with code 130, no traceback and the message "interrupted". Returns its stderr."""
    p = subprocess.Popen(
        [sys.executable, "-c", child, str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        head = _read_until(p.stderr.fileno(), MARKER, timeout=120, count=runs)
    except BaseException:
        p.kill()
        p.communicate()
        raise
    assert p.poll() is None, "finished before the signal"
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=120)  # a guard against a hang, not a timing
    after = [int(rc) for rc in re.findall(rb"<engine returned (-?\d+)>", stderr)]
    stderr = (head + stderr).decode("utf-8", "replace")
    # an engine call running at the signal returned cut short by it, and none ran to its end
    # after it (a call of another thread may not return before the process exits)
    assert after and after == [lib.SR_EINTERRUPTED] * len(after), stderr
    assert p.returncode == 130, (p.returncode, stderr)
    assert "Traceback" not in stderr and "interrupted" in stderr
    return stderr


def test_sigint_stops_paper_quickly_and_leaves_no_torn_file(tmp_path):
    out = tmp_path / "paper"
    out.mkdir()
    old = {"old": True}
    (out / "fig2.json").write_text(json.dumps(old))
    _interrupt(CHILD, out)
    for name in os.listdir(out):
        assert not name.startswith(".tmp-"), f"temporary file left: {name}"
        if name.endswith(".json"):
            json.loads((out / name).read_text())  # complete
    assert json.loads((out / "fig2.json").read_text()) == old  # not yet replaced


def test_sigint_stops_the_study_with_runs_at_once(tmp_path):
    # the study runs two region computations at once: Ctrl-C cancels both
    child = CHILD.replace(
        'main(["paper", "--out", sys.argv[1], "--grid", "60"])',
        'main(["study", "leg-mass", "--out", sys.argv[1], "--grid", "100", '
        '"--tol", "1e-9", "--threads", "2"])',
    )
    assert child != CHILD
    out = tmp_path / "study"
    _interrupt(child, out, runs=2)  # once the second run has started
    assert not out.exists() or not any(out.iterdir())  # nothing written


def test_a_ctrl_c_as_a_run_starts_stops_its_engine(monkeypatch):
    """A Ctrl-C that arrives while RegionRun starts its thread (the engine already running)
    stops that engine before the KeyboardInterrupt leaves the constructor, as every other
    interrupt does: no engine thread runs on unseen (it did, and `stepreach paper` then exited
    while its engine call had not returned)."""
    import threading

    import stepreach
    from stepreach.compute import RegionRun

    real, started = threading.Thread.start, []

    def start(self):
        real(self)
        started.append(self)
        raise KeyboardInterrupt

    monkeypatch.setattr(threading.Thread, "start", start)
    try:
        RegionRun(stepreach.IP(), 0.3, grid=400, kernel=True)
    except KeyboardInterrupt:
        pass
    else:
        raise AssertionError("no KeyboardInterrupt")
    monkeypatch.undo()
    assert started and not started[0].is_alive()
