"""The one way stepreach warns about a name kept for one more version."""

from __future__ import annotations

import warnings


def deprecated(old: str, new: str, stacklevel: int = 3) -> None:
    """Warn (DeprecationWarning, the message starting "stepreach") that ``old`` is deprecated
    and will be removed in the next version, naming its replacement ``new``. ``stacklevel``
    as warnings.warn's, counted from the caller of this function (the default, 3, names the
    caller of the deprecated function or method)."""
    warnings.warn(
        f"stepreach: {old} is deprecated and will be removed in the next version; use {new}",
        DeprecationWarning,
        stacklevel=stacklevel,
    )
