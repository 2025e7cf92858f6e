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

import concurrent.futures
import contextlib
import itertools
import json
import math
import os
import shutil
import signal
import sys
import time
import uuid

import numpy as np

import stepreach
from .errors import InvalidArgument, InvalidFile, StepreachError
from .intervals import measure
from .regionset import _state_arg

FORMAT = "stepreach.sweep/1"
ATTR = "stepreach_sweep"
LOG = os.path.join("log", "points.jsonl")
REGIONS_DIR = "regions"
MAX_POINTS = 1_000_000

# parameters each model takes, in the order of the dimensions when several are axes
MODEL_PARAMS = {
    "ip": ("p_max", "t_min", "x_min", "x_max"),
    "lip": ("t_min", "x_min", "x_max"),
    "legmass": ("mass_ratio", "law", "b", "gyration", "lead", "tau_max", "p_max", "t_min",
                "x_min", "x_max"),
}
REGION_PARAMS = ("target", "grid", "max_steps", "tol")
DEFAULTS = dict(p_max=math.inf, t_min=0.0, x_min=0.0, x_max=2.0, mass_ratio=0.3, b=0.5,
                gyration=1 / math.sqrt(12.0), law="mirror", lead=0.5, tau_max=math.inf,
                grid=200, max_steps=20, tol=1e-9)
DEFAULT_STATE = {"ip": (0.0, 1.0), "lip": (0.0, 1.0), "legmass": (0.0, 1.5)}
UNITS = dict(p_max="push-off impulse, sqrt(g l)", t_min="time, sqrt(l / g)", x_min="length, l",
             x_max="length, l", mass_ratio="m / M", b="length, l", gyration="length, l",
             law="swing law", lead="lead of the lead law", tau_max="torque, M g l",
             target="mid-stance rate, sqrt(g / l)", grid="states", max_steps="steps",
             tol="tolerance")

# per-point variables: name -> (dtype, fill value, description)
STATUS_PENDING, STATUS_DONE, STATUS_FAILED = 0, 1, 2


def _variables(controls) -> dict:
    u0, u1 = controls
    return {
        "ratio_1": ("f8", math.nan, "|C_1| / |C_inf| (NaN: |C_inf| = 0)"),
        "ratio_2": ("f8", math.nan, "|C_2| / |C_inf| (NaN: |C_inf| = 0)"),
        "converged_C": ("i4", -1, "first n at which C_n stopped changing (-1: not within max_steps)"),
        f"converged_{u0}": ("i4", -1, f"first n at which the extended region of {u0} stopped changing (-1: not within max_steps)"),
        f"converged_{u1}": ("i4", -1, f"first n at which the extended region of {u1} stopped changing (-1: not within max_steps)"),
        "nsteps": ("i4", -1, "steps computed (C_0..C_nsteps)"),
        "C_inf_length": ("f8", math.nan, "|C_inf| (C_inf: the last C_n computed)"),
        "C_inf_lo": ("f8", math.nan, "lowest state of C_inf"),
        "C_inf_hi": ("f8", math.nan, "highest state of C_inf"),
        "C_inf_pieces": ("i4", -1, "number of intervals of C_inf"),
        "kernel_length": ("f8", math.nan, "|viability kernel|"),
        "evals": ("i8", -1, "step-map evaluations"),
        "seconds": ("f8", math.nan, "wall time of the region computation, s"),
        "status": ("i1", STATUS_PENDING, "0: not computed, 1: done, 2: failed (see log/points.jsonl)"),
    }


# ---- the one adapter between the sweep and the region API ----
def _summarize(model, target, options) -> tuple:
    """Compute the regions of one point and summarize them: (values, regions)."""
    t0 = time.perf_counter()
    reg = stepreach.compute_regions(model, target, progress=False, **options)
    seconds = time.perf_counter() - t0
    conv = reg.converged_at.as_dict()
    u0, u1 = reg.control_names
    inf = measure(reg.C_inf)

    def ratio(n):  # C_n beyond the computed steps is C_inf only if C stopped changing
        if not inf > 0 or (n > reg.nsteps and conv["C"] is None):
            return math.nan
        return measure(reg.C[min(n, reg.nsteps)]) / inf

    cv = lambda v: -1 if v is None else int(v)
    ci = np.asarray(reg.C_inf).reshape(-1, 2)
    values = {"ratio_1": ratio(1), "ratio_2": ratio(2), "converged_C": cv(conv["C"]),
              f"converged_{u0}": cv(conv[u0]), f"converged_{u1}": cv(conv[u1]),
              "nsteps": int(reg.nsteps), "C_inf_length": inf,
              "C_inf_lo": float(ci[:, 0].min()) if ci.size else math.nan,
              "C_inf_hi": float(ci[:, 1].max()) if ci.size else math.nan,
              "C_inf_pieces": int(ci.shape[0]), "kernel_length": measure(reg.kernel),
              "evals": int(reg.stats.get("evals", -1)), "seconds": seconds}
    return values, reg


def _point_task(task):
    """One point, run on a worker: {"i", "status", "values", "error", "regions"}. An error
    of the computation itself (a StepreachError: a solver failure, an argument the engine
    refuses) is a result with status 2; anything else (an interrupt, a lost worker) raises."""
    i, model, target, options, keep = task
    try:
        values, reg = _summarize(model, target, options)
    except StepreachError as e:
        return {"i": i, "status": STATUS_FAILED, "values": {}, "error": f"{type(e).__name__}: {e}",
                "regions": None, "worker": os.getpid()}
    return {"i": i, "status": STATUS_DONE, "values": values, "error": None,
            "regions": reg if keep else None, "worker": os.getpid()}


# ---- arguments ----
def _is_axis(v) -> bool:
    return isinstance(v, (list, tuple, np.ndarray, range))


