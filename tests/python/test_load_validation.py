"""Regions.load checks its file: a bad file raises InvalidFile (a ValueError) naming
the field, bad data is refused, and sizes are checked against the file before allocating.
The property-based tests (hypothesis) are in test_load_fuzz.py."""

import io
import json
import tracemalloc
import zipfile

import numpy as np
import pytest

import stepreach
from stepreach import InvalidFile, Regions

from helpers import DELETE as _DELETE, edited as _mutated, write_json as _write_json


@pytest.mark.parametrize(
    "path_value, field",
    [
        (("tol", "hello"), "tol"),
        (("tol", True), "tol"),
        (("tol", -1.0), "tol"),
        (("tol", 10**400), "tol"),
        (("C", 1, 0, [0.9, 0.1]), r"C\[1\]\[0\].*reversed"),
        (("C", 1, 0, [0.1]), r"C\[1\]\[0\]"),
        (("C", 1, 0, ["0.1", 0.2]), r"C\[1\]\[0\]"),
        (("target", 0, [0.3, 10**400]), r"target\[0\]"),
        (("min_steps", [0, 1]), "min_steps"),
        (("min_steps", 0, 2.5), r"min_steps\[0\]"),
        (("min_steps", 0, 99), r"min_steps\[0\]"),
        (("extended", "p", _DELETE), r"extended\.p: missing"),
        (("extended", "x_st", [[]]), r"extended\.x_st"),
        (("extended", "x_st", 0, 0, {"a": 1}), r"extended\.x_st\[0\]\[0\]"),
        (("model", _DELETE), "model: missing"),
        (("model", 7), "model"),
        (("grid", [0.1]), "grid"),
        (("grid", 1, None), r"grid\[1\]"),
        (("limits", "t_min", "x"), r"limits\.t_min"),
        (("limits", "x_max", _DELETE), r"limits\.x_max: missing"),
        (("converged_at", "C", 10**6), r"converged_at\.C"),
        (("converged_at", "x_st", _DELETE), "converged_at"),
        (("kernel_iterations", "3"), "kernel_iterations"),
        (("control_names", ["x_st", "x_st"]), "control_names"),
        (("stats", "evals", -1), r"stats\.evals"),
        (("options", "grid", 1), r"options\.grid"),
        (("options", "colour", 1), "options"),
        (("model_spec", "model", "lip"), r"model_spec\.model"),
        (("stepreach_version", 1), "stepreach_version"),
    ],
)
def test_bad_data_is_refused_naming_the_field(tmp_path, small_doc, path_value, field):
    path = _write_json(tmp_path, _mutated(small_doc, *path_value))
    with pytest.raises(InvalidFile, match=field) as e:
        Regions.load(path)
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize(
    "text, word",
    [
        ("", "JSON"),
        ("{", "JSON"),
        ("[1, 2]", "document"),
        ('"x"', "document"),
        ('{"tol": NaN}', "NaN"),
        ('{"tol": Infinity}', "Infinity"),
        ("[" * 100000, "JSON"),
        ('{"model": "ip", "tol": 1' + "0" * 5000 + "}", "JSON"),
        ("\xff\xfe", "JSON"),
    ],
)
def test_broken_json_is_refused(tmp_path, text, word):
    path = tmp_path / "r.json"
    path.write_bytes(
        text.encode("utf-8", "surrogateescape") if text != "\xff\xfe" else b"\xff\xfe{"
    )
    with pytest.raises(InvalidFile, match=word):
        Regions.load(path)


@pytest.mark.parametrize(
    "end, word", [("NaN", "NaN"), ("-Infinity", "Infinity"), ("1e999", r"C_inf\[0\].*finite")]
)
def test_nan_and_infinite_ends_are_refused(tmp_path, small_doc, end, word):
    text = json.dumps(small_doc)
    text = text.replace('"C_inf": [[', f'"C_inf": [[{end}, ', 1)
    text = text.replace(f"[[{end}, ", f"[[{end}, 0.5], [", 1)
    path = tmp_path / "r.json"
    path.write_text(text)
    with pytest.raises(InvalidFile, match=word):
        Regions.load(path)


