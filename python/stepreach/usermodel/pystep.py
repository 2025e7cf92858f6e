"""A user model's step taken in Python, for an independent re-check of the C library's steps
(stepreach.verify(..., integrator="dop853")).

The definition's kernels (lower.py: assignments in y[i], a[i], p[i], w[i], t) become Python
callables by sympy.lambdify, and each phase is integrated by scipy's DOP853
(scipy.integrate.DOP853, an explicit Runge-Kutta method of order 8 with its own dense output)
at tight tolerances. The step follows the C driver (csrc/step/sr_step.c with
csrc/model/model_user.c): begin (static margins, phase 0's ODE state), each phase until its END
event, a FAIL event or the horizon, with every path constraint's minimum over the phase (at
both ends and at its interior minima, the roots of dc/dt), the maps with their ``require``
and the finish of the phase a step ends in; the failure is the first negative margin's, else
the event's (or the map's, or the horizon's). Events follow CVODE's root rules: a root
function that is exactly 0 where the search starts is not a root there, and the roots that
share the earliest time are reported together. Quantities are the definition's own
(non-dimensional for the examples: m = l = g = 1)."""

from __future__ import annotations

import math
import re

import numpy as np
import sympy as sp
from scipy.integrate import DOP853
from scipy.optimize import brentq

from .._stepreach_ffi import lib
from ..errors import InvalidArgument, SolverError
from ..models import FAILURE_NAMES, StepResult, float_array_arg, threads_arg
from .build import lowered
from .definition import t as T_SYMBOL
from .lower import EV_END, EV_FAIL, EV_PATH, Lowered

#: DOP853's tolerances of the re-check (relative, absolute; the absolute one follows the size
#: of a phase's initial state when that is small, as the C driver's does)
RTOL = 1e-12
ATOL = 1e-12
#: DOP853 steps a phase may take (beyond: SolverError, never a hang)
MAX_STEPS = 200_000
NFAIL = len(FAILURE_NAMES)
FAIL_STALL = FAILURE_NAMES.index("stall")
_SYM = re.compile(r"^([yapw])\[(\d+)\]$")
_MATH_ERRORS = (ValueError, ZeroDivisionError, OverflowError, np.linalg.LinAlgError)


class _Kernel:
    """One lowered kernel as Python: ``values(t, y, p, w)``, the values it assigns (to
    ``targets``, ("v" | "out" | "mg", index) each), and ``apply``, which writes them as the C
    kernel does (the accelerations a = M^-1 F solved first when the kernel needs them)."""

    def __init__(self, kern, ny, nparams, nw, na):
        names = {"y": ny, "a": na, "p": nparams, "w": nw}
        syms = {k: [sp.Symbol(f"{k}_{i}") for i in range(n)] for k, n in names.items()}
        rename = {}

        def clean(e):
            for s in e.free_symbols:
                m = _SYM.match(s.name)
                if m:
                    rename[s] = syms[m.group(1)][int(m.group(2))]
            return e.xreplace(rename)

        self.ny, self.na = ny, na
        args = [T_SYMBOL, syms["y"], syms["p"], syms["w"]]
        self.targets = []
        for tgt, _ in kern.assign:
            arr, i = tgt[:-1].split("[")
            self.targets.append((arr, int(i)))
        exprs = [clean(sp.sympify(e)) for _, e in kern.assign]
        self.f = sp.lambdify(args + [syms["a"]], exprs, modules="math", cse=True)
        self.solve = None
        if kern.solve is not None:
            M, F = kern.solve
            self.n = len(F)
            flat = [clean(sp.sympify(x)) for r in M for x in r] + [clean(sp.sympify(x)) for x in F]
            self.solve = sp.lambdify(args, flat, modules="math", cse=True)

    def values(self, t, y, p, w):
        """The assigned values, in the kernel's order (NaN where Python's math refuses, as
        C's would give NaN or inf)."""
        if len(y) != self.ny:  # begin and bounds: no ODE state
            y = [0.0] * self.ny
        try:
            a = [0.0] * self.na
            if self.solve is not None:
                v = self.solve(t, y, p, w)
                n = self.n
                if n == 1:
                    a = [v[1] / v[0]]
                else:
                    a = np.linalg.solve(np.reshape(v[: n * n], (n, n)), v[n * n :]).tolist()
            return self.f(t, y, p, w, a)
        except _MATH_ERRORS:
            return [math.nan] * len(self.targets)

    def apply(self, t, y, p, w, v=None, out=None, mg=None):
        """Evaluate and write into the arrays v, out, mg (as the C kernel writes them)."""
        dest = {"v": v, "out": out, "mg": mg}
        for (arr, i), x in zip(self.targets, self.values(t, y, p, w)):
            dest[arr][i] = float(x)


