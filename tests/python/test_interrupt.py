"""Ctrl-C: `stepreach paper` in a subprocess stops within 2 s with exit code 130 and no
traceback, and no output file is torn: each is the old file or a complete new one."""
import json
import os
import signal
import subprocess
import sys
import time


def test_sigint_stops_paper_quickly_and_leaves_no_torn_file(tmp_path):
    out = tmp_path / "paper"
    out.mkdir()
    old = {"old": True}
    (out / "fig2.json").write_text(json.dumps(old))
    # the default handler, as in a terminal (a background job of a shell would ignore SIGINT)
    code = ("import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
            "from stepreach.cli import main; "
            f"raise SystemExit(main(['paper', '--out', {str(out)!r}, '--grid', '60']))")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    time.sleep(3.0)
    assert p.poll() is None, "finished before the signal: make the run longer"
    p.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    stdout, stderr = p.communicate(timeout=30)
    dt = time.monotonic() - t0
    assert dt < 2.0, f"took {dt:.2f} s to stop"
    assert p.returncode == 130, (p.returncode, stderr)
    assert "Traceback" not in stderr and "interrupted" in stderr
    for name in os.listdir(out):
        assert not name.startswith(".tmp-"), f"temporary file left: {name}"
        if name.endswith(".json"):
            json.loads((out / name).read_text())  # complete
    assert json.loads((out / "fig2.json").read_text()) == old  # not yet replaced
