"""A sweep: the single-step QP on Fig 4.8 over two gains, in parallel on Dask.

    python examples/sweep.py [--quick]

Writes ``out/fig4_8/sweep/`` (results.jsonl, results.csv, results.md, sweep.png) and prints the
table. ``--quick`` runs the variants serially (no Dask cluster), two of them.
"""

from __future__ import annotations

import sys

import controllers

quick = "--quick" in sys.argv
table = controllers.sweep(
    "fig4_8",
    grid={"kp": [60.0, 200.0] if quick else [35.0, 95.0, 200.0, 400.0]},
    method="single-step",
    workers=0 if quick else None,
    out="out",
    overwrite=True,
    figures=not quick,
    frame=False,
)
for row in table:
    print(f"kp {row['kp']:6.0f}: deviation {row['max_deviation'] * 1e3:.2f} mm")
assert all(row["max_penetration"] <= 5e-5 for row in table)
