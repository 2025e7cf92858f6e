"""C source of a lowered model: one function per kernel (stepreach.h, "models from generated
kernels"), common subexpressions shared by sympy.cse, printed by SymPy's C99 printer. The
source includes only <math.h>."""

from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter

from .lower import Lowered

# bump when the generated code changes for the same definition (part of the cache key)
CODEGEN_VERSION = "1"

SIGNATURE = (
    "void {name}(double t, const double *y, const double *p, const double *w, "
    "double *v, double *out, double *mg)"
)

_SOLVE = """
/* a[n] = M^-1 F by Gaussian elimination with partial pivoting (M, F overwritten) */
static void sr_solve(int n, double *M, double *F, double *a) {
  for (int c = 0; c < n; ++c) {
    int piv = c;
    for (int r = c + 1; r < n; ++r)
      if (fabs(M[r * n + c]) > fabs(M[piv * n + c])) piv = r;
    if (piv != c) {
      for (int j = 0; j < n; ++j) {
        double s = M[c * n + j]; M[c * n + j] = M[piv * n + j]; M[piv * n + j] = s;
      }
      double s = F[c]; F[c] = F[piv]; F[piv] = s;
    }
    for (int r = c + 1; r < n; ++r) {
      double f = M[r * n + c] / M[c * n + c];
      for (int j = c; j < n; ++j) M[r * n + j] -= f * M[c * n + j];
      F[r] -= f * F[c];
    }
  }
  for (int r = n - 1; r >= 0; --r) {
    double s = F[r];
    for (int j = r + 1; j < n; ++j) s -= M[r * n + j] * a[j];
    a[r] = s / M[r * n + r];
  }
}
"""


class _Printer(C99CodePrinter):
    """C99 with the kernel's symbols (y[i], p[i], w[i], a[i]) printed as they are named."""

    def _print_Symbol(self, expr):
        return expr.name


def _block(assign, printer, prefix="c"):
    """C statements for [(target, expr)] with common subexpressions as local doubles."""
    exprs = [e for _, e in assign]
    subs, red = sp.cse(exprs, symbols=sp.numbered_symbols(prefix), order="none")
    lines = [f"  const double {s} = {printer.doprint(e)};" for s, e in subs]
    lines += [f"  {tgt} = {printer.doprint(e)};" for (tgt, _), e in zip(assign, red)]
    return lines


def source(low: Lowered) -> tuple[str, list[str]]:
    """(C source, kernel names in the wrapper's order, "" for a missing kernel)."""
    pr = _Printer()
    parts = [
        "#include <math.h>",
        "",
        _SOLVE
        if any(k is not None and k.solve and len(k.solve[1]) > 1 for k in low.kernels)
        else "",
    ]
    names = []
    for k in low.kernels:
        if k is None:
            names.append("")
            continue
        names.append(k.name)
        body = ["  (void)t; (void)y; (void)p; (void)w; (void)v; (void)out; (void)mg;"]
        if k.solve is not None:
            M, F = k.solve
            n = len(F)
            flat = [(f"sr_M[{i * n + j}]", M[i][j]) for i in range(n) for j in range(n)]
            flat += [(f"sr_F[{i}]", F[i]) for i in range(n)]
            body.append(f"  double sr_M[{n * n}], sr_F[{n}], a[{n}];")
            if n == 1:  # one coordinate: a = F / M
                body += ["  {"] + ["  " + s for s in _block(flat, pr, "m")] + ["  }"]
                body.append("  a[0] = sr_F[0] / sr_M[0];")
            else:
                body += ["  {"] + ["  " + s for s in _block(flat, pr, "m")] + ["  }"]
                body.append(f"  sr_solve({n}, sr_M, sr_F, a);")
        if k.assign:
            body += _block(k.assign, pr)
        parts.append(SIGNATURE.format(name=k.name) + " {\n" + "\n".join(body) + "\n}\n")
    return "\n".join(parts), names


def cdef(names) -> str:
    """The cffi declarations of the kernels."""
    return "\n".join(SIGNATURE.format(name=n) + ";" for n in names if n)
