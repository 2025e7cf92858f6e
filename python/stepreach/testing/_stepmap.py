"""A user's step map against the model's numeric one (``Model.step``), point by point."""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field

import numpy as np

from .. import InvalidArgument, Model
from . import _record
from ._strategies import draw_points, is_strategy

NONVIABLE = ("report", "fail", "compare")


class StepMapMismatch(AssertionError):
    """A user's step map differs from the numeric one; ``report`` is the
    :class:`StepMapReport` (the message is its table)."""

    def __init__(self, report: "StepMapReport"):
        super().__init__(report.format())
        self.report = report


@dataclass(frozen=True)
class StepMapRow:
    """One point of a step-map comparison.

    ``state`` and ``controls``: the point (tuples, in the order of ``model.state_names`` and
    ``model.control_names``); ``claimed`` and ``numeric``: {quantity: value} of the user's map
    and of ``Model.step`` (the next state under the model's ``next_state_names``, then the
    outputs the user's map returned); ``quantity``: the one with the largest difference,
    ``difference`` its absolute difference (nan if not compared) and ``allowed`` atol + rtol
    |numeric|. ``kind``: "compared" (both give a step), "no claim" (the numeric step is viable,
    the user's map gives no next state), "nonviable" (the user's map gives a next state, the
    numeric step violates a constraint), "both fail", or "borderline" (the two disagree on
    viability at a point whose deciding margin is within ``margin_tol`` of 0). ``failure``: the
    numeric step's first violated constraint ("none" if viable); ``margin_name``/``margin``:
    its deciding margin (the violated one, else the smallest non-zero one: a margin exactly 0
    is a control on a bound of its box); ``margins``: all of them.
    ``ok``: False iff this point fails the assertion."""

    state: tuple
    controls: tuple
    claimed: dict
    numeric: dict
    quantity: str
    difference: float
    allowed: float
    kind: str
    failure: str
    margin_name: str
    margin: float
    margins: dict = field(repr=False)
    ok: bool = True


@dataclass(frozen=True)
class StepMapReport:
    """The result of :func:`step_map_differences`: every point as a :class:`StepMapRow`,
    the failing ones first (largest difference first), then the others (likewise).

    ``compared``: points where both maps give a step and the values were compared;
    ``worst``: the largest difference among them (nan if none); ``nonviable``: points where
    the user's map claims a step that the numeric step refuses."""

    model: str
    fn: str
    names: tuple
    rows: list
    compared: int
    worst: float
    atol: float
    rtol: float
    nonviable_mode: str

    @property
    def failures(self) -> list:
        """The rows that fail the assertion."""
        return [r for r in self.rows if not r.ok]

    @property
    def nonviable(self) -> list:
        """The rows where the user's map claims a step the numeric step refuses."""
        return [r for r in self.rows if r.kind == "nonviable"]

    @property
    def ok(self) -> bool:
        return not self.failures

    def format(self, max_rows: int = 10) -> str:
        """The report as text: a summary line, then a table of the worst points (failing
        ones, else the largest differences), at most ``max_rows`` rows."""
        bad = self.failures
        head = (
            f"step map {self.fn} against {self.model}: {len(bad)} of {len(self.rows)} "
            f"points off (atol {self.atol:.3g}, rtol {self.rtol:.3g}); {self.compared} "
            f"compared, worst |difference| {_g(self.worst)}"
        )
        nv = self.nonviable
        lines = [head]
        if nv:
            how = {
                "report": "not compared",
                "fail": "each one fails",
                "compare": "compared as both maps' values",
            }[self.nonviable_mode]
            lines.append(
                f"{len(nv)} points where {self.fn} gives a next state but the numeric "
                f"step violates a constraint (nonviable={self.nonviable_mode!r}: {how})"
            )
        shown = (bad or [r for r in self.rows if r.kind == "compared"])[:max_rows]
        if shown:
            lines.append("worst points:" if bad else "largest differences (all within tolerance):")
            lines.append(_table(self.names, shown))
        if shown:
            first = shown[0]
            lines.append(
                "margins of the numeric step at the first point: "
                + ", ".join(f"{k} = {v:.3g}" for k, v in first.margins.items())
            )
        more = len(bad) - len(shown)
        if bad and more > 0:
            lines.append(f"... and {more} more failing points (report.failures holds them all)")
        return "\n".join(lines)


def _g(v) -> str:
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3g}"