def _check_value(name, v, model_name):
    """A fixed value or one axis value, checked: returns it as a plain Python value."""
    if name == "law":
        from .models import LAWS

        if not isinstance(v, str) or v not in LAWS:
            raise InvalidArgument(f"law must be one of {sorted(LAWS)}, got {v!r}")
        return v
    if name in ("grid", "max_steps"):
        lo, hi = (2, 1_000_000) if name == "grid" else (1, 1000)
        if isinstance(v, (float, np.floating)) and float(v).is_integer():
            v = int(v)
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or \
                not lo <= v <= hi:
            raise InvalidArgument(f"{name} must be an int in [{lo}, {hi}], got {v!r}")
        return int(v)
    if isinstance(v, (bool, np.bool_, str, bytes)) or not isinstance(v, (int, float, np.integer,
                                                                        np.floating)):
        raise InvalidArgument(f"{name} must be a number ({UNITS.get(name, '')}), got {v!r}")
    x = float(v)
    if math.isnan(x) or (math.isinf(x) and not (name in ("p_max", "tau_max") and x > 0)):
        raise InvalidArgument(f"{name} must be finite{' or +inf' if name in ('p_max', 'tau_max') else ''}, got {v!r}")
    if name == "tol" and not 1e-11 <= x <= 1e-2:
        raise InvalidArgument(f"tol must be in [1e-11, 1e-2], got {v!r}")
    return x


def _parse(model_name, params, state):
    """(axes: [(name, values)], fixed: {name: value}) from the keyword arguments."""
    if model_name not in MODEL_PARAMS:
        raise InvalidArgument(f"model must be one of {sorted(MODEL_PARAMS)}, got {model_name!r}")
    allowed = MODEL_PARAMS[model_name] + REGION_PARAMS
    extra = [k for k in params if k not in allowed]
    if extra:
        raise InvalidArgument(f"model {model_name!r} has no parameter {', '.join(extra)}; "
                              f"the parameters are {', '.join(allowed)}")
    if "target" not in params:
        raise InvalidArgument("target is required (a mid-stance rate, or a list of them)")
    axes, fixed = [], {}
    for name in params:  # in the order given
        v = params[name]
        if _is_axis(v):
            vals = list(np.asarray(v).ravel()) if isinstance(v, np.ndarray) else list(v)
            if not vals:
                raise InvalidArgument(f"{name} must hold at least one value, got an empty axis")
            vals = [_check_value(name, x, model_name) for x in vals]
            if len(set(vals)) != len(vals):
                raise InvalidArgument(f"{name} values must be distinct, got {vals!r}")
            axes.append((name, vals))
        else:
            fixed[name] = _check_value(name, v, model_name)
    for name in MODEL_PARAMS[model_name] + REGION_PARAMS[1:]:
        if name not in params:
            fixed[name] = DEFAULTS[name]
    lo, hi = (float(s) for s in state)
    tvals = dict(axes).get("target", [fixed.get("target")])
    for t in tvals:
        if not lo <= t <= hi:
            raise InvalidArgument(f"target must be in the state interval [{lo:g}, {hi:g}] "
                                  f"(a mid-stance rate), got {t!r}")
    n = math.prod(len(v) for _, v in axes)
    if n > MAX_POINTS:
        raise InvalidArgument(f"a sweep has at most {MAX_POINTS} points, got {n}")
    return axes, fixed


def _model(model_name, values):
    kw = {k: values[k] for k in MODEL_PARAMS[model_name]}
    if model_name == "ip":
        return stepreach.IP(**kw)
    if model_name == "lip":
        return stepreach.LIP(**kw)
    mu = kw.pop("mass_ratio")
    return stepreach.LegMass(mu, **kw)


def _points(model_name, axes, fixed):
    """Every point as (index tuple, {parameter: value}), in C order of the axes."""
    names = [a for a, _ in axes]
    for idx in itertools.product(*(range(len(v)) for _, v in axes)):
        values = dict(fixed)
        values.update({a: axes[k][1][j] for k, (a, j) in enumerate(zip(names, idx))})
        yield idx, values


def _json_value(v):
    return None if isinstance(v, float) and math.isinf(v) else v


def _document(model_name, axes, fixed, state, kernel, controls) -> dict:
    return {"format": FORMAT, "model": model_name,
            "axes": [[a, [_json_value(x) for x in v]] for a, v in axes],
            "fixed": {k: _json_value(v) for k, v in sorted(fixed.items())},
            "state": [float(state[0]), float(state[1])], "kernel": bool(kernel),
            "controls": list(controls)}


def _differences(old, new) -> list:
    """What differs between the sweep a store was made for and this one, in words."""
    out = []
    old, new = {"scan": [32, 32], **old}, {"scan": [32, 32], **new}
    for key in ("format", "model", "state", "kernel", "scan", "controls"):
        if old.get(key) != new.get(key):
            out.append(f"{key}: {old.get(key)!r} in the store, {new.get(key)!r} here")
    oa, na = dict((a, v) for a, v in old.get("axes", [])), dict(new["axes"])
    if [a for a, _ in old.get("axes", [])] != [a for a, _ in new["axes"]]:
        out.append(f"axes: {[a for a, _ in old.get('axes', [])]} in the store, "
                   f"{[a for a, _ in new['axes']]} here")
    for a in na:
        if a in oa and oa[a] != na[a]:
            out.append(f"axis {a}: {_short(oa[a])} in the store, {_short(na[a])} here")
    of, nf = old.get("fixed", {}), new["fixed"]
    for k in sorted(set(of) | set(nf)):
        if k in oa or k in na:
            continue
        if of.get(k, "(none)") != nf.get(k, "(none)"):
            out.append(f"{k}: {of.get(k, '(none)')!r} in the store, {nf.get(k, '(none)')!r} here")
    return out


def _short(v) -> str:
    r = repr(v)
    return r if len(r) <= 70 else r[:67] + "..."


# ---- stores ----
class _MemoryStore:
    def __init__(self, shape, variables):
        self.arrays = {k: np.full(shape, fill, dtype=dt) for k, (dt, fill, _) in variables.items()}
        self.log = []

    def status(self):
        return self.arrays["status"].copy()

    def write(self, idx, res, run):
        for k, v in res["values"].items():
            self.arrays[k][idx] = v
        self.arrays["status"][idx] = res["status"]
        self.log.append(_log_line(idx, res, run))

    def close(self):
        pass


