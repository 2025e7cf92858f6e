"""A :class:`~stepreach.usermodel.definition.Definition` checked and lowered to kernels: lists
of assignments (target, expression) in the symbols of the generated C (y[i], a[i], p[i],
w[i], t), and the layout the C wrapper needs (names, ranges, event slots). Every check runs
before any C is generated; each error names the field that is wrong."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.physics.mechanics import LagrangesMethod

from ..models import FAILURE_NAMES
from .definition import (
    LIMIT_SYMBOLS,
    ODE,
    Definition,
    End,
    Event,
    Lagrangian,
    Map,
    MassMatrix,
    failure_code,
    t,
)
from .errors import DefinitionError
from .structure import claim

NFAIL = len(FAILURE_NAMES)
MAX_EVENTS = 16
# the limits at the test point (p_max finite: a margin p_max - p is then finite too)
TEST_LIMITS = (1.0, 0.1, 0.0, 2.0)
EV_END, EV_FAIL, EV_PATH = 1, 2, 3


@dataclass
class Kernel:
    """One generated function: ``name``, assignments [(target, expr)], and ``solve`` = (M, F)
    when it needs the accelerations a = M^-1 F first."""

    name: str
    assign: list
    solve: tuple | None = None


@dataclass
class Lowered:
    definition: Definition
    ny: int
    kernels: list  # Kernel or None, in the C wrapper's order
    layout: dict


def _matrix(v, where, shape=None):
    """v as a list of scalar expressions (or a list of lists for shape (n, n))."""
    if isinstance(v, sp.MatrixBase):
        rows = v.tolist()
        flat = [x for r in rows for x in r]
        if shape == "square":
            if v.rows != v.cols:
                raise DefinitionError(f"{where} must be square, got shape {v.shape}")
            return rows
        if v.rows != 1 and v.cols != 1:
            raise DefinitionError(f"{where} must be a vector, got shape {v.shape}")
        return flat
    if isinstance(v, (list, tuple)):
        if shape == "square":
            return [list(r) if isinstance(r, (list, tuple)) else [r] for r in v]
        return list(v)
    return [v]


def _scalar(v, where) -> sp.Expr:
    """v as one SymPy scalar, or DefinitionError naming ``where``."""
    if isinstance(v, (sp.MatrixBase, list, tuple, np.ndarray)) or (
        hasattr(v, "shape") and getattr(v, "shape", ()) not in ((), None)
    ):
        raise DefinitionError(f"{where} must be a scalar expression, got {type(v).__name__} {v!r}")
    try:
        e = sp.sympify(v)
    except (sp.SympifyError, TypeError):
        raise DefinitionError(f"{where} must be a SymPy expression, got {v!r}") from None
    if not isinstance(e, sp.Expr) or isinstance(
        e,
        (
            sp.core.relational.Relational,
            sp.logic.boolalg.BooleanFunction,
            sp.logic.boolalg.BooleanAtom,
        ),
    ):
        raise DefinitionError(f"{where} must be a scalar expression, got {e!r}")
    return e


class _Lowering:
    def __init__(self, d: Definition):
        self.d = d
        if not isinstance(d, Definition):
            raise DefinitionError(
                f"definition must be a stepreach.usermodel.Definition, got {type(d).__name__}"
            )
        if not isinstance(d.name, str) or not d.name.isidentifier():
            raise DefinitionError(f"name must be an identifier, got {d.name!r}")
        if not isinstance(d.controls, (list, tuple)) or not 1 <= len(d.controls) <= 2:
            n = len(d.controls) if isinstance(d.controls, (list, tuple)) else d.controls
            raise DefinitionError(f"controls: a model has 1 or 2 controls, got {n}")
        if bool(d.coordinates) == bool(d.states):
            raise DefinitionError(
                "give coordinates (the ODE state is q, then q') or states "
                "(the ODE state itself), not both or neither"
            )
        if not isinstance(d.phases, (list, tuple)) or not 1 <= len(d.phases) <= 4:
            raise DefinitionError(f"phases: 1 to 4 phases, got {d.phases!r}")
        self.q = list(d.coordinates)
        self.second_order = bool(self.q)
        yfun = self.q + [qi.diff(t) for qi in self.q] if self.q else list(d.states)
        self.ny = len(yfun)
        if self.ny > 16:
            raise DefinitionError(f"the ODE state has at most 16 values, got {self.ny}")
        self.n = len(self.q)
        self.Y = [sp.Symbol(f"y[{i}]") for i in range(self.ny)]
        self.A = [sp.Symbol(f"a[{i}]") for i in range(self.n)]
        self.P = [sp.Symbol(f"p[{i}]") for i in range(len(d.params))]
        nu = len(d.controls)
        self.W = [sp.Symbol(f"w[{i}]") for i in range(5 + nu)]
        rep = {}
        for i, qi in enumerate(self.q):
            rep[qi.diff(t, 2)] = self.A[i]
        for f, s in reversed(list(zip(yfun, self.Y))):  # rates before coordinates
            rep[f] = s
        self.rep_y = rep
        rep2 = dict(zip(LIMIT_SYMBOLS, self.W[:4]))
        rep2[d.state.symbol] = self.W[4]
        for i, c in enumerate(d.controls):
            rep2[c.symbol] = self.W[5 + i]
        for i, p in enumerate(d.params):
            rep2[p.symbol] = self.P[i]
        self.rep_s = rep2
        self.yfun = yfun
        names = [m.name for m in d.margins]
        if len(set(names)) != len(names):
            raise DefinitionError(f"margins: names must be unique, got {names}")
        self.margin = {m.name: i for i, m in enumerate(d.margins)}
        if len(set(d.outputs)) != len(d.outputs):
            raise DefinitionError(f"outputs: names must be unique, got {list(d.outputs)}")
        self.output = {o: i for i, o in enumerate(d.outputs)}

    # -- expressions --
    def expr(self, v, where, allow_y=True, allow_u=True, allow_a=False):
        e = _scalar(v, where).xreplace(self.rep_y).xreplace(self.rep_s)
        ok = set(self.P) | set(self.W[:5])
        if allow_u:
            ok |= set(self.W[5:])
        if allow_y:
            ok |= set(self.Y) | {t}
        if allow_a:
            ok |= set(self.A)
        bad = sorted((str(s) for s in e.free_symbols - ok))
        funcs = sorted(str(f) for f in e.atoms(sp.core.function.AppliedUndef))
        derivs = e.atoms(sp.Derivative)
        if bad or funcs or derivs:
            what = (bad + funcs + [str(x) for x in derivs])[0]
            allowed = (
                "the section state, the controls, the parameters and the limits"
                if not allow_y
                else "the coordinates and their rates, t, the section "
                "state, the controls, the parameters and the limits"
            )
            if not allow_u:
                allowed = "the section state, the parameters and the limits"
            raise DefinitionError(
                f"{where}: the symbol {what} is not declared (it may use {allowed})"
            )
        return e

    def margins(self, m: dict, where):
        return self._assignments("margin", "mg", self.margin, m, where)

    def outputs(self, o: dict, where):
        return self._assignments("output", "out", self.output, o, where)

    def _assignments(self, kind, array, index, values, where):
        """(C lvalue, expression) of each ``values`` entry, named as a declared ``kind``."""
        out = []
        for k, v in (values or {}).items():
            if k not in index:
                raise DefinitionError(
                    f"{where}: {kind} {k!r} is not declared in {kind}s "
                    f"({', '.join(index) or 'none'})"
                )
            out.append((f"{array}[{index[k]}]", self.expr(v, f"{where} {kind} {k!r}")))
        return out

    def ystate(self, v, where, **kw):
        """A full ODE state: a list of ny expressions or a dict coordinate/rate -> expr."""
        if isinstance(v, dict):
            missing = [str(f) for f in self.yfun if f not in v]
            extra = [str(k) for k in v if k not in self.yfun]
            if missing or extra:
                raise DefinitionError(
                    f"{where} must give every value of the ODE state "
                    f"({', '.join(map(str, self.yfun))}); missing "
                    f"{missing}, not of the state {extra}"
                )
            vals = [v[f] for f in self.yfun]
        else:
            vals = _matrix(v, where)
            if len(vals) != self.ny:
                raise DefinitionError(
                    f"{where} must have {self.ny} values (the ODE state "
                    f"{', '.join(map(str, self.yfun))}), got {len(vals)}"
                )
        return [self.expr(x, f"{where}[{i}]", **kw) for i, x in enumerate(vals)]

    # -- dynamics --
    def dynamics(self, dyn, where):
        """(ydot expressions, (M, F) or None) of a phase, in the generated C's symbols."""
        if isinstance(dyn, ODE):
            rhs = self.ystate(dyn.rhs, f"{where} dynamics ODE rhs")
            return rhs, None
        if not self.second_order:
            raise DefinitionError(
                f"{where} dynamics: a Lagrangian or mass matrix needs "
                f"coordinates (states are for ODE dynamics)"
            )
        if isinstance(dyn, Lagrangian):
            L = _scalar(dyn.L, f"{where} Lagrangian")
            lm = LagrangesMethod(L, self.q)
            lm.form_lagranges_equations()
            M = lm.mass_matrix.tolist()
            F = list(lm.forcing)
            if dyn.forces:
                Q = _matrix(dyn.forces, f"{where} Lagrangian forces")
                if len(Q) != self.n:
                    raise DefinitionError(
                        f"{where} Lagrangian forces must have {self.n} "
                        f"values (one per coordinate), got {len(Q)}"
                    )
                F = [f + q for f, q in zip(F, Q)]
        elif isinstance(dyn, MassMatrix):
            M = _matrix(dyn.M, f"{where} mass matrix M", shape="square")
            F = _matrix(dyn.F, f"{where} forces F")
            if len(M) != self.n or any(len(r) != self.n for r in M):
                raise DefinitionError(
                    f"{where} mass matrix M must be {self.n} x {self.n} "
                    f"(one row per coordinate), got {len(M)} rows of "
                    f"{[len(r) for r in M]}"
                )
            if len(F) != self.n:
                raise DefinitionError(f"{where} forces F must have {self.n} values, got {len(F)}")
        else:
            raise DefinitionError(
                f"{where} dynamics must be Lagrangian, MassMatrix or ODE, got {type(dyn).__name__}"
            )
        Ms = [
            [self.expr(x, f"{where} mass matrix M[{i}][{j}]") for j, x in enumerate(r)]
            for i, r in enumerate(M)
        ]
        Fs = [self.expr(x, f"{where} forces F[{i}]") for i, x in enumerate(F)]
        return self.Y[self.n :] + self.A, (Ms, Fs)

    def end(self, e: End, where):
        if not isinstance(e, End):
            raise DefinitionError(f"{where} must be an End, got {type(e).__name__}")
        return (
            [("v[0]", self.expr(e.result, f"{where} result"))]
            + self.outputs(e.outputs, where)
            + self.margins(e.margins, where)
        )

    def run(self) -> Lowered:
        d = self.d
        nu = len(d.controls)
        ks = []
        begin = [(f"v[{i}]", e) for i, e in enumerate(self.ystate(d.start, "start", allow_y=False))]
        begin += [(f, e) for f, e in self.margins(d.static, "static")]
        for f, e in begin:
            if e.free_symbols & (set(self.Y) | {t}):
                raise DefinitionError("start and static may not use the ODE state or t")
        ks.append(Kernel("k_begin", begin))
        info = []  # per phase, what the structured path's claim is checked on
        bounds = []
        for i, c in enumerate(d.controls):
            try:
                lo, hi = c.bounds
            except (TypeError, ValueError):
                raise DefinitionError(
                    f"controls[{i}].bounds must be a (lo, hi) pair, got {c.bounds!r}"
                ) from None
            bounds.append(
                (f"v[{i}]", self.expr(lo, f"controls[{i}].bounds lo", allow_y=False, allow_u=False))
            )
            bounds.append(
                (
                    f"v[{nu + i}]",
                    self.expr(hi, f"controls[{i}].bounds hi", allow_y=False, allow_u=False),
                )
            )
        ks.append(Kernel("k_bounds", bounds))
        nev, kinds, dirs, codes, mgs, mapfail = [], [], [], [], [], []
        for k, ph in enumerate(d.phases):
            where = f"phases[{k}]"
            last = k == len(d.phases) - 1
            ydot, solve = self.dynamics(ph.dynamics, where)
            mf = [x for r in solve[0] for x in r] + list(solve[1]) if solve else []
            info.append(dict(dynamics=list(ydot) + mf, ydot0=ydot[0], fails=[], path=[]))
            info[k].update(path_names=list(ph.path or {}), start=[e for _, e in begin[: self.ny]])
            ks.append(Kernel(f"k{k}_rhs", [(f"v[{i}]", e) for i, e in enumerate(ydot)], solve))
            slots = []  # (kind, dir, code, margin, expr)
            if not isinstance(ph.end, Event):
                raise DefinitionError(f"{where}.end must be an Event, got {ph.end!r}")
            slots.append(
                (
                    EV_END,
                    self._dir(ph.end.direction, f"{where}.end"),
                    0,
                    0,
                    self.expr(ph.end.expr, f"{where}.end"),
                )
            )
            info[k].update(end=slots[0][4], direction=slots[0][1])
            fin = {}
            for i, ev in enumerate(ph.fails):
                w = f"{where}.fails[{i}]"
                if not isinstance(ev, Event):
                    raise DefinitionError(f"{w} must be an Event, got {ev!r}")
                code = failure_code(ev.failure, w)
                slots.append((EV_FAIL, self._dir(ev.direction, w), code, 0, self.expr(ev.expr, w)))
                info[k]["fails"].append(slots[-1][4])
                if ev.finish is not None:
                    if code in fin:
                        raise DefinitionError(
                            f"{w}: two failure events of failure "
                            f"{ev.failure!r} with their own finish"
                        )
                    fin[code] = self.end(ev.finish, f"{w}.finish")
            for name, c in (ph.path or {}).items():
                w = f"{where}.path {name!r}"
                if name not in self.margin:
                    raise DefinitionError(f"{w}: margin {name!r} is not declared in margins")
                ce = self.expr(c, w)
                rate = sum((sp.diff(ce, y) * f for y, f in zip(self.Y, ydot)), sp.S(0))
                rate = rate + sp.diff(ce, t)
                mi = self.margin[name]
                slots.append((EV_PATH, 0, failure_code(d.margins[mi].failure, w), mi, ce))
                slots.append((0, 0, 0, 0, rate))
                info[k]["path"] += [ce, rate]
            if len(slots) > MAX_EVENTS:
                raise DefinitionError(
                    f"{where}: at most {MAX_EVENTS} root slots (a path "
                    f"constraint takes two), got {len(slots)}"
                )
            ks.append(
                Kernel(
                    f"k{k}_roots",
                    [(f"v[{i}]", s[4]) for i, s in enumerate(slots)],
                    solve if any(s[0] == 0 for s in slots) else None,
                )
            )
            pad = MAX_EVENTS - len(slots)
            nev.append(len(slots))
            kinds += [s[0] for s in slots] + [0] * pad
            dirs += [s[1] for s in slots] + [0] * pad
            codes += [s[2] for s in slots] + [0] * pad
            mgs += [s[3] for s in slots] + [0] * pad
            if last:
                if ph.map is not None:
                    raise DefinitionError(
                        f"{where}.map: the last phase has no map (its finish ends the step)"
                    )
                if ph.finish is None:
                    raise DefinitionError(
                        f"{where}.finish: the last phase needs a finish (the next section state)"
                    )
                ks.append(None)
                mapfail.append(0)
            else:
                if not isinstance(ph.map, Map):
                    raise DefinitionError(
                        f"{where}.map: every phase but the last needs a Map "
                        f"to the next phase, got {ph.map!r}"
                    )
                if ph.finish is not None:
                    raise DefinitionError(f"{where}.finish: only the last phase has a finish")
                m = ph.map
                to = self.ystate(m.to, f"{where}.map.to")
                info[k]["to0"] = to[0]
                pieces = []
                for i, r in enumerate(m.require or ()):
                    w = f"{where}.map.require[{i}]"
                    try:
                        rexpr, rfail = r
                    except (TypeError, ValueError):
                        raise DefinitionError(
                            f"{w} must be (expression, failure), got {r!r}"
                        ) from None
                    pieces.append((sp.S(-failure_code(rfail, w)), sp.Not(self.expr(rexpr, w) > 0)))
                req = sp.Piecewise(*pieces, (sp.S(1), True)) if pieces else sp.S(1)
                code = -int(pieces[0][0]) if pieces else 0
                body = [(f"v[{i}]", e) for i, e in enumerate(to)] + [(f"v[{self.ny}]", req)]
                body += self.outputs(m.outputs, f"{where}.map")
                body += self.margins(m.margins, f"{where}.map")
                ks.append(Kernel(f"k{k}_map", body))
                mapfail.append(code if code else 1)
            if ph.on_fail is None:
                raise DefinitionError(
                    f"{where}.on_fail: every phase needs on_fail, the end of "
                    f"a step that fails in it (e.g. End(result=0))"
                )
            for name, e in (ph.ends or {}).items():
                code = failure_code(name, f"{where}.ends")
                if code in fin:
                    raise DefinitionError(
                        f"{where}.ends: failure {name!r} has a finish already (its event's)"
                    )
                fin[code] = self.end(e, f"{where}.ends[{name!r}]")
            default = self.end(ph.on_fail, f"{where}.on_fail")
            ok = self.end(ph.finish, f"{where}.finish") if last else default
            if last:
                info[k].update(result=ok[0][1], finish_margins=list(ph.finish.margins or {}))
            for code in range(NFAIL):
                body = ok if code == 0 else fin.get(code, default)
                ks.append(Kernel(f"k{k}_fin{code}", body))
        layout = self._layout(nev, kinds, dirs, codes, mgs, mapfail)
        layout.update(structured=0, end_control=0, config_min=0.0)
        if d.structured is True:
            layout.update(claim(self, info))
        elif d.structured is not False:
            raise DefinitionError(f"structured must be True or False, got {d.structured!r}")
        low = Lowered(d, self.ny, ks, layout)
        self.test_point(low)
        return low

    def _dir(self, v, where):
        if v not in (-1, 0, 1):
            raise DefinitionError(f"{where}.direction must be -1, 0 or 1, got {v!r}")
        return int(v)

    def _layout(self, nev, kinds, dirs, codes, mgs, mapfail):
        d = self.d
        crange, caps = [], []
        for i, c in enumerate(d.controls):
            lo, hi = _pair(c.range, f"controls[{i}].range")
            crange += [lo, hi]
            cap = max(abs(lo), abs(hi)) if c.cap is None else float(c.cap)
            if not math.isfinite(cap):
                raise DefinitionError(
                    f"controls[{i}].cap must be finite (the region scan's "
                    f"bound of the control), got {c.cap!r}"
                )
            caps.append(cap)
        for i, p in enumerate(d.params):
            lo, hi = _pair(p.range, f"params[{i}].range")
            if not lo <= float(p.default) <= hi:
                raise DefinitionError(
                    f"params[{i}].default must be in [{lo:g}, {hi:g}], got {p.default!r}"
                )
        return dict(
            name=d.name,
            nu=len(d.controls),
            ny=self.ny,
            nphases=len(d.phases),
            state_name=d.state.symbol.name,
            control_names=[c.symbol.name for c in d.controls],
            output_names=list(d.outputs),
            margin_names=[m.name for m in d.margins],
            param_names=[p.symbol.name for p in d.params],
            margin_codes=[
                failure_code(m.failure, f"margins[{i}]") for i, m in enumerate(d.margins)
            ],
            margin_box=[int(bool(m.box)) for m in d.margins],
            margin_landing=[int(bool(m.landing)) for m in d.margins],
            state_range=list(_pair(d.state.range, "state.range")),
            control_range=crange,
            scan_cap=caps,
            param_default=[float(p.default) for p in d.params],
            param_lo=[float(p.range[0]) for p in d.params],
            param_hi=[float(p.range[1]) for p in d.params],
            nevents=nev,
            event_kind=kinds,
            event_direction=dirs,
            event_code=codes,
            event_margin=mgs,
            map_fail_code=mapfail,
        )

    # -- the test point --
    def test_point(self, low: Lowered):
        """Every kernel evaluated at a test point: the state in the middle of its range, the
        controls in the middle of theirs, the parameters at their defaults, the limits
        TEST_LIMITS, phase 0 from start and each next phase from the map, t = 0.1. A mass
        matrix singular there, or a value that is not finite, is an error naming it."""
        d = self.d
        lay = low.layout
        w = list(TEST_LIMITS) + [0.5 * sum(lay["state_range"])]
        w += [
            0.5 * (lay["control_range"][2 * i] + lay["control_range"][2 * i + 1])
            for i in range(len(d.controls))
        ]
        vals = {s: v for s, v in zip(self.W, w)}
        vals.update({s: float(p.default) for s, p in zip(self.P, d.params)})
        vals[t] = 0.1
        where_of = {"k_begin": "start/static", "k_bounds": "controls' bounds"}
        y = None
        for kern in low.kernels:
            if kern is None:
                continue
            ph = kern.name.split("_")[0][1:]
            where = where_of.get(kern.name, f"phases[{ph}] {kern.name.split('_', 1)[1]}")
            env = dict(vals)
            if y is not None:
                env.update(zip(self.Y, y))
            if kern.solve is not None:
                M, F = kern.solve
                Mn = np.array([[_num(x, env, f"{where}: mass matrix") for x in r] for r in M])
                Fn = np.array([_num(x, env, f"{where}: forces") for x in F])
                if not np.all(np.isfinite(Mn)) or abs(np.linalg.det(Mn)) < 1e-12 * max(
                    1.0, np.abs(Mn).max()
                ) ** len(Mn):
                    raise DefinitionError(
                        f"{where}: the mass matrix is singular (or not finite) "
                        f"at the test state y = {list(map(float, y))}: "
                        f"{Mn.tolist()}"
                    )
                env.update(zip(self.A, np.linalg.solve(Mn, Fn)))
            out = []
            for tgt, e in kern.assign:
                out.append(_num(e, env, f"{where} {_describe(tgt, lay)}"))
            if kern.name == "k_begin":
                y = out[: self.ny]
            elif kern.name.endswith("_map"):
                y = out[: self.ny]


def _describe(target, lay):
    kind, i = target[:-1].split("[")
    i = int(i)
    if kind == "mg":
        return f"margin {lay['margin_names'][i]!r}"
    if kind == "out":
        return f"output {lay['output_names'][i]!r}"
    return f"value {i}"


def _num(e, env, where) -> float:
    try:
        v = complex(sp.sympify(e.xreplace(env)).evalf())
    except (TypeError, ValueError, ZeroDivisionError):
        v = complex(math.nan)
    if v.imag != 0 or not math.isfinite(v.real):
        raise DefinitionError(f"{where} is not finite at the test point ({e} = {v})")
    return v.real


def _pair(v, where):
    try:
        lo, hi = (float(x) for x in v)
    except (TypeError, ValueError):
        raise DefinitionError(f"{where} must be a (lo, hi) pair of numbers, got {v!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise DefinitionError(f"{where} must be finite with lo < hi, got {v!r}")
    return lo, hi


def lower(d: Definition) -> Lowered:
    """The kernels and layout of a definition, after every check."""
    return _Lowering(d).run()
