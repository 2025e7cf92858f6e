"""The sweep store: a Zarr (format 3) folder holding an xarray Dataset (one dimension per axis,
labelled with the axis values; one chunk per point and variable), its sweep document, the log
``log/points.jsonl`` (one JSON line per point written) and, if asked, each point's whole result
in ``regions/``; and the in-memory store of a sweep without a folder.

All quantities non-dimensional (m = l = g = 1).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import uuid

import numpy as np

import stepreach
from ..errors import InvalidArgument, InvalidFile

FORMAT = "stepreach.sweep/1"
ATTR = "stepreach_sweep"
LOG = os.path.join("log", "points.jsonl")
REGIONS_DIR = "regions"

# per-point variables: name -> (dtype, fill value, description)
STATUS_PENDING, STATUS_DONE, STATUS_FAILED = 0, 1, 2


def variables(controls) -> dict:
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


def json_value(v):
    return None if isinstance(v, float) and math.isinf(v) else v


def document(model_name, axes, fixed, state, kernel, controls) -> dict:
    return {"format": FORMAT, "model": model_name,
            "axes": [[a, [json_value(x) for x in v]] for a, v in axes],
            "fixed": {k: json_value(v) for k, v in sorted(fixed.items())},
            "state": [float(state[0]), float(state[1])], "kernel": bool(kernel),
            "controls": list(controls)}


def differences(old, new) -> list:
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


class MemoryStore:
    """The store of a sweep without a folder: arrays and the log in memory."""

    path = None

    def __init__(self, shape, variables):
        self.arrays = {k: np.full(shape, fill, dtype=dt) for k, (dt, fill, _) in variables.items()}
        self.log = []

    def status(self):
        return self.arrays["status"].copy()

    def write(self, idx, res, run):
        for k, v in res["values"].items():
            self.arrays[k][idx] = v
        self.arrays["status"][idx] = res["status"]
        self.log.append(log_line(idx, res, run))

    def close(self):
        pass


def log_line(idx, res, run) -> dict:
    d = {"index": list(idx), "status": int(res["status"]), "run": run, "worker": res.get("worker")}
    if res["error"]:
        d["error"] = res["error"]
    if res["values"]:
        d["seconds"] = res["values"].get("seconds")
    return d


def plain_path(path) -> str:
    try:
        return os.fsdecode(os.fspath(path))
    except TypeError:
        raise InvalidArgument(f"store must be a folder name, got {path!r}") from None


class ZarrStore:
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
        if res.get("regions") is not None:
            res["regions"].save(os.path.join(self.path, REGIONS_DIR, regions_name(idx)))
        for k, v in res["values"].items():
            self.arrays[k][idx] = v
        self.arrays["status"][idx] = res["status"]
        self.logf.write(json.dumps(log_line(idx, res, run)) + "\n")
        self.logf.flush()

    def close(self):
        self.logf.close()


def open_store(store, doc, axes, variables):
    """The store a sweep writes to: a :class:`ZarrStore` at the folder ``store`` (made if absent
    or empty; one made for this sweep is continued; anything else refused, writing nothing),
    or a :class:`MemoryStore` for ``store=None``."""
    if store is None:
        return MemoryStore(tuple(len(v) for _, v in axes), variables)
    path = plain_path(store)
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
    return ZarrStore(path, doc, axes, variables)


def read_attrs(path):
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
    path = plain_path(path)
    if not os.path.isdir(path):
        raise InvalidArgument(f"store {path!r} is not a folder (a sweep store is a Zarr "
                              f"folder): refused, nothing written")
    if not os.path.isfile(os.path.join(path, "zarr.json")):
        raise InvalidArgument(f"store {path!r} is a folder but not a Zarr store (no zarr.json): "
                              f"refused, nothing written")
    g, attrs = read_attrs(path)
    if ATTR not in attrs:
        raise InvalidArgument(f"store {path!r} is a Zarr store but not a stepreach sweep (no "
                              f"{ATTR!r} attribute): refused, nothing written")
    try:
        old = json.loads(attrs[ATTR])
        check_document(old)
    except (ValueError, TypeError) as e:
        raise InvalidFile(f"store {path!r} is corrupt: attribute {ATTR!r} is not a sweep "
                          f"document ({e})") from None
    if doc is not None:
        diff = differences(old, doc)
        if diff:
            raise InvalidArgument(f"store {path!r} was made for another sweep; refused, nothing "
                                  f"written. Differences: " + "; ".join(diff))
    names = list(variables(old.get("controls", ["u0", "u1"])))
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


def check_document(d) -> None:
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


def regions_name(idx) -> str:
    return ("_".join(str(i) for i in idx) or "0") + ".npz"


def memory_dataset(mem, axes, doc, variables):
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

    path = plain_path(path)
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
    with open(os.path.join(plain_path(path), LOG), encoding="utf-8") as f:
        for line in f:
            try:
                out.append(json.loads(line))
            except ValueError:
                pass
    return out


def sweep_document(ds) -> dict:
    """The sweep description a Dataset (or store) was made with: model, axes, fixed values."""
    return json.loads(ds.attrs[ATTR])


