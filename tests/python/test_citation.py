"""The citation of the paper names its authors as the paper itself does (P. Zaytsev,
S. J. Hasaneini, A. Ruina; ICRA 2015, pp. 6295-6300), in CITATION.cff and in README."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _preferred_citation_authors(text: str) -> list[str]:
    block = text.split("preferred-citation:", 1)[1]
    return re.findall(r"family-names:\s*(\S+)", block)


def test_citation_cff_names_the_papers_authors_and_pages():
    text = (ROOT / "CITATION.cff").read_text()
    assert _preferred_citation_authors(text) == ["Zaytsev", "Hasaneini", "Ruina"]
    block = text.split("preferred-citation:", 1)[1]
    assert re.search(r"start:\s*6295", block) and re.search(r"end:\s*6300", block)
    assert "year: 2015" in block


def test_readme_cites_the_same_authors():
    text = (ROOT / "README.md").read_text()
    assert (
        "P. Zaytsev, S. J. Hasaneini\nand A. Ruina" in text
        or "P. Zaytsev, S. J. Hasaneini and A. Ruina" in text
    )
    assert "Felt" not in text
    assert "Felt" not in (ROOT / "CITATION.cff").read_text()
