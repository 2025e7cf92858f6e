"""stepreach.options reads the C option table once, and every Python layer takes its
defaults and ranges from there: compute_regions' and controls' signatures and checks, and the
file format's checks of a saved document's options."""

import dataclasses
import inspect
import json
import types

import pytest

import stepreach
from stepreach import InvalidArgument, InvalidFile, Regions, options


def test_the_table_has_every_field_of_the_c_options():
    from stepreach._stepreach_ffi import ffi

    fields = dict(ffi.typeof("sr_region_opts").fields)
    assert list(options.OPTIONS) == list(fields)
    for o in options.OPTIONS.values():
        assert o.kind in ("int", "float", "bool") and o.doc
        assert o.lo <= o.default <= o.hi
        t = fields[o.name].type
        assert o.count == (t.length if t.kind == "array" else 1), o.name


def test_the_c_defaults_are_the_table_defaults():
    from stepreach._stepreach_ffi import ffi, lib

    o = ffi.new("sr_region_opts *")
    lib.sr_region_opts_default(o)
    for name, row in options.OPTIONS.items():
        got = getattr(o, name)
        got = list(got) if row.count > 1 else [got]
        assert got == [row.default] * row.count, name


def test_signatures_take_the_table_defaults():
    sig = inspect.signature(stepreach.compute_regions).parameters
    for k, v in options.REGION_DEFAULTS.items():
        assert sig[k].default == v, k
    assert options.REGION_DEFAULTS["state"] == (
        options.default("state_lo"),
        options.default("state_hi"),
    )
    c = inspect.signature(stepreach.controls).parameters
    assert c["scan"].default == options.default("scan")
    assert c["tol"].default == options.default("tol")
    assert c["state"].default == options.REGION_DEFAULTS["state"]


def test_the_scan_cell_limit_is_the_c_one():
    from stepreach._stepreach_ffi import lib

    assert options.MAX_SCAN_CELLS == lib.SR_MAX_SCAN_CELLS
    ip = stepreach.IP()
    grid = options.MAX_SCAN_CELLS // (100 * 100) + 1
    with pytest.raises(
        InvalidArgument,
        match=rf"grid \* scan\[0\] \* scan\[1\] must be <= "
        rf"{options.MAX_SCAN_CELLS}",
    ):
        stepreach.compute_regions(ip, 0.3, grid=grid, scan=100, progress=False)


@pytest.fixture
def narrowed(monkeypatch):
    """The table with one option's range changed (what each Python layer then checks)."""

    def narrow(name, lo, hi):
        table = dict(options.OPTIONS)
        table[name] = dataclasses.replace(table[name], lo=lo, hi=hi)
        monkeypatch.setattr(options, "OPTIONS", types.MappingProxyType(table))

    return narrow


@pytest.mark.parametrize(
    "name, lo, hi, call",
    [
        ("grid", 2, 3, lambda ip: stepreach.compute_regions(ip, 0.3, grid=4)),
        ("max_steps", 1, 1, lambda ip: stepreach.compute_regions(ip, 0.3, max_steps=2)),
        (
            "kernel_max_steps",
            1,
            2,
            lambda ip: stepreach.compute_regions(ip, 0.3, kernel_max_steps=3),
        ),
        ("scan", 3, 7, lambda ip: stepreach.compute_regions(ip, 0.3, scan=(8, 8))),
        ("scan", 3, 7, lambda ip: stepreach.controls(ip, [0.5], 0.3, scan=8)),
    ],
)
def test_the_python_checks_read_the_table(narrowed, name, lo, hi, call):
    narrowed(name, lo, hi)
    with pytest.raises(InvalidArgument, match=rf"{name} must be (an int|ints) in \[{lo}, {hi}\]"):
        call(stepreach.IP())


@pytest.mark.parametrize(
    "name, lo, hi, value",
    [
        ("grid", 2, 4, 5),
        ("max_steps", 1, 2, 3),
        ("kernel_max_steps", 1, 4, 5),
        ("scan", 3, 7, [8, 8]),
    ],
)
def test_the_file_checks_read_the_table(narrowed, small_doc, name, lo, hi, value):
    assert small_doc["options"][name] == value
    narrowed(name, lo, hi)
    with pytest.raises(
        InvalidFile,
        match=rf"options\.{name}(\[0\])?: must be an int in "
        rf"\[{lo}, {hi}\]",
    ):
        Regions.from_json_dict(json.loads(json.dumps(small_doc)))


def test_messages_keep_their_form():
    ip = stepreach.IP()
    with pytest.raises(InvalidArgument, match=r"^grid must be an int in \[2, 1000000\], got 1$"):
        stepreach.compute_regions(ip, 0.3, grid=1)
    with pytest.raises(InvalidArgument, match=r"^scan must be ints in \[3, 1000\], got \(2, 8\)$"):
        stepreach.compute_regions(ip, 0.3, scan=(2, 8))
    with pytest.raises(InvalidArgument, match=r"^path must be 'auto' or 'generic', got 'x'$"):
        stepreach.compute_regions(ip, 0.3, path="x")
