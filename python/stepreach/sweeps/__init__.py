"""Parameter sweeps of the region computation: where is two steps enough?

:func:`sweep` computes the regions of a model at every point of a product of axes (the model's
limits and parameters, the target, the region settings) and keeps, per point, a summary:
|C_1| / |C_inf|, |C_2| / |C_inf|, the step at which C_n and each control's extended region
stopped changing, the ends of C_inf, |kernel|, step maps and time. Points are independent tasks
run on dask.distributed (a local cluster by default, or an existing one), on any
``concurrent.futures.Executor``, or in this process.

The store is a Zarr folder holding an xarray Dataset (one dimension per axis, labelled with the
axis values; one chunk per point and variable). Each point is written as it finishes, its
``status`` last, so an interrupted sweep keeps every finished point and running it again with
the same store computes only the rest. ``log/points.jsonl`` in the store records each point written
(one JSON line per point).

All quantities are non-dimensional (m = l = g = 1; leg-mass models have total mass 1): rates
and push-offs in units of sqrt(g / l), lengths in l, times in sqrt(l / g). |C| is the total
length of the intervals of C.
"""

from __future__ import annotations

import json
import math
import sys
import uuid

import numpy as np

from ..errors import InvalidArgument
from .. import options
from ..deprecation import deprecated
from ..compute import state_arg
from .params import (
    DEFAULT_STATE,
    DEFAULTS,
    MAX_POINTS,
    MODEL_PARAMS,
    REGION_PARAMS,
    UNITS,
    default_state,
    make_model,
    model_params,
    parse,
    points,
)
from .runners import (
    Terminated,
    check_runner,
    make_runner,
    no_interrupt,
    progress_bar,
    terminate_cleanly,
)
from .store import (
    ATTR,
    FORMAT,
    LOG,
    REGIONS_DIR,
    STATUS_DONE,
    STATUS_FAILED,
    STATUS_PENDING,
    StoreInUse,
    check_store,
    document,
    memory_dataset,
    open_store,
    open_sweep,
    read_log,
    sweep_document,
    variables,
)

__all__ = [
    "sweep",
    "open_sweep",
    "read_log",
    "summary",
    "sweep_document",
    "check_store",
    "MODEL_PARAMS",
    "REGION_PARAMS",
    "DEFAULTS",
    "DEFAULT_STATE",
    "UNITS",
    "MAX_POINTS",
    "FORMAT",
    "ATTR",
    "LOG",
    "REGIONS_DIR",
    "STATUS_PENDING",
    "STATUS_DONE",
    "STATUS_FAILED",
    "Terminated",
    "StoreInUse",
]


