"""Walking models behind one interface, computed by the C library (CVODE).

All quantities are non-dimensional: m = l = g = 1, time in units of sqrt(l/g).
"""

from __future__ import annotations

import functools
import inspect
import math
import numbers
import types
from dataclasses import dataclass, field

import numpy as np

from . import _chunks
from ._stepreach_ffi import ffi, lib
from .errors import InvalidArgument, check
from .registry import LAWS, LIMITS, MODELS, TOLERANCES, default

FAILURE_NAMES = tuple(ffi.string(lib.sr_failure_name(i)).decode() for i in range(lib.SR_NFAIL))


@dataclass(frozen=True)
class StepResult:
    """Result of a batch of steps, every array of the inputs' broadcast shape.

    Attributes: ``state`` (next section state; for one-dimensional states the array itself,
    else with a trailing axis), ``outputs`` and ``margins`` (dicts of arrays, margins >= 0
    iff the constraint holds), ``failure_code`` (int32, 0 iff viable). The model's state and
    output names are attributes too (for the IP: ``theta1``, ``t_st``, ``t_2``,
    ``rate_minus``, ``rate_plus``).
    """

    state: np.ndarray
    outputs: dict
    margins: dict
    failure_code: np.ndarray
    state_names: tuple = field(default=(), repr=False)

    @property
    def viable(self) -> np.ndarray:
        """True where the step violated no constraint."""
        return self.failure_code == 0

    @property
    def failure(self) -> np.ndarray:
        """Name of the first constraint each step violated ("none" if viable)."""
        return np.asarray(FAILURE_NAMES, dtype=object)[self.failure_code]

    def __getattr__(self, name):
        outputs = object.__getattribute__(self, "outputs")
        if name in outputs:
            return outputs[name]
        names = object.__getattribute__(self, "state_names")
        if name in names:
            st = object.__getattribute__(self, "state")
            return st if len(names) == 1 else st[..., names.index(name)]
        raise AttributeError(name)


def _margin_view(m: np.ndarray) -> np.ndarray:
    """C's finite sentinels back to what they mean: -inf (never reached), +inf (no limit)."""
    m = m.copy()
    m[m <= lib.SR_UNREACHED] = -np.inf
    m[m >= lib.SR_UNLIMITED] = np.inf
    return m


def _as_doubles(a: np.ndarray):
    return ffi.from_buffer("double[]", a)


