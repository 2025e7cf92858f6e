"""Every refused input raises InvalidArgument (a ValueError) whose message names the parameter
and its allowed range; nothing crashes, hangs or returns NaN."""

import math

import numpy as np
import pytest

import stepreach
from stepreach import InvalidArgument


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(p_max=-0.1), "p_max"),
        (dict(p_max=math.nan), "p_max"),
        (dict(t_min=-0.5), "t_min"),
        (dict(t_min=math.nan), "t_min"),
        (dict(t_min=math.inf), "t_min"),
        (dict(x_min=-0.1), "x_min"),
        (dict(x_min=2.0), "x_min"),
        (dict(x_max=0.0), "x_max"),
        (dict(x_max=2.5), "x_max"),
        (dict(x_min=1.0, x_max=0.5), "x_min must be < x_max"),
        (dict(rtol=0.0), "rtol"),
        (dict(rtol=-1e-9), "rtol"),
        (dict(rtol=math.nan), "rtol"),
        (dict(atol=0.0), "atol"),
        (dict(atol=-1.0), "atol"),
        (dict(rtol=1e-30), "rtol"),
        (dict(max_steps=0), "max_steps"),
        (dict(max_steps=1.5), "max_steps"),
        (dict(horizon=-1.0), "horizon"),
        (dict(horizon=1e-300), "horizon"),
        (dict(p_max="big"), "p_max"),
    ],
)
def test_bad_model_arguments(kwargs, word):
    with pytest.raises(InvalidArgument, match=word) as e:
        stepreach.IP(**kwargs)
    assert isinstance(e.value, ValueError)
    assert "must" in str(e.value)


@pytest.mark.parametrize(
    "theta0, x_st, p, word",
    [
        (math.nan, 0.5, 0.1, "theta0"),
        (math.inf, 0.5, 0.1, "theta0"),
        (-0.2, 0.5, 0.1, "theta0"),
        (0.3, 0.0, 0.1, "x_st"),
        (0.3, 2.0, 0.1, "x_st"),
        (0.3, -1.0, 0.1, "x_st"),
        (0.3, 1e-300, 0.1, "x_st"),
        (1e-310, 0.5, 0.1, "theta0"),
        (0.3, math.nan, 0.1, "x_st"),
        (0.3, 0.5, math.nan, "p must"),
        (0.3, 0.5, math.inf, "p must"),
    ],
)
def test_bad_step_inputs(theta0, x_st, p, word):
    with pytest.raises(InvalidArgument, match=word):
        stepreach.IP().step(theta0, x_st, p)


def test_bad_value_inside_an_array_names_its_index():
    th = np.full(10, 0.3)
    th[7] = -1.0
    with pytest.raises(
        InvalidArgument, match=r"at index 7: state theta0 must be 0 or finite in \[1e-200, 10\]"
    ):
        stepreach.IP().step(th, 0.5, 0.1, threads=2)


def test_empty_and_mismatched_arrays():
    ip = stepreach.IP()
    with pytest.raises(InvalidArgument, match="empty"):
        ip.step(np.array([]), 0.5, 0.1)
    with pytest.raises(InvalidArgument, match="broadcast"):
        ip.step(np.full(3, 0.3), np.full(4, 0.5), 0.1)
    with pytest.raises(InvalidArgument, match="empty"):
        ip.min_step_length(np.array([]))


@pytest.mark.parametrize("threads", [0, -1, 257, 1.5, "2", True])
def test_bad_threads(threads):
    with pytest.raises(InvalidArgument, match="threads"):
        stepreach.IP().step(0.3, 0.5, 0.1, threads=threads)


def test_bad_state_for_bounds():
    with pytest.raises(InvalidArgument, match="theta0"):
        stepreach.IP(t_min=0.5).min_step_length(math.nan)
