"""The numeric region engine: the paper's statements, invariants (nesting, kernel, minimum
steps), independence of the grid and of threads, and a closed loop through the step map."""

import math

import numpy as np
import pytest

import stepreach
from stepreach import InvalidArgument
from stepreach.intervals import measure

TOL = 1e-9


def contained(a, b, tol=TOL):
    """Every interval of a lies inside some interval of b (to tol)."""
    return all(any(lo >= c - tol and hi <= d + tol for c, d in b) for lo, hi in a)


def test_paper_statements_with_limits(limited):
    r = limited
    # C_2 = C_inf, C-bar_3 = C-bar_inf
    assert (r.converged_at.C, r.converged_at.x_st, r.converged_at.p) == (2, 3, 3)
    assert r.converged_at.overall == 3
    np.testing.assert_allclose(r.C[2], r.C_inf, atol=TOL)
    assert r.C_inf.shape == (1, 2) and r.C_inf[0, 0] < 1e-6
    assert 0.835 < r.C_inf[0, 1] < 0.85  # "only theta0 above about 0.84 cannot reach the target"
    assert 0.81 < r.C[1][0, 1] < 0.83  # largest 1-step controllable state about 0.82


def test_paper_statements_without_limits(free):
    r = free
    assert 0.81 < r.C[1][0, 1] < 0.83
    ratio = measure(r.C[2]) / measure(r.C[-1])
    # C_8 is within 1e-4 of C_inf = (0, 1): the upper boundary closes on 1 geometrically
    assert 1 - r.C[-1][0, 1] < 1e-4
    assert 0.94 < ratio < 0.96, ratio  # "C_2 is about 95 % of C_inf"


@pytest.mark.parametrize("which", ["limited", "free"])
def test_nesting(which, request):
    r = request.getfixturevalue(which)
    for n in range(1, r.nsteps + 1):
        assert contained(r.C[n - 1], r.C[n]), n
    for name in r.control_names:
        ext = r.extended[name]
        for n in range(2, r.nsteps + 1):
            for i in range(r.grid.size):
                assert contained(ext[n - 1][i], ext[n][i]), (name, n, i)


def test_kernel_contains_C_inf_and_min_steps(limited):
    r = limited
    assert r.kernel_iterations is not None
    assert contained(r.C_inf, r.kernel)
    for i, s in enumerate(r.grid):
        inside = [n for n in range(r.nsteps + 1) if any(a <= s <= b for a, b in r.C[n])]
        assert r.min_steps[i] == (inside[0] if inside else -1)
    assert set(np.unique(r.min_steps)) <= {-1, 1, 2}


def test_C_inf_does_not_depend_on_the_target(limited):
    ip = stepreach.IP(p_max=0.25, t_min=0.5)
    # with these limits no step lands above theta1 = 0.672 (checked by sampling the closed
    # form), so targets up to 0.6: the paper states the independence for targets that can be
    # reached at all
    for target in (0.15, 0.45, 0.6):
        r = stepreach.compute_regions(ip, target, grid=30, max_steps=8, threads=2, kernel=False)
        assert r.converged_at.C is not None
        np.testing.assert_allclose(r.C_inf, limited.C_inf, atol=1e-8)


def test_doubling_the_grid_moves_no_boundary():
    ip = stepreach.IP(p_max=0.25, t_min=0.5)
    a = stepreach.compute_regions(ip, 0.3, grid=25, max_steps=3, threads=2, kernel=False)
    b = stepreach.compute_regions(ip, 0.3, grid=49, max_steps=3, threads=2, kernel=False)
    assert a.nsteps == b.nsteps
    for n in range(a.nsteps + 1):
        assert a.C[n].shape == b.C[n].shape
        assert np.abs(a.C[n] - b.C[n]).max() <= TOL, n
    # extended regions at the shared grid states
    for name in a.control_names:
        for n in range(1, a.nsteps + 1):
            for i in range(a.grid.size):
                ea, eb = a.extended[name][n][i], b.extended[name][n][2 * i]
                assert ea.shape == eb.shape and (ea.size == 0 or np.abs(ea - eb).max() <= TOL)


def assert_identical(r1, r2):
    assert len(r1.C) == len(r2.C)
    assert all(np.array_equal(a, b) for a, b in zip(r1.C, r2.C))
    assert np.array_equal(r1.kernel, r2.kernel) and np.array_equal(r1.min_steps, r2.min_steps)
    assert r1.stats == r2.stats and r1.converged_at == r2.converged_at
    for name in r1.control_names:
        for s1, s2 in zip(r1.extended[name], r2.extended[name]):
            assert all(np.array_equal(a, b) for a, b in zip(s1, s2))


def test_threads_give_bitwise_identical_regions():
    ip = stepreach.IP(p_max=0.3, t_min=0.3)
    r1 = stepreach.compute_regions(ip, (0.25, 0.35), grid=16, max_steps=3, threads=1, scan=(12, 12))
    for threads in (2, 4, 1):  # and from run to run
        assert_identical(
            r1,
            stepreach.compute_regions(
                ip, (0.25, 0.35), grid=16, max_steps=3, threads=threads, scan=(12, 12)
            ),
        )


