"""Names kept for one version: each still works, gives what its replacement gives, and warns
with a DeprecationWarning; and ``import stepreach.regions`` cannot replace the function."""

import importlib
import pickle
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

import stepreach
from stepreach import plot
from stepreach.regionset import Convergence, Steps

KW = dict(grid=6, max_steps=2, kernel=False, scan=(8, 8), progress=False)


def test_regions_is_compute_regions_with_a_warning():
    ip = stepreach.IP(p_max=0.25, t_min=0.5)
    with pytest.warns(DeprecationWarning, match=r"stepreach\.regions\(\).*compute_regions"):
        old = stepreach.regions(ip, 0.3, **KW)
    new = stepreach.compute_regions(ip, 0.3, **KW)
    assert old.to_json_dict() == new.to_json_dict()


def test_import_stepreach_regions_does_not_replace_the_function():
    before = stepreach.regions
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("stepreach.regions")
    with pytest.raises(ModuleNotFoundError):
        exec("import stepreach.regions", {})
    assert stepreach.regions is before and callable(stepreach.regions)
    assert "stepreach.regions" not in sys.modules
    assert stepreach.regionset.compute_regions is stepreach.compute_regions


def test_plot_figure2_and_figure3_warn_and_draw(ip_regions):
    free = ip_regions(grid=12, max_steps=2, kernel=False)
    lim = ip_regions(p_max=0.25, t_min=0.5, grid=12, max_steps=2, kernel=False)
    with pytest.warns(DeprecationWarning, match="figure2.*regions_figure"):
        f2 = plot.figure2(free, title="t")
    with pytest.warns(DeprecationWarning, match="figure3.*limited_regions_figure"):
        f3 = plot.figure3(lim, free, title="t")
    assert isinstance(f2, Figure) and isinstance(f3, Figure)
    same = lambda a, b: (
        len(a.axes) == len(b.axes)
        and all(len(x.collections) == len(y.collections) for x, y in zip(a.axes, b.axes))
    )
    assert same(f2, plot.regions_figure(free, title="t"))
    assert same(f3, plot.limited_regions_figure(lim, free, title="t"))


def test_converged_at_as_a_dict_warns():
    c = Convergence.of(("x_st", "p"), C=2, x_st=3, p=None)
    with pytest.warns(DeprecationWarning, match=r"converged_at\[name\]"):
        assert c["C"] == 2 and c["p"] is None
    with pytest.warns(DeprecationWarning):
        with pytest.raises(KeyError):
            c["nope"]
    for method in ("keys", "values", "items"):
        with pytest.warns(DeprecationWarning, match=method):
            got = list(getattr(c, method)())
        assert got == list(getattr(c.as_dict(), method)())
    with pytest.warns(DeprecationWarning, match="dict"):
        assert c == {"C": 2, "x_st": 3, "p": None}
    with pytest.warns(DeprecationWarning):
        assert c != {"C": 2, "x_st": 3, "p": 3}


def test_convergence_fields_and_pickling():
    c = Convergence.of(("X", "T"), C=None, X=4, T=5)
    assert (c.C, c.X, c.T) == (None, 4, 5) and c.control_names == ("X", "T")
    assert c.overall is None and Convergence.of(("X", "T"), C=1, X=4, T=5).overall == 5
    assert repr(c) == "Convergence(C=None, X=4, T=5)"
    assert pickle.loads(pickle.dumps(c)) == c and isinstance(c, Convergence)
    with pytest.raises(AttributeError):
        c.C = 3  # frozen
    with pytest.raises(stepreach.InvalidArgument):
        Convergence.of(("as_dict", "p"), C=1, as_dict=1, p=1)


def test_steps_are_indexed_by_n():
    s = Steps(["one", "two", "three"])
    assert (s[1], s[3], s[-1], len(s), list(s)) == (
        "one",
        "three",
        "three",
        3,
        ["one", "two", "three"],
    )
    assert s.items() == [(1, "one"), (2, "two"), (3, "three")]
    for bad in (0, 4, -4):
        with pytest.raises(IndexError, match="1 .. 3"):
            s[bad]
    with pytest.raises(TypeError):
        s[1:2]
    assert Steps([np.zeros((1, 2))]) == Steps([np.zeros((1, 2))])
    assert Steps([np.zeros((1, 2))]) != Steps([np.ones((1, 2))])


def test_results_index_extended_regions_by_step(small_result):
    r = small_result
    K = r.nsteps
    assert len(r.extended["p"]) == K and r.extended["p"][K] is r.extended["p"][-1]
    with pytest.raises(IndexError, match="step 0"):
        r.extended["x_st"][0]
    # C-bar_1 at a state inside C_1 (not the target) is not empty: a step lands in C_0
    i = next(i for i, s in enumerate(r.grid) if any(a <= s <= b for a, b in r.C[1]))
    assert r.extended["x_st"][1][i].size and r.extended["p"][1][i].size
    # the document lists the steps 1..K: its first entry is step 1
    d = r.to_json_dict()
    assert np.array_equal(
        np.asarray(d["extended"]["p"][0][i], dtype=float).reshape(-1, 2), r.extended["p"][1][i]
    )


def _warns_deprecation(tree) -> bool:
    """Whether a module calls warn(...) with DeprecationWarning among its arguments."""
    import ast

    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", "")) == "warn"
        ):
            args = list(node.args) + [k.value for k in node.keywords]
            if any(isinstance(a, ast.Name) and a.id == "DeprecationWarning" for a in args):
                return True
    return False


def test_every_deprecation_warning_goes_through_the_one_helper():
    """stepreach.deprecation.deprecated is the one place that issues a DeprecationWarning."""
    import ast
    import pathlib

    assert _warns_deprecation(ast.parse("warnings.warn('x', DeprecationWarning)"))
    pkg = pathlib.Path(stepreach.__file__).parent
    users = sorted(
        str(p.relative_to(pkg))
        for p in pkg.rglob("*.py")
        if _warns_deprecation(ast.parse(p.read_text()))
    )
    assert users == ["deprecation.py"]
