"""Shared helpers of the benchmark scripts: machine description, timing, result files."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import statistics
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"

PACKAGES = ("armguard", "pin", "osqp", "numpy", "scipy", "qpsolvers", "pin-pink", "daqp",
            "proxsuite", "quadprog")  # fmt: skip


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_header() -> str:
    versions = []
    for name in PACKAGES:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            continue
    return "\n".join([
        f"- date: {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- machine: {cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        f"- packages: {', '.join(versions)}",
    ])  # fmt: skip


def repeat(fn: Callable[[], object], n: int) -> list[float]:
    """Wall times (s) of ``n`` calls of ``fn``."""
    out = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def median(xs: list[float]) -> float:
    return statistics.median(xs)


def write(name: str, title: str, body: str) -> Path:
    """Print ``body`` and write it with the machine header to ``results/<name>.md``."""
    RESULTS.mkdir(exist_ok=True)
    text = f"# {title}\n\n{machine_header()}\n\n{body.rstrip()}\n"
    path = RESULTS / f"{name}.md"
    path.write_text(text)
    print(text)
    return path