def _log_line(idx, res, run) -> dict:
    d = {"index": list(idx), "status": int(res["status"]), "run": run, "worker": res.get("worker")}
    if res["error"]:
        d["error"] = res["error"]
    if res["values"]:
        d["seconds"] = res["values"].get("seconds")
    return d


def _plain(path) -> str:
    try:
        return os.fsdecode(os.fspath(path))
    except TypeError:
        raise InvalidArgument(f"store must be a folder name, got {path!r}") from None


class _ZarrStore:
    """A sweep store: a Zarr (format 3) folder with the Dataset and two sub-groups: ``log``
    (``points.jsonl``, a line per point written) and ``regions`` (the saved results, if asked). Writes go to one chunk per variable and point (each written atomically by
    Zarr: a temporary file, then a rename); a point's ``status`` is written last."""

    def __init__(self, path, doc, axes, variables, create_ok=True):
        import zarr

        self.path = path
        self.variables = variables
        shape = tuple(len(v) for _, v in axes)
        if not os.path.exists(path):
            if not create_ok:
                raise InvalidArgument(f"store {path!r} does not exist")
            self._create(doc, axes, variables)
        else:
            check_store(path, doc)
        self.group = zarr.open_group(path, mode="r+", zarr_format=3)
        self.arrays = {k: self.group[k] for k in variables}
        for k, a in self.arrays.items():
            if a.shape != shape:
                raise InvalidFile(f"store {path!r} is corrupt: variable {k} has shape {a.shape}, "
                                  f"the axes give {shape}")
        self.logf = open(os.path.join(path, LOG), "a", encoding="utf-8")

    def _create(self, doc, axes, variables):
        import xarray as xr
        import zarr

        dims = tuple(a for a, _ in axes)
        shape = tuple(len(v) for _, v in axes)
        # the law as variable-length strings (Zarr 3 has a specification for those)
        coords = {a: np.asarray(v, dtype=object if a == "law" else float) for a, v in axes}
        data = {k: (dims, np.full(shape, fill, dtype=dt), {"description": desc})
                for k, (dt, fill, desc) in variables.items()}
        ds = xr.Dataset(data, coords=coords)
        ds.attrs[ATTR] = json.dumps(doc)
        ds.attrs["stepreach_version"] = stepreach.__version__
        ds.attrs["units"] = "non-dimensional: m = l = g = 1"
        enc = {k: {"chunks": (1,) * len(dims), "fill_value": fill, "compressors": None}
               for k, (_, fill, _) in variables.items()}
        parent = os.path.dirname(os.path.abspath(self.path))
        tmp = os.path.join(parent, f".{os.path.basename(self.path)}.{uuid.uuid4().hex}.partial")
        try:
            ds.to_zarr(tmp, mode="w-", zarr_format=3, consolidated=False, encoding=enc,
                       write_empty_chunks=False)
            for sub in ("log", REGIONS_DIR):  # sub-groups, so that Zarr readers pass them by
                zarr.open_group(os.path.join(tmp, sub), mode="w-", zarr_format=3)
            open(os.path.join(tmp, LOG), "w").close()
            os.rename(tmp, self.path)  # whole or not at all
        except OSError as e:
            raise InvalidArgument(f"store {self.path!r} cannot be made here: "
                                  f"{e.strerror or e}") from None
        finally:
            if os.path.exists(tmp):
                shutil.rmtree(tmp, ignore_errors=True)

    def status(self):
        try:
            return np.asarray(self.arrays["status"][...])
        except Exception as e:  # a chunk that is not Zarr data
            raise InvalidFile(f"store {self.path!r} is corrupt: status unreadable ({e})") from None

    def write(self, idx, res, run):
        for k, v in res["values"].items():
            self.arrays[k][idx] = v
        self.arrays["status"][idx] = res["status"]
        self.logf.write(json.dumps(_log_line(idx, res, run)) + "\n")
        self.logf.flush()

    def close(self):
        self.logf.close()


def _read_attrs(path):
    import zarr

    try:
        g = zarr.open_group(path, mode="r", zarr_format=3)
        return g, dict(g.attrs)
    except Exception as e:
        raise InvalidFile(f"store {path!r} is corrupt: its Zarr metadata cannot be read ({e})") from None


def check_store(path, doc=None) -> dict:
    """Check that ``path`` is a sweep store (and, with ``doc``, one made for that sweep):
    returns the store's document. Refuses a file, a folder that is not a Zarr store, a Zarr
    store that is not a sweep, a corrupt one and one made for another sweep, writing
    nothing."""
    path = _plain(path)
    if not os.path.isdir(path):
        raise InvalidArgument(f"store {path!r} is not a folder (a sweep store is a Zarr "
                              f"folder): refused, nothing written")
    if not os.path.isfile(os.path.join(path, "zarr.json")):
        raise InvalidArgument(f"store {path!r} is a folder but not a Zarr store (no zarr.json): "
                              f"refused, nothing written")
    g, attrs = _read_attrs(path)
    if ATTR not in attrs:
        raise InvalidArgument(f"store {path!r} is a Zarr store but not a stepreach sweep (no "
                              f"{ATTR!r} attribute): refused, nothing written")
    try:
        old = json.loads(attrs[ATTR])
        _check_document(old)
    except (ValueError, TypeError) as e:
        raise InvalidFile(f"store {path!r} is corrupt: attribute {ATTR!r} is not a sweep "
                          f"document ({e})") from None
    if doc is not None:
        diff = _differences(old, doc)
        if diff:
            raise InvalidArgument(f"store {path!r} was made for another sweep; refused, nothing "
                                  f"written. Differences: " + "; ".join(diff))
    names = list(_variables(old.get("controls", ["u0", "u1"])))
    shape = tuple(len(v) for _, v in old["axes"])
    for k in names:
        try:
            a = g[k]
        except Exception:
            raise InvalidFile(f"store {path!r} is corrupt: variable {k!r} is missing") from None
        if a.shape != shape:
            raise InvalidFile(f"store {path!r} is corrupt: variable {k!r} has shape {a.shape}, "
                              f"its axes give {shape}")
    return old


