"""The version is written once, in project() of CMakeLists.txt: the C library (sr_version()),
the package metadata and stepreach.__version__ all report that one."""

import importlib.metadata
import pathlib
import re

import pytest

import stepreach
from stepreach._stepreach_ffi import ffi, lib

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _cmake_version() -> str:
    text = (ROOT / "CMakeLists.txt").read_text()
    m = re.search(r"project\(stepreach\s+VERSION\s+([0-9]+\.[0-9]+\.[0-9]+)", text)
    assert m, "CMakeLists.txt names no project(stepreach VERSION x.y.z)"
    return m.group(1)


def test_c_library_metadata_and_package_agree():
    c_version = ffi.string(lib.sr_version()).decode()
    assert re.fullmatch(r"[0-9]+\.[0-9]+\.[0-9]+", c_version), c_version
    assert importlib.metadata.version("stepreach") == c_version
    assert stepreach.__version__ == c_version


def test_installed_version_is_the_one_in_cmakelists():
    # fails for an install made from another version of the source tree
    assert ffi.string(lib.sr_version()).decode() == _cmake_version()
    assert importlib.metadata.version("stepreach") == _cmake_version()


def test_pyproject_takes_the_version_from_cmakelists():
    tomllib = pytest.importorskip("tomllib")
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in cfg["project"]
    assert "version" in cfg["project"]["dynamic"]
    provider = cfg["tool"]["scikit-build"]["metadata"]["version"]
    assert provider["input"] == "CMakeLists.txt"
    m = re.search(provider["regex"], (ROOT / "CMakeLists.txt").read_text(), re.MULTILINE)
    assert m and m.group("value") == _cmake_version()
