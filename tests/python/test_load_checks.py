"""Regions.load reads regular files only (a device, a symlink to one, a FIFO, a folder are
refused before they are opened), caps the size it reads, tells a damaged .npz from bad JSON,
and refuses a document whose fields disagree with each other (limits against the model spec,
the model spec against the model's own checks, the model's name and controls, every set
against the state interval and the control box)."""

import json
import os
import tracemalloc

import pytest

import stepreach
from stepreach import InvalidFile, Regions, fileformat

from helpers import edited as _set, write_json as _write


# ---- what is not a regular file ----
@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_dev_zero_is_refused_before_reading():
    with pytest.raises(InvalidFile, match=r"'/dev/zero'.*not a regular file"):
        Regions.load("/dev/zero")


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_an_npz_symlink_to_dev_zero_is_refused_before_reading(tmp_path):
    link = tmp_path / "x.npz"
    link.symlink_to("/dev/zero")
    tracemalloc.start()
    try:
        with pytest.raises(InvalidFile, match=r"x\.npz.*/dev/zero.*not a regular file"):
            Regions.load(link)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1e6, peak


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs")
def test_a_fifo_is_refused_without_opening_it(tmp_path):
    # no writer ever opens it: a loader that opened it for reading would block here
    fifo = tmp_path / "x.json"
    os.mkfifo(fifo)
    with pytest.raises(InvalidFile, match=r"x\.json.*FIFO, not a regular file"):
        Regions.load(fifo)


def test_a_folder_is_refused(tmp_path):
    folder = tmp_path / "r.json"
    folder.mkdir()
    with pytest.raises(InvalidFile, match=r"r\.json.*folder, not a regular file"):
        Regions.load(folder)


def test_a_missing_file_is_still_an_oserror(tmp_path):
    with pytest.raises(FileNotFoundError):
        Regions.load(tmp_path / "none.json")