def _check_document(d) -> None:
    """ValueError unless d has a sweep document's shape: axes a list of [name, values] pairs,
    fixed a dict, controls two names (what the store's checks and reads rely on)."""
    if not isinstance(d, dict) or "axes" not in d:
        raise ValueError("not a sweep document")
    axes = d["axes"]
    if not isinstance(axes, list) or not all(
            isinstance(a, list) and len(a) == 2 and isinstance(a[0], str) and isinstance(a[1], list)
            for a in axes):
        raise ValueError(f"axes must be a list of [name, values] pairs, got {_short(axes)}")
    if not isinstance(d.get("fixed", {}), dict):
        raise ValueError(f"fixed must be a mapping, got {_short(d.get('fixed'))}")
    c = d.get("controls", ["u0", "u1"])
    if not (isinstance(c, list) and len(c) == 2 and all(isinstance(v, str) for v in c)):
        raise ValueError(f"controls must be two names, got {_short(c)}")


@contextlib.contextmanager
def _no_interrupt():
    """SIGINT held back while a point is written (delivered right after)."""
    main = hasattr(signal, "pthread_sigmask") and \
        __import__("threading").current_thread() is __import__("threading").main_thread()
    if main:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        if main:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


# ---- executors ----
class _Serial:
    def run(self, tasks):
        for t in tasks:
            yield _point_task(t)

    def cancel(self):
        pass

    def close(self):
        pass


class _Futures:
    def __init__(self, executor):
        self.ex = executor
        self.futs = []

    def run(self, tasks):
        self.futs = [self.ex.submit(_point_task, t) for t in tasks]
        for f in concurrent.futures.as_completed(self.futs):
            yield f.result()

    def cancel(self):
        for f in self.futs:
            f.cancel()

    def close(self):
        self.futs = []


class _Dask:
    def __init__(self, scheduler, workers):
        import logging

        import distributed

        self.cluster = None
        self.own_client = True
        if isinstance(scheduler, distributed.Client):
            self.client, self.own_client = scheduler, False
        elif isinstance(scheduler, str):
            self.client = distributed.Client(scheduler, timeout="30s")
        else:
            self.cluster = distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                silence_logs=logging.ERROR)
            self.client = distributed.Client(self.cluster)
        self.futs = []

    def run(self, tasks):
        import distributed

        # models travel as their spec (pickled by value), the task function by reference
        self.futs = [self.client.submit(_point_task, t, pure=False, key=f"stepreach-point-{t[0]}-{uuid.uuid4().hex[:8]}")
                     for t in tasks]
        for f in distributed.as_completed(self.futs):
            res = f.result()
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


def _cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def _runner(scheduler, executor, workers):
    if executor is not None and scheduler is not None:
        raise InvalidArgument("give scheduler or executor, not both")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or not 1 <= workers <= 1024):
        raise InvalidArgument(f"workers must be an int in [1, 1024], got {workers!r}")
    if executor == "serial":
        return _Serial()
    if executor is not None:
        if not isinstance(executor, concurrent.futures.Executor):
            raise InvalidArgument(f"executor must be a concurrent.futures.Executor or "
                                  f"'serial', got {type(executor).__name__}")
        return _Futures(executor)
    if scheduler is not None:
        import distributed

        if not isinstance(scheduler, (str, distributed.Client)):
            raise InvalidArgument(f"scheduler must be an address like 'tcp://host:8786' or a "
                                  f"distributed.Client, got {scheduler!r}")
    return _Dask(scheduler, workers or _cores())


def _progress_bar(show, total, done):
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="point", desc="stepreach sweep",
                file=sys.stderr, dynamic_ncols=True, smoothing=0.1)


