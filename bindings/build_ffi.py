"""cffi API-mode builder for stepreach's C library.

CMake runs ``python -m cffi.gen_src exec-python bindings/build_ffi.py <out.c>`` and compiles the
generated source into ``stepreach._stepreach_ffi``; include paths and libraries come from CMake
(cffi.gen_src ignores them here). The declarations are csrc/stepreach.h itself, less what
cffi's parser does not take: preprocessor lines go, and each ``#define NAME value`` becomes
``#define NAME ...`` (an integer) or ``static const double NAME;`` (a floating value), whose
values the C compiler takes from the header when it builds the module.
"""

import pathlib
import re

import cffi

HEADER = pathlib.Path(__file__).resolve().parent.parent / "csrc" / "stepreach.h"

_DEFINE = re.compile(r"#\s*define\s+([A-Za-z_]\w*)(\([^)]*\))?\s*(.*)")
_FLOAT = re.compile(r"^\(?\s*[-+]?(\d+\.\d*|\.\d+|\d+)([eE][-+]?\d+)?\s*\)?$")
_INT = re.compile(r"^\(?\s*[-+]?(0[xX][0-9a-fA-F]+|\d+)[uUlL]*\s*\)?$")


def cdef_from_header(text: str) -> str:
    """The cdef of a C header: comments and preprocessor lines removed, C++ guards dropped,
    constant macros kept as cffi declares them. A macro that is neither an integer nor a
    floating constant is refused (cffi could not give it to Python)."""
    # comments out, line structure kept (a preprocessor line ends at its newline)
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group().count("\n"), text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    out, skip = [], []  # skip: one flag per open #if, 1 inside an __cplusplus block
    for line in text.splitlines():
        s = line.strip()
        if not s.startswith("#"):
            if not any(skip):
                out.append(line)
            continue
        directive = s[1:].split(None, 1)[0] if s[1:].strip() else ""
        if directive in ("if", "ifdef", "ifndef"):
            skip.append("__cplusplus" in s)
        elif directive == "endif":
            skip.pop()
        elif directive in ("else", "elif"):
            raise ValueError(f"{s!r}: #else/#elif is not supported in the public header")
        elif directive == "define" and not any(skip):
            m = _DEFINE.fullmatch(s)
            if m is None or m.group(2):
                raise ValueError(f"{s!r}: not an integer or floating constant")
            name, value = m.group(1), m.group(3).strip()
            if not value:
                continue  # a flag without a value, such as the include guard
            if _INT.match(value):
                out.append(f"#define {name} ...")
            elif _FLOAT.match(value):
                out.append(f"static const double {name};")
            else:
                raise ValueError(f"{s!r}: not an integer or floating constant")
        # #include and #pragma: nothing for cffi
    if skip:
        raise ValueError("unbalanced #if/#endif in the header")
    return "\n".join(out)


ffibuilder = cffi.FFI()
ffibuilder.cdef(cdef_from_header(HEADER.read_text()))
ffibuilder.set_source("stepreach._stepreach_ffi", '#include "stepreach.h"\n')

if __name__ == "__main__":
    raise SystemExit("run through CMake: python -m cffi.gen_src exec-python build_ffi.py out.c")
