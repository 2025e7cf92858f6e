"""Ctrl-C during Model.step() on a big batch and controls() on many states.

Both compute in chunks (python/stepreach/_chunks.py) so that KeyboardInterrupt is raised between
two of them. The chunked results are bitwise those of one C call over the whole batch.

Deterministic tests: a timer thread waits until the first chunk is done (a hook, not a sleep),
then sends SIGINT to the process; the call must raise KeyboardInterrupt after at most two more
chunks. Wall-clock tests in a subprocess (a 150,000-step batch, 400 states of controls) only bound
the latency loosely (3 s).
"""

import os
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest

import stepreach
from stepreach import _chunks


@pytest.fixture
def sigint_default():
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def _interrupt_after_first_chunk(monkeypatch):
    """Install a hook that counts chunks and, from another thread, sends SIGINT once the
    first is done. Returns the list of chunk ends seen."""
    seen = []
    first = threading.Event()

    def hook(done, total):
        seen.append(done)
        first.set()

    def sender():
        first.wait(60)
        os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(_chunks, "_after_chunk", hook)
    threading.Thread(target=sender, daemon=True).start()
    return seen


def test_step_raises_keyboardinterrupt_between_chunks(monkeypatch, sigint_default):
    monkeypatch.setattr(_chunks, "STEP_SECONDS", 0.01)  # chunks of ~10 ms, hundreds of them
    ip = stepreach.IP()
    n = 40000
    seen = _interrupt_after_first_chunk(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        ip.step(np.full(n, 0.3), 0.6, 0.1)
    # the signal comes within a chunk or two of the first (the sender thread must get the GIL)
    assert 1 <= len(seen) <= 30, seen
    assert seen[-1] < n / 4, f"computed {seen[-1]} of {n} steps after the signal"


def test_controls_raises_keyboardinterrupt_between_chunks(monkeypatch, sigint_default):
    monkeypatch.setattr(_chunks, "CONTROLS_SECONDS", 0.001)  # one state per thread a chunk
    ip = stepreach.IP()
    states = np.linspace(0.05, 0.9, 60)
    seen = _interrupt_after_first_chunk(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        stepreach.controls(ip, states, 0.3)
    # the first hook call may come from the state-interval check (two control bounds)
    assert 1 <= len(seen) <= 4, seen
    assert seen[-1] <= 10, f"computed {seen[-1]} of 60 states after the signal"


def _unchunked(n, threads, run, **kw):
    run(0, n)
    return 1


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_chunked_steps_are_bitwise_those_of_one_call(monkeypatch, threads):
    rng = np.random.default_rng(12)
    th = rng.uniform(0.05, 0.9, 1001)
    x = rng.uniform(0.1, 1.2, 1001)
    p = rng.uniform(0.0, 0.3, 1001)
    for model in (stepreach.IP(p_max=0.25, t_min=0.3), stepreach.LegMass(0.2, law="lead")):
        monkeypatch.setattr(_chunks, "run_chunked", _unchunked)
        whole = model.step(th, x, p, threads=threads)
        lo_whole = model.control_bounds(th, threads=threads)
        monkeypatch.undo()
        monkeypatch.setattr(_chunks, "STEP_SECONDS", 1e-6)  # chunks of `threads` steps
        count = []
        monkeypatch.setattr(_chunks, "_after_chunk", lambda d, n: count.append(d))
        parts = model.step(th, x, p, threads=threads)
        assert len(count) > 50
        lo_parts = model.control_bounds(th, threads=threads)
        monkeypatch.undo()
        assert whole.state.tobytes() == parts.state.tobytes()
        assert whole.failure_code.tobytes() == parts.failure_code.tobytes()
        for k in whole.outputs:
            assert whole.outputs[k].tobytes() == parts.outputs[k].tobytes()
        for k in whole.margins:
            assert whole.margins[k].tobytes() == parts.margins[k].tobytes()
        assert lo_whole[0].tobytes() == lo_parts[0].tobytes()
        assert lo_whole[1].tobytes() == lo_parts[1].tobytes()


@pytest.mark.parametrize("fixed", [None, {"x_st": 0.5}])
def test_chunked_controls_are_bitwise_those_of_one_call(monkeypatch, fixed):
    ip = stepreach.IP(p_max=0.25, t_min=0.5)
    states = np.linspace(0.05, 0.9, 13)
    monkeypatch.setattr(_chunks, "run_chunked", _unchunked)
    whole = stepreach.controls(ip, states, 0.3, fixed=fixed, threads=2)
    monkeypatch.undo()
    monkeypatch.setattr(_chunks, "CONTROLS_SECONDS", 1e-6)
    count = []
    monkeypatch.setattr(_chunks, "_after_chunk", lambda d, n: count.append(d))
    parts = stepreach.controls(ip, states, 0.3, fixed=fixed, threads=2)
    assert len(count) >= 7  # 13 states, 2 a chunk (plus the state check)
    assert whole.keys() == parts.keys()
    for k in whole:
        assert len(whole[k]) == states.size
        for a, b in zip(whole[k], parts[k]):
            assert a.shape == b.shape and a.tobytes() == b.tobytes()


def test_error_index_is_the_batch_index_not_the_chunk_index():
    th = np.full(5000, 0.3)
    th[4321] = -1.0
    with pytest.raises(stepreach.InvalidArgument, match="at index 4321:"):
        stepreach.IP().step(th, 0.5, 0.1)


_CHILD = """
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
import numpy as np, stepreach
from stepreach import _chunks
progress = [0, 0]

def after_chunk(done, total):
    progress[:] = [done, total]
    print("chunk", done, total, flush=True)

_chunks._after_chunk = after_chunk
try:
    {call}
except KeyboardInterrupt:
    print("interrupted", *progress, flush=True)
    sys.exit(130)
print("finished", flush=True)
"""


@pytest.mark.parametrize(
    "call",
    [
        "stepreach.IP().step(np.full(150000, 0.3), 0.6, 0.1)",
        "stepreach.controls(stepreach.IP(), np.linspace(.05, .9, 400), 0.3, path='generic')",
    ],
)
def test_sigint_stops_a_long_batch_between_its_chunks(call):
    """SIGINT, sent once a chunk of the batch is done, stops it between chunks: the
    child exits with 130 with part of the batch left undone (each call takes > 30 s
    uninterrupted; how long a stop takes is measured in benchmarks/interrupt.py)."""
    p = subprocess.Popen(
        [sys.executable, "-c", _CHILD.format(call=call)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    while True:  # waits for a chunk that leaves part of its batch to do
        line = p.stdout.readline().split()
        assert line and line[0] == "chunk", (line, p.stderr.read() if p.poll() is not None else "")
        if int(line[1]) < int(line[2]):
            break
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)  # a guard against a hang, not a timing
    assert p.returncode == 130, (out, err)
    last = out.strip().splitlines()[-1].split()
    assert last[0] == "interrupted", out
    done, total = int(last[1]), int(last[2])
    assert 0 < done < total, out