# ---- the sweep ----
def sweep(model: str = "ip", *, store=None, scheduler=None, executor=None, workers=None,
          save_regions: bool = False, progress=None, state=None, kernel: bool = True,
          scan=(32, 32), threads: int = 1, **params):
    """Regions over a product of axes; returns an xarray Dataset (one dimension per axis).

    ``model``: "ip", "lip" or "legmass". ``params``: the model's parameters (``p_max``,
    ``t_min``, ``x_min``, ``x_max``; for "legmass" also ``mass_ratio``, ``law``, ``b``,
    ``gyration``, ``lead``, ``tau_max``), the ``target`` (a point target: a mid-stance rate;
    required) and the region settings ``grid``, ``max_steps``, ``tol``. A list, tuple, range or
    1-D array is an axis, anything else a fixed value; the dimensions follow the order of the
    axes given. Units non-dimensional (m = l = g = 1): p_max in sqrt(g l), t_min in sqrt(l / g),
    x_min, x_max, b, gyration in l, the target in sqrt(g / l). Unset parameters take the
    models' defaults (no limits; LegMass: mass_ratio 0.3, mirror law) and grid 200,
    max_steps 20, tol 1e-9. ``state``: the state interval (default (0, 1); legmass (0, 1.5));
    ``kernel``, ``scan``: as for :func:`stepreach.regions` (fixed for the whole sweep).

    Per point: ``ratio_1``, ``ratio_2`` (|C_1| / |C_inf|, |C_2| / |C_inf|; NaN where
    |C_inf| = 0, and ``ratio_2`` where max_steps is 1 and C_1 is not C_inf), ``converged_C`` and ``converged_<control>`` (-1: not within max_steps),
    ``nsteps``, ``C_inf_length``, ``C_inf_lo``, ``C_inf_hi``, ``C_inf_pieces``,
    ``kernel_length``, ``evals`` (step maps), ``seconds`` and ``status`` (1 done, 2 failed: the
    engine raised; the message is in the store's ``log/points.jsonl``). Every value but ``seconds`` does not
    depend on where or in which order the points ran.

    Execution: by default a dask.distributed LocalCluster with ``workers`` worker processes
    (default: one per core, one thread each); ``scheduler="tcp://host:port"`` (or a
    ``distributed.Client``) runs on an existing cluster; ``executor`` takes any
    ``concurrent.futures.Executor`` instead, or "serial" (this process). ``threads``: threads
    of each region computation.

    ``store``: a Zarr folder (made if absent) written as each point finishes; a store made for
    the same sweep is continued (finished and failed points are not computed again), one made
    for another is refused naming what differs. ``save_regions``: also save each point's whole
    result as ``regions/<i>_<j>...npz`` in the store (load with ``stepreach.Regions.load``).
    ``progress``: a bar on stderr (default: when stderr is a terminal), or a function called
    as ``progress(done, total)`` after each point. Ctrl-C stops the sweep with
    KeyboardInterrupt; the store keeps every point finished.
    """
    if not isinstance(model, str):
        raise InvalidArgument(f"model must be one of {sorted(MODEL_PARAMS)}, got {model!r}")
    if state is None:
        state = DEFAULT_STATE.get(model, (0.0, 1.0))
    try:
        st = (float(state[0]), float(state[1]))
        if len(state) != 2 or not st[0] < st[1]:
            raise ValueError
    except (TypeError, ValueError, IndexError):
        raise InvalidArgument(f"state must be a (lo, hi) pair with lo < hi, got {state!r}") from None
    axes, fixed = _parse(model, params, st)
    sc = (scan, scan) if not isinstance(scan, (tuple, list)) else tuple(scan)
    if len(sc) != 2 or any(isinstance(v, bool) or not isinstance(v, (int, np.integer))
                           or not 3 <= v <= 1000 for v in sc):
        raise InvalidArgument(f"scan must be an int in [3, 1000] or a pair of them, got {scan!r}")
    scan = (int(sc[0]), int(sc[1]))
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or \
            not 1 <= threads <= 256:
        raise InvalidArgument(f"threads must be an int in [1, 256], got {threads!r}")
    if save_regions and store is None:
        raise InvalidArgument("save_regions needs a store (the folder the results are saved in)")
    # every point's model made here, so that a bad value is refused before anything runs
    tasks, shape = [], tuple(len(v) for _, v in axes)
    models = {}
    for idx, values in _points(model, axes, fixed):
        key = tuple(values[k] for k in MODEL_PARAMS[model])
        if key not in models:
            try:
                models[key] = _model(model, values)
                _state_arg(models[key], st)  # finite, inside the model's states
            except InvalidArgument as e:
                where = ", ".join(f"{k} = {values[k]!r}" for k in MODEL_PARAMS[model])
                raise InvalidArgument(f"at {where}: {e}") from None
        opts = dict(grid=values["grid"], max_steps=values["max_steps"], tol=values["tol"],
                    state=st, kernel=bool(kernel), scan=scan, threads=threads)
        tasks.append((idx, models[key], values["target"], opts, bool(save_regions)))
    controls = next(iter(models.values())).control_names
    variables = _variables(controls)
    doc = _document(model, axes, fixed, st, kernel, controls)
    if scan != (32, 32):
        doc["scan"] = list(scan)
    if store is not None:
        path = _plain(store)
        if not path.strip():
            raise InvalidArgument(f"store must be a folder name, got {store!r}")
        if os.path.islink(path.rstrip(os.sep) or path):
            raise InvalidArgument(f"store {path!r} is a symbolic link: give the folder itself "
                                  f"({os.path.realpath(path.rstrip(os.sep) or path)!r})")
        if os.path.isdir(path) and not os.listdir(path):
            os.rmdir(path)  # an empty folder: made into the store
        elif os.path.exists(path):
            check_store(path, doc)
        elif not os.path.isdir(os.path.dirname(os.path.abspath(path))):
            raise InvalidArgument(f"store {path!r}: the folder it would be made in does not exist")
        out = _ZarrStore(path, doc, axes, variables)
    else:
        out = _MemoryStore(shape, variables)
    try:
        status = out.status()
        todo = [t for t in tasks if status[t[0]] == STATUS_PENDING]
        total, done = len(tasks), len(tasks) - len(todo)
        run = uuid.uuid4().hex[:12]
        show = sys.stderr.isatty() if progress is None else (progress is True)
        callback = progress if callable(progress) else None
        bar = _progress_bar(show, total, done)
        computed = 0
        if todo:
            runner = _runner(scheduler, executor, workers)
            try:
                for res in runner.run(todo):
                    idx = tuple(res["i"])
                    with _no_interrupt():
                        if res["regions"] is not None:
                            rdir = os.path.join(out.path, REGIONS_DIR)
                            res["regions"].save(os.path.join(rdir, _rname(idx)))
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
        elif bar is not None:
            bar.close()
    finally:
        out.close()
    ds = open_sweep(out.path) if store is not None else _dataset(out, axes, doc, variables)
    ds.attrs["points_computed"] = computed
    ds.attrs["points_skipped"] = total - computed
    if store is None:
        ds.attrs["log"] = json.dumps(out.log)
    return ds


def _flat(idx, shape) -> int:
    return int(np.ravel_multi_index(idx, shape)) if shape else 0


def _rname(idx) -> str:
    return ("_".join(str(i) for i in idx) or "0") + ".npz"


def _dataset(mem, axes, doc, variables):
    import xarray as xr

    dims = tuple(a for a, _ in axes)
    coords = {a: np.asarray(v, dtype=str if a == "law" else float) for a, v in axes}
    ds = xr.Dataset({k: (dims, mem.arrays[k], {"description": variables[k][2]})
                     for k in variables}, coords=coords)
    ds.attrs[ATTR] = json.dumps(doc)
    ds.attrs["stepreach_version"] = stepreach.__version__
    ds.attrs["units"] = "non-dimensional: m = l = g = 1"
    return ds


def open_sweep(path):
    """The Dataset of a sweep store (loaded into memory), checked to be one."""
    import xarray as xr

    path = _plain(path)
    check_store(path)
    try:
        ds = xr.open_zarr(path, consolidated=False, zarr_format=3, mask_and_scale=False).load()
    except Exception as e:
        raise InvalidFile(f"store {path!r} is corrupt: {e}") from None
    ds.attrs.pop("_FillValue", None)
    return ds


def read_log(path) -> list:
    """The lines of a store's ``log/points.jsonl`` (one dict per point written); a last line cut
    short by a crash is left out."""
    out = []
    with open(os.path.join(_plain(path), LOG), encoding="utf-8") as f:
        for line in f:
            try:
                out.append(json.loads(line))
            except ValueError:
                pass
    return out