def _crossed(a, b, direction):
    """CVODE's root rule for one function from value a to value b: a sign change (or b = 0) in
    the event's direction; a = 0 (a root already, or one the search starts on) is none."""
    if a == 0.0 or not (math.isfinite(a) and math.isfinite(b)):
        return False
    if a < 0.0 <= b:
        return direction >= 0
    if a > 0.0 >= b:
        return direction <= 0
    return False


class PyStepper:
    """Steps of a lowered user model in Python (scipy DOP853). ``params``: the parameter
    values (the definition's order); ``limits``: p_max, t_min, x_min, x_max; ``horizon``: the
    longest phase; ``rtol``, ``atol``: DOP853's tolerances."""

    def __init__(self, low: Lowered, params, limits, horizon, rtol=RTOL, atol=ATOL):
        lay = low.layout
        self.layout, self.ny = lay, low.ny
        self.nu, self.nphases = lay["nu"], lay["nphases"]
        self.ncon, self.nout = len(lay["margin_names"]), len(lay["output_names"])
        self.p = [float(v) for v in params]
        self.limits = [float(limits[k]) for k in ("p_max", "t_min", "x_min", "x_max")]
        self.horizon, self.rtol, self.atol = float(horizon), float(rtol), float(atol)
        d = low.definition
        na = len(d.coordinates)
        made = {}  # one callable per distinct body (most finishes share the phase's on_fail)

        def mk(kern):
            if kern is None:
                return None
            key = (tuple(kern.assign), None if kern.solve is None else id(kern.solve))
            if key not in made:
                made[key] = _Kernel(kern, low.ny, len(self.p), 5 + self.nu, na)
            return made[key]

        ks = [mk(k) for k in low.kernels]
        self.begin_k, self.bounds_k = ks[0], ks[1]
        per = 3 + NFAIL
        self.rhs_k, self.roots_k, self.map_k, self.fin_k, self.events = [], [], [], [], []
        for k in range(self.nphases):
            b = ks[2 + k * per : 2 + (k + 1) * per]
            self.rhs_k.append(b[0])
            self.roots_k.append(b[1])
            self.map_k.append(b[2])
            self.fin_k.append(b[3:])
            j = k * 16
            ne = lay["nevents"][k]
            self.events.append(
                [
                    (
                        lay["event_kind"][j + i],
                        lay["event_direction"][j + i],
                        lay["event_code"][j + i],
                        lay["event_margin"][j + i],
                    )
                    for i in range(ne)
                ]
            )
        self.map_fail = lay["map_fail_code"]

    # -- inputs --
    def _w(self, q0, u):
        return self.limits + [float(q0)] + [float(x) for x in u]

    def check(self, q0, u=()):
        """InvalidArgument (naming the value and its range) for a state or control the C
        model refuses (controls ``u``: none to check the state alone)."""
        lay = self.layout
        lo, hi = lay["state_range"]
        vals = [(lay["state_name"], q0, lo, hi)]
        cr = lay["control_range"]
        vals += [
            (n, x, cr[2 * i], cr[2 * i + 1])
            for i, (n, x) in enumerate(zip(lay["control_names"], u))
        ]
        for name, v, a, b in vals:
            if not (math.isfinite(v) and a <= v <= b):
                raise InvalidArgument(f"{name} must be finite and in [{a:g}, {b:g}], got {v!r}")

    def control_bounds(self, q0):
        """(lo, hi) of every control at state q0, inside the controls' ranges."""
        self.check(q0)
        v = [math.nan] * (2 * self.nu)
        self.bounds_k.apply(0.0, (), self.p, self._w(q0, [0.0] * self.nu), v=v)
        cr = self.layout["control_range"]
        lo = [max(v[i], cr[2 * i]) for i in range(self.nu)]
        hi = [min(v[self.nu + i], cr[2 * i + 1]) for i in range(self.nu)]
        if any(math.isnan(x) for x in v):
            raise InvalidArgument(
                f"model {self.layout['name']!r}: the bounds of the controls are not finite at "
                f"{self.layout['state_name']} = {q0!r}"
            )
        return lo, hi

    # -- one phase --
    def _roots(self, k, t, y, w):
        g = [0.0] * len(self.events[k])
        self.roots_k[k].apply(t, np.asarray(y, dtype=float).tolist(), self.p, w, v=g)
        return g

    def _fold(self, k, g, mg):
        """Path constraint values g of phase k into the margins (their minimum)."""
        for i, (kind, _, _, m) in enumerate(self.events[k]):
            if kind == EV_PATH and (math.isnan(mg[m]) or g[i] < mg[m]):
                mg[m] = g[i]

    def _dirs(self, k):
        """Each root slot's direction: END/FAIL their own; PATH: c falling, dc/dt rising."""
        out = []
        for i, (kind, d, _, _) in enumerate(self.events[k]):
            if kind == EV_PATH:
                out.append(-1)
            elif kind == 0 and i > 0 and self.events[k][i - 1][0] == EV_PATH:
                out.append(1)
            else:
                out.append(d)
        return out

    def run_phase(self, k, y0, w, mg):
        """Phase k from (0, y0) until its END event, a FAIL event or the horizon: (t, y at the
        end, 0 or the failure code that ended the step); path minima folded into mg."""
        ev, dirs = self.events[k], self._dirs(k)
        rhs = self.rhs_k[k]
        ydot = [0.0] * self.ny

        def fun(t, y):
            rhs.apply(t, y.tolist(), self.p, w, v=ydot)
            return np.array(ydot)

        y0 = np.asarray(y0, dtype=float)
        g = self._roots(k, 0.0, y0, w)
        self._fold(k, g, mg)
        scale = max(float(np.max(np.abs(y0))), 1e-280) if y0.size else 1.0
        atol = self.atol * min(1.0, scale)
        sol = DOP853(fun, 0.0, y0, self.horizon, rtol=self.rtol, atol=atol)
        ne = len(ev)
        # each slot's lower bracket (time, value); slots that are exactly 0 there are probed
        # just after it (CVODE's rule: a function 0 where the search starts is not a root there,
        # its sign is taken just after), else stay inactive until they are nonzero
        t_lo, g_lo = [0.0] * ne, list(g)
        probe = {i for i in range(ne) if g_lo[i] == 0.0}
        term, t_end, y_end = 0, None, None
        nsteps = 0
        while t_end is None:
            if sol.status != "running":
                # the horizon passed without an END event
                term, t_end, y_end = FAIL_STALL, sol.t, sol.y.copy()
                break
            msg = sol.step()
            nsteps += 1
            if sol.status == "failed" or not np.all(np.isfinite(sol.y)):
                raise SolverError(
                    f"DOP853 failed in phase {k} at t = {sol.t!r}: {msg or 'a value is not finite'}"
                )
            if nsteps > MAX_STEPS:
                raise SolverError(f"DOP853 took more than {MAX_STEPS} steps in phase {k}")
            t_hi, y_hi = sol.t, sol.y
            g_hi = self._roots(k, t_hi, y_hi, w)
            dense = None
            while True:  # the roots in (t_lo, t_hi], earliest first
                if probe:
                    dense = dense or sol.dense_output()
                    self._probe(k, probe, dense, t_lo, g_lo, t_hi, w)
                    probe = set()
                hit = [i for i in range(ne) if _crossed(g_lo[i], g_hi[i], dirs[i])]
                if not hit:
                    break
                dense = dense or sol.dense_output()
                ts, gs, ys = t_hi, g_hi, y_hi
                for i in hit:
                    tr = self._locate(
                        k, i, dense, t_lo[i], t_hi, g_lo[i], dirs[i], t_hi - sol.t_old, w
                    )
                    if tr < ts:
                        ts = tr
                if ts < t_hi:
                    ys = dense(ts)
                    gs = self._roots(k, ts, ys, w)
                ended, failed = False, 0
                for i, (kind, _, code, m) in enumerate(ev):
                    if not (t_lo[i] < ts and _crossed(g_lo[i], gs[i], dirs[i])):
                        continue
                    if kind == EV_END:
                        ended = True
                    elif kind == EV_FAIL and not failed:
                        failed = code
                    elif kind == EV_PATH or (kind == 0 and ev[i - 1][0] == EV_PATH):
                        j = i if kind == EV_PATH else i - 1
                        mm = ev[j][3]
                        if math.isnan(mg[mm]) or gs[j] < mg[mm]:
                            mg[mm] = gs[j]
                if ended or failed:
                    term = 0 if ended else failed
                    t_end, y_end = ts, np.array(ys, dtype=float)
                    break
                # a non-terminal root (a path constraint's crossing or minimum): go on
                probe = {i for i in range(ne) if gs[i] == 0.0 and g_lo[i] != 0.0}
                t_lo, g_lo = [ts] * ne, list(gs)
                if ts >= t_hi:
                    break
            if t_end is None:
                probe = {i for i in range(ne) if g_hi[i] == 0.0 and g_lo[i] != 0.0}
                t_lo, g_lo = [t_hi] * ne, list(g_hi)
        g = self._roots(k, t_end, y_end, w)
        self._fold(k, g, mg)
        return t_end, y_end, term

    def _probe(self, k, slots, dense, t_lo, g_lo, t_hi, w):
        """Slots exactly 0 at their lower bracket: their value just after it (the first
        nonzero one at 1e-12, 1e-9, 1e-6, 1e-3 of the way to t_hi) becomes the bracket."""
        for frac in (1e-12, 1e-9, 1e-6, 1e-3):
            for i in sorted(slots):
                if g_lo[i] != 0.0:
                    continue
                ts = t_lo[i] + frac * (t_hi - t_lo[i])
                gi = self._roots(k, ts, dense(ts), w)[i]
                if gi != 0.0:
                    t_lo[i], g_lo[i] = ts, gi

    def _locate(self, k, i, dense, a, b, ga, direction, h, w):
        """The time in (a, b] at which root slot i of phase k is reported: past its root by
        half of CVODE's root tolerance 100 eps (|t| + |h|) (h: the step), the middle of where
        CVODE reports it (the end of its last bracket, on the crossed side)."""
        f = lambda s: self._roots(k, s, dense(s), w)[i]  # noqa: E731
        ttol = 100 * np.finfo(float).eps * (abs(b) + abs(h))
        try:
            r = brentq(f, a, b, xtol=0.25 * ttol, rtol=4 * np.finfo(float).eps, maxiter=200)
        except ValueError:  # no sign change of f on [a, b] as evaluated (roundoff)
            return b
        x = r
        for _ in range(8):  # on the crossed side
            if _crossed(ga, f(x), direction):
                break
            x = min(x + 0.25 * ttol, b)
        past = min(x + 0.5 * ttol, b)
        return past if _crossed(ga, f(past), direction) else x

    # -- one step --
    def step(self, q0, u):
        """One step: (q1, outputs, margins, failure code), margins with C's sentinels turned
        into -inf (never reached) and +inf (no limit)."""
        q0, u = float(q0), [float(x) for x in u]
        self.check(q0, u)
        w = self._w(q0, u)
        mg = [math.nan] * self.ncon
        out = [0.0] * self.nout
        q1 = [0.0]
        y = [0.0] * (self.ny + 1)
        self.begin_k.apply(0.0, (), self.p, w, v=y, out=out, mg=mg)
        y = y[: self.ny]
        term = 0
        for k in range(self.nphases):
            t, yend, term = self.run_phase(k, y, w, mg)
            if term or k == self.nphases - 1:
                self.fin_k[k][term].apply(t, yend, self.p, w, v=q1, out=out, mg=mg)
                break
            v = [0.0] * (self.ny + 1)
            self.map_k[k].apply(t, yend, self.p, w, v=v, out=out, mg=mg)
            y, ok = v[: self.ny], v[self.ny]
            if not ok > 0.0:  # -ok: the failure code, when it is one
                self._fold(k + 1, self._roots(k + 1, 0.0, np.asarray(y), w), mg)
                term = int(-ok) if 1 <= -ok <= NFAIL - 1 else self.map_fail[k]
                self.fin_k[k + 1][term].apply(0.0, y, self.p, w, v=q1, out=out, mg=mg)
                break
        code = 0
        codes = self.layout["margin_codes"]
        for i, m in enumerate(mg):
            if not math.isnan(m) and m < 0.0:
                code = codes[i]
                break
        if code == 0:
            code = term
        if not all(math.isfinite(x) for x in q1 + out):
            raise SolverError(
                f"model {self.layout['name']!r} produced NaN in Python for "
                f"{self.layout['state_name']} = {q0!r}"
            )
        unreached, unlimited = lib.SR_UNREACHED, lib.SR_UNLIMITED
        mg = [
            -math.inf if math.isnan(m) or m <= unreached else (math.inf if m >= unlimited else m)
            for m in mg
        ]
        return q1[0], out, mg, code


