"""Verification helpers for your own tests: your closed forms against stepreach's numeric
step maps and regions (docs/testing.md).

- :func:`assert_step_map_matches` (and :func:`step_map_differences`, the same as data): a step
  map of yours, any callable, against ``Model.step`` of any model, at given points or at
  points drawn by hypothesis (:func:`steps`, :func:`states`, :func:`controls`).
- :func:`assert_regions_match` (and :func:`region_differences`): claimed C_n, C_inf, extended
  regions or the kernel, as intervals or membership callables, against a computed
  :class:`stepreach.Regions`, set by set and end by end.

Failures raise :class:`StepMapMismatch` / :class:`RegionMismatch` (AssertionError
subclasses) with a report. The module needs neither pytest nor hypothesis (hypothesis only
for drawn points). With pytest, the plugin ``stepreach.testing.pytest_plugin`` (loaded
automatically once stepreach is installed) adds model fixtures, ``--stepreach-tol`` and a
summary of the checks made. Units are the models' (non-dimensional, m = l = g = 1).
"""

from ._record import (
    DEFAULT_TOL,
    CheckRecord,
    Recorder,
    default_tol,
    set_default_tol,
    start_recording,
    stop_recording,
)
from ._regions import (
    RegionMismatch,
    RegionRow,
    assert_regions_match,
    format_region_rows,
    region_differences,
)
from ._stepmap import (
    StepMapMismatch,
    StepMapReport,
    StepMapRow,
    assert_step_map_matches,
    step_map_differences,
)
from ._strategies import (
    CONTROL_SPAN,
    STATE_MARGIN,
    control_box,
    controls,
    default_states,
    states,
    steps,
)

__all__ = [
    "assert_step_map_matches",
    "step_map_differences",
    "StepMapMismatch",
    "StepMapReport",
    "StepMapRow",
    "assert_regions_match",
    "region_differences",
    "format_region_rows",
    "RegionMismatch",
    "RegionRow",
    "states",
    "controls",
    "steps",
    "control_box",
    "default_states",
    "CONTROL_SPAN",
    "STATE_MARGIN",
    "DEFAULT_TOL",
    "default_tol",
    "set_default_tol",
    "CheckRecord",
    "Recorder",
    "start_recording",
    "stop_recording",
]
