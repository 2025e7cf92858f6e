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
