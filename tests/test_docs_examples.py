"""Every Python block of the README and of ``docs/`` runs, as written there, and so does every
script of ``examples/``.

The blocks of one page run in order in one namespace (a page may build on its earlier blocks),
in a temporary working directory, with figures drawn off screen. A block that raises fails its
page's test with the block's first line; an example that stops working fails ``make test``.
"""

from __future__ import annotations

import re
import runpy
import sys
from pathlib import Path

import matplotlib
import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
_BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_blocks(page: Path) -> list[tuple[int, str]]:
    """The page's Python blocks: (line of the opening fence, code)."""
    text = page.read_text()
    return [(text.count("\n", 0, m.start()) + 1, m.group(1)) for m in _BLOCK.finditer(text)]


def _pages_with_code() -> list[Path]:
    return [p for p in PAGES if python_blocks(p)]


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """A working directory of the test's own, figures off screen."""
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.slow
@pytest.mark.parametrize("page", _pages_with_code(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_python_block_of_the_page_runs(page, scratch):
    namespace: dict = {"__name__": f"docs_example_{page.stem}"}
    for line, code in python_blocks(page):
        where = f"{page.relative_to(ROOT)}:{line}"
        exec(compile(code, where, "exec"), namespace)


def test_the_collector_finds_the_blocks():
    """The pages have blocks to run (a broken pattern would make the test above vacuous)."""
    counts = {p.name: len(python_blocks(p)) for p in PAGES}
    assert counts["README.md"] >= 1 and sum(counts.values()) >= 10, counts


@pytest.mark.slow
@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_every_example_script_runs(script, scratch, monkeypatch):
    monkeypatch.setattr(sys, "argv", [str(script), "--quick"])
    monkeypatch.setenv("MPLBACKEND", "Agg")
    runpy.run_path(str(script), run_name="__main__")
