"""Small helpers several test files share (not a test module: pytest collects test_*.py)."""

import copy
import hashlib
import json
import os

DELETE = object()  # a value for edited(): delete the key instead

# a sweep point as small as it gets (one step at grid 6), in this process
TINY_SWEEP = dict(grid=6, max_steps=1, tol=1e-6, scan=(8, 8), executor="serial", progress=False)


def write_json(tmp_path, doc, name="r.json"):
    """``doc`` written as JSON to tmp_path/name; the path."""
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def edited(doc, *keys_and_value):
    """A deep copy of ``doc`` with doc[k0][k1]...[kn] set to the last argument (DELETE: the key
    deleted)."""
    d = copy.deepcopy(doc)
    *keys, value = keys_and_value
    node = d
    for k in keys[:-1]:
        node = node[k]
    if value is DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return d


def tree_digest(path):
    """Every file of a folder (name and bytes), to show that nothing was written."""
    h = hashlib.sha256()
    for root, dirs, files in sorted(os.walk(path)):
        dirs.sort()
        for f in sorted(files):
            p = os.path.join(root, f)
            h.update(os.path.relpath(p, path).encode())
            with open(p, "rb") as fh:
                h.update(fh.read())
    return h.hexdigest()


def regions_only(model, target, **options):
    """stepreach.compute_regions without the viability kernel and without progress output."""
    import stepreach

    return stepreach.compute_regions(model, target, kernel=False, progress=False, **options)


EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[2] / "examples"


def example(name):
    """The module of examples/<name>.py, run as ``python examples/<name>.py`` would run it
    (its folder on sys.path, for the module it shares with the other examples)."""
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(EXAMPLES))
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(EXAMPLES))
    return mod


def corrupt_extended_end(reg, n, c, i, k, side, shift):
    """A copy of reg with end ``side`` of interval k of extended[c][n][i] moved by ``shift``,
    its witness with it."""
    import numpy as np

    bad = copy.deepcopy(reg)
    name = reg.control_names[c]
    iv = np.array(bad.extended[name][n][i])
    iv[k, side] += shift
    u = np.array(bad.extended_ends[name][n][i])
    u[k, side, c] += shift
    ext = {m: [list(s) for s in bad.extended[m]] for m in reg.control_names}
    ends = {m: [list(s) for s in bad.extended_ends[m]] for m in reg.control_names}
    ext[name][n - 1][i], ends[name][n - 1][i] = iv, u
    bad.extended, bad.extended_ends = ext, ends
    return bad
