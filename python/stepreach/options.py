"""The region options' defaults and ranges, read once from the C library's option table
(``sr_region_option_info``), for every Python layer that takes or checks them
(:func:`~stepreach.compute_regions`, :func:`~stepreach.controls`, the file format).

``OPTIONS[name]`` is an :class:`Option` for each field of the C options, by its C name:
``grid``, ``state_lo``, ``state_hi``, ``max_steps``, ``tol``, ``threads``, ``scan``, ``kernel``,
``kernel_max_steps``, ``path``. ``bounds(name)`` is its range (ints for integer options),
``default(name)`` its default. ``REGION_DEFAULTS`` are the defaults as compute_regions spells
them (``state`` a (lo, hi) pair, ``scan`` a pair, ``kernel`` a bool, ``path`` a name of
``PATHS``). ``MAX_SCAN_CELLS``: grid * scan[0] * scan[1] at most (the same limit holds for
the states of one controls call times its scan samples per state); ``MAX_CONTROL_STATES_PER_CALL``:
states of one C controls call. All quantities are non-dimensional (m = l = g = 1).
"""

from __future__ import annotations

import types
from dataclasses import dataclass

from ._stepreach_ffi import ffi, lib

KINDS = {lib.SR_OPTION_INT: "int", lib.SR_OPTION_DOUBLE: "float", lib.SR_OPTION_BOOL: "bool"}

# the values of the path option, by their Python names (index = the C value)
PATHS = ("auto", "generic")


@dataclass(frozen=True)
class Option:
    """One row of the C option table. ``kind``: "int", "float" or "bool"; ``count``: values
    the field holds (2 for scan); ``lo``, ``hi``: the allowed range, both ends included."""

    name: str
    kind: str
    count: int
    default: int | float | bool
    lo: int | float
    hi: int | float
    doc: str


def _read_table() -> dict:
    rows = {}
    info = ffi.new("sr_option_info *")
    for i in range(lib.sr_region_option_count()):
        if lib.sr_region_option_info(i, info) != lib.SR_OK:  # pragma: no cover (a C bug)
            raise RuntimeError(ffi.string(lib.sr_errmsg()).decode())
        kind = KINDS[info.kind]
        num = float if kind == "float" else int
        d = num(info.default_value)
        rows[ffi.string(info.name).decode()] = Option(
            name=ffi.string(info.name).decode(),
            kind=kind,
            count=int(info.count),
            default=bool(d) if kind == "bool" else d,
            lo=num(info.lo),
            hi=num(info.hi),
            doc=ffi.string(info.doc).decode(),
        )
    return rows


OPTIONS = types.MappingProxyType(_read_table())
MAX_SCAN_CELLS = int(lib.SR_MAX_SCAN_CELLS)
MAX_CONTROL_STATES_PER_CALL = int(lib.SR_MAX_CONTROL_STATES)


def bounds(name: str) -> tuple:
    """(lo, hi) of option ``name`` (KeyError for a name the table does not have)."""
    o = OPTIONS[name]
    return o.lo, o.hi


def default(name: str):
    """The default of option ``name`` (one value; both of scan's are the same)."""
    return OPTIONS[name].default


REGION_DEFAULTS = types.MappingProxyType(
    {
        "grid": default("grid"),
        "max_steps": default("max_steps"),
        "tol": default("tol"),
        "threads": default("threads"),
        "state": (default("state_lo"), default("state_hi")),
        "scan": (default("scan"),) * OPTIONS["scan"].count,
        "kernel": default("kernel"),
        "kernel_max_steps": default("kernel_max_steps"),
        "path": PATHS[default("path")],
    }
)
