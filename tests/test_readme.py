"""The README's worked example runs: its code block, executed as it is written there."""

from __future__ import annotations

from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def _block(marker: str) -> str:
    """The python code block right after the HTML comment ``marker`` in the README."""
    text = README.read_text()
    start = text.index(f"<!-- example: {marker} -->")
    start = text.index("```python\n", start) + len("```python\n")
    return text[start : text.index("```", start)]


def test_the_worked_example_of_a_new_row_family_runs():
    code = _block("a new row family")
    namespace: dict = {"__name__": "readme_example"}
    exec(compile(code, "README.md (a new row family)", "exec"), namespace)
    assert "JointAccelerationLimits" in namespace and "gentle" in namespace
