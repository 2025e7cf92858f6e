"""The structured path (docs/regions.md) against the generic path and the closed form.

The structured path evaluates the searches from phase 0 recorded once per grid state and from
backward curves of the planar phase after impact; every endpoint is still confirmed by a full
step map. Both paths must give the same regions to tol on every model that declares the
structure, and the structured one must integrate far fewer step maps."""

import numpy as np
import pytest

import stepreach
from stepreach import analytic_regions as AR


def _same_regions(a, b, tol):
    """Largest difference between two results: C_n ends and every extended set."""
    assert a.nsteps == b.nsteps, (a.nsteps, b.nsteps)
    worst = 0.0
    for ca, cb in zip(a.C, b.C):
        assert ca.shape == cb.shape, (ca, cb)
        if ca.size:
            worst = max(worst, float(np.max(np.abs(ca - cb))))
    for name in a.extended:
        assert len(a.extended[name]) == len(b.extended[name]) == a.nsteps
        for n, sa in a.extended[name].items():
            for i, (ea, eb) in enumerate(zip(sa, b.extended[name][n])):
                assert ea.shape == eb.shape, (name, n, i, ea, eb)
                if ea.size:
                    worst = max(worst, float(np.max(np.abs(ea - eb))))
    return worst


# The LIP at rest (state 0) is an equilibrium: it stays there only with X = 0 exactly, so its
# extended sets exist only within the constraint tolerance (X up to 3e-6, the fall-back margin
# -1e-18) and their step-time ends are arbitrary (measured: 100 on one path, 96.98 on the
# other). The second LIP case starts its states above it.
CASES = [  # model factory, target, grid, state
    (lambda: stepreach.IP(p_max=0.25, t_min=0.5), 0.3, 30, (0.0, 1.0)),
    (lambda: stepreach.IP(x_max=0.6), 0.5, 30, (0.0, 1.0)),
    (lambda: stepreach.LIP(t_min=0.3, x_max=0.8), 0.0, 20, (0.0, 2.0)),
    (lambda: stepreach.LIP(t_min=0.2, x_max=1.0), 0.5, 20, (0.05, 2.0)),
    # the IP with leg mass under the mirror law (no torque limit): structured
    (lambda: stepreach.LegMass(0.3, law="mirror"), 0.3, 20, (0.0, 1.5)),
    (lambda: stepreach.LegMass(0.5, law="mirror", p_max=0.25, t_min=0.5), 0.3, 20, (0.0, 1.5)),
    # without leg mass the lead law is the IP: structured too
    (lambda: stepreach.LegMass(0.0, law="lead", p_max=0.25, t_min=0.5), 0.3, 20, (0.0, 1.5)),
]


@pytest.mark.parametrize("make, target, grid, state", CASES)
def test_structured_and_generic_paths_agree(make, target, grid, state):
    m = make()
    kw = dict(grid=grid, max_steps=4, state=state, kernel=False, threads=2, progress=False)
    a = stepreach.compute_regions(m, target, path="auto", **kw)
    b = stepreach.compute_regions(m, target, path="generic", **kw)
    worst = _same_regions(a, b, 1e-9)
    print(
        f"\n{m!r} target {target}: paths differ by {worst:.1e}; step maps "
        f"{a.stats['evals']} structured, {b.stats['evals']} generic"
    )
    assert worst < 1e-8
    assert a.stats["unconfirmed"] == 0
    # the point of the structured path: most evaluations are not integrations
    assert a.stats["evals"] < b.stats["evals"] / 5


def test_generic_path_with_continuation_in_blocks():
    """On a grid of 65 states or more the generic path continues the states between every
    K-th one from their neighbours' ends (K = 4 at N = 130: a block spans at most 1/32 of the
    state interval; docs/regions.md, "Continuation in blocks"): its
    regions still agree with the structured path's to tol and against the closed form, with
    the same bits on 1 and 2 threads, and it takes fewer step maps than a scan (32 x 32) at
    every state does."""
    m = stepreach.IP(p_max=0.25, t_min=0.5)
    kw = dict(grid=130, max_steps=3, kernel=False, progress=False)
    a = stepreach.compute_regions(m, 0.3, path="auto", threads=1, **kw)
    b = stepreach.compute_regions(m, 0.3, path="generic", threads=1, **kw)
    c = stepreach.compute_regions(m, 0.3, path="generic", threads=2, **kw)
    assert _same_regions(a, b, 1e-9) < 1e-8
    assert _same_regions(b, c, 0.0) == 0.0
    assert b.stats == c.stats
    assert b.stats["unconfirmed"] == 0
    assert b.stats["evals"] < 800 * 130  # a scan at every state: about 1,150 per state
    C, _ = AR.regions(0.3, max_steps=b.nsteps, p_max=0.25, t_min=0.5)
    for n in range(1, b.nsteps + 1):
        np.testing.assert_allclose(b.C[n], np.asarray(C[n]).reshape(-1, 2), atol=1e-8)


@pytest.mark.parametrize(
    "make",
    [
        lambda: stepreach.LegMass(0.3, law="lead"),  # m > 0: the stance ODE depends on x_st
        lambda: stepreach.LegMass(0.3, law="mirror", tau_max=0.2),  # torque peak after impact
    ],
)
def test_instances_without_the_structure_take_the_generic_path(make):
    """The leg-mass definition declares its structure only for the mirror law without a
    torque limit; any other instance must give exactly the generic path's run."""
    m = make()
    kw = dict(grid=6, max_steps=2, state=(0.0, 1.2), kernel=False, threads=1, progress=False)
    a = stepreach.compute_regions(m, 0.3, path="auto", **kw)
    b = stepreach.compute_regions(m, 0.3, path="generic", **kw)
    assert a.stats == b.stats
    assert _same_regions(a, b, 0.0) == 0.0
    assert a.nsteps == 2 and a.C[1].size  # not a vacuous comparison


def test_structured_extended_regions_match_closed_form():
    """Fig. 3 (p_max 0.25, t_min 0.5) at every grid state and step, structured path."""
    lim = dict(p_max=0.25, t_min=0.5)
    r = stepreach.compute_regions(
        stepreach.IP(**lim),
        0.3,
        grid=60,
        max_steps=6,
        threads=2,
        kernel=False,
        progress=False,
        path="auto",
    )
    worst, bad, total = AR.extended_differences(r, **lim)
    print(
        f"\nFig. 3 grid 60, structured: {total - len(bad)}/{total} within 1e-8 (worst {worst:.1e})"
    )
    assert not bad, bad[:5]
    C, _ = AR.regions(0.3, max_steps=r.nsteps, **lim)
    for n in range(1, r.nsteps + 1):
        np.testing.assert_allclose(r.C[n], np.asarray(C[n]).reshape(-1, 2), atol=1e-7)


def test_thin_push_off_sliver_is_found():
    """p_max = 1e-4: the feasible (x_st, p) set of a step is a sliver far thinner than the
    scan spacing. The structured path brackets it from the landing curves (the generic scan
    misses it); C_1's upper end against the closed form."""
    lim = dict(p_max=1e-4)
    r = stepreach.compute_regions(
        stepreach.IP(**lim), 0.3, grid=41, max_steps=2, tol=1e-6, kernel=False, progress=False
    )
    C, _ = AR.regions(0.3, max_steps=1, **lim)
    cf = np.asarray(C[1]).reshape(-1, 2)
    print(f"\nC_1 numeric {r.C[1].tolist()} closed form {cf.tolist()}")
    assert r.C[1].shape == cf.shape
    np.testing.assert_allclose(r.C[1], cf, atol=1e-6)