def test_models_from_python_threads():
    """Separate models and one shared model, used from several Python threads at once, give
    the serial results (a model is immutable; every call makes its own integrator memory)."""
    import threading

    kw = dict(grid=10, max_steps=2, scan=(10, 10), kernel=False)
    serial = stepreach.compute_regions(stepreach.IP(p_max=0.3), 0.3, **kw)
    shared = stepreach.IP(p_max=0.3)
    results, errors = [None] * 4, []

    def run(k):
        try:
            model = shared if k % 2 else stepreach.IP(p_max=0.3)
            results[k] = stepreach.compute_regions(model, 0.3, **kw)
        except BaseException as e:  # reported below
            errors.append(e)

    ts = [threading.Thread(target=run, args=(k,)) for k in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert not errors
    for r in results:
        assert_identical(serial, r)
    th0 = np.linspace(0.1, 0.8, 500)
    ref = shared.step(th0, 0.6, 0.1).theta1
    out = [None] * 3
    ts = [
        threading.Thread(target=lambda k=k: out.__setitem__(k, shared.step(th0, 0.6, 0.1).theta1))
        for k in range(3)
    ]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert all(np.array_equal(ref, o) for o in out)


def _pick(intervals):
    """The middle of the widest interval."""
    return np.array([iv[np.argmax(iv[:, 1] - iv[:, 0])].mean() for iv in intervals])


def test_closed_loop_reaches_the_target(limited):
    """From 1000 random states in C_2, controls taken from the extended regions make the
    numeric step map reach the target in two steps. The policy: aim at the inner 80 % of
    C_{n-1} when possible (the whole of it otherwise), take the middle of the step-length set,
    then the middle of the push-off set for that step length."""
    ip = stepreach.IP(p_max=0.25, t_min=0.5)
    lo, hi = limited.C[2][0]
    rng = np.random.default_rng(7)
    s = rng.uniform(lo + 1e-6, hi - 1e-6, 1000)
    for n in (2, 1):
        full = limited.C[n - 1]
        w = full[:, 1] - full[:, 0]
        inner = np.stack([full[:, 0] + 0.1 * w, full[:, 1] - 0.1 * w], 1)
        x = np.full(s.size, np.nan)
        p = np.full(s.size, np.nan)
        for target in (inner, full):
            todo = np.flatnonzero(np.isnan(p))
            if todo.size == 0:
                break
            xs = stepreach.controls(ip, s[todo], target, scan=12, threads=2)["x_st"]
            ok = np.array([iv.size > 0 for iv in xs])
            todo, xs = todo[ok], [iv for iv in xs if iv.size]
            if todo.size == 0:
                continue
            xt = _pick(xs)
            ps = stepreach.controls(ip, s[todo], target, fixed={"x_st": xt}, scan=12, threads=2)[
                "p"
            ]
            ok = np.array([iv.size > 0 for iv in ps])
            x[todo[ok]] = xt[ok]
            p[todo[ok]] = _pick([iv for iv in ps if iv.size])
        bad = s[np.isnan(p)]
        assert bad.size == 0, f"states in C_{n} without feasible controls: {bad[:5]}"
        step = ip.step(s, x, p, threads=2)
        assert step.viable.all()
        s = step.theta1
        inside = np.zeros(s.size, bool)
        for a, b in full:
            inside |= (s >= a - 1e-8) & (s <= b + 1e-8)
        assert inside.all(), n
    assert np.abs(s - 0.3).max() < 1e-8


def test_save_and_load_round_trip(limited, tmp_path):
    for name in ("r.json", "r.npz"):
        limited.save(tmp_path / name)
        back = stepreach.Regions.load(tmp_path / name)
        assert all(np.array_equal(a, b) for a, b in zip(back.C, limited.C))
        assert back.converged_at == limited.converged_at and back.limits == limited.limits
        assert np.array_equal(back.extended["p"][2][10], limited.extended["p"][2][10])
        assert back.extended == limited.extended  # every step, state and control
        assert np.array_equal(back.min_steps, limited.min_steps)
    assert not list(tmp_path.glob(".tmp-*"))


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(grid=1), "grid"),
        (dict(grid=10**9), "grid"),
        (dict(max_steps=0), "max_steps"),
        (dict(max_steps=10**7), "max_steps"),
        (dict(tol=0.0), "tol"),
        (dict(tol=math.nan), "tol"),
        (dict(threads=0), "threads"),
        (dict(scan=(2, 16)), "scan"),
        (dict(grid=10**6, scan=(100, 100)), "memory"),
        (dict(state=(1.0, 0.0)), "state_hi"),
    ],
)
def test_bad_region_arguments(kwargs, word):
    with pytest.raises(InvalidArgument, match=word):
        stepreach.compute_regions(stepreach.IP(), 0.3, **kwargs)


@pytest.mark.parametrize(
    "target, word",
    [
        (math.nan, "target"),
        ((0.5, 0.2), "target"),
        (1.5, "target"),
        ([], "target"),
    ],
)
def test_bad_targets(target, word):
    with pytest.raises(InvalidArgument, match=word):
        stepreach.compute_regions(stepreach.IP(), target, grid=5)
