"""The layout a newcomer reads: layers that import one way, and sizes that fit on a screen.

- Imports flow one way: ``robots`` <- ``avoidance`` <- ``controllers``; inside ``avoidance``:
  the base modules <- ``qp`` <- ``terms`` and ``planning``; inside ``controllers``: ``laws`` <-
  ``online`` (its shared parts <- ``single_step`` <- ``horizon`` <- ``two_rate``), ``plants``
  and ``simulation`` <- ``scenarios`` <- ``viz`` <- ``experiments`` <-
  ``cli``. A module imports from its own layer or those before it, lazily or not; nothing
  imports ``benchmarks`` or ``tests``.
- No function longer than 60 code lines (docstrings and comments not counted), no class longer
  than 300 lines, no module longer than 500 lines.
- ``# fmt: skip`` only where a table reads better: a handful in the whole code.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("robots", "avoidance", "controllers")

# rank of each layer; a module may import any module whose rank is at most its own
RANKS = {
    "robots": 0,
    "avoidance": 10,
    "avoidance.qp": 11,
    "avoidance.terms": 12,
    "avoidance.collision": 13,
    "avoidance.stops.geometry_clearance": 13.5,  # the stops' side of the collision shapes
    "avoidance.planning": 14,  # the planner's capsule rows are the collision layer's
    "controllers": 20,
    "controllers.laws": 20,
    "controllers.online": 21,  # the forms' shared parts
    "controllers.online.single_step": 21.1,
    "controllers.online.horizon": 21.2,  # its rung is a single-step tick
    "controllers.online.two_rate": 21.3,  # its planner is the look-ahead QP
    "controllers.simulation": 21,
    "controllers.plants": 21,
    "controllers.scenarios": 22,
    "controllers.viz": 23,
    "controllers.experiments": 24,
    "controllers.cli": 25,
    "controllers.cli_parser": 25,  # the command's parser, beside it
}
# modules that gather a package's names for its users: they import from every layer below
GATHERING = {"controllers", "avoidance", "robots", "controllers.online"}


def _modules() -> list[tuple[str, Path]]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out.append((".".join(parts), path))
    return out


def _rank(module: str) -> int | None:
    """The rank of the longest layer prefix of ``module`` (None outside the packages)."""
    parts = module.split(".")
    for i in range(len(parts), 0, -1):
        name = ".".join(parts[:i])
        if name in RANKS:
            return RANKS[name]
    return None


def _imports(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
            names += [f"{node.module}.{alias.name}" for alias in node.names]
    return names


def _layer_of(module: str) -> str:
    """The layer ``_rank`` used for ``module`` (for messages)."""
    parts = module.split(".")
    prefixes = (".".join(parts[:i]) for i in range(len(parts), 0, -1))
    return next(p for p in prefixes if p in RANKS)


def test_the_layer_table_covers_every_module():
    for module, _path in _modules():
        assert _rank(module) is not None, module


@pytest.mark.parametrize(("module", "path"), _modules(), ids=[m for m, _ in _modules()])
def test_imports_flow_one_way(module, path):
    if module in GATHERING:
        return
    own = _rank(module)
    for name in _imports(path):
        assert not name.startswith(("benchmarks", "tests")), (module, name)
        rank = _rank(name)
        if rank is None:  # a third-party or standard module
            continue
        assert rank <= own, f"{module} ({_layer_of(module)}) imports {name}"


def _code_lines(node: ast.AST, lines: list[str]) -> int:
    """Lines of ``node`` that hold code: docstrings, comments and blank lines not counted."""
    keep = set(range(node.lineno, node.end_lineno + 1))
    for inner in ast.walk(node):
        body = getattr(inner, "body", None)
        if isinstance(inner, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) and body:
            first = body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                keep -= set(range(first.lineno, first.end_lineno + 1))
    return sum(1 for i in keep if lines[i - 1].strip() and not lines[i - 1].strip().startswith("#"))


def test_no_function_module_or_class_is_too_long():
    too_long = []
    for module, path in _modules():
        text = path.read_text()
        lines = text.splitlines()
        if len(lines) > 500:
            too_long.append(f"module {module}: {len(lines)} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                if (n := _code_lines(node, lines)) > 60:
                    too_long.append(f"function {module}.{node.name}: {n} code lines")
            elif isinstance(node, ast.ClassDef):
                if (n := node.end_lineno - node.lineno + 1) > 300:
                    too_long.append(f"class {module}.{node.name}: {n} lines")
    assert not too_long, too_long


def test_formatting_is_skipped_only_for_a_handful_of_tables():
    skips = []
    for folder in (*PACKAGES, "tests", "benchmarks"):
        for path in (ROOT / folder).rglob("*.py"):
            for i, line in enumerate(path.read_text().splitlines(), 1):
                if line.rstrip().endswith("# fmt: " + "skip"):
                    skips.append(f"{path.name}:{i}")
    assert len(skips) <= 5, skips
