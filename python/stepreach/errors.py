"""Exceptions, and the one place where C status codes become them."""

from __future__ import annotations

from ._stepreach_ffi import ffi, lib


class StepreachError(Exception):
    """Base class of every error stepreach raises on its own."""


class InvalidArgument(StepreachError, ValueError):
    """An argument is outside its allowed range (the message names it and the range)."""


class SolverError(StepreachError, RuntimeError):
    """The integrator (CVODE) or the optimizer (NLopt) failed; the message has its code."""


class InternalError(StepreachError, RuntimeError):
    """A bug in stepreach: please report it with the message."""


_BY_STATUS = {
    lib.SR_EINVAL: InvalidArgument,
    lib.SR_ESOLVER: SolverError,
    lib.SR_EINTERNAL: InternalError,
}


def check(status: int, msg: str | None = None) -> None:
    """Raise the exception that matches a C status code (nothing for SR_OK). The message is
    the calling thread's sr_errmsg() unless given (a call made on another thread)."""
    if status == lib.SR_OK:
        return
    if msg is None:
        msg = ffi.string(lib.sr_errmsg()).decode("utf-8", "replace")
    if status == lib.SR_ENOMEM:
        raise MemoryError(msg)
    if status == lib.SR_EINTERRUPTED:
        raise KeyboardInterrupt(msg)
    raise _BY_STATUS.get(status, InternalError)(msg)


class InvalidFile(StepreachError, ValueError):
    """A file to load is not a valid stepreach file: the message names the field (or the
    part of the file) that is wrong and what was expected."""


def short_repr(v, limit: int = 60) -> str:
    """``repr(v)`` cut to ``limit`` characters, as error messages quote a value."""
    r = repr(v)
    return r if len(r) <= limit else r[: limit - 3] + "..."
