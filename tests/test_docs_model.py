"""Docstrings cite docs/model.md by section (``docs/model.md §4.2``): every cited section is a heading
there, and nothing cites the design notes that are not in the repository."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CITE = re.compile(r"docs/model\.md §(\d+(?:\.\d+)*)")
HEADING = re.compile(r"^#{1,6} §(\d+(?:\.\d+)*) ", re.MULTILINE)
SOURCES = ("shared", "services", "clients", "tests")


def python_files() -> list[Path]:
    return sorted(p for top in SOURCES for p in (ROOT / top).rglob("*.py") if ".venv" not in p.parts)


def docstrings(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), str(path))
    nodes = [
        tree,
        *(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)),
    ]
    return [d for n in nodes if (d := ast.get_docstring(n, clean=False))]


def test_every_cited_section_of_docs_model_is_a_heading():
    sections = set(HEADING.findall((ROOT / "docs" / "model.md").read_text()))
    assert {"1", "2", "3", "4.2", "5", "6.2"} <= sections  # the page is there and numbered
    cited: dict[str, list[str]] = {}
    for path in python_files():
        for doc in docstrings(path):
            for section in CITE.findall(doc):
                cited.setdefault(section, []).append(str(path.relative_to(ROOT)))
    assert len(cited) >= 8, f"docstrings cite docs/model.md: {sorted(cited)}"
    missing = {s: files for s, files in cited.items() if s not in sections}
    assert not missing, f"cited but not headings of docs/model.md: {missing}"


def test_no_docstring_cites_the_design_notes_outside_the_repository():
    stale = [
        str(path.relative_to(ROOT)) for path in python_files() if re.search(r"\bDESIGN §", path.read_text())
    ]
    assert stale == []
