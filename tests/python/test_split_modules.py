"""The modules of one concern that hold the regions' code (stepreach.results, .fileformat,
.compute): the names stepreach.regionset held still import from there and are the same
objects; the run objects have public names; they import no private name of one another; and
the one deprecation helper warns as stepreach's deprecations do."""

import pickle
import warnings

import pytest

import stepreach
from stepreach import compute, fileformat, regionset, results
from stepreach.deprecation import deprecated

KW = dict(grid=5, max_steps=2, kernel=False, scan=(8, 8))


def test_old_imports_are_the_new_objects():
    from stepreach.regionset import (
        FORMAT,
        MAX_CONTROL_STATES,
        Convergence,
        Regions,
        Steps,
        compute_regions,
        controls,
        output_format,
    )

    assert (Regions, Convergence, Steps) == (results.Regions, results.Convergence, results.Steps)
    assert (compute_regions, controls) == (compute.compute_regions, compute.controls)
    assert (compute_regions, Regions) == (stepreach.compute_regions, stepreach.Regions)
    assert (FORMAT, output_format) == (fileformat.FORMAT, fileformat.output_format)
    assert MAX_CONTROL_STATES == compute.MAX_CONTROL_STATES


def test_region_runs_by_their_public_names():
    ip = stepreach.IP(p_max=0.25, t_min=0.5)
    runs = [compute.RegionRun(ip, 0.3, threads=1, **KW), compute.RegionRun(ip, 0.25, **KW)]
    seen = []
    got = compute.wait_runs(runs, progress=False, on_done=lambda k, r: seen.append(k))
    assert sorted(seen) == [0, 1]
    for r, t in zip(got, (0.3, 0.25)):
        assert r.to_json_dict() == stepreach.compute_regions(ip, t, **KW).to_json_dict()
    assert compute.state_arg(ip, (0.1, 0.9)) == (0.1, 0.9)


def test_convergence_pickles_and_old_pickles_load():
    c = results.Convergence.of(("x_st", "p"), C=2, x_st=3, p=None)
    assert pickle.loads(pickle.dumps(c)) == c

    class Old:  # a Convergence as pickled when it was defined in stepreach.regionset
        def __reduce__(self):
            return (regionset._make_convergence, (("x_st", "p"), c.as_dict()))

    assert pickle.loads(pickle.dumps(Old())) == c


def _old_name():
    deprecated("stepreach.old()", "stepreach.new()")


def test_deprecated_warns_for_the_caller():
    with pytest.warns(DeprecationWarning) as rec:
        _old_name()
    w = rec[0]
    assert str(w.message).startswith("stepreach: stepreach.old() is deprecated")
    assert "use stepreach.new()" in str(w.message)
    assert w.filename == __file__  # the line that called the deprecated function


def test_convergence_as_a_dict_warns_through_the_helper():
    c = results.Convergence.of(("x_st", "p"), C=1, x_st=2, p=2)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        assert c["C"] == 1
    assert len(rec) == 1 and rec[0].category is DeprecationWarning
    assert str(rec[0].message).startswith("stepreach: converged_at[name] is deprecated")
    assert rec[0].filename == __file__
