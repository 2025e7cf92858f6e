"""Inputs, property-based (hypothesis): any bool, complex, string or huge-int value
of a step input gives InvalidArgument naming it; threads is an int in [1, 256] or refused."""

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings, strategies as st  # noqa: E402

import stepreach  # noqa: E402
from stepreach import InvalidArgument  # noqa: E402

ip = stepreach.IP()


_scalars = st.one_of(
    st.booleans(),
    st.complex_numbers(allow_nan=False).filter(lambda z: z.imag != 0),
    st.text(max_size=5),
    st.none(),
    st.integers(min_value=2**64),
    st.integers(max_value=-(2**64)),
)


@settings(max_examples=200, deadline=None)
@given(st.lists(_scalars, min_size=1, max_size=3), st.integers(0, 2))
def test_any_bad_scalar_gives_invalidargument_naming_the_input(values, where):
    args = [0.3, 0.6, 0.1]
    args[where] = values if len(values) > 1 else values[0]
    name = ("theta0", "x_st", "p")[where]
    with pytest.raises(InvalidArgument, match=name):
        ip.step(*args)


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.integers(), st.floats(), st.booleans(), st.text(max_size=3), st.none()))
def test_threads_is_an_int_in_range_or_refused(threads):
    ok = type(threads) is int and 1 <= threads <= 256
    if ok:
        ip.step(0.3, 0.6, 0.1, threads=threads)
    else:
        with pytest.raises(InvalidArgument, match="threads"):
            ip.step(0.3, 0.6, 0.1, threads=threads)
