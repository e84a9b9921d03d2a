"""Shared helpers of the benchmark scripts: machine description, timing, result files."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import statistics
import time
import warnings
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"

PACKAGES = (
    "armguard",
    "pin",
    "osqp",
    "numpy",
    "scipy",
    "qpsolvers",
    "pin-pink",
    "daqp",
    "proxsuite",
    "quadprog",
    "dask",
    "distributed",
)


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
    return "\n".join(
        [
            f"- date: {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
            f"- machine: {cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}",
            f"- packages: {', '.join(versions)}",
        ]
    )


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


# ---------------------------------------------------------------------------------- cases
# One real scenario per arm for the tick benchmarks: the tool runs a circle that crosses a
# wall (half of it behind), so the wall rows switch on and off every loop.

#: Checked points per arm: the tool plus, on the 6- and 7-joint arms, three links (4 rows).
CASE_POINTS = {
    "planar_2link": [("tool", 0.0)],
    "crs_3dof": [("tool", 0.0)],
    "ur5": [("tool0", 0.0), ("wrist_1_link", 0.05), ("wrist_2_link", 0.05), ("forearm_link", 0.05)],
    "panda": [
        ("panda_hand_tcp", 0.0),
        ("panda_link4", 0.06),
        ("panda_link5", 0.06),
        ("panda_link6", 0.06),
    ],
}


def wall_case(name: str, radius: float = 0.12, period: float = 2.0):
    """(robot, points, wall, reference, q0) of an arm's circle across a wall.

    The circle starts at the tool's position at q0 (the thesis arms: the path start of their
    thesis figure), in the vertical plane of the world x axis; the wall's plane holds the
    circle's centre, so the tool is inside the wall half the time if nothing stops it.
    """
    import numpy as np

    with warnings.catch_warnings():  # the 0.1 path (it warns): revision.py runs 0.1 too
        warnings.simplefilter("ignore", DeprecationWarning)
        from controllers.runner import start_configuration

    import robots
    from avoidance import Circle, Point, Wall
    from controllers import scenarios

    robot = robots.load(name)
    points = [Point(frame, radius=r) for frame, r in CASE_POINTS[name]]
    if name in ("planar_2link", "crs_3dof"):
        sc = scenarios.get("fig4_7" if name == "planar_2link" else "fig4_12")
        q0 = start_configuration(robot, sc)
        return robot, points, sc.walls[0], sc.path, q0
    q0 = robot.q0.copy()
    p0 = robot.ee_position(q0)
    centre = p0 + np.array([radius, 0.0, 0.0])
    path = Circle(
        centre,
        radius,
        2.0 * np.pi / period,
        axes=((1, 0, 0), (0, 0, 1)),
        start_angle=np.pi,
        turns=2.0,
    )
    wall = Wall((-1.0, 0.0, 0.0), -centre[0], name=f"wall x <= {centre[0]:.3f} m")
    return robot, points, wall, path, q0


def record(robot, controller, path, q0, duration: float | None = None):
    """The closed loop (RK4 plant at 1 ms) of ``controller`` on ``path``; returns the ticks as
    (t, q, v, x_ref, xd_ref, xdd_ref) tuples, to be replayed by fresh controllers."""
    from controllers import simulate

    duration = path.duration if duration is None else duration
    result = simulate(
        robot,
        lambda t, q, v: controller.torque(q, v, *path.sample(t), t=t),
        duration=duration,
        dt=1e-3,
        q0=q0,
    )
    return [
        (t, q, v, *path.sample(t)) for t, q, v in zip(result.t, result.q, result.v, strict=True)
    ]


def percentile(xs, p: float) -> float:
    import numpy as np

    return float(np.percentile(xs, p))


class Replay:
    """A fresh controller replaying recorded ticks a block at a time: the tick without the plant.

    Replaying the states of a recorded closed loop gives the controller the same QPs and warm
    starts as the loop had; at the end of the recording it starts over (after a ``reset()``).

    Args:
        controller: An on-line controller (fresh).
        ticks: The recording of :func:`record`.
        check: Run the tick with input validation.
        warmup: Ticks not counted.
        count: Ticks counted (default the recording's length).

    Attributes:
        times: Wall time of each counted tick (s), without a wait for a due plan (the
            ``"worker"`` planner: the loop's own call).
        plan_times: The planner's time of each plan received (s).
        osqp: OSQP's own solve time of each (s).
        rows_on: Distance rows switched on at each.
        phases: The controller's ``phase_times`` at each, if it has them.
    """

    def __init__(
        self, controller, ticks, *, check: bool = False, warmup: int = 300, count: int | None = None
    ):
        self.c, self.ticks, self.check, self.k = controller, ticks, check, 0
        self.warmup = warmup
        self.target = warmup + (len(ticks) if count is None else count)
        self.times, self.osqp, self.rows_on, self.phases = [], [], [], []
        self.plans, self.plan_times = 0, []

    @property
    def done(self) -> bool:
        return self.k >= self.target

    def block(self, n: int) -> None:
        import time

        c, ticks = self.c, self.ticks
        for _ in range(n):
            t, q, v, x, xd, xdd = ticks[self.k % len(ticks)]
            if self.k and self.k % len(ticks) == 0:
                c.reset()
            started = time.perf_counter()
            c.torque(q, v, x, xd, xdd, t=t, check=self.check)
            elapsed = time.perf_counter() - started
            if self.k >= self.warmup:
                d = c.diagnostics
                self.times.append(elapsed - d.get("plan_wait", 0.0))  # the loop's own call
                if d.get("plans", 0) > self.plans:
                    self.plans = d["plans"]
                    self.plan_times.append(d["plan_time"])
                self.osqp.append(d["solve_time"])
                self.rows_on.append(d["rows_on"])
                if hasattr(c, "phase_times"):
                    self.phases.append(c.phase_times.copy())
            self.k += 1


def interleave(cases: dict, block) -> None:
    """Run every case a block at a time in turn until all are done, so machine noise hits
    them alike. ``block``: ticks per turn, or a function of the case's key giving them."""
    while not all(c.done for c in cases.values()):
        for key, c in cases.items():
            if not c.done:
                c.block(block(key) if callable(block) else block)
