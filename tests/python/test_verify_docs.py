"""docs/verify.md: every ```python block runs, in order, in one namespace; the blocks call
their own pytest-style tests (functions named test_*), so a failing claim fails here."""

import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "verify.md"


def python_blocks(path):
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


def test_the_claims_page_runs():
    blocks = python_blocks(DOC)
    assert len(blocks) >= 7
    ns = {"__name__": "verify_md"}
    for k, code in enumerate(blocks):
        exec(compile(code, f"{DOC.name} block {k + 1}", "exec"), ns)
    # every test the page defines was called by its block: one per claim at least
    tests = [name for name in ns if name.startswith("test_")]
    assert len(tests) >= 6
    for name in tests:
        assert re.search(rf"^{name}\(\)", DOC.read_text(), flags=re.M), name
