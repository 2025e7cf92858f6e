"""Models from Python: a walking model written in SymPy (coordinates, parameters, phases with
their dynamics, events, constraints and maps), generated as C, compiled at run time into a
per-user cache and run by the C library as any built-in model (docs/your-model.md).

    from stepreach.usermodel import UserModel
    ip = UserModel(definition, p_max=0.25, t_min=0.5)

Needs SymPy (``pip install "stepreach[models]"``) and a C compiler.
"""

try:
    import sympy  # noqa: F401
except ImportError:  # pragma: no cover - the extra is not installed
    raise ImportError(
        "stepreach.usermodel needs SymPy: pip install 'stepreach[models]' (and a C "
        "compiler, e.g. apt-get install gcc)"
    ) from None

from .build import cache_root
from .definition import ODE, Control, Definition, End, Event, Lagrangian, MassMatrix
from .definition import Map, Margin, Param, Phase, State
from .definition import p_max, t, t_min, x_max, x_min
from .errors import BuildError, DefinitionError
from .model import UserModel, load, load_definition, model_from_spec

__all__ = [
    "Definition",
    "Phase",
    "Event",
    "End",
    "Map",
    "Margin",
    "Control",
    "State",
    "Param",
    "Lagrangian",
    "MassMatrix",
    "ODE",
    "t",
    "p_max",
    "t_min",
    "x_min",
    "x_max",
    "UserModel",
    "load",
    "load_definition",
    "model_from_spec",
    "cache_root",
    "BuildError",
    "DefinitionError",
]
