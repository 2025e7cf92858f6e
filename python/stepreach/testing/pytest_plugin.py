"""The stepreach pytest plugin (entry point ``pytest11``, name ``stepreach``; disable it with
``-p no:stepreach``).

- fixtures: ``ip_model`` (``stepreach.IP()``), ``ip_paper_model`` (the IP with the limits of the
  paper's Fig. 3, :data:`PAPER_LIMITS`), ``lip_model`` (``stepreach.LIP()``), ``legmass_model``
  (``stepreach.LegMass`` with the registry's default parameters), ``stepreach_tol`` (the default tolerance of the
  ``stepreach.testing`` assertions in this session);
- ``--stepreach-tol TOL``: that default tolerance (else ``stepreach.testing.DEFAULT_TOL``);
- the marker ``stepreach_slow`` for slow region tests; ``--stepreach-skip-slow`` skips them;
- a terminal summary of the checks the ``stepreach.testing`` assertions made (step maps and
  claimed regions, the worst differences seen), printed only when some were made.
"""

from __future__ import annotations

import math

import pytest

import stepreach
from stepreach import testing

#: the limits of the paper's Fig. 3: push-off <= 0.25 sqrt(g l), step time from mid-stance
#: >= 0.5 sqrt(l/g) (non-dimensional, m = l = g = 1)
PAPER_LIMITS = {"p_max": 0.25, "t_min": 0.5}

_STATE = pytest.StashKey[dict]()


def pytest_addoption(parser):
    group = parser.getgroup("stepreach", "stepreach verification helpers")
    group.addoption(
        "--stepreach-tol",
        action="store",
        default=None,
        metavar="TOL",
        help="default tolerance (> 0) of the stepreach.testing assertions "
        f"(default {testing.DEFAULT_TOL:g})",
    )
    group.addoption(
        "--stepreach-skip-slow",
        action="store_true",
        default=False,
        help="skip the tests marked stepreach_slow",
    )


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "stepreach_slow: a slow stepreach region test (skipped with --stepreach-skip-slow)",
    )
    raw = config.getoption("stepreach_tol", None)
    state = {"prev_tol": None}
    if raw is not None:
        try:
            tol = float(raw)
            state["prev_tol"] = testing.set_default_tol(tol)
        except (ValueError, stepreach.InvalidArgument):
            raise pytest.UsageError(
                f"--stepreach-tol must be a number > 0 and finite, got {raw!r}"
            ) from None
    state["recorder"] = testing.start_recording()
    config.stash[_STATE] = state


def pytest_unconfigure(config):
    state = config.stash.get(_STATE, None)
    if state is None:
        return
    testing.stop_recording(state["recorder"])
    if state["prev_tol"] is not None:
        testing.set_default_tol(state["prev_tol"])


def pytest_collection_modifyitems(config, items):
    if not config.getoption("stepreach_skip_slow", False):
        return
    skip = pytest.mark.skip(reason="stepreach_slow (--stepreach-skip-slow)")
    for item in items:
        if item.get_closest_marker("stepreach_slow") is not None:
            item.add_marker(skip)


def _worst(records) -> float:
    vals = [r.worst for r in records if not math.isnan(r.worst)]
    return max(vals) if vals else math.nan


def _g(v) -> str:
    return "-" if math.isnan(v) else f"{v:.3g}"


def summary_lines(records) -> list:
    """The summary of a session's :class:`stepreach.testing.CheckRecord` list, as lines."""
    lines = []
    for kind, what, unit in (
        ("step_map", "step-map checks", "points compared"),
        ("regions", "region checks", "ends compared"),
    ):
        recs = [r for r in records if r.kind == kind]
        if not recs:
            continue
        lines.append(
            f"{len(recs)} {what}, {sum(r.compared for r in recs)} {unit}, "
            f"{sum(r.failed for r in recs)} off, worst |difference| "
            f"{_g(_worst(recs))}"
        )
        groups = {}
        for r in recs:
            groups.setdefault((r.against, r.subject), []).append(r)
        for (against, subject), rs in groups.items():
            lines.append(
                f"  {against} vs {subject}: {len(rs)} check{'s' * (len(rs) != 1)}, "
                f"{sum(r.compared for r in rs)} compared, {sum(r.failed for r in rs)} "
                f"off, worst {_g(_worst(rs))}"
            )
    return lines


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    state = config.stash.get(_STATE, None)
    if not state or not state["recorder"]:
        return
    terminalreporter.section("stepreach")
    terminalreporter.write_line(f"stepreach: default tol {testing.default_tol():g}")
    for line in summary_lines(state["recorder"]):
        terminalreporter.write_line(f"stepreach: {line}")


@pytest.fixture(scope="session")
def ip_model():
    """The paper's inverted pendulum without limits, ``stepreach.IP()``."""
    return stepreach.IP()


@pytest.fixture(scope="session")
def ip_paper_model():
    """The IP with the limits of the paper's Fig. 3 (p_max = 0.25, t_min = 0.5)."""
    return stepreach.IP(**PAPER_LIMITS)


@pytest.fixture(scope="session")
def lip_model():
    """The linear inverted pendulum without limits, ``stepreach.LIP()``."""
    return stepreach.LIP()


@pytest.fixture(scope="session")
def legmass_model():
    """The leg-mass IP with its default parameters (mass_ratio given, as the registry's default,
    so that no warning about the changed default is raised)."""
    from stepreach import registry

    return stepreach.LegMass(mass_ratio=registry.default("legmass", "mass_ratio"))


@pytest.fixture
def stepreach_tol():
    """The default tolerance of the stepreach.testing assertions in this session (the value
    of ``--stepreach-tol``, else ``stepreach.testing.DEFAULT_TOL``)."""
    return testing.default_tol()
