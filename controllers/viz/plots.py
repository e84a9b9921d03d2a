"""Figures of a recorded run, as PNG files, with matplotlib (headless, Agg backend).

:func:`save_figures` writes, for a :class:`~controllers.simulation.SimulationResult` of a
scenario:

- ``path.png``: the thesis-style path figure: the reference path, the executed tool path, the
  walls (at their position at the end of the run, and at the start if they move), the start and
  end points, with equal aspect, in the thesis's units (m for the planar arm; for the CRS arm the
  two panels of Fig 4.12, top view and side view, in inches);
- ``clearance.png``: the signed distance of every checked point to every obstacle against time,
  with the safety distance;
- ``joints.png``: joint torques and joint positions against time;
- ``solver.png`` (local runs): OSQP's solve time and the fallback level of every tick.

:func:`sweep_figure` draws a sweep's table (``sweep.png``): penetration and deviation against
each swept parameter, or, for random layouts alone, their distributions.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")  # never a window: the figures are files

import matplotlib.pyplot as plt
import numpy as np
from scipy.spatial import ConvexHull

from avoidance.collision import CollisionPairs, urdf_geometry
from avoidance.geometry import Sphere, Wall
from avoidance.points import point_clearances
from avoidance.shapes import ConvexSolid
from controllers.online.report import FALLBACKS
from controllers.scenarios import Scenario
from controllers.simulation import SimulationResult
from controllers.viz.solids import solid_outline
from robots.analytic import INCH
from robots.robot import Robot

__all__ = ["comparison_figure", "draw_obstacles", "save_figures", "sweep_figure", "view_scale"]

_DPI = 100


def save_figures(
    robot: Robot, scenario: Scenario, result: SimulationResult, folder: str | FilePath
) -> list[FilePath]:
    """Write the run's PNG figures to ``folder``; returns their paths."""
    folder = FilePath(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [
        _path_figure(scenario, result, folder / "path.png"),
        _clearance_figure(robot, scenario, result, folder / "clearance.png"),
        _joints_figure(robot, result, folder / "joints.png"),
    ]
    if "solve_time" in result.diagnostics:
        paths.append(_solver_figure(result, folder / "solver.png"))
    return paths


def view_scale(scenario: Scenario) -> tuple[float, str]:
    """The factor from metres to the scenario's plot unit, and the unit's name."""
    return (1.0 / INCH, "in") if scenario.plot_unit == "in" else (1.0, "m")


def _views(scenario: Scenario) -> tuple[float, str, list[tuple[int, int, str]]]:
    scale, unit = view_scale(scenario)
    if unit == "in":
        return scale, unit, [(0, 1, "top view"), (0, 2, "side view")]
    return scale, unit, [(0, 1, "")]


def draw_obstacles(
    ax, scenario: Scenario, axes: tuple[int, int], t: float, scale: float, color: str = "tab:orange"
) -> None:
    """Draw the scenario's obstacles on ``ax`` (world axes ``axes``) at time ``t`` (s).

    A moving obstacle is drawn also where it was at t = 0, dashed.
    """
    for ob in scenario.walls:
        _obstacle_artists(ax, ob, axes, t, scale, {"color": color, "lw": 2.0, "label": ob.name})
        if getattr(ob, "moving", False):
            _obstacle_artists(
                ax,
                ob,
                axes,
                0.0,
                scale,
                {"color": color, "lw": 1.0, "ls": "--", "label": f"{ob.name} at t = 0"},
            )


def _obstacle_artists(ax, ob, axes: tuple[int, int], t: float, scale: float, style: dict):
    i, j = axes
    lo, hi = ax.get_xlim(), ax.get_ylim()
    if isinstance(ob, Wall):
        n = ob.normal[[i, j]]
        if np.linalg.norm(n) < 1e-9:
            return  # the wall is parallel to this view
        n_len = float(np.linalg.norm(n))
        # points p of the view plane with n . p = offset (the rest of p on the axes' plane)
        offset = ob.offset_at(t) * scale / n_len
        n = n / n_len
        tangent = np.array([-n[1], n[0]])
        span = 2.0 * max(hi[1] - lo[1], lo[1] - hi[1], hi[0] - lo[0], 1e-3)
        centre = np.array([np.mean(lo), np.mean(hi)])
        foot = centre + (offset - centre @ n) * n
        a, b = foot - span * tangent, foot + span * tangent
        ax.plot([a[0], b[0]], [a[1], b[1]], **style)
    elif isinstance(ob, Sphere):
        c = ob.center_at(t)[[i, j]] * scale
        ax.add_patch(plt.Circle(c, ob.radius * scale, fill=False, **style))
    elif isinstance(ob, ConvexSolid):  # its outline seen along the view's normal
        points = (solid_outline(ob, t) + ob.center_at(t))[:, [i, j]] * scale
        hull = ConvexHull(points)
        ax.add_patch(plt.Polygon(points[hull.vertices], closed=True, fill=False, **style))


def _path_figure(scenario: Scenario, result: SimulationResult, out: FilePath) -> FilePath:
    scale, unit, views = _views(scenario)
    fig, axes = plt.subplots(1, len(views), figsize=(6 * len(views), 5.5), dpi=_DPI, squeeze=False)
    t0, t1 = scenario.loop
    ref = scenario.reference()
    clipped = scenario.clipped_reference()
    loop = np.linspace(t0, t1, 600)
    ref_pts = np.array([ref.position(t) for t in loop]) * scale
    clip_pts = np.array([clipped.position(t) for t in loop]) * scale
    ee = result.ee * scale
    for ax, (i, j, title) in zip(axes[0], views, strict=True):
        ax.plot(ref_pts[:, i], ref_pts[:, j], "--", color="0.55", lw=1.2, label="reference path")
        ax.plot(
            clip_pts[:, i],
            clip_pts[:, j],
            ":",
            color="tab:green",
            lw=1.5,
            label="avoidance (clipped) path",
        )
        ax.plot(ee[:, i], ee[:, j], color="tab:blue", lw=1.4, label="executed tool path")
        ax.plot(*ee[0, [i, j]], "o", color="tab:red", label="start point")
        ax.plot(
            *(np.asarray(scenario.path.start) * scale)[[i, j]],
            "s",
            color="k",
            label="end point (path start)",
        )
        data = np.vstack([ref_pts[:, [i, j]], ee[:, [i, j]]])
        lo, hi = data.min(axis=0), data.max(axis=0)
        centre, half = 0.5 * (lo + hi), 0.6 * max(float(np.max(hi - lo)), 1e-3)
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_aspect("equal", adjustable="box")
        draw_obstacles(ax, scenario, (i, j), result.t[-1], scale)
        ax.set_xlim(centre[0] - half, centre[0] + half)  # the obstacles do not rescale the view
        ax.set_ylim(centre[1] - half, centre[1] + half)
        names = "xyz"
        ax.set_xlabel(f"{names[i]} ({unit})")
        ax.set_ylabel(f"{names[j]} ({unit})")
        ax.grid(True, alpha=0.3)
        if title:
            ax.set_title(title)
    axes[0][0].legend(loc="best", fontsize=8)
    method = result.metadata.get("method", "")
    title = textwrap.fill(f"{scenario.name} ({method}): {scenario.description}", 110)
    fig.suptitle(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def _clearance_figure(
    robot: Robot, scenario: Scenario, result: SimulationResult, out: FilePath
) -> FilePath:
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=_DPI)
    if scenario.points != ():
        clear = point_clearances(robot, result.q, scenario.walls, scenario.points, result.t)
        points = scenario.points or (None,)
        for p in range(clear.shape[1]):
            for o, ob in enumerate(scenario.walls):
                label = f"{points[p].label if points[p] else 'tool'} - {ob.name}"
                ax.plot(result.t, clear[:, p, o] * 1e3, lw=1.2, label=label)
    if scenario.geometry is not None:
        _geometry_clearances(ax, robot, scenario, result)
    ax.axhline(0.0, color="tab:red", lw=1.0, ls="--", label="contact (0)")
    ax.axvspan(*scenario.loop, color="0.9", zorder=0, label="the loop")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("clearance (mm)")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def _geometry_clearances(ax, robot: Robot, scenario: Scenario, result: SimulationResult) -> None:
    """The URDF collision geometry's smallest distance to each obstacle (and itself), in mm."""
    args = dict(self_collision=scenario.self_collision, reach=1e9, per_link=False)
    pairs = CollisionPairs(robot, scenario.walls, urdf_geometry(scenario.geometry), **args)
    ticks = np.arange(0, len(result.t), 5)
    zero = np.zeros(robot.nv)
    d = np.array([pairs.terms(result.q[k], zero, result.t[k]).d for k in ticks])
    groups = {ob.name: ~pairs.own & (pairs.second == j) for j, ob in enumerate(scenario.walls)}
    if scenario.self_collision:
        groups["its own links"] = pairs.own
    for name, mine in groups.items():
        if np.any(mine):
            ax.plot(
                result.t[ticks], d[:, mine].min(axis=1) * 1e3, lw=1.2, label=f"geometry - {name}"
            )


def _joints_figure(robot: Robot, result: SimulationResult, out: FilePath) -> FilePath:
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), dpi=_DPI, sharex=True)
    names = robot.joint_names or [str(i) for i in range(robot.nv)]
    for i in range(robot.nv):
        top.plot(result.t, result.tau[:, i], lw=1.0, label=names[i])
    for i in range(robot.nq):
        bottom.plot(result.t, result.q[:, i], lw=1.0, label=names[i] if i < len(names) else i)
    top.set_ylabel("torque (N m)")
    bottom.set_ylabel("joint position (rad)")
    bottom.set_xlabel("t (s)")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best", ncol=2)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def _solver_figure(result: SimulationResult, out: FilePath) -> FilePath:
    d = result.diagnostics
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5), dpi=_DPI, sharex=True)
    top.semilogy(result.t, np.maximum(d["solve_time"], 1e-7) * 1e3, lw=0.8, label="OSQP solve")
    if "tick_time" in d:
        top.semilogy(result.t, d["tick_time"] * 1e3, lw=0.8, alpha=0.7, label="whole tick")
    top.set_ylabel("time (ms)")
    top.legend(fontsize=8)
    bottom.step(result.t, d["status"], where="post", lw=1.0)
    bottom.set_yticks(range(len(FALLBACKS)), FALLBACKS)  # the same level numbers for every form
    bottom.set_ylabel("fallback")
    bottom.set_xlabel("t (s)")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def sweep_figure(
    rows: list[dict], swept: list[str], png: str | FilePath, units: Mapping[str, str] | None = None
) -> FilePath | None:
    """A sweep's figure, ``png``: penetration and deviation (mm) against the swept parameters.

    ``units`` names the parameters' SI units for the axes (``q0_<i>`` are in rad).

    Up to four numeric swept parameters, one column each; when nothing numeric was swept
    (random layouts alone), histograms of clearance and deviation.
    Returns ``png``, or None when no variant succeeded.
    """
    ok = [r for r in rows if r.get("status") == "ok"]
    if not ok:
        return None
    numeric = [
        k
        for k in swept
        if all(isinstance(r.get(k), int | float) and not isinstance(r.get(k), bool) for r in ok)
    ][:4]
    metrics = (("max_penetration", "max penetration (mm)"), ("max_deviation", "max deviation (mm)"))
    if numeric:
        fig, axes = plt.subplots(2, len(numeric), figsize=(4.2 * len(numeric), 6.4), squeeze=False)
        for j, key in enumerate(numeric):
            x = np.array([r[key] for r in ok], dtype=float)
            for i, (metric, label) in enumerate(metrics):
                ax = axes[i, j]
                y = np.array([r[metric] for r in ok], dtype=float) * 1e3
                ax.plot(x, y, "o", alpha=0.6, ms=4)
                values = np.unique(x)
                ax.plot(
                    values, [np.median(y[x == v]) for v in values], "-", color="C3", label="median"
                )
                if values.size > 2 and values.min() > 0 and values.max() / values.min() >= 20:
                    ax.set_xscale("log")
                unit = (units or {}).get(key, "rad" if key.startswith("q0_") else "")
                ax.set_xlabel(f"{key} ({unit})" if unit else key)
                ax.set_ylabel(label)
                ax.grid(True, alpha=0.3)
                if i == 0 and j == 0:
                    ax.legend(fontsize=8)
    else:
        fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.6), squeeze=False)
        for ax, (metric, label) in zip(
            axes[0], (("min_clearance", "min clearance (mm)"), metrics[1]), strict=True
        ):
            ax.hist(np.array([r[metric] for r in ok], dtype=float) * 1e3, bins=40)
            ax.set_xlabel(label)
            ax.set_ylabel("variants")
            ax.grid(True, alpha=0.3)
    fig.suptitle(f"sweep: {len(ok)} variants ok, {len(rows) - len(ok)} failed", fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=_DPI)
    plt.close(fig)
    return FilePath(png)


def comparison_figure(
    sc: Scenario, results: dict[str, SimulationResult], out: str | FilePath
) -> FilePath:
    """``compare.png``: the executed tool paths of several runs over the reference and walls."""
    scale, unit = view_scale(sc)
    fig, ax = plt.subplots(figsize=(7, 6), dpi=100)
    t0, t1 = sc.loop
    loop = np.linspace(t0, t1, 600)
    ref = np.array([sc.reference().position(t) for t in loop]) * scale
    ax.plot(ref[:, 0], ref[:, 1], "--", color="0.5", label="reference path")
    for label, r in results.items():
        window = r.t >= t0 - 0.05
        ax.plot(r.ee[window, 0] * scale, r.ee[window, 1] * scale, lw=1.2, label=label)
    lo, hi = ref.min(axis=0), ref.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.7 * float(np.max(hi - lo))
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal", adjustable="box")
    draw_obstacles(ax, sc, (0, 1), t1, scale, color="k")
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"{sc.name}: the loop, every pipeline", fontsize=9)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return FilePath(out)
