"""The fast inner loop: ``make test-fast`` (``pytest --fast``), from a committed durations record.

``tests/data/durations.json`` holds each test's wall time in the full suite (setup, call and
teardown, seconds), written by ``make durations`` (``pytest --record-durations PATH``).
``--fast`` leaves out every test recorded over :data:`FAST_LIMIT` seconds and every test of the
modules in :data:`OUTSIDE` (a real browser, the network), and scales the property tests' example
counts by ``ARMGUARD_PROPERTY_SCALE`` (:func:`examples`; ``make test-fast`` sets 0.1). A test
not in the record (a new one) runs. ``make test`` runs everything, as CI does.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

RECORD = Path(__file__).parent / "data" / "durations.json"
FAST_LIMIT = 1.0  # s: a test recorded slower than this is left to the full suite
OUTSIDE = ("test_playback.py", "test_wheel.py")  # headless Chromium; the network (marked)


def examples(n: int) -> int:
    """A property's example count ``n`` times ``ARMGUARD_PROPERTY_SCALE`` (at least 1)."""
    scale = float(os.environ.get("ARMGUARD_PROPERTY_SCALE", "1"))
    return max(1, round(n * scale))


def recorded() -> dict[str, float]:
    """The durations record (test id to seconds); empty if there is none."""
    return json.loads(RECORD.read_text()) if RECORD.exists() else {}


def left_out(nodeid: str, record: dict[str, float]) -> bool:
    """Whether ``--fast`` leaves the test out: too slow when last recorded, or outside."""
    module = nodeid.split("::", 1)[0].rsplit("/", 1)[-1]
    return module in OUTSIDE or record.get(nodeid, 0.0) > FAST_LIMIT


def write_record(path: Path, durations: dict[str, float]) -> None:
    """The durations (s) as JSON, sorted by test id, rounded to 10 ms."""
    rows = {k: round(v, 2) for k, v in sorted(durations.items())}
    path.write_text(json.dumps(rows, indent=0) + "\n")