def sweep(
    model: str = "ip",
    *,
    store=None,
    scheduler=None,
    executor=None,
    workers=None,
    save_regions: bool = False,
    progress=None,
    state=None,
    kernel: bool = True,
    scan=options.REGION_DEFAULTS["scan"],
    threads: int = 1,
    scheduler_timeout: float = 30.0,
    **params,
):
    """Regions over a product of axes; returns an xarray Dataset (one dimension per axis).

    ``model``: "ip", "lip" or "legmass", or a user model "path/to/file.py:NAME" (its
    parameters and limits by name, docs/your-model.md). ``params``: the model's parameters (``p_max``,
    ``t_min``, ``x_min``, ``x_max``; for "legmass" also ``mass_ratio``, ``law``, ``b``,
    ``gyration``, ``lead``, ``tau_max``), the point target (required): ``target=0.3`` (one
    mid-stance rate) or ``targets=[0.2, 0.3]`` (an axis of point targets, the dimension
    ``target``; a list given as ``target`` is taken as ``targets`` with a DeprecationWarning:
    in :func:`stepreach.compute_regions` ``target=(0.2, 0.4)`` is an interval), and the region
    settings ``grid``, ``max_steps``, ``tol``. A list, tuple, range or 1-D array is an axis
    (an array of more dimensions is refused), anything else a fixed value; the dimensions
    follow the order of the axes given. Units non-dimensional (m = l = g = 1): p_max in
    sqrt(g l), t_min in sqrt(l / g), x_min, x_max, b, gyration in l, the target in sqrt(g / l). Unset parameters take the
    models' defaults (stepreach.registry: no limits; LegMass: mass_ratio 0.3, mirror law)
    and the region options' defaults (stepreach.options: grid 200, max_steps 20, tol 1e-9).
    ``state``: the state interval (default (0, 1); legmass (0, 1.5));
    ``kernel``, ``scan``: as for :func:`stepreach.compute_regions` (fixed for the whole sweep).

    Per point: ``ratio_1``, ``ratio_2`` (|C_1| / |C_inf|, |C_2| / |C_inf|; NaN where
    |C_inf| = 0, and ``ratio_2`` where max_steps is 1 and C_1 is not C_inf), ``converged_C``
    and ``converged_<control>`` (-1: not within max_steps),
    ``nsteps``, ``C_inf_length``, ``C_inf_lo``, ``C_inf_hi``, ``C_inf_pieces``,
    ``kernel_length``, ``evals`` (step maps), ``seconds`` and ``status`` (1 done, 2 failed: the
    engine raised; the message is in the store's ``log/points.jsonl``). Every value but
    ``seconds`` does not depend on where or in which order the points ran.

    Execution: by default a dask.distributed LocalCluster with ``workers`` worker processes
    (default: one per core, one thread each); ``scheduler="tcp://host:port"`` (or a
    ``distributed.Client``) runs on an existing cluster (``workers`` is refused with it: the
    cluster has its own), asked first whether it is one, ``scheduler_timeout`` seconds at most
    (default 30); ``executor`` takes any ``concurrent.futures.Executor`` instead, or "serial"
    (this process). ``threads``: threads of each region computation.

    ``store``: a Zarr folder (made if absent) written as each point finishes; a store made for
    the same sweep is continued (finished and failed points are not computed again), one made
    for another is refused naming what differs. ``save_regions``: also save each point's whole
    result as ``regions/<i>_<j>...npz`` in the store (load with ``stepreach.Regions.load``).
    ``progress``: a bar on stderr (default: when stderr is a terminal), or a function called
    as ``progress(done, total)`` after each point. Ctrl-C stops the sweep with
    KeyboardInterrupt, SIGTERM (where no handler of the caller's is set) with
    :class:`stepreach.sweeps.runners.Terminated`, both after shutting the local cluster down;
    the store keeps every point finished.
    """
    if not isinstance(model, str):
        raise InvalidArgument(
            f"model must be one of {sorted(MODEL_PARAMS)} or a user model "
            f"path/to/file.py:NAME, got {model!r}"
        )
    if state is None:
        state = default_state(model)
    try:
        st = (float(state[0]), float(state[1]))
        if len(state) != 2 or not st[0] < st[1]:
            raise ValueError
    except (TypeError, ValueError, IndexError):
        raise InvalidArgument(
            f"state must be a (lo, hi) pair with lo < hi, got {state!r}"
        ) from None
    axes, fixed = parse(model, params, st)
    sc = (scan, scan) if not isinstance(scan, (tuple, list)) else tuple(scan)
    if len(sc) != 2 or any(
        isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 3 <= v <= 1000
        for v in sc
    ):
        raise InvalidArgument(f"scan must be an int in [3, 1000] or a pair of them, got {scan!r}")
    scan = (int(sc[0]), int(sc[1]))
    if (
        isinstance(threads, bool)
        or not isinstance(threads, (int, np.integer))
        or not 1 <= threads <= 256
    ):
        raise InvalidArgument(f"threads must be an int in [1, 256], got {threads!r}")
    check_runner(scheduler, executor, workers, scheduler_timeout)
    if save_regions and store is None:
        raise InvalidArgument("save_regions needs a store (the folder the results are saved in)")
    # every point's model made here, so that a bad value is refused before anything runs
    tasks = []
    models = {}
    for idx, values in points(model, axes, fixed):
        key = tuple(values[k] for k in model_params(model))
        if key not in models:
            try:
                models[key] = make_model(model, values)
                state_arg(models[key], st)  # finite, inside the model's states
            except InvalidArgument as e:
                where = ", ".join(f"{k} = {values[k]!r}" for k in model_params(model))
                raise InvalidArgument(f"at {where}: {e}") from None
        opts = dict(
            grid=values["grid"],
            max_steps=values["max_steps"],
            tol=values["tol"],
            state=st,
            kernel=bool(kernel),
            scan=scan,
            threads=threads,
        )
        tasks.append((idx, models[key], values["target"], opts, bool(save_regions)))
    controls = next(iter(models.values())).control_names
    var = variables(controls)
    doc = document(model, axes, fixed, st, kernel, controls)
    if tuple(scan) != options.REGION_DEFAULTS["scan"]:
        doc["scan"] = list(scan)
    if save_regions:  # a store keeps it: a resume without it would leave regions/ short
        doc["save_regions"] = True
    out = open_store(store, doc, axes, var)
    try:
        status = out.status()
        todo = [t for t in tasks if status[t[0]] == STATUS_PENDING]
        total, done = len(tasks), len(tasks) - len(todo)
        run = uuid.uuid4().hex[:12]
        show = sys.stderr.isatty() if progress is None else (progress is True)
        callback = progress if callable(progress) else None
        bar = progress_bar(show, total, done)
        computed = 0
        if todo:
            with terminate_cleanly():
                computed = _run(
                    out,
                    todo,
                    run,
                    bar,
                    callback,
                    total,
                    done,
                    make_runner(scheduler, executor, workers, scheduler_timeout),
                )
        elif bar is not None:
            bar.close()
    finally:
        out.close()
    ds = open_sweep(out.path) if store is not None else memory_dataset(out, axes, doc, var)
    ds.attrs["points_computed"] = computed
    ds.attrs["points_skipped"] = total - computed
    if store is None:
        ds.attrs["log"] = json.dumps(out.log)
    return ds