def _table(names, rows) -> str:
    hdr = list(names) + ["quantity", "fn", "numeric", "|diff|", "allowed", "numeric step"]
    body = []
    for r in rows:
        step = ("viable" if r.failure == "none" else f"fails {r.failure}") + (
            f", {r.margin_name} = {r.margin:.3g}" if r.margin_name else ""
        )
        c, n = r.claimed.get(r.quantity, math.nan), r.numeric.get(r.quantity, math.nan)
        body.append(
            [repr(float(v)) for v in r.state + r.controls]
            + [
                r.quantity,
                f"{c:.12g}",
                f"{n:.12g}",
                _g(r.difference),
                f"{r.allowed:.3g}",
                f"{r.kind}: {step}",
            ]
        )
    w = [max(len(h), *(len(b[k]) for b in body)) for k, h in enumerate(hdr)]
    out = ["  " + "  ".join(h.ljust(w[k]) for k, h in enumerate(hdr))]
    out += ["  " + "  ".join(b[k].ljust(w[k]) for k in range(len(hdr))) for b in body]
    return "\n".join(out)


def _fn_name(fn) -> str:
    mod = getattr(fn, "__module__", None)
    name = getattr(fn, "__qualname__", None) or getattr(fn, "__name__", None) or repr(fn)
    return f"{mod}.{name}" if mod and mod != "__main__" else name


def _point_arrays(model: Model, points) -> list:
    """The points as one 1-D float array per state component and control (step's order)."""
    names = tuple(model.state_names) + tuple(model.control_names)
    if isinstance(points, dict):
        missing = [k for k in names if k not in points]
        unknown = [k for k in points if k not in names]
        if missing or unknown:
            raise InvalidArgument(
                f"points must have the keys {list(names)} (the model's state "
                f"and control names), missing {missing}, unknown {unknown}"
            )
        arrays = [points[k] for k in names]
    elif isinstance(points, (list, tuple)) and len(points) == len(names):
        arrays = list(points)
    else:
        raise InvalidArgument(
            f"points must be a dict {{name: values}} or a sequence of "
            f"{len(names)} arrays in the order {list(names)}, got "
            f"{type(points).__name__}"
        )
    out = []
    for k, a in zip(names, arrays):
        kind = np.asarray(a).dtype.kind
        if kind not in "fiu":
            raise InvalidArgument(f"points[{k!r}] must be real numbers, got {a!r:.100}")
        out.append(np.asarray(a, dtype=float))
    try:
        out = np.broadcast_arrays(*out)
    except ValueError:
        raise InvalidArgument(
            f"points {list(names)} must broadcast to one shape, got shapes "
            f"{[np.shape(a) for a in out]}"
        ) from None
    out = [np.ascontiguousarray(a).ravel() for a in out]
    if out[0].size == 0:
        raise InvalidArgument("points: at least one point is needed")
    return out


def _claimed(model: Model, res, n: int, fn_name: str):
    """(next state (n, nq), {output: (n,)}, viable claim (n,) bool or None) from fn's result."""
    next_names = tuple(model.next_state_names)
    viable = None
    outputs = {}
    if isinstance(res, dict):
        if all(k in res for k in next_names):
            try:
                state = np.stack(
                    [np.broadcast_to(np.asarray(res[k], dtype=float), (n,)) for k in next_names],
                    axis=-1,
                )
            except (TypeError, ValueError):
                raise InvalidArgument(
                    f"{fn_name}: the next state {list(next_names)} must be "
                    f"numbers of shape ({n},) for {n} points, got shapes "
                    f"{[np.shape(res[k]) for k in next_names]}"
                ) from None
        elif "state" in res:
            state = res["state"]
        else:
            raise InvalidArgument(
                f"{fn_name} returned a dict without the next state: give "
                f"{' and '.join(map(repr, next_names))} (or 'state')"
            )
        outputs = {k: res[k] for k in model.output_names if k in res}
        viable = res.get("viable")
    elif isinstance(res, tuple) and len(res) == 2 and isinstance(res[1], dict):
        state, extra = res
        unknown = [k for k in extra if k not in model.output_names and k != "viable"]
        if unknown:
            raise InvalidArgument(
                f"{fn_name} returned outputs {unknown} that model "
                f"{model.name!r} does not have (its outputs: "
                f"{list(model.output_names)}, and 'viable')"
            )
        outputs = {k: v for k, v in extra.items() if k != "viable"}
        viable = extra.get("viable")
    else:
        state = res
    try:
        state = np.asarray(state, dtype=float)
        if model.nq == 1 and state.shape == (n, 1):
            state = state[:, 0]
        state = np.broadcast_to(state, (n,) if model.nq == 1 else (n, model.nq))
    except (TypeError, ValueError):
        raise InvalidArgument(
            f"{fn_name} must return the next state as numbers of shape "
            f"({n},){'' if model.nq == 1 else f' + ({model.nq},)'} for {n} "
            f"points, got {np.shape(state)}"
        ) from None
    state = state.reshape(n, model.nq)
    outs = {}
    for k, v in outputs.items():
        try:
            outs[k] = np.broadcast_to(np.asarray(v, dtype=float), (n,))
        except (TypeError, ValueError):
            raise InvalidArgument(
                f"{fn_name}: output {k!r} must be numbers of shape ({n},), got {np.shape(v)}"
            ) from None
    if viable is not None:
        viable = np.broadcast_to(np.asarray(viable, dtype=bool), (n,))
    return state, outs, viable


