"""A thesis figure: Fig 4.7's circle past the wall, the thesis's local law against armguard's.

    python examples/thesis_figure.py [--quick]

Runs the scenario ``fig4_7`` with the thesis's 10 ms local law and armguard's look-ahead QP,
prints their figures and writes ``fig4_7_paths.png`` (the executed tool paths over the wall).
``--quick`` runs the single-step QP instead of the look-ahead one (seconds, not a minute).
"""

from __future__ import annotations

import sys

import matplotlib.pyplot as plt

import controllers

quick = "--quick" in sys.argv
ours = "single-step" if quick else "local"
runs = {m: controllers.run("fig4_7", m) for m in ("thesis-local", ours)}
fig, ax = plt.subplots(figsize=(5, 5))
for method, result in runs.items():
    m = result.metrics
    print(
        f"{method:>12}: deviation {m['max_deviation'] * 1e3:7.2f} mm, "
        f"penetration {m['max_penetration'] * 1e3:.3f} mm"
    )
    ax.plot(result.ee[:, 0], result.ee[:, 1], label=method)
# the thesis's law only pushes the path back (14.7 mm into the wall here); armguard's hard rows
# keep the tool out
assert runs[ours].metrics["max_penetration"] <= 5e-5
ref = runs[ours].ee_ref
ax.plot(ref[:, 0], ref[:, 1], "k:", label="reference")
ax.axvline(0.3, color="grey", lw=3, label="wall x = 0.3 m")
ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal")
ax.legend()
fig.savefig("fig4_7_paths.png", dpi=120)
print("wrote fig4_7_paths.png")
