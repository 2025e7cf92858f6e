"""Step-map throughput, side by side in one run: the C/CVODE map (1 and 2 threads), the closed
form (numpy), and a scipy solve_ivp step map with events, each with its error against the
closed form. The ratios are the figures; absolute rates on a shared machine are not.

    python benchmarks/stepmap.py            # full sizes
    python benchmarks/stepmap.py --quick    # seconds, for the smoke test
    python benchmarks/stepmap.py --quick --json out.json   # the figures as JSON too

``main`` returns the figures: ``rows`` ({name: {rate [steps/s], err, vs_scipy}}),
``equal_accuracy`` ({scipy method: C rate / scipy rate at equal accuracy}), ``threads_2_over_1``
and ``closed_form_over_c``.
"""

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

import _figures
import stepreach
from stepreach import analytic


def triples(n, seed=0):
    rng = np.random.default_rng(seed)
    th0 = rng.uniform(0.05, 0.8, n)
    a = rng.uniform(0.05, np.arccos(2 / 3), n)
    x = analytic.step_length(a)
    p = rng.uniform(0, 1, n) * np.minimum(analytic.impulse_bound(th0, x), 2.0)
    keep = analytic.viable(th0, x, p)
    return th0[keep], x[keep], p[keep]


def _rhs(t, y):
    return [y[1], np.sin(y[0])]


def scipy_step(th0, x, p, rtol, method="DOP853"):
    """The same step map with scipy's solve_ivp and event location (rtol given, atol 1e-14)."""
    a = np.arcsin(x / 2)
    hs = lambda t, y: y[0] - a
    hs.terminal, hs.direction = True, 1
    s1 = solve_ivp(_rhs, (0, 1e3), [0.0, th0], method=method, events=hs, rtol=rtol, atol=1e-14)
    t_st, rm = s1.t_events[0][0], s1.y_events[0][0][1]
    rp = rm * np.cos(2 * a) + p * np.sin(2 * a)
    mid = lambda t, y: y[0]
    mid.terminal, mid.direction = True, 1
    back = lambda t, y: y[1]
    back.terminal, back.direction = True, -1
    s2 = solve_ivp(
        _rhs, (0, 1e3), [-a, rp], method=method, events=[mid, back], rtol=rtol, atol=1e-14
    )
    th1 = s2.y_events[0][0][1] if s2.t_events[0].size else 0.0
    return th1, t_st


def rate(fn, n, min_time):
    """Calls fn() until min_time has passed; returns evaluations per second."""
    calls, t0 = 0, time.perf_counter()
    while True:
        fn()
        calls += 1
        dt = time.perf_counter() - t0
        if dt >= min_time:
            return calls * n / dt


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke test)")
    _figures.add_json_option(ap)
    args = ap.parse_args(argv)
    n_c, n_sp, min_time = (400, 10, 0.05) if args.quick else (20000, 200, 1.0)
    th0, x, p = triples(int(n_c * 1.6))
    th0, x, p = th0[:n_c], x[:n_c], p[:n_c]
    exact1 = analytic.step_map(th0, x, p)
    exact_t = analytic.step_time(th0, analytic.step_angle(x))
    rows = {}

    def c_row(rtol, atol, threads):
        ip = stepreach.IP(rtol=rtol, atol=atol)
        r = ip.step(th0, x, p)
        err = max(np.abs(r.theta1 - exact1).max(), np.abs(r.t_st - exact_t).max())
        return rate(lambda: ip.step(th0, x, p, threads=threads), n_c, min_time), err

    for rtol, atol in ((1e-13, 1e-15), (1e-12, 1e-15), (1e-11, 1e-14), (1e-10, 1e-14)):
        for threads in (1, 2):
            rows[f"C/CVODE rtol {rtol:.0e}, {threads} thread(s)"] = c_row(rtol, atol, threads)
    cf = lambda: (analytic.step_map(th0, x, p), analytic.step_time(th0, analytic.step_angle(x)))
    rows["closed form (numpy, theta1 and t_st)"] = (rate(cf, n_c, min_time), 0.0)
    sp_rates = {}
    for method, n in (("DOP853", n_sp), ("RK45", max(n_sp // 4, 3))):
        args3 = list(zip(th0[:n], x[:n], p[:n]))
        t0 = time.perf_counter()
        sp = np.array([scipy_step(a, b, c, 1e-10, method) for a, b, c in args3])
        sp_rate = n / (time.perf_counter() - t0)
        sp_err = np.abs(sp - np.stack([exact1[:n], exact_t[:n]], 1)).max()
        rows[f"scipy solve_ivp {method}, events, rtol 1e-10"] = (sp_rate, sp_err)
        sp_rates[method] = (sp_rate, sp_err)
    base = sp_rates["DOP853"][0]
    print(
        f"step maps per second ({n_c} viable triples; scipy on {n_sp}); max error of theta1 "
        f"and t_st vs the closed form; rate relative to scipy DOP853"
    )
    for name, (r, e) in rows.items():
        print(f"  {name:46s} {r:12.0f} /s   err {e:.1e}   x{r / base:9.1f}")
    figs = dict(
        rows={k: dict(rate=r, err=e, vs_scipy=r / base) for k, (r, e) in rows.items()},
        equal_accuracy={},
    )
    for method, (sp_rate, sp_err) in sp_rates.items():
        # equal accuracy: the fastest 1-thread C setting at least as accurate as scipy
        ok = [
            (r, k)
            for k, (r, e) in rows.items()
            if k.startswith("C/") and "1 thread" in k and e <= sp_err
        ]
        r, k = max(ok) if ok else (rows["C/CVODE rtol 1e-13, 1 thread(s)"][0], "default")
        print(
            f"ratio at equal accuracy vs scipy {method} (err {sp_err:.1e}): {r / sp_rate:.0f}x "
            f"({k})"
        )
        figs["equal_accuracy"][method] = r / sp_rate
    c1 = rows["C/CVODE rtol 1e-13, 1 thread(s)"][0]
    figs["threads_2_over_1"] = rows["C/CVODE rtol 1e-13, 2 thread(s)"][0] / c1
    figs["closed_form_over_c"] = rows["closed form (numpy, theta1 and t_st)"][0] / c1
    print(
        f"ratios: 2 threads / 1 thread = {figs['threads_2_over_1']:.2f}; "
        f"closed form / C(default) = {figs['closed_form_over_c']:.0f}"
    )
    return _figures.finish(figs, args.json)


if __name__ == "__main__":
    main()