def step_map_differences(
    model: Model,
    fn,
    points=None,
    *,
    atol=None,
    rtol=0.0,
    nonviable: str = "report",
    margin_tol: float = 1e-12,
    examples: int = 100,
    seed: int = 0,
    threads: int = 1,
) -> StepMapReport:
    """Compare the step map ``fn`` with ``model.step`` at ``points``; returns a
    :class:`StepMapReport` (see :func:`assert_step_map_matches` for the arguments)."""
    if not isinstance(model, Model):
        raise InvalidArgument(f"model must be a stepreach model, got {type(model).__name__}")
    if not callable(fn):
        raise InvalidArgument(f"fn must be a callable (the step map), got {type(fn).__name__}")
    if nonviable not in NONVIABLE:
        raise InvalidArgument(f"nonviable must be one of {NONVIABLE}, got {nonviable!r}")
    atol = _record.default_tol() if atol is None else _record.check_tol("atol", atol)
    rtol = float(rtol)
    if not (rtol >= 0.0 and math.isfinite(rtol)):
        raise InvalidArgument(f"rtol must be >= 0 and finite, got {rtol!r}")
    margin_tol = float(margin_tol)
    if not margin_tol >= 0.0:
        raise InvalidArgument(f"margin_tol must be >= 0, got {margin_tol!r}")
    if points is None or is_strategy(points):
        points = draw_points(model, points, examples, seed)
    arrays = _point_arrays(model, points)
    n, nq = arrays[0].size, model.nq
    name = _fn_name(fn)
    q = np.stack(arrays[:nq], axis=-1)
    u = np.stack(arrays[nq:], axis=-1)
    r = model.step_arrays(q[:, 0] if nq == 1 else q, u, threads=threads)
    c_state, c_out, c_viable = _claimed(model, fn(*arrays), n, name)
    n_state = np.asarray(r.state, dtype=float).reshape(n, nq)
    quantities = list(model.next_state_names) + list(c_out)
    claimed_v = np.column_stack([c_state] + [c_out[k] for k in c_out])
    numeric_v = np.column_stack([n_state] + [np.asarray(r.outputs[k], float) for k in c_out])
    with np.errstate(invalid="ignore"):
        diff = np.abs(claimed_v - numeric_v)
    diff[np.isnan(diff)] = math.inf
    allowed = atol + rtol * np.abs(numeric_v)
    excess = diff / allowed

    claims = np.isfinite(c_state).all(axis=1)
    if c_viable is not None:
        claims &= c_viable
    viable = np.asarray(r.viable)
    margin_names = tuple(model.margin_names)
    M = np.column_stack([np.asarray(r.margins[k], float) for k in margin_names])
    # the deciding margin: the first violated one, else the smallest non-zero one (a margin
    # exactly 0 is a control on a bound of its box, as p = 0: no sign of a close call)
    neg = M < 0
    nonzero = np.where(M == 0.0, np.inf, M)
    smallest = np.where(
        np.isinf(nonzero).all(axis=1), np.argmin(M, axis=1), np.argmin(nonzero, axis=1)
    )
    first_neg = np.where(neg.any(axis=1), np.argmax(neg, axis=1), smallest)
    deciding = M[np.arange(n), first_neg]
    failure = np.asarray(r.failure)

    rows, compared, worst = [], 0, math.nan
    for i in range(n):
        if viable[i] and claims[i]:
            kind = "compared"
        elif viable[i]:
            kind = "no claim"
        elif claims[i]:
            kind = "nonviable"
        else:
            kind = "both fail"
        compare = kind == "compared" or (
            kind == "nonviable" and nonviable == "compare" and np.isfinite(numeric_v[i]).all()
        )
        if kind in ("no claim", "nonviable") and abs(deciding[i]) <= margin_tol:
            kind, compare = "borderline", False
        j = int(np.argmax(excess[i])) if compare else 0
        d = float(diff[i, j]) if compare else math.nan
        if compare:
            compared += 1
            worst = d if math.isnan(worst) else max(worst, d)
        ok = (
            (not compare or diff[i, j] <= allowed[i, j])
            and kind != "no claim"
            and not (kind == "nonviable" and nonviable == "fail")
        )
        rows.append(
            StepMapRow(
                state=tuple(float(a[i]) for a in arrays[:nq]),
                controls=tuple(float(a[i]) for a in arrays[nq:]),
                claimed={k: float(claimed_v[i, m]) for m, k in enumerate(quantities)},
                numeric={k: float(numeric_v[i, m]) for m, k in enumerate(quantities)},
                quantity=quantities[j],
                difference=d,
                allowed=float(allowed[i, j]),
                kind=kind,
                failure=str(failure[i]),
                margin_name=margin_names[first_neg[i]],
                margin=float(deciding[i]),
                margins={k: float(M[i, m]) for m, k in enumerate(margin_names)},
                ok=bool(ok),
            )
        )
    rows.sort(
        key=lambda row: (
            row.ok,
            -(
                row.difference
                if not math.isnan(row.difference)
                else (math.inf if not row.ok else -1.0)
            ),
        )
    )
    rep = StepMapReport(
        model=repr(model),
        fn=name,
        names=tuple(model.state_names) + tuple(model.control_names),
        rows=rows,
        compared=compared,
        worst=worst,
        atol=atol,
        rtol=rtol,
        nonviable_mode=nonviable,
    )
    _record.record(
        _record.CheckRecord("step_map", repr(model), name, n, compared, worst, len(rep.failures))
    )
    return rep