@pytest.mark.parametrize("name", ["big.json", "big.npz"])
def test_a_file_over_the_default_cap_is_refused_before_reading(tmp_path, name):
    path = tmp_path / name
    with open(path, "wb") as f:  # sparse: nothing is written to the disk
        f.write(b"PK" if name.endswith(".npz") else b"{")
        f.truncate(fileformat.MAX_BYTES + 1)
    tracemalloc.start()
    try:
        with pytest.raises(
            InvalidFile,
            match=rf"{fileformat.MAX_BYTES + 1} bytes, more than "
            rf"max_bytes = {fileformat.MAX_BYTES}",
        ):
            Regions.load(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20e6, peak


def test_max_bytes_can_raise_the_cap(tmp_path, small_result):
    path = tmp_path / "r.json"
    small_result.save(path)
    size = path.stat().st_size
    assert Regions.load(path, max_bytes=size).to_json_dict() == small_result.to_json_dict()
    with pytest.raises(InvalidFile, match="max_bytes"):
        Regions.load(path, max_bytes=size - 1)


# ---- an .npz that is not an archive ----
@pytest.mark.parametrize(
    "content",
    [b"", b"{}", b"\x00" * 100, b'{"model": "ip"}'],
    ids=["empty", "json", "zeros", "json_doc"],
)
def test_an_npz_that_is_not_a_zip_is_reported_as_such(tmp_path, content):
    path = tmp_path / "r.NPZ"
    path.write_bytes(content)
    with pytest.raises(InvalidFile, match=r"not a valid \.?npz") as e:
        Regions.load(path)
    assert "JSON" not in str(e.value)


def test_an_npz_document_in_a_json_name_still_loads(tmp_path, small_result):
    small_result.save(tmp_path / "r.npz")
    os.rename(tmp_path / "r.npz", tmp_path / "r.json")  # told apart by content
    assert Regions.load(tmp_path / "r.json").to_json_dict() == small_result.to_json_dict()


# ---- fields that disagree with each other ----
@pytest.mark.parametrize(
    "keys_value, field",
    [
        (("limits", "p_max", 0.9), r"limits\.p_max.*0\.25"),  # the spec's p_max is 0.25
        (("limits", "t_min", 0.0), r"limits\.t_min"),
        (("limits", "p_max", None), r"limits\.p_max"),
        (("model_spec", "p_max", -1), r"model_spec\.p_max"),
        (("model_spec", "t_min", -0.5), r"model_spec\.t_min"),
        (("model_spec", "x_max", 0.0), r"model_spec\.x_max"),
        (("model_spec", "rtol", 1.0), r"model_spec\.rtol"),
        (("model_spec", "max_steps", 2.5), r"model_spec\.max_steps"),
        (("model_spec", "colour", 1), r"model_spec\.colour"),
        (("model_spec", "p_max", "x"), r"model_spec\.p_max"),
        (("target", [[5, 6]]), r"target\[0\].*state interval"),
        (("kernel", [[5, 6]]), r"kernel\[0\].*state interval"),
        (("C", 1, [[0.3, 6.0]]), r"C\[1\]\[0\].*state interval"),
        (("C_inf", [[-3.0, 0.5]]), r"C_inf\[0\].*state interval"),
        (("grid", 4, 7.0), r"grid\[4\].*state interval"),
        (("options", "state", [1, 0]), r"options\.state.*lo < hi"),
        (("options", "state", [0.5, 0.5]), r"options\.state"),
        (("options", "state", [0.4, 1.0]), r"target\[0\].*state interval"),  # target 0.3 outside
        (("options", "grid", 6), r"options\.grid.*5"),
        (("options", "tol", 1e-6), r"options\.tol"),
        (("options", "max_steps", 2), r"max_steps"),  # C_0 .. C_3 computed
        (("options", "kernel", False), r"kernel_iterations"),
        (("options", "path", "fast"), r"options\.path"),
        (("extended", "p", 0, 2, [[0.0, 0.9]]), r"extended\.p\[0\]\[2\].*control box"),
        (("extended", "x_st", 1, 3, [[0.1, 2.5]]), r"extended\.x_st\[1\]\[3\].*control box"),
        (("extended", "p", 0, 1, [[-0.2, 0.1]]), r"extended\.p\[0\]\[1\].*control box"),
    ],
)
def test_inconsistent_fields_are_refused_naming_the_field(tmp_path, small_doc, keys_value, field):
    assert small_doc["model_spec"]["p_max"] == 0.25 and small_doc["options"]["state"] == [0, 1]
    with pytest.raises(InvalidFile, match=field):
        Regions.load(_write(tmp_path, _set(small_doc, *keys_value)))


@pytest.fixture(scope="module")
def lip_doc():
    r = stepreach.compute_regions(
        stepreach.LIP(t_min=0.2, x_max=1.0), 0.3, grid=5, max_steps=2, scan=(8, 8), kernel=False
    )
    return json.loads(json.dumps(r.to_json_dict()))


def test_a_lip_file_relabelled_ip_is_refused(tmp_path, lip_doc):
    assert Regions.from_json_dict(lip_doc).model == "lip"
    d = _set(lip_doc, "model", "ip")
    d["model_spec"]["model"] = "ip"
    with pytest.raises(InvalidFile, match=r"control_names.*\['x_st', 'p'\].*\['X', 'T'\]"):
        Regions.load(_write(tmp_path, d))
    with pytest.raises(InvalidFile, match=r"model_spec\.model"):  # the model alone
        Regions.load(_write(tmp_path, _set(lip_doc, "model", "ip")))


def test_the_checks_accept_what_compute_regions_makes(tmp_path):
    for model, kw in [
        (stepreach.LegMass(mass_ratio=0.2, p_max=0.3), {}),
        (stepreach.IP(t_min=0.3), dict(state=(0.1, 0.8))),
        (stepreach.LIP(x_min=0.1), dict(state=(0.0, 2.0), path="generic")),
    ]:
        r = stepreach.compute_regions(
            model, 0.3, grid=7, max_steps=3, scan=(8, 8), kernel_max_steps=4, **kw
        )
        for name in ("r.json", "r.npz"):
            r.save(tmp_path / name)
            assert Regions.load(tmp_path / name).to_json_dict() == r.to_json_dict()


def test_a_model_spec_whose_model_cannot_step_is_refused(tmp_path, small_doc):
    d = _set(small_doc, "model_spec", "max_steps", 10)  # CVODE steps per stance: too few
    d["model_spec"]["horizon"] = 1e-6
    with pytest.raises(InvalidFile, match=r"model_spec: the model's control bounds"):
        Regions.load(_write(tmp_path, d))
