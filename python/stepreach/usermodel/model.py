"""A Model made from a user definition: built (or found in the cache) and wrapped by the C
library's sr_user_model_create, then used as any built-in model (steps, trajectories,
controls, regions, pickling)."""

from __future__ import annotations

import importlib.util
import math
import pathlib
import sys
import threading

import numpy as np

from .._stepreach_ffi import ffi, lib
from ..errors import InvalidArgument, check
from ..models import Model, float_array_arg
from .build import build
from .definition import Definition
from .errors import DefinitionError

_defs: dict = {}  # key -> the sr_user_def of this process (shared by its models)
_lock = threading.Lock()
_MODEL_KEYS = ("p_max", "t_min", "x_min", "x_max", "rtol", "atol", "max_steps", "horizon")


def _user_def(mod, layout, names, key):
    with _lock:
        if key in _defs:
            return _defs[key]
        keep = []

        def strs(v):
            a = [ffi.new("char[]", s.encode()) for s in v]
            keep.extend(a)
            arr = ffi.new("const char *[]", a or [ffi.NULL])
            keep.append(arr)
            return arr

        def arr(kind, v):
            a = ffi.new(f"{kind}[]", list(v) or [0])
            keep.append(a)
            return a

        s = ffi.new("sr_user_model *")
        name = ffi.new("char[]", layout["name"].encode())
        state = ffi.new("char[]", layout["state_name"].encode())
        s.name, s.state_name = name, state
        for f in ("nu", "ny", "nphases"):
            setattr(s, f, layout[f])
        s.nout, s.ncon = len(layout["output_names"]), len(layout["margin_names"])
        s.nparams = len(layout["param_names"])
        for f in ("control_names", "output_names", "margin_names", "param_names"):
            setattr(s, f, strs(layout[f]))
        for f in (
            "margin_codes",
            "nevents",
            "event_kind",
            "event_direction",
            "event_code",
            "event_margin",
            "map_fail_code",
        ):
            setattr(s, f, arr("int", layout[f]))
        for f in ("margin_box", "margin_landing"):
            setattr(s, f, arr("unsigned char", layout[f]))
        for f in (
            "state_range",
            "control_range",
            "scan_cap",
            "param_default",
            "param_lo",
            "param_hi",
        ):
            setattr(s, f, arr("double", layout[f]))
        # the kernels of the generated module, passed by address (two cffi modules)
        addr = [
            int(mod.ffi.cast("uintptr_t", mod.ffi.addressof(mod.lib, n))) if n else 0 for n in names
        ]
        s.structured = int(layout.get("structured", 0))
        s.end_control = int(layout.get("end_control", 0))
        s.config_min = float(layout.get("config_min", 0.0))
        s.kernels = arr("uintptr_t", addr)
        s.nkernels = len(addr)
        out = ffi.new("sr_user_def **")
        check(lib.sr_user_def_create(s, out))
        _defs[key] = (ffi.gc(out[0], lib.sr_user_def_free), mod)
        return _defs[key]


