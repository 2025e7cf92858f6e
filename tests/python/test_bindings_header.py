"""The cffi declarations come from csrc/stepreach.h itself (bindings/build_ffi.py): every
function and constant of the public header reaches the Python module, with the header's
values, and the header reader keeps what cffi needs and nothing it cannot parse."""

import importlib.util
import pathlib
import re

import pytest

from stepreach._stepreach_ffi import lib

ROOT = pathlib.Path(__file__).resolve().parents[2]
HEADER = (ROOT / "csrc" / "stepreach.h").read_text()


def _builder():
    spec = importlib.util.spec_from_file_location("build_ffi", ROOT / "bindings" / "build_ffi.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _no_comments(text):
    return re.sub(r"/\*.*?\*/", "", text, flags=re.S)


def test_every_function_of_the_header_is_bound():
    names = set(re.findall(r"^[A-Za-z_][\w\s\*]*?\b(sr_\w+)\s*\(", _no_comments(HEADER), re.M))
    assert {"sr_step", "sr_version", "sr_regions_compute", "sr_model_name_at"} <= names
    missing = sorted(n for n in names if not callable(getattr(lib, n, None)))
    assert not missing


def test_every_constant_has_the_header_value():
    defines = re.findall(
        r"^#define\s+(SR_\w+)\s+\(?([-+]?[0-9][0-9.eE+-]*)\)?", _no_comments(HEADER), re.M
    )
    assert len(defines) >= 15
    for name, value in defines:
        want = float(value) if re.search(r"[.eE]", value) else int(value)
        assert getattr(lib, name) == want, name
        assert type(getattr(lib, name)) is type(want), name


def test_header_reader():
    b = _builder()
    text = """/* a comment
#define HIDDEN 1 */
#ifndef GUARD_H
#define GUARD_H
#include <stddef.h>
#ifdef __cplusplus
extern "C" {
#endif
#define A_INT (-3)   /* an int */
#define A_HEX 0x1f
#define A_FLOAT (1e300)
int f(int x); // a line comment
#ifdef __cplusplus
}
#endif
#endif
"""
    cdef = b.cdef_from_header(text)
    lines = [s.strip() for s in cdef.splitlines() if s.strip()]
    assert lines == [
        "#define A_INT ...",
        "#define A_HEX ...",
        "static const double A_FLOAT;",
        "int f(int x);",
    ]
    with pytest.raises(ValueError, match="not an integer or floating constant"):
        b.cdef_from_header("#define MACRO(x) ((x) + 1)\n")
    with pytest.raises(ValueError, match="unbalanced"):
        b.cdef_from_header("#ifndef X\nint f(void);\n")