def _run(out, todo, run, bar, callback, total, done, runner) -> int:
    """Run the points ``todo`` on ``runner``, writing each to ``out`` as it comes; the number
    computed. An exception (Ctrl-C, SIGTERM, a lost cluster) cancels the rest, and the runner
    is closed (its local cluster shut down) in any case."""
    computed = 0
    try:
        for res in runner.run(todo):
            idx = tuple(res["i"])
            with no_interrupt():
                out.write(idx, res, run)
            computed += 1
            done += 1
            if bar is not None:
                bar.update(1)
            if callback is not None:
                callback(done, total)
    except BaseException:
        runner.cancel()
        raise
    finally:
        runner.close()
        if bar is not None:
            bar.close()
    return computed


def summary(ds) -> dict:
    """A small JSON-ready summary of a sweep: its description, the axes, every per-point
    variable (NaN as None) and the share of finished points with |C_2| / |C_inf| >= 0.95 and
    >= 0.99."""
    clean = lambda a: (
        [clean(x) for x in a]
        if isinstance(a, list)
        else (None if isinstance(a, float) and not math.isfinite(a) else a)
    )
    done = ds["status"].values == STATUS_DONE
    r2 = ds["ratio_2"].values[done]
    r2 = r2[np.isfinite(r2)]
    return {
        "sweep": sweep_document(ds),
        "stepreach_version": ds.attrs.get("stepreach_version"),
        "units": "non-dimensional: m = l = g = 1",
        "dims": list(ds["status"].dims),
        "axes": {d: clean(ds[d].values.tolist()) for d in ds["status"].dims},
        "points": int(done.size),
        "done": int(done.sum()),
        "failed": int((ds["status"].values == STATUS_FAILED).sum()),
        "share_ratio_2_at_least_0.95": float(np.mean(r2 >= 0.95)) if r2.size else None,
        "share_ratio_2_at_least_0.99": float(np.mean(r2 >= 0.99)) if r2.size else None,
        "variables": {k: clean(ds[k].values.tolist()) for k in ds.data_vars},
    }


def _moved(old, new):
    deprecated(f"stepreach.sweeps.{old}", new, stacklevel=4)


def figure(ds, x=None, y=None, legmass=None):
    """Deprecated name of :func:`stepreach.plot.sweep_figure` (it warns with a
    DeprecationWarning)."""
    _moved("figure", "stepreach.plot.sweep_figure")
    from ..plot import sweep_figure

    return sweep_figure(ds, x=x, y=y, legmass=legmass)


def parse_axis(text, flag):
    """Deprecated name of :func:`stepreach.cli_sweep.parse_axis` (it warns with a
    DeprecationWarning)."""
    _moved("parse_axis", "stepreach.cli_sweep.parse_axis")
    from ..cli_sweep import parse_axis as parse

    return parse(text, flag)


def add_cli(sub) -> None:
    """Deprecated name of :func:`stepreach.cli_sweep.add_cli` (it warns with a
    DeprecationWarning)."""
    _moved("add_cli", "stepreach.cli_sweep.add_cli")
    from ..cli_sweep import add_cli as add

    add(sub)