def sweep_document(ds) -> dict:
    """The sweep description a Dataset (or store) was made with: model, axes, fixed values."""
    return json.loads(ds.attrs[ATTR])


# ---- summary and figure ----
def summary(ds) -> dict:
    """A small JSON-ready summary of a sweep: its description, the axes, every per-point
    variable (NaN as None) and the share of finished points with |C_2| / |C_inf| >= 0.95 and
    >= 0.99."""
    clean = lambda a: [clean(x) for x in a] if isinstance(a, list) else (
        None if isinstance(a, float) and not math.isfinite(a) else a)
    done = ds["status"].values == STATUS_DONE
    r2 = ds["ratio_2"].values[done]
    r2 = r2[np.isfinite(r2)]
    return {"sweep": sweep_document(ds), "stepreach_version": ds.attrs.get("stepreach_version"),
            "units": "non-dimensional: m = l = g = 1",
            "dims": list(ds["status"].dims),
            "axes": {d: clean(ds[d].values.tolist()) for d in ds["status"].dims},
            "points": int(done.size), "done": int(done.sum()),
            "failed": int((ds["status"].values == STATUS_FAILED).sum()),
            "share_ratio_2_at_least_0.95": float(np.mean(r2 >= 0.95)) if r2.size else None,
            "share_ratio_2_at_least_0.99": float(np.mean(r2 >= 0.99)) if r2.size else None,
            "variables": {k: clean(ds[k].values.tolist()) for k in ds.data_vars}}


# the paper's two cases: Fig. 2 (no limits) and Fig. 3 (p_max = 0.25, t_min = 0.5)
PAPER_CASES = ({"label": "Fig. 3: p$_{max}$ = 0.25, t$_{min}$ = 0.5", "p_max": 0.25, "t_min": 0.5},
               {"label": "Fig. 2: no limits (p$_{max}$ = $\\infty$, t$_{min}$ = 0)",
                "p_max": math.inf, "t_min": 0.0})

_LABELS = dict(p_max="p$_{max}$ (push-off limit)", t_min="t$_{st,min}$ (minimum step time)",
               x_min="x$_{min}$", x_max="x$_{max}$", mass_ratio="leg mass ratio m / M",
               target="target $\\dot\\theta_t$", b="b", gyration="gyration", lead="lead",
               tau_max="$\\tau_{max}$", grid="grid", max_steps="max_steps", tol="tol")


