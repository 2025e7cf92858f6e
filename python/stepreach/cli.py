"""The ``stepreach`` command line."""

from __future__ import annotations

import argparse
import sys

import numpy as np


def _demo(args) -> int:
    """Numeric (C, CVODE) next to closed-form step maps for a few states."""
    import stepreach
    from stepreach import analytic

    ip = stepreach.IP(p_max=args.p_max, t_min=args.t_min)
    th0 = np.array([0.1, 0.2, 0.3, 0.5, 0.7, 0.8])
    x = np.array([0.4, 0.5, 0.6, 0.7, 0.5, 0.3])
    p = np.array([0.05, 0.1, 0.1, 0.15, 0.1, 0.05])
    r = ip.step(th0, x, p)
    cf1 = analytic.step_map(th0, x, p)
    cft = analytic.step_time(th0, analytic.step_angle(x))
    print(f"stepreach {stepreach.__version__}: IP step map, numeric (CVODE) vs closed form (eq. 5)")
    print(f"limits: {ip.limits}")
    print(f"{'theta0':>7} {'x_st':>5} {'p':>5} | {'theta1 (C)':>16} {'theta1 (eq. 5)':>16} "
          f"{'|d|':>8} | {'t_st (C)':>14} {'|d t_st|':>8} | failure")
    for i in range(th0.size):
        d1 = abs(r.theta1[i] - cf1[i]) if r.viable[i] else float("nan")
        print(f"{th0[i]:7.3f} {x[i]:5.2f} {p[i]:5.2f} | {r.theta1[i]:16.12f} {cf1[i]:16.12f} "
              f"{d1:8.1e} | {r.t_st[i]:14.10f} {abs(r.t_st[i] - cft[i]):8.1e} | {r.failure[i]}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="stepreach", description="Step-to-step reachability of "
                                 "walking models (non-dimensional units, m = l = g = 1).")
    sub = ap.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="numeric vs closed-form IP step maps for a few states")
    d.add_argument("--p-max", type=float, default=float("inf"), help="push-off limit (default inf)")
    d.add_argument("--t-min", type=float, default=0.0, help="minimum step time (default 0)")
    d.set_defaults(func=_demo)
    args = ap.parse_args(argv)
    from .errors import StepreachError

    try:
        return args.func(args)
    except (StepreachError, ValueError) as e:
        print(f"stepreach: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
