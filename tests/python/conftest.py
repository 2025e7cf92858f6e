"""Shared fixtures: region results that several test modules read (computed once per session;
tests must not modify them)."""

import json
import math

import pytest

import stepreach

pytest_plugins = ["pytester"]

#: the limits of the paper's Fig. 3 (non-dimensional: push-off <= 0.25 sqrt(g l), step time
#: from mid-stance >= 0.5 sqrt(l/g))
PAPER_LIMITS = dict(p_max=0.25, t_min=0.5)


@pytest.fixture(scope="session")
def small_result():
    """A small result of the IP with the paper's limits (target 0.3, 5 grid states, 3 steps,
    the kernel): a valid file to save, load and damage."""
    return stepreach.compute_regions(
        stepreach.IP(**PAPER_LIMITS), 0.3, grid=5, max_steps=3, scan=(8, 8), kernel_max_steps=5
    )


@pytest.fixture(scope="session")
def small_doc(small_result):
    """The JSON document of ``small_result`` as read back from JSON text."""
    return json.loads(json.dumps(small_result.to_json_dict()))


@pytest.fixture(scope="session")
def ip_regions():
    """``ip_regions(p_max=inf, t_min=0, **options)``: the IP's regions for the target 0.3
    (threads=2), computed once per set of arguments in a session."""
    cache = {}

    def make(p_max=math.inf, t_min=0.0, **options):
        key = (p_max, t_min, tuple(sorted(options.items())))
        if key not in cache:
            cache[key] = stepreach.compute_regions(
                stepreach.IP(p_max=p_max, t_min=t_min), 0.3, threads=2, **options
            )
        return cache[key]

    return make


@pytest.fixture(scope="session")
def limited(ip_regions):
    """The IP with the paper's limits (Fig. 3), target 0.3: 40 grid states, up to 6 steps,
    the kernel."""
    return ip_regions(**PAPER_LIMITS, grid=40, max_steps=6)


@pytest.fixture(scope="session")
def free(ip_regions):
    """The unconstrained IP (Fig. 2), target 0.3: 40 grid states, up to 8 steps, no kernel."""
    return ip_regions(grid=40, max_steps=8, kernel=False)


@pytest.fixture(scope="module")
def user_model_cache(tmp_path_factory):
    """A module's own cache of built user models ($STEPREACH_CACHE), so that its builds are
    its own (use: pytestmark = pytest.mark.usefixtures("user_model_cache"))."""
    mp = pytest.MonkeyPatch()
    mp.setenv("STEPREACH_CACHE", str(tmp_path_factory.mktemp("srcache")))
    yield
    mp.undo()
