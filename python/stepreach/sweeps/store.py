"""The sweep store: a Zarr (format 3) folder holding an xarray Dataset (one dimension per axis,
labelled with the axis values; one chunk per point and variable; consolidated metadata), its
sweep document, the log ``log/points.jsonl`` (one JSON line per point written), the lock
``log/lock`` of the sweep writing to it and, if asked, each point's whole result in
``regions/``; and the in-memory store of a sweep without a folder.

All quantities non-dimensional (m = l = g = 1).
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import shutil
import time
import uuid
import warnings

import numpy as np

import stepreach
from .. import options
from ..errors import InvalidArgument, InvalidFile, StepreachError

try:
    import fcntl
except ImportError:  # not POSIX
    fcntl = None

FORMAT = "stepreach.sweep/1"
ATTR = "stepreach_sweep"
LOG = os.path.join("log", "points.jsonl")
LOCK = os.path.join("log", "lock")
REGIONS_DIR = "regions"

# per-point variables: name -> (dtype, fill value, description)
STATUS_PENDING, STATUS_DONE, STATUS_FAILED = 0, 1, 2
STATUS_CODES = {STATUS_PENDING: "not computed", STATUS_DONE: "done", STATUS_FAILED: "failed"}


def variables(controls) -> dict:
    """The sweep's variables, with one convergence step per control (one or two)."""
    conv = {
        f"converged_{u}": (
            "i4",
            -1,
            f"first n at which the extended region of {u} stopped changing (-1: not within max_steps)",
        )
        for u in controls
    }
    return {
        "ratio_1": ("f8", math.nan, "|C_1| / |C_inf| (NaN: |C_inf| = 0)"),
        "ratio_2": ("f8", math.nan, "|C_2| / |C_inf| (NaN: |C_inf| = 0)"),
        "converged_C": (
            "i4",
            -1,
            "first n at which C_n stopped changing (-1: not within max_steps)",
        ),
        **conv,
        "nsteps": ("i4", -1, "steps computed (C_0..C_nsteps)"),
        "C_inf_length": ("f8", math.nan, "|C_inf| (C_inf: the last C_n computed)"),
        "C_inf_lo": ("f8", math.nan, "lowest state of C_inf"),
        "C_inf_hi": ("f8", math.nan, "highest state of C_inf"),
        "C_inf_pieces": ("i4", -1, "number of intervals of C_inf"),
        "kernel_length": ("f8", math.nan, "|viability kernel|"),
        "evals": ("i8", -1, "step-map evaluations"),
        "seconds": ("f8", math.nan, "wall time of the region computation, s"),
        "status": (
            "i1",
            STATUS_PENDING,
            "0: not computed, 1: done, 2: failed (see log/points.jsonl)",
        ),
    }


def json_value(v):
    return None if isinstance(v, float) and math.isinf(v) else v


def document(model_name, axes, fixed, state, kernel, controls) -> dict:
    return {
        "format": FORMAT,
        "model": model_name,
        "axes": [[a, [json_value(x) for x in v]] for a, v in axes],
        "fixed": {k: json_value(v) for k, v in sorted(fixed.items())},
        "state": [float(state[0]), float(state[1])],
        "kernel": bool(kernel),
        "controls": list(controls),
    }


def differences(old, new) -> list:
    """What differs between the sweep a store was made for and this one, in words."""
    out = []
    # a document leaves these out when they are the defaults
    unset = {"scan": list(options.REGION_DEFAULTS["scan"]), "save_regions": False}
    old, new = {**unset, **old}, {**unset, **new}
    for key in ("format", "model", "state", "kernel", "scan", "controls", "save_regions"):
        if old.get(key) != new.get(key):
            out.append(f"{key}: {old.get(key)!r} in the store, {new.get(key)!r} here")
    if old["save_regions"] and not new["save_regions"]:
        out[-1] += (
            " (the store keeps every point's whole result: continue it with "
            "save_regions=True, --save-regions)"
        )
    elif new["save_regions"] and not old["save_regions"]:
        out[-1] += (
            " (the points already in the store have no saved result: use a new store to save them)"
        )
    oa, na = dict((a, v) for a, v in old.get("axes", [])), dict(new["axes"])
    if [a for a, _ in old.get("axes", [])] != [a for a, _ in new["axes"]]:
        out.append(
            f"axes: {[a for a, _ in old.get('axes', [])]} in the store, "
            f"{[a for a, _ in new['axes']]} here"
        )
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