def int_arg(name, v, lo, hi) -> int:
    """``v`` as an int in [lo, hi] (a Python or numpy integer, not a bool), or InvalidArgument
    naming ``name``."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
        raise InvalidArgument(f"{name} must be an int in [{lo}, {hi}], got {v!r}")
    return int(v)


def threads_arg(threads) -> int:
    """``threads`` checked: an int in [1, 256] (worker threads of a computation)."""
    return int_arg("threads", threads, 1, 256)


# model constructor arguments (besides the model's own parameters) in the order of a spec
_LIMIT_KEYS = ("p_max", "t_min", "x_min", "x_max")
_SETTING_KEYS = (*_LIMIT_KEYS, "rtol", "atol", "max_steps", "horizon")


def _table_init(keys, own=None):
    """Decorate a model's ``__init__(self, given)``: the constructor takes ``own`` (its own
    parameters: name -> default) then the limits and tolerances ``keys`` with their defaults
    from the C tables (stepreach.registry), by position or by name; ``given`` is the dict of
    every argument, defaults filled in."""
    P = inspect.Parameter
    table = lambda k: (LIMITS[k] if k in LIMITS else TOLERANCES[k]).default
    defaults = {**(own or {}), **{k: table(k) for k in keys}}
    params = [P(k, P.POSITIONAL_OR_KEYWORD, default=d) for k, d in defaults.items()]
    sig = inspect.Signature([P("self", P.POSITIONAL_OR_KEYWORD), *params])

    def wrap(init):
        @functools.wraps(init)
        def __init__(self, *args, **kwargs):
            bound = sig.bind(self, *args, **kwargs)
            bound.apply_defaults()
            init(self, {k: v for k, v in bound.arguments.items() if k != "self"})

        __init__.__signature__ = sig
        return __init__

    return wrap


_TOL_KEYS = ("rtol", "atol", "max_steps", "horizon")


class Model:
    """A model created by name in the C library, with its limits and tolerances.

    The object is immutable (setting an attribute raises AttributeError; ``limits`` and
    ``tolerances`` are read-only mappings) and safe to use from several threads at once: every
    call makes its own integrator memory (one per worker thread). Models compare equal when
    they are made with the same arguments (``spec``); they can be pickled and deep-copied
    (the copy is rebuilt from ``spec`` and computes bitwise the same results).
    """

    def __init__(
        self,
        name: str,
        params=(),
        *,
        p_max=LIMITS["p_max"].default,
        t_min=LIMITS["t_min"].default,
        x_min=LIMITS["x_min"].default,
        x_max=LIMITS["x_max"].default,
        rtol=TOLERANCES["rtol"].default,
        atol=TOLERANCES["atol"].default,
        max_steps=TOLERANCES["max_steps"].default,
        horizon=TOLERANCES["horizon"].default,
        user_def=None,
    ):
        # user_def: an sr_user_def of stepreach.usermodel (a model from generated kernels)
        if not isinstance(name, str) or "\x00" in name:
            raise InvalidArgument(f"name must be a model name (a str without NUL), got {name!r}")
        lim = ffi.new("sr_limits *")
        tol = ffi.new("sr_tolerances *")
        for key, val in dict(p_max=p_max, t_min=t_min, x_min=x_min, x_max=x_max).items():
            setattr(lim, key, float_arg(key, val))
        tol.rtol, tol.atol = float_arg("rtol", rtol), float_arg("atol", atol)
        tol.horizon = float_arg("horizon", horizon)
        tol.max_steps = int_arg(
            "max_steps", max_steps, TOLERANCES["max_steps"].lo, TOLERANCES["max_steps"].hi
        )
        par = np.ascontiguousarray(float_array_arg("params", params)).ravel()
        out = ffi.new("sr_model **")
        if user_def is not None:
            check(
                lib.sr_user_model_create(
                    out, user_def, _as_doubles(par) if par.size else ffi.NULL, par.size, lim, tol
                )
            )
        else:
            check(
                lib.sr_model_create(
                    out,
                    name.encode(),
                    _as_doubles(par) if par.size else ffi.NULL,
                    par.size,
                    lim,
                    tol,
                )
            )
        self._adopt(out[0], name, par)

    def _adopt(self, handle, name, par):
        """Own the C model ``handle`` and take its dimensions, names, limits and tolerances."""
        self._m = ffi.gc(handle, lib.sr_model_free)
        lim = ffi.new("sr_limits *")
        tol = ffi.new("sr_tolerances *")
        check(lib.sr_model_limits(self._m, lim))
        check(lib.sr_model_tolerances(self._m, tol))
        info = ffi.new("sr_model_info *")
        check(lib.sr_model_info_get(self._m, info))
        self.name = name
        self.nq, self.nu, self.nout, self.ncon = info.nq, info.nu, info.nout, info.ncon
        names = lambda f, n: tuple(ffi.string(f(self._m, i)).decode() for i in range(n))
        self.state_names = names(lib.sr_model_state_name, self.nq)
        self.control_names = names(lib.sr_model_control_name, self.nu)
        self.output_names = names(lib.sr_model_output_name, self.nout)
        self.margin_names = names(lib.sr_model_margin_name, self.ncon)
        self.nprobe, self.nphases, self.ny = info.nprobe, info.nphases, info.ny
        self.probe_names = names(lib.sr_model_probe_name, self.nprobe)
        self.params = tuple(float(v) for v in par)
        # attribute names of the next state in results: "theta0" -> "theta1", else "<name>_next"
        self.next_state_names = tuple(
            s[:-1] + "1" if s.endswith("0") else s + "_next" for s in self.state_names
        )
        self.limits = types.MappingProxyType(
            dict(p_max=lim.p_max, t_min=lim.t_min, x_min=lim.x_min, x_max=lim.x_max)
        )
        self.tolerances = types.MappingProxyType(
            dict(rtol=tol.rtol, atol=tol.atol, max_steps=int(tol.max_steps), horizon=tol.horizon)
        )
        self._frozen = True

    # -- immutability, equality, pickling --
    def __setattr__(self, key, value):
        if self.__dict__.get("_frozen"):
            raise AttributeError(
                f"stepreach models are immutable (cannot set {key!r}): make a "
                f"new model, e.g. stepreach.Model.from_spec(...)"
            )
        object.__setattr__(self, key, value)

    def __delattr__(self, key):
        raise AttributeError(f"stepreach models are immutable (cannot delete {key!r})")

    @property
    def handle(self):
        """The C library's model (a cffi ``sr_model *``), for the package's own C calls."""
        return self._m

    @property
    def spec(self) -> dict:
        """Everything needed to make this model again: ``{"model": name, ...}`` with every
        constructor argument (the model's parameters, limits and tolerances), as plain
        Python values. ``Model.from_spec(m.spec) == m``."""
        d = {"model": self.name, "params": list(self.params)}
        d.update({k: float(self.limits[k]) for k in _LIMIT_KEYS})
        d.update(
            rtol=float(self.tolerances["rtol"]),
            atol=float(self.tolerances["atol"]),
            max_steps=int(self.tolerances["max_steps"]),
            horizon=float(self.tolerances["horizon"]),
        )
        return d

    @staticmethod
    def from_spec(spec) -> "Model":
        """The model a ``spec`` describes (see :attr:`spec`); ``None`` for a float means +inf
        (as written in JSON files)."""
        if not isinstance(spec, dict) or not isinstance(spec.get("model"), str):
            raise InvalidArgument(f"spec must be a dict with a 'model' name, got {spec!r}")
        if "definition" in spec:  # a model from a user definition (stepreach.usermodel)
            from .usermodel import model_from_spec

            return model_from_spec(spec)
        kw = {k: (math.inf if v is None else v) for k, v in spec.items() if k != "model"}
        cls = globals()[MODELS[spec["model"]].cls] if spec["model"] in MODELS else None
        if cls is None:
            return Model(spec["model"], kw.pop("params", ()), **kw)
        if kw.pop("params", None) not in (None, [], ()) and cls is not LegMass:
            raise InvalidArgument(f"spec: model {spec['model']!r} takes no params")
        if cls is LegMass:
            kw.pop("params", None)
        try:
            return cls(**kw)
        except TypeError as e:
            raise InvalidArgument(f"spec does not fit model {spec['model']!r}: {e}") from None

    def __reduce__(self):
        return (Model.from_spec, (self.spec,))

    def __eq__(self, other):
        if not isinstance(other, Model):
            return NotImplemented
        return type(self) is type(other) and self.spec == other.spec

    def __hash__(self):
        return hash(
            tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in self.spec.items())
        )

    def __repr__(self):
        lim = ", ".join(f"{k}={v:g}" for k, v in self.limits.items())
        return f"<stepreach model {self.name!r} {lim}>"

    # -- steps --
    def step_arrays(self, q0, u, threads: int = 1) -> StepResult:
        """Steps from states ``q0`` (shape (..., nq), or (...) when nq == 1) with controls
        ``u`` (shape (..., nu)); returns a StepResult of the leading shape."""
        threads = threads_arg(threads)
        q0 = float_array_arg("q0", q0)
        u = float_array_arg("u", u)
        if self.nq == 1:
            q0 = q0[..., None]
        if q0.shape[-1] != self.nq or u.shape[-1:] != (self.nu,):
            raise InvalidArgument(
                f"q0 must have trailing size {self.nq} and u trailing size {self.nu}, "
                f"got shapes {q0.shape} and {u.shape}"
            )
        try:
            shape = np.broadcast_shapes(q0.shape[:-1], u.shape[:-1])
        except ValueError:
            raise InvalidArgument(
                f"state and control arrays do not broadcast: shapes "
                f"{q0.shape[:-1]} and {u.shape[:-1]}"
            ) from None
        n = math.prod(shape)
        if n == 0:
            raise InvalidArgument("empty arrays: at least one step is needed")
        qf = np.ascontiguousarray(np.broadcast_to(q0, shape + (self.nq,)).reshape(n, self.nq))
        uf = np.ascontiguousarray(np.broadcast_to(u, shape + (self.nu,)).reshape(n, self.nu))
        q1 = np.empty((n, self.nq))
        out = np.empty((n, self.nout))
        mg = np.empty((n, self.ncon))
        fail = np.empty(n, dtype=np.int32)

        def run(i, j):  # rows i..j-1 (every step on its own: chunks change nothing)
            try:
                check(
                    lib.sr_step_batch(
                        self._m,
                        j - i,
                        _as_doubles(qf[i:j]),
                        _as_doubles(uf[i:j]),
                        threads,
                        _as_doubles(q1[i:j]),
                        _as_doubles(out[i:j]),
                        _as_doubles(mg[i:j]),
                        ffi.from_buffer("int32_t[]", fail[i:j]),
                    )
                )
            except InvalidArgument as e:
                raise _shift_index(e, i) from None

        _chunks.run_chunked(n, threads, run, first=256 * threads, target=_chunks.STEP_SECONDS)
        state = q1.reshape(shape) if self.nq == 1 else q1.reshape(shape + (self.nq,))
        return StepResult(
            state=state,
            outputs={k: out[:, i].reshape(shape) for i, k in enumerate(self.output_names)},
            margins={
                k: _margin_view(mg[:, i]).reshape(shape) for i, k in enumerate(self.margin_names)
            },
            failure_code=fail.reshape(shape),
            state_names=self.next_state_names,
        )

    def trajectory_arrays(self, q0, u) -> dict:
        """The trajectory of one step from state ``q0`` (nq values) with controls ``u`` (nu
        values): the ODE state after every internal CVODE step of the same integration
        ``step_arrays`` does. Returns a dict with ``t`` (time since the step began, in
        the model's time unit, sqrt(l/g)),
        ``phase`` (int array) and ``y`` (shape (n, ny))."""
        q0 = np.ascontiguousarray(np.atleast_1d(float_array_arg("q0", q0)).ravel())
        u = np.ascontiguousarray(np.atleast_1d(float_array_arg("u", u)).ravel())
        if q0.size != self.nq or u.size != self.nu:
            raise InvalidArgument(
                f"trajectory needs {self.nq} state and {self.nu} control "
                f"values, got {q0.size} and {u.size}"
            )
        w = ffi.new("sr_work **")
        check(lib.sr_work_create(self._m, w))
        work = ffi.gc(w[0], lib.sr_work_free)
        cap = 4096
        while True:
            t = np.empty(cap)
            ph = np.empty(cap, dtype=np.int32)
            y = np.empty((cap, self.ny))
            count = ffi.new("size_t *")
            check(
                lib.sr_step_trajectory(
                    self._m,
                    work,
                    _as_doubles(q0),
                    _as_doubles(u),
                    cap,
                    _as_doubles(t),
                    ffi.from_buffer("int32_t[]", ph),
                    _as_doubles(y),
                    count,
                )
            )
            n = int(count[0])
            if n <= cap:
                return dict(t=t[:n].copy(), phase=ph[:n].copy(), y=y[:n].copy())
            cap = n

    def probe_arrays(self, q0, u, phase, y) -> dict:
        """The model's diagnostic quantities (``probe_names``) at ODE states ``y`` (shape
        (..., ny)) of ``phase`` for steps from ``q0`` with controls ``u``; all broadcast.
        Returns a dict of arrays."""
        if self.nprobe == 0:
            raise InvalidArgument(f"model {self.name!r} has no probe quantities")
        q0 = float_array_arg("q0", q0)
        if self.nq == 1:
            q0 = q0[..., None]
        u = float_array_arg("u", u)
        y = float_array_arg("y", y)
        for name, a, k in (("q0", q0, self.nq), ("u", u, self.nu), ("y", y, self.ny)):
            if a.ndim == 0 or a.shape[-1] != k:
                raise InvalidArgument(f"{name} must have trailing size {k}, got shape {a.shape}")
        phase = np.asarray(phase)
        if not np.issubdtype(phase.dtype, np.integer):
            raise InvalidArgument(
                f"phase must be integers in [0, {self.nphases - 1}], got {phase!r}"
            )
        try:
            shape = np.broadcast_shapes(q0.shape[:-1], u.shape[:-1], y.shape[:-1], phase.shape)
        except ValueError:
            raise InvalidArgument("q0, u, phase and y do not broadcast") from None
        n = math.prod(shape)
        if n == 0:
            raise InvalidArgument(
                f"empty arrays: at least one point is needed (shapes q0 "
                f"{q0.shape}, u {u.shape}, phase {phase.shape}, y {y.shape})"
            )
        if phase.min() < 0 or phase.max() > self.nphases - 1:
            raise InvalidArgument(
                f"phase must be integers in [0, {self.nphases - 1}], got {phase!r}"
            )
        qf = np.ascontiguousarray(np.broadcast_to(q0, shape + (self.nq,)).reshape(n, self.nq))
        uf = np.ascontiguousarray(np.broadcast_to(u, shape + (self.nu,)).reshape(n, self.nu))
        yf = np.ascontiguousarray(np.broadcast_to(y, shape + (self.ny,)).reshape(n, self.ny))
        pf = np.broadcast_to(phase, shape).reshape(n)
        vals = np.empty((n, self.nprobe))
        for i in range(n):
            check(
                lib.sr_model_probe(
                    self._m,
                    ffi.from_buffer("double[]", qf[i]),
                    ffi.from_buffer("double[]", uf[i]),
                    int(pf[i]),
                    ffi.from_buffer("double[]", yf[i]),
                    ffi.from_buffer("double[]", vals[i]),
                )
            )
        return {k: vals[:, j].reshape(shape) for j, k in enumerate(self.probe_names)}

    def control_bounds(self, q0, threads: int = 1):
        """State-dependent control bounds implied by the limits: (lo, hi), each of shape
        (..., nu). For the IP, lo[..., 0] is the shortest step the time limit allows, found by
        integrating stance to t = t_min exactly, and hi[..., 0] the longest leg compression
        allows (at the angle where cos(theta) = theta'^2, found as a root of the first stance,
        where the compression margin is 0 to roundoff; for 0 < theta0 < 1), or x_max if less."""
        threads = threads_arg(threads)
        q0 = float_array_arg(self.state_names[0] if self.nq == 1 else "q0", q0)
        shape = q0.shape if self.nq == 1 else q0.shape[:-1]
        if self.nq != 1 and (q0.ndim == 0 or q0.shape[-1] != self.nq):
            raise InvalidArgument(f"q0 must have trailing size {self.nq}, got shape {q0.shape}")
        n = math.prod(shape)
        if n == 0:
            raise InvalidArgument("empty arrays: at least one state is needed")
        qf = np.ascontiguousarray(q0.reshape(n, self.nq))
        lo = np.empty((n, self.nu))
        hi = np.empty((n, self.nu))

        def run(i, j):
            try:
                check(
                    lib.sr_control_bounds_batch(
                        self._m,
                        j - i,
                        _as_doubles(qf[i:j]),
                        threads,
                        _as_doubles(lo[i:j]),
                        _as_doubles(hi[i:j]),
                    )
                )
            except InvalidArgument as e:
                raise _shift_index(e, i) from None

        _chunks.run_chunked(n, threads, run, first=256 * threads, target=_chunks.STEP_SECONDS)
        return lo.reshape(shape + (self.nu,)), hi.reshape(shape + (self.nu,))


def _shift_index(e: InvalidArgument, offset: int) -> InvalidArgument:
    """The C message of a chunk names the index inside the chunk: make it the batch's."""
    import re

    msg = re.sub(
        r"at index (\d+)", lambda m: f"at index {int(m.group(1)) + offset}", str(e), count=1
    )
    return type(e)(msg)


def _short(v) -> str:
    r = repr(v)
    return r if len(r) <= 80 else r[:77] + "..."


def _bad_scalar(v) -> str | None:
    """Why a Python/numpy scalar is not a real number (None if it is one)."""
    if v is None:
        return "a None"
    if isinstance(v, (bool, np.bool_)):
        return "a bool"
    if isinstance(v, (str, bytes)):
        return "a string"
    if isinstance(v, numbers.Complex) and not isinstance(v, numbers.Real):
        return "complex"
    return None


def _check_nested(v, name, depth=0):
    if isinstance(v, (list, tuple)) and depth < 64:
        for x in v:
            _check_nested(x, name, depth + 1)
        return
    why = _bad_scalar(v)
    if why is not None:
        raise InvalidArgument(f"{name} must be real numbers, got {why} value {_short(v)}")


def float_array_arg(name, v) -> np.ndarray:
    """``v`` as a float array; bool, complex and string values are refused (not cast)."""
    if isinstance(v, (list, tuple)):
        _check_nested(v, name)
    why = _bad_scalar(v)
    if why is not None:
        raise InvalidArgument(f"{name} must be real numbers, got {why} value {_short(v)}")
    try:
        a = np.asarray(v)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgument(f"{name} must be numbers, got {_short(v)}") from None
    kind = a.dtype.kind
    if kind == "b":
        raise InvalidArgument(f"{name} must be real numbers, got a bool array")
    if kind == "c":
        raise InvalidArgument(f"{name} must be real numbers, got a complex array")
    if kind in "fiu":
        return a.astype(float, copy=False)
    if kind == "O":
        for x in a.flat:
            why = _bad_scalar(x)
            if why is not None:
                raise InvalidArgument(f"{name} must be real numbers, got {why} value {_short(x)}")
    else:  # strings, bytes, dates, voids
        raise InvalidArgument(f"{name} must be numbers, got {_short(v)}")
    try:
        return a.astype(float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgument(f"{name} must be numbers, got {_short(v)}") from None


def float_arg(name, v) -> float:
    why = _bad_scalar(v)
    if why is not None:
        raise InvalidArgument(f"{name} must be a real number, got {why} value {_short(v)}")
    try:
        return float(v)
    except OverflowError:  # an int beyond the floats: +-inf (then the usual range message)
        if isinstance(v, (int, np.integer)):
            return math.inf if v > 0 else -math.inf
        raise InvalidArgument(f"{name} must be a number, got {_short(v)}") from None
    except (TypeError, ValueError):
        raise InvalidArgument(f"{name} must be a number, got {_short(v)}") from None


class RecheckModel(Model):
    """``base`` integrated another way, for re-checking its results (stepreach.verify):
    CVODE's BDF method instead of Adams, at rtol and atol ``tol_factor`` times ``base``'s
    (rtol at least 1e-15). Steps, control bounds and margins as ``base``'s; not equal to it."""

    def __init__(self, base: Model, tol_factor: float = 0.01):
        if not isinstance(base, Model):
            raise InvalidArgument(f"base must be a stepreach model, got {type(base).__name__}")
        out = ffi.new("sr_model **")
        check(lib.sr_model_recheck_create(base._m, float_arg("tol_factor", tol_factor), out))
        object.__setattr__(self, "_base", base)  # owns what the copy points to (a user model)
        object.__setattr__(self, "tol_factor", float(tol_factor))
        self._adopt(out[0], base.name, np.asarray(base.params, dtype=float))

    @property
    def spec(self) -> dict:
        return {**self._base.spec, "recheck_tol_factor": self.tol_factor}

    def __reduce__(self):
        return (RecheckModel, (self._base, self.tol_factor))

    def __repr__(self):
        return f"<stepreach re-check (BDF, tolerances x{self.tol_factor:g}) of {self._base!r}>"


class _PendulumSteps:
    """``step`` of the models with the IP's state and controls (the IP and the leg-mass IP)."""

    def step(self, theta0, x_st, p, threads: int = 1) -> StepResult:
        """One step from mid-stance rate ``theta0`` [rad per sqrt(l/g)] with step length
        ``x_st`` [l] and push-off impulse ``p`` [per unit total mass, sqrt(g l)] (arrays
        broadcast together). Returns a StepResult with ``theta1`` (rate at the next
        mid-stance; for a step that falls back, minus the angle short of mid-stance where it
        turned, a continuous extension), ``t_st`` (mid-stance to heel-strike), ``t_2``
        (heel-strike to next mid-stance; times in sqrt(l/g)), ``rate_minus``/``rate_plus``
        (rates just before and after the collision), ``margins``, ``viable`` and ``failure``;
        the leg-mass model also ``tau_peak`` (largest |hip torque|, in (total mass) g l)."""
        t, x, pp = _broadcast(("theta0", "x_st", "p"), (theta0, x_st, p))
        return self.step_arrays(t, np.stack([x, pp], axis=-1), threads=threads)

    def trajectory(self, theta0, x_st, p) -> dict:
        """The trajectory of one step from ``theta0`` with ``x_st`` and ``p`` (scalars): the
        ODE state (theta [rad], theta' [rad per sqrt(l/g)]) after every internal CVODE step
        of the integration ``step`` does; phase 0 ends at heel-strike, phase 1 at the next
        mid-stance (or where the step ends). See ``Model.trajectory_arrays``."""
        return self.trajectory_arrays([theta0], [x_st, p])


class IP(_PendulumSteps, Model):
    """The paper's inverted-pendulum biped: point-mass hip, massless rigid legs (m = l = g = 1).

    State on the section (mid-stance): ``theta0`` > 0, the stance-leg rate. Controls: step
    length ``x_st`` in (0, 2) and push-off impulse ``p`` along the trailing leg just before
    heel-strike. Limits: ``p`` in [0, p_max], step time (mid-stance to heel-strike) >= t_min,
    ``x_st`` in [x_min, x_max]. ``rtol``/``atol`` are CVODE's tolerances.
    """

    @_table_init(_SETTING_KEYS)
    def __init__(self, given):
        super().__init__("ip", **given)

    @property
    def spec(self) -> dict:
        d = super().spec
        del d["params"]
        return d

    def min_step_length(self, theta0, threads: int = 1) -> np.ndarray:
        """Shortest step length the limits allow from ``theta0``: max(x_min, 2 sin theta(t_min))
        with theta(t_min) the stance angle at t = t_min (2.0 if the leg would pass the
        horizontal first)."""
        lo, _ = self.control_bounds(theta0, threads=threads)
        return lo[..., 0]


def _broadcast(names, values):
    """The arrays broadcast together, or InvalidArgument naming them."""
    arrays = [float_array_arg(n, v) for n, v in zip(names, values)]
    try:
        return np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = [np.shape(v) for v in values]
        raise InvalidArgument(
            f"{', '.join(names)} must broadcast to one shape, got shapes {shapes}"
        ) from None


class LIP(Model):
    """The linear inverted pendulum: hip at constant height 1 over massless telescopic legs
    (m = g = 1, hip height 1; time in units of sqrt(z0/g)).

    State on the section (mid-stance, hip above the foot): ``v0`` >= 0, the hip speed.
    Controls: step length ``X`` (new foot from the old one) in [x_min, x_max] and step time
    ``T`` >= t_min counted from mid-stance. A step is viable when the new foot lands ahead of
    the hip and the hip reaches the next mid-stance. Closed form (not used by the C code):
    ``stepreach.analytic.lip_step``.
    """

    @_table_init(_SETTING_KEYS[1:])  # the LIP has no push-off
    def __init__(self, given):
        hi = MODELS["lip"].limit_ranges["t_min"].hi
        if float_arg("t_min", given["t_min"]) > hi:
            raise InvalidArgument(
                f"t_min must be <= {hi:g} for the LIP (its step times T are "
                f"in [1e-9, {hi:g}]), got {given['t_min']!r}"
            )
        super().__init__("lip", **given)

    @property
    def spec(self) -> dict:
        d = super().spec
        del d["params"], d["p_max"]  # the LIP has no push-off (p_max stays inf)
        return d

    def step(self, v0, X, T, threads: int = 1) -> StepResult:
        """One step from mid-stance speed ``v0`` with step length ``X`` and step time ``T``
        (broadcast together). Returns a StepResult with ``v1`` (speed at the next mid-stance;
        for a step that falls back, minus the distance short of mid-stance where it turned),
        ``x_T``/``v_T`` (hip position over the old foot and speed at the switch), ``t_2``
        (switch to next mid-stance), margins, ``viable`` and ``failure``."""
        v, x, t = _broadcast(("v0", "X", "T"), (v0, X, T))
        return self.step_arrays(v, np.stack([x, t], axis=-1), threads=threads)

    def trajectory(self, v0, X, T) -> dict:
        """The trajectory of one step from ``v0`` with ``X`` and ``T`` (scalars): the ODE
        state (x, the hip over the stance foot, and its speed x') after every internal CVODE
        step of the integration ``step`` does; phase 0 ends at the switch (t = T), phase 1
        at the next mid-stance (or where the step ends). See ``Model.trajectory_arrays``."""
        return self.trajectory_arrays([v0], [X, T])


class _Default(float):
    """A default value, told apart from the same value passed (``is``); shows as the float."""

    def __repr__(self):
        return float.__repr__(self)


_MASS_RATIO_DEFAULT = _Default(default("legmass", "mass_ratio"))


def _lm(name):
    return default("legmass", name)


_LM_FLOATS = ("b", "gyration", "lead", "tau_max")
_LM_OWN = ("b", "gyration", "law", "lead", "tau_max")  # in the constructor's order


class LegMass(_PendulumSteps, Model):
    """The IP biped with leg mass (docs/models.md): hip mass M, two legs of mass m each with
    their centre of mass at distance ``b`` from the hip and moment of inertia m k^2 about it
    (``gyration`` k), point feet. Non-dimensional: g = l = 1 and total mass M + 2m = 1, so
    ``mass_ratio`` = m / M and push-off impulses are per unit total mass (as the IP's).

    The hip torque makes the swing leg follow a law phi = h(theta): ``law="mirror"`` (swing
    angle = minus stance angle) or ``"lead"`` (lags the mirror before mid-stance and leads it
    after, by ``lead`` * theta (alpha -/+ theta) / alpha). ``tau_max``: optional bound on
    |tau|. State, controls and limits as the IP's: ``theta0``, ``x_st``, ``p``. The defaults
    (stepreach.registry): ``mass_ratio`` 0.3 (called without it, the model warns with a
    FutureWarning: the default was 0 before), legs as uniform rods (``b`` 0.5, ``gyration``
    1/sqrt(12)), the mirror law, ``lead`` 0.5, no torque limit.
    """

    @_table_init(
        _SETTING_KEYS,
        own={"mass_ratio": _MASS_RATIO_DEFAULT, **{k: _lm(k) for k in _LM_OWN}},
    )
    def __init__(self, given):
        mass_ratio, law = given.pop("mass_ratio"), given.pop("law")
        if mass_ratio is _MASS_RATIO_DEFAULT:
            import warnings

            warnings.warn(
                f"stepreach: LegMass() without mass_ratio uses mass_ratio = "
                f"{float(mass_ratio):g} (as `stepreach regions` and `stepreach sweep` "
                f"do); before this version it used 0 (no leg mass, the IP's "
                f"dynamics). Pass mass_ratio to choose it and silence this warning",
                FutureWarning,
                stacklevel=3,
            )
            mass_ratio = float(mass_ratio)
        if not isinstance(law, str) or law not in LAWS:
            raise InvalidArgument(f"law must be one of {sorted(LAWS)}, got {law!r}")
        b, gyration, lead, tau_max = (float_arg(k, given.pop(k)) for k in _LM_FLOATS)
        self.mass_ratio, self.b, self.gyration = float_arg("mass_ratio", mass_ratio), b, gyration
        self.law, self.lead, self.tau_max = law, lead, tau_max
        params = [self.mass_ratio, b, gyration, LAWS[law], lead, tau_max]
        super().__init__("legmass", params, **given)

    @property
    def spec(self) -> dict:
        d = super().spec
        del d["params"]
        own = dict(
            model="legmass",
            mass_ratio=self.mass_ratio,
            b=self.b,
            gyration=self.gyration,
            law=self.law,
            lead=self.lead,
            tau_max=self.tau_max,
        )
        own.update((k, v) for k, v in d.items() if k != "model")
        return own

    def __repr__(self):
        return (
            f"<stepreach model 'legmass' law={self.law} mass_ratio={self.mass_ratio:g} "
            f"b={self.b:g} gyration={self.gyration:g} "
            + ", ".join(f"{k}={v:g}" for k, v in self.limits.items())
            + ">"
        )

    def probe(self, theta0, x_st, p, phase, theta, theta_dot) -> dict:
        """Diagnostics at stance state (theta [rad], theta_dot [rad per sqrt(l/g)]) of
        ``phase`` (0: mid-stance to heel-strike, 1: after it) for the step (theta0, x_st, p):
        ``theta_dd``, ``phi`` (swing leg angle), ``phi_d``, ``phi_dd``, ``tau`` (hip torque on
        the swing leg, in units of (total mass) g l), ``normal_force`` (vertical ground
        force, in units of the total weight), ``L_foot`` (angular momentum about the stance
        foot, positive with theta, in (total mass) sqrt(g l^3)), ``L_foot_rate`` (its rate,
        Newton-Euler), ``gravity_moment`` (same units as tau), ``swing_height`` (swing foot
        height, in leg lengths), ``normal_force_rate`` and ``tau_rate`` (their time
        derivatives along the stance, per sqrt(l/g), with which the path constraints' minima
        are placed)."""
        ph = np.asarray(phase)
        if not np.issubdtype(ph.dtype, np.integer):
            raise InvalidArgument(f"phase must be integers in [0, 1], got {phase!r}")
        t0, x, pp, th, thd, phf = _broadcast(
            ("theta0", "x_st", "p", "theta", "theta_dot", "phase"),
            (theta0, x_st, p, theta, theta_dot, ph),
        )
        ph = phf.astype(np.int64)
        return self.probe_arrays(t0, np.stack([x, pp], axis=-1), ph, np.stack([th, thd], axis=-1))

    def ip_equivalent(self):
        """For the mirror law: the time-rescaled IP this model reduces to exactly
        (docs/models.md). Returns (omega, IP) with omega = sqrt((M + 2m) / sigma),
        sigma = M + 2m(1 - b): theta0_ip = theta0 / omega, t_ip = omega t, p_ip = omega p."""
        if self.law != "mirror":
            raise InvalidArgument("only the mirror law reduces to the IP")
        if math.isfinite(self.tau_max):
            raise InvalidArgument(
                "the reduction to the IP holds for tau_max = inf only (the IP has no hip torque)"
            )
        M = 1.0 / (1.0 + 2.0 * self.mass_ratio)
        m = self.mass_ratio * M
        omega = math.sqrt(1.0 / (M + 2.0 * m * (1.0 - self.b)))
        lim = self.limits
        tol = self.tolerances
        return omega, IP(
            p_max=lim["p_max"] * omega,
            t_min=lim["t_min"] * omega,
            x_min=lim["x_min"],
            x_max=lim["x_max"],
            rtol=tol["rtol"],
            atol=tol["atol"],
            max_steps=tol["max_steps"],
            horizon=tol["horizon"] * omega,
        )


def model_names() -> tuple[str, ...]:
    """The names of the models the C library knows (its registry), in its order."""
    names = []
    while (name := lib.sr_model_name_at(len(names))) != ffi.NULL:
        names.append(ffi.string(name).decode())
    return tuple(names)