def _npz_bytes(arrays, compression=zipfile.ZIP_DEFLATED):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression) as z:
        for name, data in arrays.items():
            z.writestr(name, data)
    return buf.getvalue()


def _npy_header(dtype, shape):
    h = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        h, {"descr": dtype, "fortran_order": False, "shape": shape}
    )
    return h.getvalue()


def _small_peak(fn):
    """Peak Python memory while fn runs: a loader that read or decompressed what the file
    declares would hold hundreds of MB (no wall-clock bound: these machines are noisy)."""
    tracemalloc.start()
    try:
        fn()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


@pytest.mark.parametrize(
    "data, match",
    [
        (
            _npy_header("<f8", (400_000_000,)) + b"\0" * 1000,
            "regions_json",
        ),  # 400 M floats declared
        (
            _npy_header("<U400000000", ()) + "{}".encode("utf-32-le"),
            "declares",
        ),  # header overstates
    ],
    ids=["declares_400M_floats", "header_overstates_data"],
)
def test_an_npz_that_declares_more_than_it_holds_fails_before_reading_it(tmp_path, data, match):
    path = tmp_path / "r.npz"
    path.write_bytes(_npz_bytes({"regions_json.npy": data}))

    def load():
        with pytest.raises(InvalidFile, match=match):
            Regions.load(path)

    peak = _small_peak(load)
    assert peak < 20e6, peak


def test_a_compressed_run_of_zeros_fails_at_its_first_piece(tmp_path):
    n = 10_000_000  # 40 MB of UCS4 zeros, ~40 kB compressed
    data = _npy_header(f"<U{n}", ()) + bytes(4 * n)
    path = tmp_path / "r.npz"
    path.write_bytes(_npz_bytes({"regions_json.npy": data}))
    assert path.stat().st_size < 1e6

    def load():
        with pytest.raises(InvalidFile, match="NUL"):
            Regions.load(path)

    peak = _small_peak(load)
    assert peak < 20e6, peak


@pytest.mark.parametrize(
    "arrays, word",
    [
        ({}, "exactly one"),
        ({"other.npy": b""}, "exactly one"),
        ({"regions_json.npy": b"not npy"}, "npz"),
        ({"regions_json.npy": _npy_header("|O", ())}, "unicode"),
    ],
)
def test_wrong_npz_contents_are_refused(tmp_path, arrays, word):
    path = tmp_path / "r.npz"
    path.write_bytes(_npz_bytes(arrays))
    with pytest.raises(InvalidFile, match=word):
        Regions.load(path)


def test_max_bytes(tmp_path, small_result):
    path = tmp_path / "r.json"
    small_result.save(path)
    with pytest.raises(InvalidFile, match="max_bytes"):
        Regions.load(path, max_bytes=100)
    small_result.save(tmp_path / "r.npz")
    with pytest.raises(InvalidFile, match="max_bytes"):
        Regions.load(tmp_path / "r.npz", max_bytes=100)


def test_round_trips_still_load(tmp_path, small_result):
    for name in ("r.json", "r.npz"):
        small_result.save(tmp_path / name)
        back = Regions.load(tmp_path / name)
        assert back.to_json_dict() == small_result.to_json_dict()


def test_files_of_stepreach_0_1_still_load(tmp_path, small_doc):
    old = {
        k: v
        for k, v in small_doc.items()
        if k not in ("format", "model_spec", "options", "stepreach_version")
    }
    back = Regions.load(_write_json(tmp_path, old))
    assert back.model_spec is None and back.options == {}
    with pytest.raises(stepreach.InvalidArgument, match="model_spec"):
        back.rebuild_model()
