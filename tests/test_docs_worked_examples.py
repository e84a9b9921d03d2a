"""Two worked examples of the docs print what their text says: their blocks, run as written.

(Every block of every page also runs in ``test_docs_examples``; these check the figures.)"""

from __future__ import annotations

from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs" / "guides"


def _block(marker: str, page: str) -> str:
    """The python code block right after the HTML comment ``marker`` in a guide."""
    text = (DOCS / page).read_text()
    start = text.index(f"<!-- example: {marker} -->")
    start = text.index("```python\n", start) + len("```python\n")
    return text[start : text.index("```", start)]


def test_the_worked_example_of_a_new_row_family_runs():
    code = _block("a new row family", "architecture.md")
    namespace: dict = {"__name__": "readme_example"}
    exec(compile(code, "architecture.md (a new row family)", "exec"), namespace)
    assert "JointAccelerationLimits" in namespace and "gentle" in namespace


def test_the_plant_example_runs_and_prints_what_it_says():
    code = _block("a plant that is not the model", "plants.md")
    namespace: dict = {"__name__": "readme_example"}
    exec(compile(code, "plants.md (a plant that is not the model)", "exec"), namespace)
    exact, heavy, blind = (
        namespace[k].metrics["max_deviation"] for k in ("exact", "heavy", "blind")
    )
    assert heavy <= 1.5 * exact + 1e-3 < blind  # the observer's work, as the README says
    assert namespace["slippery"].metadata["plant"]["coulomb"] == 1.0
