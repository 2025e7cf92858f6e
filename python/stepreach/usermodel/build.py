"""Generated C compiled by cffi into a per-user cache, keyed by a hash of the definition, the
compiler and the stepreach, SymPy and code generator versions.

The cache is ``$STEPREACH_CACHE`` if set, else ``$XDG_CACHE_HOME/stepreach``, else
``~/.cache/stepreach``; each model is a directory named by its key, holding the generated
source, the compiled module and the layout (layout.json). A build happens in a temporary
directory next to it that is renamed into place when complete, so a directory of that name
is always a finished build: two processes building the same model at once both get a good
one (the second rename fails and that process uses the first's)."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import pathlib
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import threading

import sympy as sp

from .codegen import CODEGEN_VERSION, cdef, source
from .definition import Definition
from .errors import BuildError
from .lower import lower

_loaded: dict = {}  # key -> (lib, ffi, layout, names) of this process
_lowered: dict = {}  # key -> the Lowered of a definition this process built or lowered
_lock = threading.Lock()


def cache_root() -> pathlib.Path:
    """The cache directory (created when first needed)."""
    env = os.environ.get("STEPREACH_CACHE")
    if env:
        return pathlib.Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = pathlib.Path(xdg) if xdg else pathlib.Path.home() / ".cache"
    return base / "stepreach"


def _compiler() -> list:
    cc = sysconfig.get_config_var("CC") or "cc"
    return shlex.split(cc)


def compiler_id() -> str:
    """The C compiler's command and the first line of its --version (part of the key)."""
    cmd = _compiler()
    path = shutil.which(cmd[0])
    if path is None:
        raise BuildError(
            f"no C compiler: {cmd[0]!r} (sysconfig CC) is not on PATH; install one "
            f"(Debian: apt-get install gcc; or set CC) to build user models"
        )
    st = os.stat(path)
    return _compiler_version(tuple(cmd), path, st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=8)
def _compiler_version(cmd, path, mtime, size) -> str:
    """The compiler's identity (once per process for one compiler binary)."""
    try:
        r = subprocess.run(list(cmd) + ["--version"], capture_output=True, text=True, timeout=30)
        first = (r.stdout or r.stderr).splitlines()[0] if (r.stdout or r.stderr) else ""
    except (OSError, subprocess.SubprocessError) as e:
        raise BuildError(f"the C compiler {cmd[0]!r} does not run: {e}") from None
    return " ".join(cmd) + " | " + first


def _canon(v) -> str:
    """A text that determines the definition (SymPy's srepr for expressions)."""
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return (
            type(v).__name__
            + "("
            + ",".join(f"{f.name}={_canon(getattr(v, f.name))}" for f in dataclasses.fields(v))
            + ")"
        )
    if isinstance(v, dict):
        return "{" + ",".join(f"{_canon(k)}:{_canon(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_canon(x) for x in v) + "]"
    if isinstance(v, sp.MatrixBase):
        return "Matrix(" + _canon(v.tolist()) + ")"
    if isinstance(v, sp.Basic):
        return sp.srepr(v)
    return repr(v)


def cache_key(d: Definition) -> str:
    from .._stepreach_ffi import ffi, lib

    version = ffi.string(lib.sr_version()).decode()
    text = "\n".join(
        [
            _canon(d),
            f"stepreach {version}",
            f"codegen {CODEGEN_VERSION}",
            f"sympy {sp.__version__}",
            compiler_id(),
            f"python {sys.implementation.cache_tag} {sysconfig.get_platform()}",
        ]
    )
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _module_name(key: str) -> str:
    return f"_srum_{key}"


def _compile_into(tmp: pathlib.Path, key: str, d: Definition) -> None:
    import cffi

    low = lower(d)  # every check, before any C is written
    _lowered[key] = low
    src, names = source(low)
    mod = _module_name(key)
    ffi = cffi.FFI()
    ffi.cdef(cdef(names))
    ffi.set_source(mod, src, extra_compile_args=["-O2"])
    (tmp / "kernels.c").write_text(src)
    try:
        ffi.compile(tmpdir=str(tmp), verbose=False)
    except Exception as e:  # cffi's VerificationError, distutils/setuptools errors
        keep = cache_root() / f"failed-{key}"
        shutil.rmtree(keep, ignore_errors=True)
        shutil.copytree(tmp, keep)
        c_file = keep / f"{mod}.c"
        msg = _compiler_message(c_file)
        raise BuildError(
            f"compiling model {d.name!r} failed: {msg or e}\n(generated file: {c_file})"
        ) from None
    (tmp / "layout.json").write_text(json.dumps(dict(layout=low.layout, kernels=names, module=mod)))


def _compiler_message(c_file: pathlib.Path) -> str:
    """The compiler's own message for a generated file (compiled again, output captured)."""
    inc = sysconfig.get_paths()["include"]
    try:
        r = subprocess.run(
            _compiler() + ["-c", "-o", os.devnull, f"-I{inc}", str(c_file)],
            capture_output=True,
            text=True,
            timeout=120,
        )
    except (OSError, subprocess.SubprocessError) as e:
        return str(e)
    return (r.stderr or r.stdout).strip()


def lowered(d: Definition, key: str):
    """The lowered kernels of definition ``d`` of cache key ``key`` (kept from its build in
    this process, else lowered again), for the steps taken in Python (pystep.py)."""
    with _lock:
        if key not in _lowered:
            _lowered[key] = lower(d)
        return _lowered[key]


def build(d: Definition):
    """The compiled kernels of definition ``d``: from this process's memory, the cache, or a
    new build. Returns (lib, layout, kernel names, key)."""
    key = cache_key(d)
    with _lock:
        if key in _loaded:
            return _loaded[key]
        final = cache_root() / key
        if not (final / "layout.json").is_file():
            final.parent.mkdir(parents=True, exist_ok=True)
            tmp = pathlib.Path(tempfile.mkdtemp(prefix=f".build-{key}-", dir=final.parent))
            try:
                _compile_into(tmp, key, d)
                try:
                    os.rename(tmp, final)
                except OSError:  # another process was first: its build is complete
                    if not (final / "layout.json").is_file():
                        raise
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
        _loaded[key] = _load(final, key)
        return _loaded[key]


def _load(final: pathlib.Path, key: str):
    meta = json.loads((final / "layout.json").read_text())
    mod = meta["module"]
    suffixes = importlib.machinery.EXTENSION_SUFFIXES
    so = next((final / (mod + s) for s in suffixes if (final / (mod + s)).is_file()), None)
    if so is None:
        raise BuildError(
            f"the cache directory {final} has no compiled module {mod}; remove it to build again"
        )
    spec = importlib.util.spec_from_file_location(mod, so)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m, meta["layout"], meta["kernels"], key