def assert_step_map_matches(
    model: Model, fn, points=None, *, max_rows: int = 10, **options
) -> StepMapReport:
    """Assert that the step map ``fn`` agrees with the model's numeric one, ``model.step``.

    ``fn`` is called once, as ``fn(*state, *controls)``: one 1-D float array per state
    component and per control, in the order of ``model.state_names`` then
    ``model.control_names`` (the arguments of ``model.step``; for the IP ``fn(theta0, x_st,
    p)``, for the LIP ``fn(v0, X, T)``), all of the same length (one entry per point). It
    returns the next state, as an array of that length (shape (n, nq) for nq > 1), NaN where
    the map gives no next state (the step does not reach the next section); or a tuple
    ``(next_state, {output: array})``; or a dict holding the next state under the model's
    ``next_state_names`` (``"theta1"``, ``"v1"``) or ``"state"``. Outputs named as the
    model's ``output_names`` (the IP's ``t_st``, ``t_2``, ...) are compared too, other keys of
    a dict are ignored; a ``"viable"`` entry (bool array) is the map's own claim of where it
    gives a step (``stepreach.analytic.lip_step`` returns one).

    ``points``: a dict ``{name: values}`` or a sequence of arrays in ``fn``'s argument order
    (broadcast together); a hypothesis strategy of such tuples (one point each, e.g.
    :func:`steps`); or None: ``examples`` points drawn from :func:`steps` (``model``'s
    default states, controls in its control box; hypothesis is needed, with ``seed`` the
    draws are the same in every run).

    A point where the numeric step is viable and ``fn`` gives a next state is compared:
    it fails if a quantity differs by more than ``atol + rtol |numeric|`` (``atol``: the
    default tolerance, :func:`default_tol`, if None). A point where the numeric step is
    viable but ``fn`` gives none fails. A point where ``fn`` gives a next state and the
    numeric step violates a constraint is, by ``nonviable``: "report" (not compared, listed
    in the report), "fail" (fails: ``fn`` is meant to apply the constraints), or "compare"
    (compared with the numeric step's continuous extension, where that is finite). Where the
    two disagree on viability at a point whose deciding margin (the violated one, else the
    smallest non-zero one) is within ``margin_tol`` of 0 (a constraint at its limit), the point
    is "borderline" and does not fail.

    The keyword arguments other than ``max_rows`` (the rows the table shows) are those of
    :func:`step_map_differences`.

    Raises :class:`StepMapMismatch` (an AssertionError) with a table of the worst points:
    state, controls, both results, the difference and the numeric step's failure and margin.
    Returns the :class:`StepMapReport` otherwise."""
    rep = step_map_differences(model, fn, points, **options)
    if not rep.ok:
        err = StepMapMismatch(rep)
        err.args = (rep.format(max_rows),)
        raise err
    return rep


# the signature help() shows: step_map_differences's, with max_rows
assert_step_map_matches.__signature__ = inspect.signature(step_map_differences).replace(
    parameters=[
        *inspect.signature(step_map_differences).parameters.values(),
        inspect.Parameter("max_rows", inspect.Parameter.KEYWORD_ONLY, default=10),
    ],
    return_annotation=StepMapReport,
)