def figure(ds, x=None, y=None, legmass=None):
    """|C_2| / |C_inf| over two axes of ``ds`` (contours at 0.95 and 0.99, the paper's cases
    marked where they fall on the axes) beside the step at which C_n converged; with
    ``legmass`` (a sweep of model "legmass" over ``mass_ratio`` and ``law``) a third panel of
    |C_1| / |C_inf| and |C_2| / |C_inf| against m / M for each swing law."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure

    dims = [d for d in ds["status"].dims if ds.sizes[d] > 1]
    if x is None or y is None:
        if len(dims) < 2:
            raise InvalidArgument(f"the map needs two axes of more than one value, the sweep "
                                  f"has {dims}")
        x, y = (x or dims[0]), (y or dims[1] if dims[1] != x else dims[0])
    for a in (x, y):
        if a not in ds["status"].dims:
            raise InvalidArgument(f"{a} is not an axis of the sweep (axes: {list(ds['status'].dims)})")
    other = [d for d in ds["status"].dims if d not in (x, y)]
    sel = ds.isel({d: 0 for d in other}) if other else ds
    sel = sel.transpose(y, x)
    X, Y = sel[x].values.astype(float), sel[y].values.astype(float)
    done = sel["status"].values == STATUS_DONE
    r2 = np.where(done, sel["ratio_2"].values, np.nan)
    conv = np.where(done, sel["converged_C"].values, -2).astype(float)
    doc = sweep_document(ds)
    ncol = 3 if legmass is not None else 2
    fig = Figure(figsize=(5.2 * ncol, 4.6), layout="constrained")
    axs = fig.subplots(1, ncol, squeeze=False)[0]
    ax = axs[0]
    m = ax.pcolormesh(X, Y, r2, shading="nearest", cmap="viridis", vmin=max(0.0, np.nanmin(r2) if np.isfinite(r2).any() else 0.0), vmax=1.0)
    fig.colorbar(m, ax=ax, label="|C$_2$| / |C$_\\infty$|")
    if X.size > 1 and Y.size > 1 and np.isfinite(r2).sum() >= 4:
        cs = ax.contour(X, Y, np.where(np.isfinite(r2), r2, 1.0), levels=[0.95, 0.99],
                        colors=["w", "k"], linewidths=[1.2, 1.6], linestyles=["--", "-"])
        ax.clabel(cs, fmt={0.95: "0.95", 0.99: "0.99"}, fontsize=8)
    nan = ~np.isfinite(r2) & done
    if nan.any():
        yy, xx = np.nonzero(nan)
        ax.plot(X[xx], Y[yy], "x", color="tab:red", ms=5, label="|C$_\\infty$| = 0")
    for case in PAPER_CASES:
        cx, cy = case.get(x), case.get(y)
        if cx is None or cy is None:
            continue
        inx = X.min() <= cx <= X.max()
        iny = Y.min() <= cy <= Y.max()
        if inx and iny:
            ax.plot(cx, cy, "*", color="tab:orange", mec="k", ms=14, label=case["label"])
        else:
            ax.annotate(case["label"] + " lies outside the map", xy=(0.02, 0.02),
                        xycoords="axes fraction", fontsize=7, color="w")
    ax.set_xlabel(_LABELS.get(x, x))
    ax.set_ylabel(_LABELS.get(y, y))
    fixed = ", ".join(f"{k} = {v}" for k, v in doc["fixed"].items()
                      if k in ("target", "grid", "max_steps") or (v not in (None, 0.0, 2.0) and k in
                                                                 ("p_max", "t_min", "x_min", "x_max")))
    ax.set_title(f"{doc['model'].upper()}: |C$_2$| / |C$_\\infty$|  ({fixed})", fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper right")
    # the step at which C_n stopped changing
    ax = axs[1]
    ms = int(max(doc["fixed"].get("max_steps", 20) or 20, np.nanmax(conv) if conv.size else 1))
    levels = np.arange(-1.5, ms + 1.5)
    cmap = ListedColormap(["lightgrey"] + [__import__("matplotlib").colormaps["plasma_r"](k / max(ms, 1))
                                           for k in range(ms + 1)])
    show = np.where(conv == -2, np.nan, conv)
    m = ax.pcolormesh(X, Y, show, shading="nearest", cmap=cmap, norm=BoundaryNorm(levels, cmap.N))
    cb = fig.colorbar(m, ax=ax, label="n at which C$_n$ = C$_\\infty$ (grey: not within max_steps)")
    cb.set_ticks([t for t in range(-1, ms + 1) if t == -1 or t % max(1, ms // 10) == 0])
    if X.size * Y.size <= 400:
        for j in range(Y.size):
            for i in range(X.size):
                if np.isfinite(show[j, i]):
                    v = int(show[j, i])
                    ax.text(X[i], Y[j], ">" + str(ms) if v < 0 else str(v), ha="center",
                            va="center", fontsize=6, color="k" if v < 0 or v < ms / 2 else "w")
    ax.set_xlabel(_LABELS.get(x, x))
    ax.set_ylabel(_LABELS.get(y, y))
    ax.set_title("step at which C$_n$ converges", fontsize=9)
    if legmass is not None:
        _legmass_panel(axs[2], legmass)
    return fig


def _legmass_panel(ax, lm):
    if "mass_ratio" not in lm["status"].dims:
        raise InvalidArgument("the leg-mass panel needs a sweep over mass_ratio (and law)")
    laws = list(lm["law"].values) if "law" in lm["status"].dims else [sweep_document(lm)["fixed"].get("law")]
    styles = {"mirror": dict(color="tab:blue", marker="o"), "lead": dict(color="tab:red", marker="s")}
    other = [d for d in lm["status"].dims if d not in ("mass_ratio", "law")]
    lm = lm.isel({d: 0 for d in other}) if other else lm
    for law in laws:
        sub = lm.sel(law=law) if "law" in lm["status"].dims else lm
        mu = sub["mass_ratio"].values
        ok = sub["status"].values == STATUS_DONE
        st = styles.get(str(law), dict(color="k", marker="^"))
        ax.plot(mu[ok], sub["ratio_2"].values[ok], ls="-", label=f"{law}: |C$_2$|/|C$_\\infty$|", **st)
        ax.plot(mu[ok], sub["ratio_1"].values[ok], ls="--", mfc="none",
                label=f"{law}: |C$_1$|/|C$_\\infty$|", **st)
    doc = sweep_document(lm)
    lim = ", ".join(f"{k} = {doc['fixed'][k]}" for k in ("p_max", "t_min") if doc["fixed"].get(k) not in (None, 0.0))
    ax.set_title(f"IP with leg mass ({lim or 'no limits'}; target {doc['fixed'].get('target')}, "
                 f"grid {doc['fixed'].get('grid')})", fontsize=9)
    ax.axhline(0.99, color="k", lw=0.6, ls=":")
    ax.axhline(0.95, color="grey", lw=0.6, ls=":")
    ax.set_xlabel(_LABELS["mass_ratio"])
    ax.set_ylabel("fraction of C$_\\infty$")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")


# ---- command line: `stepreach sweep` ----
_CLI_PARAMS = (("p_max", "--p-max"), ("t_min", "--t-min"), ("x_min", "--x-min"),
               ("x_max", "--x-max"), ("mass_ratio", "--mass-ratio"), ("law", "--law"),
               ("b", "--b"), ("gyration", "--gyration"), ("lead", "--lead"),
               ("tau_max", "--tau-max"), ("target", "--target"), ("grid", "--grid"),
               ("max_steps", "--max-steps"), ("tol", "--tol"))


def parse_axis(text, flag):
    """'0.3' is a fixed value, '0.05:0.5:10' ten values from 0.05 to 0.5 (both included),
    '0.1,0.2,0.4' a list; 'mirror,lead' for the law."""
    text = text.strip()
    if flag == "--law":
        vals = [v.strip() for v in text.split(",")]
        return vals if "," in text else vals[0]
    try:
        if ":" in text:
            a, b, n = text.split(":")
            n = int(n)
            if not 1 <= n <= MAX_POINTS:
                raise ValueError
            return [float(v) for v in np.linspace(float(a), float(b), n)]
        if "," in text:
            return [float(v) for v in text.split(",")]
        return float(text)
    except ValueError:
        raise InvalidArgument(f"{flag} must be a value (0.3), a range START:STOP:COUNT "
                              f"(0.05:0.5:10, COUNT an int >= 1) or a list (0.1,0.2,0.4), got "
                              f"{text!r}") from None


def add_cli(sub) -> None:
    """Register the ``sweep`` subcommand on an argparse subparsers object."""
    s = sub.add_parser("sweep", help="regions over a product of parameter axes (on Dask), "
                       "stored in Zarr; resumable",
                       description="Each of the parameter flags takes a value (0.3), a range "
                       "START:STOP:COUNT (0.05:0.5:10) or a list (0.1,0.2): ranges and lists are "
                       "axes of the sweep. Units non-dimensional (m = l = g = 1).")
    s.add_argument("--model", choices=sorted(MODEL_PARAMS), default="ip", help="model (ip)")
    for key, flag in _CLI_PARAMS:
        d = DEFAULTS.get(key)
        s.add_argument(flag, dest=key, default=None, action="append",
                       help=f"{UNITS.get(key, key)}" + (f" (default {d:g})" if isinstance(d, float)
                                                        else f" (default {d})" if d is not None
                                                        else " (required)"))
    s.add_argument("--state", type=float, nargs=2, metavar=("LO", "HI"),
                   help="state interval (default 0 1; legmass 0 1.5)")
    s.add_argument("--scan", default="32", help="samples per control of the box scan that "
                   "brackets the feasible controls: N or N0,N1 (default 32)")
    s.add_argument("--store", help="Zarr folder the points are written to (continued if it "
                   "holds this sweep)")
    s.add_argument("--scheduler", help="address of a running dask scheduler (tcp://host:port); "
                   "default: a local cluster")
    s.add_argument("--workers", type=int, default=None, help="local cluster worker processes "
                   "(default: one per core)")
    s.add_argument("--serial", action="store_true", help="compute in this process, no cluster")
    s.add_argument("--threads", type=int, default=1, help="threads per region computation (1)")
    s.add_argument("--save-regions", action="store_true", help="save each point's whole result "
                   "in the store (regions/)")
    s.add_argument("--plot", help="write the map (PNG) of |C_2| / |C_inf| over the first two axes")
    s.add_argument("--legmass-store", help="with --plot: a leg-mass sweep store (over "
                   "--mass-ratio and --law) for the figure's third panel")
    s.add_argument("--summary", help="write a JSON summary of the sweep (small) to this file")
    s.set_defaults(func=_cli)


def _cli(args) -> int:
    from ._io import check_writable

    params = {}
    for key, flag in _CLI_PARAMS:
        v = getattr(args, key)
        if v is None:
            continue
        if len(v) > 1:  # the last one would win silently
            raise InvalidArgument(f"{flag} was given {len(v)} times: give it once (a list "
                                  f"0.1,0.2 or a range START:STOP:COUNT makes an axis; a sweep's "
                                  f"target is one mid-stance rate per point)")
        params[key] = parse_axis(v[0], flag)
        if key in ("grid", "max_steps"):  # integers, written as integers (as `regions` wants)
            for t in v[0].replace(":", ",").split(",")[: (2 if ":" in v[0] else None)]:
                if not t.strip().lstrip("+").isdigit():
                    raise InvalidArgument(f"{flag} takes integers, got {v[0]!r}")
    if "target" not in params:
        raise InvalidArgument("--target is required (a mid-stance rate, a range or a list)")
    for flag, v in (("--summary", args.summary), ("--plot", args.plot), ("--store", args.store)):
        if v is not None and not v.strip():
            raise InvalidArgument(f"{flag} must be a file or folder name, got {v!r}")
    if args.plot:
        if not args.plot.lower().endswith(".png"):
            raise InvalidArgument(f"--plot must end in .png (a PNG is written), got {args.plot!r}")
        check_writable(args.plot, "--plot")
    if args.summary:
        if not args.summary.lower().endswith(".json"):
            raise InvalidArgument(f"--summary must end in .json, got {args.summary!r}")
        check_writable(args.summary, "--summary")
    if args.legmass_store and not args.plot:
        raise InvalidArgument("--legmass-store is for the figure: give --plot too")
    lm = open_sweep(args.legmass_store) if args.legmass_store else None
    if args.serial and (args.scheduler or args.workers):
        raise InvalidArgument("--serial computes in this process: no --scheduler or --workers")
    try:
        scan = tuple(int(v) for v in args.scan.split(","))
        scan = scan * 2 if len(scan) == 1 else scan
    except ValueError:
        raise InvalidArgument(f"--scan must be an int or two ints N0,N1, got {args.scan!r}") from None
    if args.plot:  # what the figure needs, before the sweep runs
        numeric = [k for k, v in params.items() if k != "law" and isinstance(v, list) and len(v) > 1]
        if len(numeric) < 2:
            raise InvalidArgument(f"--plot maps two numeric axes of more than one value; this "
                                  f"sweep has {numeric or 'none'} (a law axis is not mapped)")
        if lm is not None and "mass_ratio" not in lm["status"].dims:
            raise InvalidArgument(f"--legmass-store {args.legmass_store!r} is not a sweep over "
                                  f"--mass-ratio (the leg-mass panel plots against it)")
    t0 = time.monotonic()
    ds = sweep(args.model, store=args.store, scan=scan, scheduler=args.scheduler, workers=args.workers,
               executor="serial" if args.serial else None, save_regions=args.save_regions,
               state=tuple(args.state) if args.state else None, threads=args.threads, **params)
    secs = time.monotonic() - t0
    s = summary(ds)
    wrote = []
    if args.summary:
        from .study import write_json

        write_json(args.summary, s)
        wrote.append(args.summary)
    if args.plot:
        from . import plot

        axes = [d for d in ds["status"].dims if d != "law" and ds.sizes[d] > 1]
        plot.save(figure(ds, x=axes[0], y=axes[1], legmass=lm), args.plot)
        wrote.append(args.plot)
    dims = s["dims"]
    print(f"sweep of {s['points']} points over {', '.join(f'{d} ({ds.sizes[d]})' for d in dims) or 'no axes'}: "
          f"{ds.attrs['points_computed']} computed, {ds.attrs['points_skipped']} already in the "
          f"store, {s['failed']} failed ({secs:.1f} s)")
    sh = lambda v: "-" if v is None else f"{100 * v:.0f} %"
    print(f"|C_2| / |C_inf| >= 0.99 at {sh(s['share_ratio_2_at_least_0.99'])} of the points, "
          f">= 0.95 at {sh(s['share_ratio_2_at_least_0.95'])} (points with |C_inf| > 0)")
    if len(dims) == 2 and ds.sizes[dims[0]] * ds.sizes[dims[1]] <= 400:
        a, b = dims
        print(f"|C_2| / |C_inf| ({a} down, {b} across):")
        print(f"{a:>8s} | " + " ".join(f"{v:>6.3g}" if not isinstance(v, str) else f"{v:>6s}" for v in ds[b].values.tolist()))
        for i, va in enumerate(ds[a].values.tolist()):
            row = ds["ratio_2"].values[i]
            st = ds["status"].values[i]
            cells = ["  fail" if st[j] == STATUS_FAILED else "     -" if not np.isfinite(row[j])
                     else f"{row[j]:6.3f}" for j in range(row.size)]
            print((f"{va:>8.3g}" if not isinstance(va, str) else f"{va:>8s}") + " | " + " ".join(cells))
    for w in wrote:
        print(f"wrote {w}")
    return 0
