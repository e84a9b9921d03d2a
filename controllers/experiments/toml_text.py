"""TOML as text: writing plain data out, and finding the line a key of it was read from.

The standard library reads TOML (``tomllib``) but does not write it; a scenario file is plain
data of a few kinds (strings, booleans, numbers, arrays of them, tables, arrays of tables), and
:func:`dumps` writes exactly those. Floats are written with ``repr``, which reads back to the
same double, so a file round-trips bit for bit.

:func:`key_lines` maps every key of a file to its line, so that an error found after parsing
(``tomllib`` gives lines for syntax errors only) can say where the bad value is.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from typing import Any

__all__ = ["dumps", "key_lines", "line_of"]

Where = tuple[str | int, ...]

# patterns (``re`` caches them compiled)
_BARE_KEY = r"^[A-Za-z0-9_-]+$"
_ARRAY_HEADER = r"^\s*\[\[\s*([^\]]+?)\s*\]\]"
_TABLE_HEADER = r"^\s*\[\s*([^\]\[]+?)\s*\]"
_KEY = r"^\s*([A-Za-z0-9_\-.\s\"]+?)\s*="


def dumps(data: Mapping[str, Any], header: str = "") -> str:
    """``data`` as TOML text, ``header`` (lines without the ``#``) as a comment on top."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    body = _table(data, ())
    if lines and body and body[0]:
        lines.append("")
    return "\n".join(lines + body).rstrip("\n") + "\n"


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


def _table(data: Mapping[str, Any], prefix: tuple[str, ...]) -> list[str]:
    """The lines of one table: its plain keys first, then its tables and arrays of tables."""
    lines = [
        f"{_key(k)} = {_value(v)}"
        for k, v in data.items()
        if not isinstance(v, Mapping) and not _is_table_array(v)
    ]
    for k, v in data.items():
        name = ".".join(_key(p) for p in (*prefix, k))
        if isinstance(v, Mapping):
            inner = _table(v, (*prefix, k))
            implicit = inner and inner[0] == ""  # only tables inside: no header of its own
            lines += inner if implicit else ["", f"[{name}]", *inner]
        elif _is_table_array(v):
            for item in v:
                lines += ["", f"[[{name}]]", *_table(item, (*prefix, k))]
    return lines


def _key(key: str) -> str:
    return key if re.match(_BARE_KEY, key) else _string(key)


def _string(text: str) -> str:
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, (list, tuple)):
        items = [_value(v) for v in value]
        if value and all(isinstance(v, (list, tuple)) for v in value):
            return "[\n" + "".join(f"    {item},\n" for item in items) + "]"
        return "[" + ", ".join(items) + "]"
    raise TypeError(f"no TOML form for {type(value).__name__}")


def _names(header: str) -> list[str]:
    return [part.strip().strip('"') for part in header.split(".")]


def key_lines(text: str) -> dict[Where, int]:
    """Every key and table of ``text`` (TOML) to its line number (1-based).

    A key is its path: table names, the index of an element of an array of tables, the key
    (``("obstacles", 1, "radius")``). A value spread over lines is at its key's line.
    """
    lines: dict[Where, int] = {}
    counts: dict[Where, int] = {}
    table: Where = ()

    def resolve(names: list[str]) -> Where:
        path: Where = ()
        for name in names:
            path = (*path, name)
            if path in counts:
                path = (*path, counts[path] - 1)
        return path

    for number, line in enumerate(text.splitlines(), start=1):
        if match := re.match(_ARRAY_HEADER, line):
            names = _names(match.group(1))
            array = (*resolve(names[:-1]), names[-1])
            counts[array] = counts.get(array, 0) + 1
            table = (*array, counts[array] - 1)
        elif match := re.match(_TABLE_HEADER, line):
            table = resolve(_names(match.group(1)))
        elif match := re.match(_KEY, line):
            lines.setdefault((*table, *_names(match.group(1))), number)
            continue
        else:
            continue
        lines.setdefault(table, number)
    return lines


def line_of(lines: Mapping[Where, int], where: Where) -> int | None:
    """The line of ``where``, else of the nearest table or key that holds it; None if none."""
    for end in range(len(where), 0, -1):
        if where[:end] in lines:
            return lines[where[:end]]
    return None