class UserModel(Model):
    """A model from a :class:`~stepreach.usermodel.Definition`: the definition's parameters
    by name (each in its range; the rest at their defaults), the limits and tolerances as
    for the built-in models. ``source`` ("path/to/file.py:NAME") is where the definition was
    loaded from, kept in ``spec`` so that a saved result can rebuild the model."""

    def __init__(self, definition: Definition, *, source: str | None = None, **values):
        if not isinstance(definition, Definition):
            raise DefinitionError(
                f"definition must be a stepreach.usermodel.Definition, got "
                f"{type(definition).__name__}"
            )
        mod, layout, names, key = build(definition)
        handle = _user_def(mod, layout, names, key)
        pnames = layout["param_names"]
        unknown = sorted(set(values) - set(pnames) - set(_MODEL_KEYS))
        if unknown:
            raise InvalidArgument(
                f"model {layout['name']!r} has no parameter "
                f"{', '.join(unknown)}; its parameters are "
                f"{', '.join(pnames + list(_MODEL_KEYS))}"
            )
        params = [values.pop(n, d) for n, d in zip(pnames, layout["param_default"])]
        self.definition, self.source, self.key = definition, source, key
        self.state_interval = tuple(definition.state.interval or layout["state_range"])
        self._handle = handle
        self.param_values = {n: float(v) for n, v in zip(pnames, params)}
        super().__init__(layout["name"], params, user_def=handle[0], **values)

    @property
    def spec(self) -> dict:
        d = super().spec
        del d["params"]
        own = {
            "model": self.name,
            "definition": self.source,
            "definition_key": self.key,
            **self.param_values,
        }
        own.update((k, v) for k, v in d.items() if k != "model")
        return own

    def __reduce__(self):
        kw = {
            k: v for k, v in self.spec.items() if k not in ("model", "definition", "definition_key")
        }
        return (_rebuild, (self.definition, self.source, kw))

    def __repr__(self):
        lim = ", ".join(f"{k}={v:g}" for k, v in self.limits.items())
        return f"<stepreach user model {self.name!r} {lim}>"

    def step(self, q0, *controls, threads: int = 1):
        """One step from section state ``q0`` with the controls (in the definition's order),
        all broadcast together; a StepResult (``state`` is the next section state)."""
        if len(controls) != self.nu:
            raise InvalidArgument(
                f"step takes the state and {self.nu} controls "
                f"({', '.join(self.control_names)}), got {len(controls)}"
            )
        arrays = [
            float_array_arg(n, v)
            for n, v in zip(self.state_names + self.control_names, (q0,) + controls)
        ]
        try:
            arrays = np.broadcast_arrays(*arrays)
        except ValueError:
            raise InvalidArgument("the state and controls must broadcast to one shape") from None
        return self.step_arrays(arrays[0], np.stack(arrays[1:], axis=-1), threads=threads)

    def trajectory(self, q0, *controls) -> dict:
        """The trajectory of one step (scalars), as ``Model.trajectory_arrays``."""
        return self.trajectory_arrays([q0], list(controls))


def _rebuild(definition, source, kw):
    return UserModel(definition, source=source, **kw)


def _run_file(p: pathlib.Path):
    """The module of Python file ``p``, run with its folder first on sys.path (as ``python
    p`` would run it), so that it can import the modules beside it."""
    spec = importlib.util.spec_from_file_location(f"_stepreach_user_{abs(hash(str(p)))}", p)
    mod = importlib.util.module_from_spec(spec)
    folder = str(p.resolve().parent)
    sys.path.insert(0, folder)
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(folder)
    return mod


def load_definition(where: str) -> Definition:
    """The Definition named NAME in the Python file of ``where`` = "path/to/file.py:NAME"."""
    if not isinstance(where, str) or ":" not in where:
        raise InvalidArgument(f"a user model is given as path/to/file.py:NAME, got {where!r}")
    path, _, name = where.rpartition(":")
    p = pathlib.Path(path)
    if not p.is_file():
        raise InvalidArgument(f"model file {path!r} does not exist")
    mod = _run_file(p)
    d = getattr(mod, name, None)
    if not isinstance(d, Definition):
        raise InvalidArgument(f"{path!r} has no Definition named {name!r}")
    return d


def load(where: str, **values) -> UserModel:
    """The model of "path/to/file.py:NAME" with parameters, limits and tolerances ``values``."""
    return UserModel(load_definition(where), source=where, **values)


def model_from_spec(spec: dict) -> UserModel:
    """A user model's ``spec`` back to the model (its definition loaded from its file)."""
    src = spec.get("definition")
    if not isinstance(src, str):
        raise InvalidArgument(
            "spec: this user model was not loaded from a file (definition "
            "is None): make it from its Definition (stepreach.usermodel."
            "UserModel)"
        )
    kw = {
        k: (math.inf if v is None else v)
        for k, v in spec.items()
        if k not in ("model", "definition", "definition_key")
    }
    m = load(src, **kw)
    if spec.get("definition_key") not in (None, m.key):
        import warnings

        warnings.warn(
            f"stepreach: the definition in {src} has changed since this spec was made",
            UserWarning,
            stacklevel=2,
        )
    return m
