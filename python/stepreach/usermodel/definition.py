"""A walking model written in SymPy: its coordinates, parameters, controls, phases, events,
constraints and maps (docs/your-model.md).

All quantities are the user's; stepreach's built-in models are non-dimensional (m = l = g = 1)
and the examples keep that. The limit symbols :data:`p_max`, :data:`t_min`, :data:`x_min` and
:data:`x_max` stand for the model's actuation limits (the constructor's arguments, as for the
built-in models) and :data:`t` for the time since the phase began.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp
from sympy.physics.mechanics import dynamicsymbols

from ..models import FAILURE_NAMES

FAILURE_CODES = {n: i for i, n in enumerate(FAILURE_NAMES)}

t = dynamicsymbols._t
p_max, t_min, x_min, x_max = sp.symbols("p_max t_min x_min x_max", real=True)
LIMIT_SYMBOLS = (p_max, t_min, x_min, x_max)

__all__ = [
    "t",
    "p_max",
    "t_min",
    "x_min",
    "x_max",
    "Param",
    "State",
    "Control",
    "Margin",
    "Lagrangian",
    "MassMatrix",
    "ODE",
    "Event",
    "End",
    "Map",
    "Phase",
    "Definition",
]


@dataclass(frozen=True)
class Param:
    """A parameter: its symbol, default, unit and allowed range [lo, hi] (both ends included)."""

    symbol: sp.Symbol
    default: float
    range: tuple = (-1e300, 1e300)
    unit: str = ""


@dataclass(frozen=True)
class State:
    """The section state (one value): its symbol, the valid values [lo, hi], its unit and
    ``interval``, the state interval regions are computed on by default (default: range)."""

    symbol: sp.Symbol
    range: tuple
    unit: str = ""
    interval: tuple | None = None  # the default state interval of regions (default: range)


@dataclass(frozen=True)
class Control:
    """A control: its symbol; ``range``, the values a step accepts (outside: an error);
    ``bounds``, the (lo, hi) box the limits give at a state (expressions of the state, the
    parameters and the limit symbols); ``cap``, a finite bound of |control| for the region
    scan beyond which no step is viable (default: the range's larger end)."""

    symbol: sp.Symbol
    range: tuple
    bounds: tuple
    cap: float | None = None
    unit: str = ""


@dataclass(frozen=True)
class Margin:
    """A constraint margin (>= 0 iff it holds): its name, the failure it reports when it is the
    first one negative (a name of stepreach.FAILURE_NAMES), ``box`` if it only restates a
    control bound, ``landing`` if it holds iff the step reaches the section (sr_model.h)."""

    name: str
    failure: str
    box: bool = False
    landing: bool = False


@dataclass(frozen=True)
class Lagrangian:
    """Dynamics from a Lagrangian L(q, q', t) by sympy.physics.mechanics.LagrangesMethod;
    ``forces``: generalized forces, one per coordinate (default none)."""

    L: sp.Expr
    forces: tuple = ()


@dataclass(frozen=True)
class MassMatrix:
    """Dynamics M(q, q', t) q'' = F(q, q', t); M is solved in C at every evaluation."""

    M: object
    F: object


@dataclass(frozen=True)
class ODE:
    """A first-order ODE: dy/dt for the whole ODE state y (coordinates, then their rates)."""

    rhs: object


@dataclass(frozen=True)
class End:
    """Where a step ends: ``result`` (the next section state), and outputs and margins set
    there (dicts name -> expression)."""

    result: object
    outputs: dict = field(default_factory=dict)
    margins: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Event:
    """A root function ``expr`` of a phase crossed in ``direction`` (+1 rising, -1 falling, 0
    both). As a phase's ``end`` it ends the phase; in ``fails`` it ends the step with
    ``failure`` (a failure name), the step's end being ``finish`` (default: the phase's
    ``on_fail``)."""

    expr: object
    direction: int = 1
    failure: str | None = None
    finish: End | None = None


@dataclass(frozen=True)
class Map:
    """The map from the end of a phase to the start of the next: ``to`` (the next phase's ODE
    state, a list or a dict coordinate/rate -> expression), outputs and margins set there, and
    ``require``, a list of (expression, failure): the step goes on only where every
    expression is > 0, else it fails with the first failing one's failure."""

    to: object
    outputs: dict = field(default_factory=dict)
    margins: dict = field(default_factory=dict)
    require: tuple = ()


@dataclass(frozen=True)
class Phase:
    """A continuous phase: its dynamics, the ``end`` event, failure events ``fails``, path
    constraints ``path`` (margin name -> expression c, the margin is min c over the phase),
    ``map`` to the next phase (every phase but the last), ``finish`` (the last phase: the end
    of a step that reaches the section) and ``on_fail`` (the end of a step that fails in this
    phase: a failure event without a finish of its own, no end within the horizon, a map's
    ``require``) unless ``ends`` (failure name -> End) gives one for its failure."""

    dynamics: object
    end: Event
    fails: tuple = ()
    path: dict = field(default_factory=dict)
    map: Map | None = None
    finish: End | None = None
    on_fail: End | None = None
    ends: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Definition:
    """A model: its ``name``; ``coordinates`` (dynamicsymbols q; the ODE state is q then q')
    or ``states`` (dynamicsymbols, the ODE state itself, for ODE dynamics); the section
    ``state``; ``controls`` (one or two); ``params``; ``start`` (phase 0's ODE state from the
    section state: a list, or a dict coordinate/rate -> expression); ``static`` margins at
    the step's start (name -> expression of the state, controls, parameters and limits);
    ``margins`` (every margin in the order a step meets them: the first negative one names
    the failure); ``outputs`` (names); ``phases``. ``structured=True`` claims the region
    engine's structured path, which the definition's step must have (checked symbolically
    before building and on samples by every model made from it: usermodel.structure);
    ``config_min``, for a structured definition, the lowest configuration phase 1 starts at
    (default: found from the map)."""

    name: str
    state: State
    controls: tuple
    phases: tuple
    start: object
    coordinates: tuple = ()
    states: tuple = ()
    params: tuple = ()
    margins: tuple = ()
    outputs: tuple = ()
    static: dict = field(default_factory=dict)
    structured: bool = False
    config_min: float | None = None


def failure_code(name, where: str) -> int:
    """The failure code of a failure name, or DefinitionError naming ``where``."""
    from .errors import DefinitionError

    if name not in FAILURE_CODES or FAILURE_CODES[name] == 0:
        raise DefinitionError(
            f"{where}: failure must be one of "
            f"{', '.join(k for k in FAILURE_CODES if k != 'none')}, got {name!r}"
        )
    return FAILURE_CODES[name]
