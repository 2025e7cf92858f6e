"""Long batches in short chunks, so that Ctrl-C is seen between them.

A C call holds no Python bytecode, so a KeyboardInterrupt is raised only when it returns. Batch
calls (steps, control bounds, controls) are therefore split into consecutive chunks of about
``target`` seconds each (the size follows the measured rate, growing at most 8x a chunk, a
multiple of the thread count so that every worker thread has work). Every state is computed on
its own, into its own slot, so the results are bitwise identical to one call over the whole
batch.
"""

from __future__ import annotations

import time

STEP_SECONDS = 0.25  # aimed length of one chunk of steps / control bounds
CONTROLS_SECONDS = 0.5  # of controls() (each C call there has a fixed setup cost)

# tests: called as _after_chunk(done, total) after every chunk (None: nothing)
_after_chunk = None


def run_chunked(
    n: int, threads: int, run, first: int, target: float, max_chunk: int | None = None
) -> int:
    """Call ``run(i0, i1)`` on consecutive chunks covering [0, n); return the chunk count."""
    threads = max(1, int(threads))
    size = max(1, min(n, int(first)))
    if max_chunk is not None:
        size = min(size, max(1, int(max_chunk)))
    i = 0
    chunks = 0
    last = None  # (states, seconds) of the chunk before
    while i < n:
        j = min(n, i + size)
        t0 = time.perf_counter()
        run(i, j)
        dt = time.perf_counter() - t0
        chunks += 1
        hook = _after_chunk
        if hook is not None:
            hook(j, n)
        done = j - i
        i = j
        # seconds = a + b * states: a fixed cost per call and a cost per state, from the last
        # two chunks where they differ in size, else all of it counted per state
        want = int(target * done / dt) if dt > 0 else 8 * size
        if last is not None and last[0] != done:
            b = (dt - last[1]) / (done - last[0])
            a = dt - b * done
            if b > 0 and a >= 0:
                want = int((target - a) / b) if target > a else threads
        last = (done, dt)
        size = min(8 * size, max(threads, want))
        if size > threads:
            size -= size % threads
        if max_chunk is not None:
            size = min(size, max(1, int(max_chunk)))
        size = max(1, size)
    return chunks
