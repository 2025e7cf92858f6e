"""docs/testing.md: every ```python block runs, in order, in one namespace; its pytest examples
(functions named test_*) are called with the plugin's models."""

import re
from pathlib import Path

import stepreach

DOC = Path(__file__).resolve().parents[2] / "docs" / "testing.md"


def test_the_guide_examples_run():
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) >= 6
    ns = {"__name__": "testing_md"}
    for k, code in enumerate(blocks):
        exec(compile(code, f"{DOC.name} block {k + 1}", "exec"), ns)
    # the pytest examples, with the models the plugin's fixtures give
    ns["test_eq5"](stepreach.IP())
    ns["test_fig3_regions"](stepreach.IP(p_max=0.25, t_min=0.5), 1e-8)