class DOP853Model:
    """A user model whose steps are taken in Python by scipy's DOP853 (:class:`PyStepper`),
    with the names, limits and parameters of ``base`` (a UserModel). It has what the
    re-check of certificates needs of a model (``step_arrays``, ``control_bounds``, the
    names); the engine's rule for a confirmed step (C's sr_region_step_confirms) stays
    ``base``'s (``handle``). ``rtol``, ``atol``: DOP853's tolerances."""

    def __init__(self, base, rtol: float = RTOL, atol: float = ATOL):
        from .model import UserModel

        if not isinstance(base, UserModel):
            raise InvalidArgument(
                f"base must be a user model (stepreach.usermodel.UserModel), got "
                f"{type(base).__name__}"
            )
        for name, v in (("rtol", rtol), ("atol", atol)):
            if not (isinstance(v, (int, float)) and 1e-14 <= v <= 1e-3):
                raise InvalidArgument(f"{name} must be in [1e-14, 1e-3], got {v!r}")
        self.base = base
        self.handle = base.handle
        for a in (
            "name",
            "nq",
            "nu",
            "nout",
            "ncon",
            "state_names",
            "control_names",
            "output_names",
            "margin_names",
            "next_state_names",
            "limits",
        ):
            setattr(self, a, getattr(base, a))
        self.rtol, self.atol = float(rtol), float(atol)
        self.stepper = PyStepper(
            lowered(base.definition, base.key),
            [base.param_values[n] for n in base.param_values],
            base.limits,
            base.tolerances["horizon"],
            rtol,
            atol,
        )

    def __repr__(self):
        return f"<stepreach DOP853 steps (rtol {self.rtol:g}, atol {self.atol:g}) of {self.base!r}>"

    def _rows(self, q0, u):
        q0 = float_array_arg("q0", q0)
        u = float_array_arg("u", u)
        if u.shape[-1:] != (self.nu,):
            raise InvalidArgument(f"u must have trailing size {self.nu}, got shape {u.shape}")
        try:
            shape = np.broadcast_shapes(q0.shape, u.shape[:-1])
        except ValueError:
            raise InvalidArgument(
                f"state and control arrays do not broadcast: shapes {q0.shape} and {u.shape[:-1]}"
            ) from None
        n = math.prod(shape)
        if n == 0:
            raise InvalidArgument("empty arrays: at least one step is needed")
        qf = np.broadcast_to(q0, shape).reshape(n)
        uf = np.broadcast_to(u, shape + (self.nu,)).reshape(n, self.nu)
        return shape, qf, uf

    def step_arrays(self, q0, u, threads: int = 1) -> StepResult:
        """Steps from states ``q0`` (shape (...)) with controls ``u`` (shape (..., nu)), one
        after another (``threads`` is accepted for the models' interface). Every input is
        checked before any step is taken."""
        threads_arg(threads)
        shape, qf, uf = self._rows(q0, u)
        for r in range(qf.size):
            try:
                self.stepper.check(qf[r], uf[r])
            except InvalidArgument as e:
                raise InvalidArgument(f"{e} (at index {r})") from None
        n = qf.size
        q1 = np.empty(n)
        out = np.empty((n, self.nout))
        mg = np.empty((n, self.ncon))
        fail = np.empty(n, dtype=np.int32)
        for r in range(n):
            q1[r], out[r], mg[r], fail[r] = self.stepper.step(qf[r], uf[r])
        return StepResult(
            state=q1.reshape(shape),
            outputs={k: out[:, i].reshape(shape) for i, k in enumerate(self.output_names)},
            margins={k: mg[:, i].reshape(shape) for i, k in enumerate(self.margin_names)},
            failure_code=fail.reshape(shape),
            state_names=self.next_state_names,
        )

    def step(self, q0, *controls) -> StepResult:
        """One or more steps with the controls given one by one (broadcast together)."""
        if len(controls) != self.nu:
            raise InvalidArgument(
                f"step takes the state and {self.nu} controls, got {len(controls)}"
            )
        arrays = np.broadcast_arrays(*[float_array_arg("u", c) for c in (q0,) + controls])
        return self.step_arrays(arrays[0], np.stack(arrays[1:], axis=-1))

    def control_bounds(self, q0, threads: int = 1):
        """(lo, hi) of the controls at states ``q0``, each of shape (..., nu), from the
        definition's bounds in Python."""
        threads_arg(threads)
        q0 = float_array_arg(self.state_names[0], q0)
        flat = q0.reshape(-1)
        if flat.size == 0:
            raise InvalidArgument("empty arrays: at least one state is needed")
        lo = np.empty((flat.size, self.nu))
        hi = np.empty((flat.size, self.nu))
        for r, q in enumerate(flat):
            lo[r], hi[r] = self.stepper.control_bounds(q)
        return lo.reshape(q0.shape + (self.nu,)), hi.reshape(q0.shape + (self.nu,))
