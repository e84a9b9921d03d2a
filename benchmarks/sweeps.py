"""Sweeps on Dask: the thesis's step-size sweep, the random validation, and how sweeps scale.

Parts (each writes its own results file):

- ``step-size``: SPEC 8's sweep of the thesis law's update step on the planar circle (Fig 4.7,
  Kp 95) beside SPEC's figures -> results/sweep_step_size.md;
- ``validation [--count N] [--method M]``: N random layouts (wall offset and normal, path
  centre, start state) of each thesis arm's local scenario (fig4_7, fig4_12), the worst cases
  and the distributions -> results/sweep_validation_<method>.md, and the tables in
  results/sweeps/<scenario>-<method>.csv (the streamed runs live in out/bench-sweeps/, so
  ``--resume`` continues an interrupted validation);
- ``scaling``: variants per second serially, on 1 and on 2 Dask workers (interleaved, three
  rounds, medians), the scaling efficiency, Dask's overhead per variant against the plain loop,
  a no-op task's round trip and the local cluster's start-up -> results/sweep_scaling.md.

Run: .venv/bin/python benchmarks/sweeps.py step-size | validation | scaling
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from common import RESULTS, write

from controllers.experiments.sweeps import TIMING_COLUMNS, sweep

OUT = Path(__file__).resolve().parent.parent / "out" / "bench-sweeps"
ARMS = ("fig4_7", "fig4_12")
#: SPEC 8: update step (s) -> (max error, penetration) (m) of the verification.
SPEC_STEP_SIZE = {
    0.001: (3.0e-3, 2.4e-3),
    0.002: (5.9e-3, 3.9e-3),
    0.005: (14.6e-3, 8.2e-3),
    0.01: (28.7e-3, 14.7e-3),
    0.02: (58.0e-3, 27.1e-3),
}


def step_size() -> None:
    started = time.perf_counter()
    rows = sweep(
        "fig4_7",
        method="thesis-local",
        grid={"update_step": list(SPEC_STEP_SIZE)},
        out=OUT / "step-size",
        overwrite=True,
        frame=False,
    )
    took = time.perf_counter() - started
    shutil.copy(OUT / "step-size" / "sweep.png", RESULTS / "sweep_step_size.png")
    lines = [
        "| update step | max error, SPEC 8 (mm) | max error, armguard (mm) | penetration, "
        "SPEC 8 (mm) | penetration, armguard (mm) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        spec = SPEC_STEP_SIZE[r["update_step"]]
        lines.append(
            f"| {r['update_step'] * 1e3:g} ms | {spec[0] * 1e3:.1f} | "
            f"{r['max_deviation'] * 1e3:.1f} | {spec[1] * 1e3:.1f} | "
            f"{r['max_penetration'] * 1e3:.1f} |"
        )
    body = (
        "`armguard sweep fig4_7 --method thesis-local --grid "
        "update_step=0.001,0.002,0.005,0.01,0.02` (the thesis law, Kp 95, the planar "
        f"circle), on a local Dask cluster: {took:.1f} s for the {len(rows)} variants.\n\n"
        + "\n".join(lines)
        + "\n\n![step-size sweep](sweep_step_size.png)\n"
    )
    write("sweep_step_size", "SPEC 8's step-size sweep, reproduced by `armguard sweep`", body)


def _which(row: dict, key: str) -> str:
    return f" (#{row['variant']})" if row[key] > 0.0 else " (none)"


def _dist(values: list[float], scale: float, digits: int = 2) -> str:
    a = np.asarray(values) * scale
    return " / ".join(f"{x:.{digits}f}" for x in (np.median(a), np.percentile(a, 95), a.max()))


def validation(count: int, method: str, resume: bool, workers: int | None) -> None:
    parts, tables, figures = [], [], []
    (RESULTS / "sweeps").mkdir(exist_ok=True)
    for name in ARMS:
        folder = OUT / f"{name}-{method}"
        rows = sweep(
            name,
            method=method,
            random=count,
            seed=2026,
            out=folder,
            resume=resume,
            overwrite=not resume,
            workers=workers,
            progress=True,
            frame=False,
        )
        took = sum(r["wall_time"] or 0.0 for r in rows)  # whatever a resume skipped
        shutil.copy(folder / "results.csv", RESULTS / "sweeps" / f"{name}-{method}.csv")
        shutil.copy(folder / "sweep.png", RESULTS / "sweeps" / f"{name}-{method}.png")
        figures.append(f"![{name}, {method}](sweeps/{name}-{method}.png)")
        ok = [r for r in rows if r["status"] == "ok"]
        failed = [r for r in rows if r["status"] != "ok"]
        pen = max(ok, key=lambda r: r["max_penetration"])
        close = min(ok, key=lambda r: r["min_clearance"])
        dev = max(ok, key=lambda r: r["max_deviation"])
        fallbacks = [r["solver_failures"] or 0 for r in ok]
        tables.append(
            f"| {name} | {len(rows)} | {len(ok)} | {len(failed)} | "
            f"{pen['max_penetration'] * 1e3:.3g}{_which(pen, 'max_penetration')} | "
            f"{sum(r['max_penetration'] > 1e-4 for r in ok)} | "
            f"{close['min_clearance'] * 1e3:.3f} (#{close['variant']}) | "
            f"{_dist([r['max_deviation'] for r in ok], 1e3)} (#{dev['variant']}) | "
            f"{_dist([r['rms_tracking_error'] for r in ok], 1e3)} | "
            f"{_dist([r['peak_torque'] for r in ok], 1.0, 0)} | "
            f"{sum(f > 0 for f in fallbacks)} / {sum(fallbacks)} | "
            f"{statistics.median(r['median_tick_time'] for r in ok) * 1e6:.0f} | {took:.0f} |"
        )
        keys = [
            k for k in pen if k.startswith(("wall_", "centre_", "q0_")) and k not in TIMING_COLUMNS
        ]
        worst = ", ".join(f"{k} = {pen[k]:.4f}" for k in keys)
        if pen["max_penetration"] > 0.0:
            parts.append(f"- {name}, worst penetration, variant {pen['variant']}: {worst}")
        worst = ", ".join(f"{k} = {close[k]:.4f}" for k in keys)
        parts.append(f"- {name}, smallest clearance, variant {close['variant']}: {worst}")
        if dev is not pen:
            worst = ", ".join(f"{k} = {dev[k]:.4f}" for k in keys)
            parts.append(f"- {name}, worst deviation, variant {dev['variant']}: {worst}")
        for r in failed[:5]:
            parts.append(f"- {name}, variant {r['variant']} failed: {r['error']}")
    head = (
        "| scenario | variants | ok | failed | worst penetration (mm) | variants > 0.1 mm | "
        "smallest clearance (mm) | max deviation median / p95 / max (mm) | RMS median / p95 "
        "/ max (mm) | peak torque median / p95 / max (N m) | variants with fallbacks / "
        "fallback ticks | median tick (us) | CPU time of the variants (s) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    body = (
        f"`armguard sweep NAME --method {method} --random {count} --seed 2026` on each "
        f"thesis arm's local scenario, on a local Dask cluster (one worker per core). A "
        "layout: the path centre anywhere in a box of a quarter of the reach (kept when the "
        "whole path is reachable with a 10 % margin), the wall's normal turned by up to "
        "30 deg (and tilted by up to 15 deg on the CRS arm), the wall cutting 5-50 % of "
        "the path's extent, the start configuration the scenario's plus up to 0.25 rad a "
        "joint. Deviation is from the wall-clipped reference, over the path.\n\n"
        + head
        + "\n"
        + "\n".join(tables)
        + "\n\nThe worst cases (rerun one with "
        "`controllers.experiments.sweeps.run_variant(scenarios.get(NAME), row)`):\n\n"
        + "\n".join(parts)
        + f"\n\nThe tables: results/sweeps/NAME-{method}.csv; the distributions of "
        "clearance and deviation:\n\n" + "\n".join(figures) + "\n"
    )
    write(
        f"sweep_validation_{method}",
        f"Random validation of the {method!r} controller on both thesis arms",
        body,
    )


def scaling(rounds: int = 3) -> None:
    from dask.distributed import Client, LocalCluster

    grid = {"kp": [80.0, 95.0]}
    count = 12  # 24 variants of ~0.4 s (the single-step form)
    n = 2 * count
    kwargs = dict(method="single-step", grid=grid, random=count, seed=7, frame=False)
    sweep("fig4_7", method="single-step", grid=grid, random=1, workers=0, frame=False)  # warm-up
    warm = {k: _cluster_process(k) for k in (1, 2)}  # clusters that stay up, elsewhere
    for k, (_, address) in warm.items():  # their workers warmed by a first sweep
        sweep("fig4_7", scheduler=address, **{**kwargs, "random": k})
    cases = {
        "serial (no Dask)": dict(workers=0),
        "1 worker, cold cluster": dict(workers=1),
        "2 workers, cold cluster": dict(workers=2),
        "1 worker, warm cluster": dict(scheduler=warm[1][1]),
        "2 workers, warm cluster": dict(scheduler=warm[2][1]),
    }
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(rounds):
        for label, how in cases.items():
            started = time.perf_counter()
            rows = sweep("fig4_7", **kwargs, **how)
            times[label].append(time.perf_counter() - started)
            assert all(r["status"] == "ok" for r in rows)
    client = Client(warm[2][1])
    noop = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        client.gather(client.map(_noop, range(200), pure=False))
        noop.append((time.perf_counter() - t0) / 200)
    client.close()
    for proc, _ in warm.values():
        proc.terminate()
        proc.wait(30)
    startup = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        cluster = LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address="127.0.0.1:0",
            silence_logs=50,
        )
        Client(cluster).close()
        cluster.close()
        startup.append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    rate = {k: n / v for k, v in med.items()}
    serial = "serial (no Dask)"
    lines = [
        "| execution | wall time, median of 3 (s) | variants/s | vs serial |",
        "|---|---|---|---|",
    ]
    for k in times:
        lines.append(f"| {k} | {med[k]:.2f} | {rate[k]:.2f} | {rate[k] / rate[serial]:.2f}x |")
    eff_cold = rate["2 workers, cold cluster"] / (2 * rate["1 worker, cold cluster"])
    eff_warm = rate["2 workers, warm cluster"] / (2 * rate["1 worker, warm cluster"])
    over_cold = (med["1 worker, cold cluster"] - med[serial]) / n
    over_warm = (med["1 worker, warm cluster"] - med[serial]) / n
    body = (
        f"{n} variants (fig4_7 in the single-step form, 12 random layouts x kp 80, 95; "
        f"{med[serial] / n:.2f} s each serially), each execution {rounds} times, "
        "interleaved. A cold cluster is the default `sweep(..., workers=K)`: it starts a "
        "local cluster, its workers import Pinocchio and load the robot on their first "
        "variant, and it stops at the end; a warm one is a cluster already up and used "
        "once, in another process, reached with `scheduler=` (a cluster you keep for many "
        "sweeps).\n\n" + "\n".join(lines) + "\n\n"
        f"- scaling efficiency, 2 workers against 1: {eff_cold:.2f} cold, {eff_warm:.2f} "
        "warm (2 cores, one of them also running the scheduler and this script)\n"
        f"- Dask's overhead per variant against the plain loop (1 worker minus serial, "
        f"over {n}): {over_cold * 1e3:.0f} ms cold, {over_warm * 1e3:.0f} ms warm\n"
        f"- a local cluster of 2 workers, started and stopped: "
        f"{statistics.median(startup):.2f} s; a no-op task's round trip on it: "
        f"{statistics.median(noop) * 1e3:.2f} ms (medians of {rounds})\n"
    )
    write("sweep_scaling", "Sweeps: serial against Dask workers", body)


def _cluster_process(workers: int) -> tuple[subprocess.Popen, str]:
    """A local Dask cluster in its own process (its scheduler off this one's GIL)."""
    code = (
        "import time; from dask.distributed import LocalCluster; "
        f"c = LocalCluster(n_workers={workers}, threads_per_worker=1, host='127.0.0.1', "
        "dashboard_address='127.0.0.1:0', silence_logs=50); "
        "print(c.scheduler_address, flush=True); time.sleep(1e6)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    return proc, proc.stdout.readline().strip()


def _noop(x: int) -> int:
    return x


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("part", choices=("step-size", "validation", "scaling"))
    p.add_argument("--count", type=int, default=1000, help="random layouts per arm (1000)")
    p.add_argument("--method", default="single-step", help="local controller (single-step)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted validation")
    p.add_argument("--workers", type=int, help="local workers (default one per core)")
    a = p.parse_args()
    if a.part == "step-size":
        step_size()
    elif a.part == "validation":
        validation(a.count, a.method, a.resume, a.workers)
    else:
        scaling()


if __name__ == "__main__":
    main()
