"""Where the points of a sweep run: in this process, on a ``concurrent.futures.Executor`` or on
dask.distributed (a local cluster or an existing one); one point's computation and summary;
interrupts held back while a point is written; the progress bar.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import math
import os
import signal
import sys
import time
import uuid

import numpy as np

import stepreach
from ..errors import InvalidArgument, StepreachError
from ..intervals import measure
from .store import STATUS_DONE, STATUS_FAILED


# ---- the one adapter between the sweep and the region API ----
def summarize(model, target, options) -> tuple:
    """Compute the regions of one point and summarize them: (values, regions)."""
    t0 = time.perf_counter()
    reg = stepreach.compute_regions(model, target, progress=False, **options)
    seconds = time.perf_counter() - t0
    conv = reg.converged_at.as_dict()
    inf = measure(reg.C_inf)

    def ratio(n):  # C_n beyond the computed steps is C_inf only if C stopped changing
        if not inf > 0 or (n > reg.nsteps and conv["C"] is None):
            return math.nan
        return measure(reg.C[min(n, reg.nsteps)]) / inf

    cv = lambda v: -1 if v is None else int(v)
    ci = np.asarray(reg.C_inf).reshape(-1, 2)
    values = {
        "ratio_1": ratio(1),
        "ratio_2": ratio(2),
        "converged_C": cv(conv["C"]),
        **{f"converged_{u}": cv(conv[u]) for u in reg.control_names},  # one or two
        "nsteps": int(reg.nsteps),
        "C_inf_length": inf,
        "C_inf_lo": float(ci[:, 0].min()) if ci.size else math.nan,
        "C_inf_hi": float(ci[:, 1].max()) if ci.size else math.nan,
        "C_inf_pieces": int(ci.shape[0]),
        "kernel_length": measure(reg.kernel),
        "evals": int(reg.stats.get("evals", -1)),
        "seconds": seconds,
    }
    return values, reg


def point_task(task):
    """One point, run on a worker: {"i", "status", "values", "error", "regions"}. An error
    of the computation itself (a StepreachError: a solver failure, an argument the engine
    refuses) is a result with status 2; anything else (an interrupt, a lost worker) raises."""
    i, model, target, options, keep = task
    try:
        values, reg = summarize(model, target, options)
    except StepreachError as e:
        return {
            "i": i,
            "status": STATUS_FAILED,
            "values": {},
            "error": f"{type(e).__name__}: {e}",
            "regions": None,
            "worker": os.getpid(),
        }
    return {
        "i": i,
        "status": STATUS_DONE,
        "values": values,
        "error": None,
        "regions": reg if keep else None,
        "worker": os.getpid(),
    }


class Terminated(BaseException):
    """SIGTERM arrived while a sweep ran (raised in the main thread, as KeyboardInterrupt is
    for SIGINT, so that the cluster is shut down and the store closed on the way out)."""


@contextlib.contextmanager
def terminate_cleanly():
    """While a sweep runs in the main thread: SIGTERM raises :class:`Terminated` instead of
    ending the process on the spot (which left the local cluster's processes and semaphores
    behind). A handler set by the caller is left as it is."""
    import threading

    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    ):
        yield
        return

    def handler(signum, frame):
        raise Terminated("terminated (SIGTERM)")

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def no_interrupt():
    """SIGINT held back while a point is written (delivered right after)."""
    main = (
        hasattr(signal, "pthread_sigmask")
        and __import__("threading").current_thread() is __import__("threading").main_thread()
    )
    if main:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        if main:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


# ---- executors ----
class Serial:
    def run(self, tasks):
        for t in tasks:
            yield point_task(t)

    def cancel(self):
        pass

    def close(self):
        pass


class Futures:
    def __init__(self, executor):
        self.ex = executor
        self.futs = []

    def run(self, tasks):
        self.futs = [self.ex.submit(point_task, t) for t in tasks]
        for f in concurrent.futures.as_completed(self.futs):
            yield f.result()

    def cancel(self):
        for f in self.futs:
            f.cancel()

    def close(self):
        self.futs = []


def check_scheduler(address, timeout) -> None:
    """Ask the dask scheduler at ``address`` who it is, ``timeout`` seconds at most in all
    (connection, handshake, answer): InvalidArgument unless a scheduler answers. (The Client
    itself waited without end on a port that accepts and never answers, and met an HTTP
    server's reply with an attempt to allocate exabytes.) Runs on a thread of its own, so that
    a running event loop (a notebook's) does not matter."""
    import asyncio
    import threading

    from distributed.comm import connect
    from distributed.security import Security

    # the security settings a Client would use (dask's configuration: TLS, if set)
    args = Security().get_connection_args("client")

    async def ask():
        comm = await connect(address, timeout=timeout, **args)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    out = {}

    def probe():
        try:
            out["answer"] = asyncio.run(asyncio.wait_for(ask(), timeout))
        except BaseException as e:  # noqa: BLE001  (whatever it was, it is no scheduler)
            out["error"] = e

    t = threading.Thread(target=probe, name="stepreach-scheduler-probe", daemon=True)
    t.start()
    t.join(timeout + 5.0)  # wait_for has ended the attempt by then
    err = out.get("error")
    if t.is_alive() or isinstance(err, (asyncio.TimeoutError, TimeoutError)):
        raise InvalidArgument(
            f"scheduler {address!r} did not answer within {timeout:g} s "
            f"(is a dask scheduler listening there? --scheduler-timeout "
            f"sets the wait)"
        )
    if err is not None:
        why = f"{type(err).__name__}: {err}"
        raise InvalidArgument(
            f"scheduler {address!r} did not answer as a dask scheduler "
            f"({why if len(why) < 200 else why[:197] + '...'})"
        )
    answer = out.get("answer")
    if not isinstance(answer, dict) or answer.get("type") != "Scheduler":
        raise InvalidArgument(
            f"scheduler {address!r} answered, but not as a dask scheduler "
            f"(got {str(answer)[:100]!r})"
        )


def local_cluster(workers: int):
    """The dask LocalCluster a sweep starts for ``workers``: one process per worker, one
    thread each (a step map is one thread's work), no dashboard port, errors logged only."""
    import logging

    import distributed

    return distributed.LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    )


class Dask:
    def __init__(self, scheduler, workers, timeout=30.0):
        import distributed

        self.cluster = None
        self.own_client = True
        if isinstance(scheduler, distributed.Client):
            self.client, self.own_client = scheduler, False
        elif isinstance(scheduler, str):
            check_scheduler(scheduler, timeout)
            self.client = distributed.Client(scheduler, timeout=f"{timeout}s")
        else:
            self.cluster = local_cluster(workers)
            try:
                self.client = distributed.Client(self.cluster)
            except BaseException:
                with contextlib.suppress(Exception):
                    self.cluster.close()
                raise
        self.futs = []

    MAX_RESUBMITS = 3  # per point, where the cluster lost its result (not where it failed)

    def _submit(self, t):
        # models travel as their spec (pickled by value), the task function by reference
        return self.client.submit(
            point_task, t, pure=False, key=f"stepreach-point-{t[0]}-{uuid.uuid4().hex[:8]}"
        )

    def run(self, tasks):
        import distributed

        task_of = {}
        for t in tasks:
            f = self._submit(t)
            task_of[f.key] = (t, 0)
            self.futs.append(f)
        done = distributed.as_completed(self.futs)
        for f in done:
            try:
                res = f.result()
            except Exception:
                # the point's own error is raised; a result the cluster lost on the way (a
                # worker killed while its result was gathered) is computed again
                t, n = task_of[f.key]
                if f.status == "error" or n >= self.MAX_RESUBMITS:
                    raise
                g = self._submit(t)
                task_of[g.key] = (t, n + 1)
                self.futs.append(g)
                done.add(g)
                continue
            finally:
                f.release()
            yield res

    def cancel(self):
        if self.futs:
            with contextlib.suppress(Exception):
                self.client.cancel(self.futs)

    def close(self):
        self.futs = []
        with contextlib.suppress(Exception):
            if self.own_client:
                self.client.close()
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close()


def cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


MAX_SCHEDULER_TIMEOUT = 3600.0


def check_runner(scheduler, executor, workers, scheduler_timeout) -> None:
    """The arguments of where the points run, checked (before anything runs)."""
    if executor is not None and scheduler is not None:
        raise InvalidArgument("give scheduler or executor, not both")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 1024
    ):
        raise InvalidArgument(f"workers must be an int in [1, 1024], got {workers!r}")
    if workers is not None and scheduler is not None:
        raise InvalidArgument(
            "workers is the number of local cluster processes: not with a "
            "scheduler (its cluster has the workers it has)"
        )
    if workers is not None and executor is not None:
        raise InvalidArgument(
            "workers is the number of local cluster processes: not with an "
            "executor (it has the workers it was made with)"
        )
    t = scheduler_timeout
    if (
        isinstance(t, bool)
        or not isinstance(t, (int, float, np.integer, np.floating))
        or not 0 < t <= MAX_SCHEDULER_TIMEOUT
    ):
        raise InvalidArgument(
            f"scheduler_timeout must be a number of seconds in (0, "
            f"{MAX_SCHEDULER_TIMEOUT:g}], got {t!r}"
        )


def make_runner(scheduler, executor, workers, scheduler_timeout=30.0):
    check_runner(scheduler, executor, workers, scheduler_timeout)
    if executor == "serial":
        return Serial()
    if executor is not None:
        if not isinstance(executor, concurrent.futures.Executor):
            raise InvalidArgument(
                f"executor must be a concurrent.futures.Executor or "
                f"'serial', got {type(executor).__name__}"
            )
        return Futures(executor)
    if scheduler is not None:
        import distributed

        if not isinstance(scheduler, (str, distributed.Client)):
            raise InvalidArgument(
                f"scheduler must be an address like 'tcp://host:8786' or a "
                f"distributed.Client, got {scheduler!r}"
            )
    return Dask(scheduler, workers or cores(), float(scheduler_timeout))


def progress_bar(show, total, done):
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=done,
        unit="point",
        desc="stepreach sweep",
        file=sys.stderr,
        dynamic_ncols=True,
        smoothing=0.1,
    )
