"""Atomic file writes: a temporary file in the same folder, then a rename, so a reader (or an
interrupted run) sees the old file or the new one, never a torn one."""

import os
import tempfile


def atomic_write(path, writer) -> None:
    """Call ``writer(f)`` on a binary file object, then move the result to ``path``."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=os.path.basename(path))
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as f:
            writer(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