class StoreInUse(StepreachError):
    """Another sweep is writing to the store: it holds the store's lock (``log/lock``)."""


_HELD = set()  # the descriptors of the locks this process holds


def _forget_locks_in_child():
    """A forked process closes its copies of the locks' descriptors: the lock stays its
    parent's alone (and goes with the parent)."""
    for fd in _HELD:
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_locks_in_child)


class Lock:
    """An exclusive ``flock`` on ``file``, taken without waiting (StoreInUse naming the
    holder's pid if another process has it) and held until :meth:`release`. The holder's pid
    is in the file while it holds the lock. The lock belongs to the open file, not to the pid
    in it: it goes with the process that took it, also one killed with SIGKILL (processes
    forked from it, such as a ProcessPoolExecutor's, close their copies)."""

    def __init__(self, file, name):
        self.fd = None
        if fcntl is None:  # no flock (not POSIX): one sweep per store is the user's care
            return
        fd = os.open(file, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            for _ in range(100):
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    pid = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
                    if pid:
                        raise in_use(name, pid) from None
                    time.sleep(0.01)  # the holder is writing its pid, or letting go
                    continue
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
                self.fd = fd
                _HELD.add(fd)
                return
            raise in_use(name, "unknown")
        except BaseException:
            os.close(fd)
            raise

    def release(self):
        fd, self.fd = self.fd, None
        if fd is not None:
            _HELD.discard(fd)
            with contextlib.suppress(OSError):
                os.ftruncate(fd, 0)
                fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)


def in_use(name, pid) -> StoreInUse:
    return StoreInUse(
        f"store {name!r} is in use by another sweep (pid {pid}): refused, nothing "
        f"written; run again when it has finished (it continues the same store)"
    )


