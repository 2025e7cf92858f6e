"""Regions.load, property-based (hypothesis): random bytes, damaged files and
mutated documents either load as a valid result or raise InvalidFile, never anything else."""

import copy
import json

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from stepreach import InvalidFile, Regions  # noqa: E402


def _valid_or_invalidfile(load):
    try:
        r = load()
    except InvalidFile:
        return None
    # a result that loads is a valid one: it saves and loads back to the same document
    d = r.to_json_dict()
    again = Regions.from_json_dict(json.loads(json.dumps(d, allow_nan=False)))
    assert again.to_json_dict() == d
    for ivs in [r.target, r.C_inf, r.kernel, *r.C]:
        assert np.all(np.isfinite(ivs)) and np.all(ivs[:, 0] <= ivs[:, 1])
    return r


_SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@_SETTINGS
@given(st.binary(max_size=2000))
def test_random_bytes(tmp_path, data):
    path = tmp_path / "r.bin"
    path.write_bytes(data)
    _valid_or_invalidfile(lambda: Regions.load(path))


@_SETTINGS
@given(st.data())
def test_damaged_files(tmp_path, small_result, data):
    fmt = data.draw(st.sampled_from(["json", "npz"]))
    path = tmp_path / f"r.{fmt}"
    small_result.save(path)
    raw = bytearray(path.read_bytes())
    how = data.draw(st.sampled_from(["truncate", "flip", "splice"]))
    if how == "truncate":
        raw = raw[: data.draw(st.integers(0, len(raw) - 1))]
    elif how == "flip":
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(raw) - 1))
            raw[i] = data.draw(st.integers(0, 255))
    else:
        i = data.draw(st.integers(0, len(raw)))
        raw[i:i] = data.draw(st.binary(min_size=1, max_size=50))
    path.write_bytes(bytes(raw))
    _valid_or_invalidfile(lambda: Regions.load(path))


_json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**30), 10**30)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4)
    ),
    max_leaves=12,
)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node[:6]):
            yield from _paths(v, prefix + (i,))


@_SETTINGS
@given(st.data())
def test_mutated_documents(small_doc, data):
    d = copy.deepcopy(small_doc)
    for _ in range(data.draw(st.integers(1, 3))):
        paths = [p for p in _paths(d) if p]
        p = data.draw(st.sampled_from(paths))
        node = d
        for k in p[:-1]:
            node = node[k]
        if data.draw(st.booleans()) and isinstance(node, dict):
            del node[p[-1]]
        else:
            node[p[-1]] = data.draw(_json_values)
    _valid_or_invalidfile(lambda: Regions.from_json_dict(d))
