"""The results of a region computation: :class:`Regions` (with its provenance and files),
:class:`Convergence` (the step at which each region stopped changing) and :class:`Steps` (a
per-step sequence indexed by the step n = 1 .. K).

All quantities are non-dimensional (m = l = g = 1). Sets are unions of closed intervals,
stored as float arrays of shape (k, 2) with rows [lo, hi]. Every per-step result is indexed by
the step n: ``C[n]`` is C_n (``C[0]`` the target) and ``extended[name][n]`` the extended
region C-bar_n (n >= 1; C-bar_0 does not exist).
"""

from __future__ import annotations

import keyword
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, make_dataclass

import numpy as np

from .deprecation import deprecated
from .errors import InvalidArgument
from .models import Model


@dataclass(frozen=True)
class Convergence:
    """The first step n at which each region stopped changing beyond ``tol`` (None: not within
    the computed steps): ``C`` for C_n, and one field per control, named after it, for its
    extended region C-bar_n (the IP's: ``x_st`` and ``p``; the LIP's: ``X`` and ``T``).

    ``Convergence.of(("x_st", "p"), C=2, x_st=3, p=3)`` makes one; :meth:`as_dict` gives
    ``{"C": 2, "x_st": 3, "p": 3}`` (as saved in files) and :attr:`overall` the step from which
    on all of them are unchanged.
    """

    C: int | None

    @staticmethod
    def of(control_names, **steps) -> "Convergence":
        """A Convergence for the controls ``control_names`` with the steps given by name
        (``C`` and each control; each an int >= 0 or None)."""
        cls = _convergence_class(tuple(control_names))
        return cls(**steps)

    @property
    def control_names(self) -> tuple:
        """The controls whose extended regions have a field (in the model's order)."""
        return tuple(f.name for f in fields(self))[1:]

    def as_dict(self) -> dict:
        """``{"C": n, <control>: n, ...}`` in field order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def overall(self) -> int | None:
        """The first n with C_n and every extended region unchanged from then on (the largest
        of the fields), or None if one of them did not stop changing."""
        vals = list(self.as_dict().values())
        return None if any(v is None for v in vals) else max(int(v) for v in vals)

    def __reduce__(self):
        return (_make_convergence, (self.control_names, self.as_dict()))

    # a result's ``converged_at`` as the dict it is saved as, kept for one version
    def __getitem__(self, name):
        deprecated(
            "converged_at[name]",
            "converged_at.<name> (a Convergence) or converged_at.as_dict()[name]",
        )
        try:
            return self.as_dict()[name]
        except KeyError:
            raise KeyError(name) from None

    def keys(self):
        deprecated("converged_at.keys()", "converged_at.as_dict().keys()")
        return self.as_dict().keys()

    def values(self):
        deprecated("converged_at.values()", "converged_at.as_dict().values()")
        return self.as_dict().values()

    def items(self):
        deprecated("converged_at.items()", "converged_at.as_dict().items()")
        return self.as_dict().items()

    def __eq__(self, other):
        if isinstance(other, Convergence):
            return self.as_dict() == other.as_dict()
        if isinstance(other, Mapping):
            deprecated("comparing converged_at with a dict", "converged_at.as_dict() == {...}")
            return self.as_dict() == dict(other)
        return NotImplemented

    def __hash__(self):
        return hash(tuple(self.as_dict().items()))


_CONVERGENCE_CLASSES: dict = {}


def _convergence_class(names: tuple) -> type:
    """The Convergence subclass with the fields C, names[0], names[1], ... (one per control
    name tuple, made once)."""
    cls = _CONVERGENCE_CLASSES.get(names)
    if cls is None:
        why = control_names_problem(names)
        if why:
            raise InvalidArgument(f"control names {names!r}: {why}")
        cls = make_dataclass(
            "Convergence",
            [(n, "int | None") for n in names],
            bases=(Convergence,),
            frozen=True,
            eq=False,
            namespace={"__module__": __name__},
        )
        cls.__qualname__ = "Convergence"
        _CONVERGENCE_CLASSES[names] = cls
    return cls


def control_names_problem(names) -> str | None:
    """Why ``names`` cannot name the fields of a Convergence (None if they can)."""
    for n in names:
        if not isinstance(n, str) or not n.isidentifier() or keyword.iskeyword(n):
            return f"{n!r} is not a Python identifier"
        if n == "C" or n.startswith("_") or hasattr(Convergence, n):
            return f"{n!r} is reserved (C, names starting with _, Convergence's attributes)"
    if len(set(names)) != len(names):
        return "the names must differ"
    return None


def _make_convergence(names, steps):
    return Convergence.of(names, **steps)


class Steps:
    """Per-step results indexed by the step n = 1 .. ``nsteps``: ``steps[n]`` is the result of
    step n, ``steps[-1]`` the last one; ``steps[0]`` raises IndexError (there is no step 0:
    C_0 is the target). ``len(steps)`` is ``nsteps``; iterating yields steps 1 .. nsteps in
    order and :meth:`items` the pairs ``(n, steps[n])``. Read-only."""

    __slots__ = ("_items",)

    def __init__(self, items=()):
        self._items = tuple(items)

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, n):
        if isinstance(n, slice):
            raise TypeError("Steps are indexed by one step n; use [steps[n] for n in ...]")
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)):
            raise TypeError(f"a step must be an int, got {n!r}")
        K = len(self._items)
        if n == 0:
            raise IndexError(
                f"step 0 has no extended region: steps are n = 1 .. {K} "
                f"(C-bar_n lands in C_(n-1); C_0 is the target)"
            )
        if n > K or n < -K:
            raise IndexError(
                f"step {n} out of range: steps are n = 1 .. {K} (or -1 .. -{K} from the last)"
            )
        return self._items[n - 1] if n > 0 else self._items[n]

    def __iter__(self):
        return iter(self._items)

    def items(self):
        """The pairs ``(n, steps[n])`` for n = 1 .. nsteps."""
        return list(zip(range(1, len(self._items) + 1), self._items))

    def __eq__(self, other):
        if not isinstance(other, Steps):
            return NotImplemented
        return len(self) == len(other) and all(_same_sets(a, b) for a, b in zip(self, other))

    __hash__ = None

    def __repr__(self):
        return f"<Steps n = 1 .. {len(self._items)}>"


END_KINDS = ("witness", "bound", "target", "none")  # what an end of a set of states is


@dataclass(frozen=True, eq=False)
class Ends:
    """The ends of one set of states (a C_n or the kernel), for its k intervals.

    ``witness`` (k, 2, 1 + nu) floats: at each interval's lower end (``[:, 0]``), then at its
    upper end (``[:, 1]``), the state (the end itself) and the controls of a step the engine
    confirmed viable from that state and landing in C_(n-1) (the kernel's: in
    :attr:`SetEnds.kernel_previous`); NaN where the end has none. ``kind`` (k, 2) str, what
    each end is (:data:`END_KINDS`): "witness" (refined between grid states, its witness
    given), "bound" (the state interval's own bound, not refined), "target" (an end of the
    target C_0, given) or "none" (no witness kept: the end is not certified)."""

    witness: np.ndarray
    kind: np.ndarray

    def __eq__(self, other):
        if not isinstance(other, Ends):
            return NotImplemented
        return np.array_equal(self.witness, other.witness, equal_nan=True) and np.array_equal(
            self.kind, other.kind
        )

    __hash__ = None


@dataclass(frozen=True, eq=False)
class SetEnds:
    """The certificates of the ends of C_n and of the kernel (``Regions.set_ends``).

    ``C[n]``: the :class:`Ends` of C_n, n = 0 .. nsteps (C_0's are the target's: "target";
    an end of C_n that is an end of C_(n-1) keeps C_(n-1)'s witness, which lands in C_(n-2),
    within C_(n-1)); C_inf's are those of the last C_n. ``kernel``: the kernel's :class:`Ends`
    (None if the kernel was not computed), whose witnesses land in ``kernel_previous``, the
    kernel's previous iterate K_(k-1) ((m, 2) intervals; the kernel K_k = K_(k-1) n
    pre(K_(k-1)) lies in it, within tol of it once converged). Non-dimensional."""

    C: tuple
    kernel: Ends | None = None
    kernel_previous: np.ndarray | None = None

    def __post_init__(self):
        object.__setattr__(self, "C", tuple(self.C))

    def __eq__(self, other):
        if not isinstance(other, SetEnds):
            return NotImplemented
        kp = (self.kernel_previous is None) == (other.kernel_previous is None) and (
            self.kernel_previous is None
            or np.array_equal(self.kernel_previous, other.kernel_previous)
        )
        return self.C == other.C and self.kernel == other.kernel and kp

    __hash__ = None


def _same_sets(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return len(a) == len(b) and all(_same_sets(x, y) for x, y in zip(a, b))


@dataclass
class Regions:
    """Result of :func:`compute_regions`. Every per-step result is indexed by the step n.

    ``C[n]`` is C_n as an (k, 2) interval array (``C[0]`` the target, n = 0 .. ``nsteps``),
    ``C_inf`` the last C_n computed (C_inf itself when ``converged_at.C`` is not None),
    ``converged_at`` a :class:`Convergence`: the first n at which C_n and each extended region
    stopped changing (None if not within ``max_steps``). ``extended[name]`` is a
    :class:`Steps` of n = 1 .. ``nsteps``: ``extended[name][n][i]`` is C-bar_n for control
    ``name`` at grid state ``grid[i]``, the values of that control (an interval array) for
    which a viable step lands in C_(n-1); ``extended[name][0]`` raises IndexError.
    ``min_steps[i]``: fewest steps from
    ``grid[i]`` to the target (-1: not within the computed steps). ``kernel``: the viability
    kernel (intervals), ``kernel_iterations`` the iterations it took (None if not converged or
    not computed). ``stats``: step-map evaluations, endpoints decided (each end of a piece of an
    extended region or of a C_n boundary, once per stage that sets it), and of those the ones
    no step map confirmed.

    Provenance: ``model_spec`` (the model's ``spec``: its name and every constructor argument,
    see :meth:`rebuild_model`), ``options`` (the arguments of :func:`compute_regions` that
    shape the result: grid, max_steps, tol, state, scan, kernel, kernel_max_steps, path) and
    ``version`` (of stepreach). ``stepreach.compute_regions(r.rebuild_model(), r.target,
    **r.options)`` computes the result again. Results saved by stepreach 0.1 have
    ``model_spec`` None.

    Certificates: ``extended_ends[name][n][i]`` is a (k, 2, nu) array, for each of the k
    intervals of ``extended[name][n][i]``: the controls of a step from ``grid[i]`` that the
    engine confirmed viable and landing in C_(n-1) with control ``name`` at the interval's
    lower end (``[:, 0]``), then at its upper end (``[:, 1]``). :meth:`brackets` turns them
    into a bracket per end, :func:`stepreach.verify` re-checks them. Empty (``{}``) for a
    result made by hand or read from a file that has none. ``set_ends`` (a :class:`SetEnds`,
    or None without certificates) holds the same for every end of every C_n and of the
    kernel: the state at the end and the controls of the step confirmed from it, or what the
    end is where no witness is needed (the state interval's bound, the target's end).

    Made by hand, ``converged_at`` may be a dict ``{"C": n, <control>: n, ...}`` and each
    ``extended[name]`` a list of the steps 1 .. nsteps in order: both are converted.
    """

    model: str
    target: np.ndarray
    limits: dict
    tol: float
    grid: np.ndarray
    C: list
    C_inf: np.ndarray
    converged_at: Convergence
    extended: dict
    min_steps: np.ndarray
    kernel: np.ndarray
    kernel_iterations: int | None
    stats: dict = field(default_factory=dict)
    control_names: tuple = ("x_st", "p")
    model_spec: dict | None = None
    options: dict = field(default_factory=dict)
    version: str | None = None
    extended_ends: dict = field(default_factory=dict)
    set_ends: SetEnds | None = None

    def __post_init__(self):
        self.converged_at = self.converged_at  # converted now that control_names is set

    def __setattr__(self, key, value):
        if key in ("extended", "extended_ends"):
            value = {k: v if isinstance(v, Steps) else Steps(v) for k, v in dict(value).items()}
        elif (
            key == "converged_at"
            and not isinstance(value, Convergence)
            and "control_names" in self.__dict__
        ):
            value = Convergence.of(self.control_names, **dict(value))
        object.__setattr__(self, key, value)

    @property
    def nsteps(self) -> int:
        """Number of steps computed (C_0..C_nsteps)."""
        return len(self.C) - 1

    def rebuild_model(self) -> Model:
        """The model this result was computed with, made again from ``model_spec``."""
        if self.model_spec is None:
            raise InvalidArgument(
                "this result records no model_spec (saved by stepreach 0.1 "
                "or made by hand): its model cannot be rebuilt"
            )
        return Model.from_spec(self.model_spec)

    def recompute(self, threads: int = 1, progress: bool | None = None) -> "Regions":
        """Compute this result again from its provenance (the same model, target and options;
        the result does not depend on ``threads``)."""
        from .compute import compute_regions

        return compute_regions(
            self.rebuild_model(), self.target, threads=threads, progress=progress, **self.options
        )

    def brackets(self, threads: int = 1):
        """The bracket of every end of every extended region, C_n and kernel (``set_ends``),
        both steps taken by the model
        (:func:`stepreach.certificates.brackets`); InvalidArgument if the result carries no
        certificates."""
        from .certificates import brackets

        return brackets(self, threads=threads)

    # ---- save / load (the file format: stepreach.fileformat) ----
    def to_json_dict(self) -> dict:
        """The JSON document :meth:`save` writes. Valid JSON only: +inf is written as null
        (limits, model_spec), nothing is NaN. ``C`` lists C_0 .. C_K, ``converged_at`` is
        ``{"C": n, <control>: n}`` and ``extended.<control>`` lists the steps 1 .. K (its first
        entry is step 1), each a list over the grid states of interval lists."""
        from . import fileformat

        return fileformat.to_document(self)

    @classmethod
    def from_json_dict(cls, d) -> "Regions":
        """A result from the document :meth:`to_json_dict` gives. Every field is checked, and
        the fields against each other (the limits and controls against the model the
        ``model_spec`` makes, every set against the state interval and the control box):
        :class:`~stepreach.errors.InvalidFile` (a ValueError) names the first one that is
        missing, wrong or inconsistent."""
        from . import fileformat

        return fileformat.from_document(cls, d)

    def save(self, path) -> None:
        """Write to ``path`` atomically (temporary file, then rename): a name ending in
        ``.json`` as JSON, in ``.npz`` as a numpy archive holding the same JSON document (either
        case); other names are refused. A symlink is written through to its target; a path that
        is not a regular file (a folder, a device) is refused."""
        from . import fileformat

        fileformat.save(self, path)

    @classmethod
    def load(cls, path, max_bytes: int | None = None) -> "Regions":
        """Read a file written by :meth:`save`: a name ending in ``.npz`` must be a numpy
        archive, any other a JSON document (or an archive: told apart by content). Only a
        regular file is read (a folder, a device, a FIFO is refused before it is opened). A
        file that is not a valid result raises :class:`~stepreach.errors.InvalidFile` (a
        ValueError) naming what is wrong; sizes are checked against the file before anything
        large is allocated, and files over ``max_bytes`` (of file or JSON text; default
        :data:`stepreach.fileformat.MAX_BYTES`, 256 MiB) are refused."""
        from . import fileformat

        return fileformat.load(cls, path, max_bytes)