def lock_holder(file):
    """The pid written in a lock file that another process holds (None if nobody holds it),
    found without making or changing anything."""
    if fcntl is None:
        return None
    try:
        fd = os.open(file, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return os.pread(fd, 64, 0).decode("ascii", "replace").strip() or "unknown"
        except OSError:
            return None
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


class ZarrStore:
    """A sweep store: a Zarr (format 3) folder with the Dataset (consolidated metadata) and two
    sub-groups: ``log`` (``points.jsonl``, a line per point written, and ``lock``) and
    ``regions`` (the saved results, if asked). Writes go to one chunk per variable and point
    (each written atomically by Zarr: a temporary file, then a rename); a point's ``status`` is
    written last. Opening checks the whole store (:func:`check_store`). A store with points
    left to compute is locked (:class:`Lock` on ``log/lock``) until :meth:`close`, and its log
    opened; one with none is only read (it may be read-only)."""

    def __init__(self, path, doc, axes, variables, create_ok=True):
        self.path = path
        self.real = os.path.abspath(path)  # "." and "dir/" as folders
        self.variables = variables
        self.arrays = {}
        self.logf = None
        self.lock = None
        try:
            if not create_ok and not os.path.lexists(self.real):
                raise InvalidArgument(f"store {path!r} does not exist")
            self._open(doc, axes, variables)
        except BaseException:
            self.close()
            raise

    def _open(self, doc, axes, variables):
        import zarr

        if not os.path.lexists(self.real):
            self._create(doc, axes, variables)
        elif being_made(self.real):
            self._create_here(doc, axes, variables)
        try:
            _, status = inspect_store(self.path, doc)
        except StepreachError:
            holder = lock_holder(os.path.join(self.real, LOCK)) if self.lock is None else None
            if holder is not None:  # (also a store that another sweep is making in its folder)
                raise in_use(self.path, holder) from None
            raise
        pending = int((status == STATUS_PENDING).sum())
        if pending:
            self._prepare(status, pending)
            self.group = zarr.open_group(
                self.real, mode="r+", zarr_format=3, use_consolidated=False
            )
            self.arrays = {k: self.group[k] for k in variables}
            status = read_status(self.group, self.path)  # now locked: another sweep's points in
        self._status = status

    def _prepare(self, status, pending):
        """Points are to be written: the lock, the sub-groups (a missing one made anew), the
        log opened, consolidated metadata where an older store has none."""
        import zarr

        try:
            for sub in ("log", REGIONS_DIR):
                if not os.path.isfile(os.path.join(self.real, sub, "zarr.json")):
                    zarr.open_group(os.path.join(self.real, sub), mode="a", zarr_format=3)
            if self.lock is None:
                self.lock = Lock(os.path.join(self.real, LOCK), self.path)
            log = os.path.join(self.real, LOG)
            if not os.path.isfile(log) and (status != STATUS_PENDING).any():
                warnings.warn(
                    f"stepreach: store {self.path!r} had no {LOG}: a new log is begun "
                    f"(the lines of the {int((status != STATUS_PENDING).sum())} points "
                    f"already in the store are lost: run, worker, a failure's message; "
                    f"their values and status are in the store)",
                    RuntimeWarning,
                    stacklevel=4,
                )
            self.logf = open(log, "a", encoding="utf-8")
            if not has_consolidated(self.real):
                consolidate(self.real)
        except OSError as e:
            raise InvalidArgument(
                f"store {self.path!r} cannot be written "
                f"({e.strerror or e}): {pending} points are left to "
                f"compute"
            ) from None

    def _create(self, doc, axes, variables):
        """Made in a temporary folder beside it, locked, then renamed into place (whole or
        not at all). If another sweep made it first, its store is opened instead."""
        if not os.path.isdir(os.path.dirname(self.real)):
            raise InvalidArgument(
                f"store {self.path!r}: the folder it would be made in does not exist"
            )
        tmp = os.path.join(
            os.path.dirname(self.real), f".{os.path.basename(self.real)}.{uuid.uuid4().hex}.partial"
        )
        lock = None
        try:
            build(tmp, doc, axes, variables, "w-")
            lock = Lock(os.path.join(tmp, LOCK), self.path)
            try:
                os.rename(tmp, self.real)
                self.lock, lock = lock, None
            except OSError as e:
                if e.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                    raise
        except OSError as e:
            raise InvalidArgument(
                f"store {self.path!r} cannot be made here: {e.strerror or e}"
            ) from None
        finally:
            if lock is not None:
                lock.release()
            if os.path.exists(tmp):
                shutil.rmtree(tmp, ignore_errors=True)

    def _create_here(self, doc, axes, variables):
        """An empty folder (also "." or a mount point) is made into the store where it is,
        under the lock (a sweep killed while it is made leaves a folder that is
        refused as damaged)."""
        import zarr

        try:
            os.makedirs(os.path.join(self.real, "log"), exist_ok=True)
            self.lock = Lock(os.path.join(self.real, LOCK), self.path)
            if being_made(self.real):  # nobody made it meanwhile
                zarr.open_group(os.path.join(self.real, "log"), mode="a", zarr_format=3)
                build(self.real, doc, axes, variables, "a")
        except OSError as e:
            raise InvalidArgument(
                f"store {self.path!r} cannot be made here: {e.strerror or e}"
            ) from None

    def status(self):
        return self._status.copy()

    def write(self, idx, res, run):
        if res.get("regions") is not None:
            res["regions"].save(os.path.join(self.real, REGIONS_DIR, regions_name(idx)))
        for k, v in res["values"].items():
            self.arrays[k][idx] = v
        self.arrays["status"][idx] = res["status"]
        self.logf.write(json.dumps(log_line(idx, res, run)) + "\n")
        self.logf.flush()

    def close(self):
        if self.logf is not None:
            self.logf.close()
            self.logf = None
        if self.lock is not None:
            self.lock.release()
            self.lock = None


def build(target, doc, axes, variables, mode):
    """Write a new store's Dataset (every point pending), its sub-groups, consolidated
    metadata and an empty log into the folder ``target``."""
    import xarray as xr
    import zarr

    dims = tuple(a for a, _ in axes)
    shape = tuple(len(v) for _, v in axes)
    # the law as variable-length strings (Zarr 3 has a specification for those)
    coords = {a: np.asarray(v, dtype=object if a == "law" else float) for a, v in axes}
    data = {
        k: (dims, np.full(shape, fill, dtype=dt), {"description": desc})
        for k, (dt, fill, desc) in variables.items()
    }
    ds = xr.Dataset(data, coords=coords)
    ds.attrs[ATTR] = json.dumps(doc)
    ds.attrs["stepreach_version"] = stepreach.__version__
    ds.attrs["units"] = "non-dimensional: m = l = g = 1"
    enc = {
        k: {"chunks": (1,) * len(dims), "fill_value": fill, "compressors": None}
        for k, (_, fill, _) in variables.items()
    }
    ds.to_zarr(
        target, mode=mode, zarr_format=3, consolidated=False, encoding=enc, write_empty_chunks=False
    )
    for sub in ("log", REGIONS_DIR):  # sub-groups, so that Zarr readers pass them by
        zarr.open_group(os.path.join(target, sub), mode=mode, zarr_format=3)
    consolidate(target)
    open(os.path.join(target, LOG), "a").close()


def consolidate(path) -> None:
    """Consolidated metadata (every array's and group's metadata in the top ``zarr.json``), so
    that ``xarray.open_zarr`` opens the store in one read, without a warning. The points'
    writes change no metadata: made once."""
    import zarr

    with warnings.catch_warnings():
        # zarr says that consolidated metadata is its own extension of format 3, and that
        # log/ and regions/ hold files that are not Zarr nodes: both known
        warnings.simplefilter("ignore")
        zarr.consolidate_metadata(path, zarr_format=3)


def has_consolidated(path) -> bool:
    try:
        with open(os.path.join(path, "zarr.json"), encoding="utf-8") as f:
            return isinstance(json.load(f).get("consolidated_metadata"), dict)
    except (OSError, ValueError, AttributeError):
        return False


def being_made(path) -> bool:
    """An empty folder, or one holding nothing but the lock of a store being made in it."""
    try:
        top = os.listdir(path)
        return set(top) <= {"log"} and (
            not top or set(os.listdir(os.path.join(path, "log"))) <= {"lock", "zarr.json"}
        )
    except OSError:
        return False


def open_store(store, doc, axes, variables):
    """The store a sweep writes to: a :class:`ZarrStore` at the folder ``store`` (made if absent
    or empty; one made for this sweep is continued, :class:`StoreInUse` while another sweep
    writes to it; anything else refused, writing nothing), or a :class:`MemoryStore` for
    ``store=None``."""
    if store is None:
        return MemoryStore(tuple(len(v) for _, v in axes), variables)
    path = plain_path(store)
    if not path.strip():
        raise InvalidArgument(f"store must be a folder name, got {store!r}")
    if os.path.islink(path.rstrip(os.sep) or path):
        raise InvalidArgument(
            f"store {path!r} is a symbolic link: give the folder itself "
            f"({os.path.realpath(path.rstrip(os.sep) or path)!r})"
        )
    return ZarrStore(path, doc, axes, variables)


def read_attrs(path):
    import zarr

    try:
        # the metadata on disk, not the consolidated copy (which would hide a deleted array)
        g = zarr.open_group(path, mode="r", zarr_format=3, use_consolidated=False)
        return g, dict(g.attrs)
    except Exception as e:
        raise InvalidFile(
            f"store {path!r} is corrupt: its Zarr metadata cannot be read ({e})"
        ) from None


def check_store(path, doc=None) -> dict:
    """Check that ``path`` is a sweep store (and, with ``doc``, one made for that sweep):
    returns the store's document. Refuses a file, a folder that is not a Zarr store, a Zarr
    store that is not a sweep, one made for another sweep and a damaged one (a variable or
    coordinate missing or of the wrong shape, dtype or values, a status that is not one of
    the codes, a saved result missing), writing nothing."""
    return inspect_store(path, doc)[0]


def inspect_store(path, doc=None):
    """:func:`check_store`, returning (the store's document, its status array)."""
    path = plain_path(path)
    if not os.path.isdir(path):
        raise InvalidArgument(
            f"store {path!r} is not a folder (a sweep store is a Zarr "
            f"folder): refused, nothing written"
        )
    if not os.path.isfile(os.path.join(path, "zarr.json")):
        raise InvalidArgument(
            f"store {path!r} is a folder but not a Zarr store (no zarr.json): "
            f"refused, nothing written"
        )
    g, attrs = read_attrs(path)
    if ATTR not in attrs:
        raise InvalidArgument(
            f"store {path!r} is a Zarr store but not a stepreach sweep (no "
            f"{ATTR!r} attribute): refused, nothing written"
        )
    try:
        old = json.loads(attrs[ATTR])
        check_document(old)
    except (ValueError, TypeError) as e:
        raise InvalidFile(
            f"store {path!r} is corrupt: attribute {ATTR!r} is not a sweep document ({e})"
        ) from None
    if doc is not None:
        diff = differences(old, doc)
        if diff:
            raise InvalidArgument(
                f"store {path!r} was made for another sweep; refused, nothing "
                f"written. Differences: " + "; ".join(diff)
            )

    def damaged(what):
        return InvalidFile(f"store {path!r} is corrupt: {what}; refused, nothing written")

    dims = tuple(a for a, _ in old["axes"])
    shape = tuple(len(v) for _, v in old["axes"])
    for k, (dt, _, _) in variables(old.get("controls", ["u0", "u1"])).items():
        try:
            a = g[k]
        except Exception:
            raise damaged(f"variable {k!r} is missing") from None
        if not hasattr(a, "dtype"):
            raise damaged(f"variable {k!r} is a group, not an array")
        if a.shape != shape:
            raise damaged(f"variable {k!r} has shape {a.shape}, its axes give {shape}")
        if a.dtype != np.dtype(dt):
            raise damaged(f"variable {k!r} has dtype {a.dtype}, a sweep's is {np.dtype(dt)}")
        names = getattr(a.metadata, "dimension_names", None)
        if tuple(names or ()) != dims:
            raise damaged(
                f"variable {k!r} has dimensions {list(names or ())}, the axes are {list(dims)}"
            )
    for a, values in old["axes"]:
        try:
            c = g[a]
        except Exception:
            raise damaged(f"coordinate {a!r} (the values of axis {a}) is missing") from None
        try:
            got = np.asarray(c[...]).tolist()
        except Exception as e:
            raise damaged(f"coordinate {a!r} is unreadable ({e})") from None
        if not same_axis(got, values):
            raise damaged(
                f"coordinate {a!r} holds {_short(got)}, the sweep's axis {_short(values)}"
            )
    status = read_status(g, path)
    if old.get("save_regions"):
        lost = [
            i
            for i in np.ndindex(status.shape)
            if status[i] == STATUS_DONE
            and not os.path.isfile(os.path.join(path, REGIONS_DIR, regions_name(i)))
        ]
        if lost:
            raise damaged(
                f"{REGIONS_DIR}/ lacks the saved result of {len(lost)} point(s) done "
                f"(first: {regions_name(lost[0])})"
            )
    return old, status


def read_status(group, path):
    """The status array of a store's group, every value one of the codes (InvalidFile if
    not)."""
    try:
        status = np.asarray(group["status"][...])
    except Exception as e:  # a chunk that is not Zarr data
        raise InvalidFile(f"store {path!r} is corrupt: status unreadable ({e})") from None
    bad = ~np.isin(status, list(STATUS_CODES))
    if bad.any():
        at = next(i for i in np.ndindex(status.shape) if bad[i])
        codes = ", ".join(f"{c} ({w})" for c, w in STATUS_CODES.items())
        raise InvalidFile(
            f"store {path!r} is corrupt: status holds {int(status[at])} at index "
            f"{list(at)} ({int(bad.sum())} of {status.size} values are no status; "
            f"the codes are {codes}); refused, nothing written"
        )
    return status


def same_axis(got, values) -> bool:
    """The values of a coordinate array against a document's axis (an infinite value is None
    there)."""
    if len(got) != len(values):
        return False
    for c, v in zip(got, values):
        if v is None:
            if not (isinstance(c, float) and math.isinf(c)):
                return False
        elif isinstance(v, str) or isinstance(c, str):
            if str(c) != str(v):
                return False
        elif not c == v:
            return False
    return True


def check_document(d) -> None:
    """ValueError unless d has a sweep document's shape: axes a list of [name, values] pairs,
    fixed a dict, controls one or two names (what the store's checks and reads rely on)."""
    if not isinstance(d, dict) or "axes" not in d:
        raise ValueError("not a sweep document")
    axes = d["axes"]
    if not isinstance(axes, list) or not all(
        isinstance(a, list) and len(a) == 2 and isinstance(a[0], str) and isinstance(a[1], list)
        for a in axes
    ):
        raise ValueError(f"axes must be a list of [name, values] pairs, got {_short(axes)}")
    if not isinstance(d.get("fixed", {}), dict):
        raise ValueError(f"fixed must be a mapping, got {_short(d.get('fixed'))}")
    c = d.get("controls", ["u0", "u1"])
    if not (isinstance(c, list) and len(c) in (1, 2) and all(isinstance(v, str) for v in c)):
        raise ValueError(f"controls must be one or two names, got {_short(c)}")


def regions_name(idx) -> str:
    return ("_".join(str(i) for i in idx) or "0") + ".npz"


def memory_dataset(mem, axes, doc, variables):
    import xarray as xr

    dims = tuple(a for a, _ in axes)
    coords = {a: np.asarray(v, dtype=str if a == "law" else float) for a, v in axes}
    ds = xr.Dataset(
        {k: (dims, mem.arrays[k], {"description": variables[k][2]}) for k in variables},
        coords=coords,
    )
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
        ds = xr.open_zarr(
            path, consolidated=has_consolidated(path), zarr_format=3, mask_and_scale=False
        ).load()
    except Exception as e:
        raise InvalidFile(f"store {path!r} is corrupt: {e}") from None
    ds.attrs.pop("_FillValue", None)
    return ds


def read_log(path) -> list:
    """The lines of a store's ``log/points.jsonl`` (one dict per point written); a last line cut
    short by a crash is left out. InvalidFile if the store has no log (a sweep that writes
    to it begins a new one)."""
    out = []
    path = plain_path(path)
    try:
        f = open(os.path.join(path, LOG), encoding="utf-8")
    except FileNotFoundError:
        raise InvalidFile(f"store {path!r} has no log ({LOG})") from None
    with f:
        for line in f:
            try:
                out.append(json.loads(line))
            except ValueError:
                pass
    return out


def sweep_document(ds) -> dict:
    """The sweep description a Dataset (or store) was made with: model, axes, fixed values."""
    return json.loads(ds.attrs[ATTR])
