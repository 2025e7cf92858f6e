"""Files: atomic writes and careful reads.

Writes go to a temporary file in the target's folder, then a rename, so a reader (or an
interrupted run) sees the old file or the new one, never a torn one. A symlink is written
through (its target is replaced, atomically); anything that is not a regular file (a folder, a
device, a FIFO) is refused. SIGINT and SIGTERM during a write remove the temporary file; the
leftovers of a process killed with SIGKILL are removed by the next write to the same path.

Reads open regular files only (a folder, a device, a FIFO, a socket is refused before it is
opened, so that reading cannot block or run without end), check sizes against the file before
allocating and raise ``InvalidFile``.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import re
import signal
import socket
import stat
import tempfile
import threading
import zipfile

import numpy as np

from .errors import InvalidArgument, InvalidFile

# .tmp-<host hash>-<pid>-<random>-<name>: whose it is, so that a later write can tell a
# leftover of a dead process from a write in progress
_HOST = hashlib.sha1(socket.gethostname().encode()).hexdigest()[:8]
_TMP = re.compile(r"^\.tmp-([0-9a-f]{8})-(\d+)-[a-z0-9_]+-(.*)$")


def _kind(mode) -> str:
    for test, name in (
        (stat.S_ISDIR, "folder"),
        (stat.S_ISCHR, "character device"),
        (stat.S_ISBLK, "block device"),
        (stat.S_ISFIFO, "FIFO"),
        (stat.S_ISSOCK, "socket"),
    ):
        if test(mode):
            return name
    return "special file"


def resolve_target(path, name: str = "path") -> str:
    """The file a write to ``path`` replaces: symlinks followed (also a dangling one, to the
    file it names). InvalidArgument if that exists and is not a regular file,
    FileNotFoundError if its folder does not exist."""
    try:
        path = os.fspath(path)
    except TypeError:
        raise InvalidArgument(f"{name} must be a file name, got {path!r}") from None
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not path:
        raise InvalidArgument(f"{name} must be a file name, got ''")
    real = os.path.realpath(path)
    try:
        st = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise InvalidArgument(f"{name} {path!r} cannot be written: {e.strerror}") from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise InvalidArgument(
            f"{name} {path!r} is a {_kind(st.st_mode)}: stepreach writes "
            f"regular files only (give a new file name or a regular file)"
        )
    folder = os.path.dirname(real)
    if not os.path.isdir(folder):
        via = " (the symbolic link points into it)" if os.path.islink(path) else ""
        raise FileNotFoundError(
            errno.ENOENT,
            f"{name} {path!r} cannot be written: folder {folder!r} does not exist{via}",
            path,
        )
    return real


def check_writable(path, name: str = "path") -> str:
    """Check before a long computation that ``path`` can be written (see resolve_target; the
    folder must also allow creating a file there). Returns the resolved target."""
    try:
        real = resolve_target(path, name)
    except FileNotFoundError as e:
        raise InvalidArgument(e.strerror) from None
    _try_a_file(os.path.dirname(real), "-" + os.path.basename(real)[:100], name, path)
    return real


def _try_a_file(folder, suffix, name, path) -> None:
    """Create and remove a file in ``folder``, or InvalidArgument: ``name`` ``path`` cannot
    be written."""
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".tmp-{_HOST}-{os.getpid()}-", suffix=suffix)
    except OSError as e:
        raise InvalidArgument(
            f"{name} {os.fspath(path)!r} cannot be written: {e.strerror}"
        ) from None
    os.close(fd)
    os.unlink(tmp)


def check_folder(path, name: str = "folder") -> str:
    """Check that ``path`` is a folder stepreach can write files in, or can be made (its
    parent exists and is writable). Creates nothing."""
    p = os.path.abspath(os.fspath(path))
    probe = p
    while not os.path.exists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    if not os.path.isdir(probe):
        raise InvalidArgument(
            f"{name} {os.fspath(path)!r} cannot be made: {probe!r} is not a folder"
        )
    _try_a_file(probe, "-probe", name, path)
    return p


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OverflowError, OSError):
        return False
    return True


def remove_leftovers(real: str) -> list:
    """Remove temporary files that a killed process (of this machine) left next to ``real``
    while writing it. Returns the names removed."""
    folder, base = os.path.split(real)
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for n in names:
        m = _TMP.match(n)
        if not m or m.group(1) != _HOST or m.group(3) != base[:100]:
            continue
        pid = int(m.group(2))
        if pid == os.getpid() or _pid_alive(pid):
            continue
        try:
            os.unlink(os.path.join(folder, n))
            removed.append(n)
        except OSError:
            pass
    return removed


class _Terminated(BaseException):
    """SIGTERM arrived during a write (raised to run the clean-up, then the signal is
    delivered again with its default action)."""


@contextlib.contextmanager
def _sigterm_cleans_up():
    """While writing: SIGTERM raises _Terminated (if SIGTERM has its default action and this
    is the main thread; a handler of the program's own is left alone)."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    ):
        yield
        return
    fired = []

    def handler(signum, frame):
        if not fired:
            fired.append(signum)
            raise _Terminated()

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def atomic_write(path, writer) -> None:
    """Call ``writer(f)`` on a binary file object, then move the result to ``path`` (through a
    symlink to its target; a path that is not a regular file is refused)."""
    real = resolve_target(path)
    folder, base = os.path.split(real)
    remove_leftovers(real)
    try:
        mode = stat.S_IMODE(os.stat(real).st_mode)  # keep the mode of the file replaced
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    try:
        with _sigterm_cleans_up():
            fd, tmp = tempfile.mkstemp(
                dir=folder, prefix=f".tmp-{_HOST}-{os.getpid()}-", suffix="-" + base[:100]
            )
            try:
                os.chmod(tmp, mode)
                with os.fdopen(fd, "wb") as f:
                    writer(f)
                    f.flush()
                    os.fsync(f.fileno())
                os.replace(tmp, real)
            except BaseException:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
                raise
    except _Terminated:
        # cleaned up: now end the way SIGTERM ends a process
        os.kill(os.getpid(), signal.SIGTERM)
        raise SystemExit(128 + signal.SIGTERM)


# ---- reading ----
_CHUNK = 1 << 20


def open_regular(path):
    """``path`` opened for reading in binary, if it is a regular file (a symlink is followed);
    else InvalidFile naming it, before anything is opened. The file is opened without
    blocking (a FIFO put in its place after the check cannot block the open) and checked
    again on the open descriptor. A missing or unreadable file is an OSError."""
    p = os.fspath(path)
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    st = os.stat(p)
    _check_regular(p, st.st_mode)
    fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        _check_regular(p, os.fstat(fd).st_mode)
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def _check_regular(path: str, mode) -> None:
    if stat.S_ISREG(mode):
        return
    via = ""
    if os.path.islink(path):
        via = f" (a symbolic link to {os.path.realpath(path)!r})"
    raise InvalidFile(
        f"{path!r}{via} is a {_kind(mode)}, not a regular file: stepreach reads regular files only"
    )


def read_limited(f, max_bytes: int) -> bytes:
    """The bytes of the binary file ``f`` (from its start), refusing one larger than
    ``max_bytes``. Read in pieces of at most 1 MiB: one read of max_bytes + 1 would reserve
    that much memory up front, whatever the file's size (a 2-byte file failed with
    MemoryError under a 3 GB address-space limit)."""
    size = os.fstat(f.fileno()).st_size
    if size > max_bytes:
        raise InvalidFile(f"file is {size} bytes, more than max_bytes = {max_bytes}")
    f.seek(0)
    parts, n = [], 0
    while n <= max_bytes:  # the size can be wrong (a growing file): count
        b = f.read(min(_CHUNK, max_bytes + 1 - n))
        if not b:
            break
        parts.append(b)
        n += len(b)
    if n > max_bytes:
        raise InvalidFile(f"file is more than max_bytes = {max_bytes} bytes")
    return b"".join(parts)


_DEFLATE_MAX_RATIO = 1100  # deflate cannot expand more than ~1032:1


def read_npz_text(fh, key: str, max_bytes: int) -> str:
    """The text stored by ``np.savez[_compressed](f, key=np.array(text))`` in the binary file
    ``fh`` (left open): the archive must hold that one array, a 0-d unicode string. Sizes
    declared by the archive and the array header are checked against the file before
    anything is allocated, and the text is decompressed in bounded pieces."""
    member = key + ".npy"
    try:
        file_size = os.fstat(fh.fileno()).st_size
        if file_size > max_bytes:
            raise InvalidFile(f"file is {file_size} bytes, more than max_bytes = {max_bytes}")
        fh.seek(0)
        with zipfile.ZipFile(fh) as zf:
            infos = zf.infolist()
            names = [i.filename for i in infos]
            if names != [member]:
                raise InvalidFile(f"npz must hold exactly one array {key!r}, holds {names[:5]}")
            info = infos[0]
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                raise InvalidFile(
                    f"{key}: compression {info.compress_type} is not numpy's (stored or deflate)"
                )
            if info.compress_size > file_size:
                raise InvalidFile(
                    f"{key}: the archive declares {info.compress_size} compressed "
                    f"bytes, more than the file's {file_size}"
                )
            if info.file_size > max_bytes:
                raise InvalidFile(
                    f"{key}: {info.file_size} bytes declared, more than max_bytes = {max_bytes}"
                )
            if info.file_size > _DEFLATE_MAX_RATIO * info.compress_size + 4096:
                raise InvalidFile(
                    f"{key}: {info.file_size} bytes declared from "
                    f"{info.compress_size} compressed bytes (impossible)"
                )
            with zf.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
                elif version in ((2, 0), (3, 0)):
                    shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
                else:
                    raise InvalidFile(f"{key}: unknown npy version {version}")
                if dtype.kind != "U" or shape != () or dtype.itemsize == 0:
                    raise InvalidFile(
                        f"{key} must be one unicode string (a 0-d '<U' array), got "
                        f"dtype {dtype.str} and shape {shape}"
                    )
                nbytes = dtype.itemsize
                if nbytes > info.file_size:
                    raise InvalidFile(
                        f"{key}: the array header declares {nbytes} bytes, the "
                        f"archive holds {info.file_size}"
                    )
                codec = "utf-32-be" if dtype.byteorder == ">" else "utf-32-le"
                parts = []
                left = nbytes
                while left > 0:
                    buf = f.read(min(_CHUNK, left))
                    if not buf:
                        raise InvalidFile(
                            f"{key}: the data ends {left} bytes before the declared size"
                        )
                    if len(buf) % 4:
                        extra = f.read(4 - len(buf) % 4)
                        buf += extra
                    left -= len(buf)
                    text = buf.decode(codec)
                    if "\x00" in text:
                        raise InvalidFile(
                            f"{key}: the text holds NUL characters (not a stepreach file)"
                        )
                    parts.append(text)
                if f.read(1):
                    raise InvalidFile(f"{key}: more data than the array header declares")
            return "".join(parts)
    except InvalidFile:
        raise
    except UnicodeDecodeError:
        raise InvalidFile(f"{key}: not a valid unicode string") from None
    except MemoryError:
        raise
    except Exception as e:  # zipfile, zlib and npy-header errors of every kind (BadZipFile,
        # zlib.error, EOFError, SyntaxError from the header's literal, OSError on a bad offset)
        raise InvalidFile(f"not a valid npz archive: {type(e).__name__}: {e}") from None
