"""meshcat playback of a recorded run: the robot, the obstacles, the paths, the checked points.

:class:`Playback` turns a :class:`~controllers.simulation.SimulationResult` into a meshcat scene
with one animation (keyframes at ``fps`` per second of simulated time), and shows it two ways:

- :meth:`Playback.save_html`: one self-contained HTML file that plays offline from ``file://``
  (meshcat's viewer inlined, the scene and the animation as ``data:`` URLs);
- :meth:`Playback.serve`: a live meshcat viewer on the loopback interface
  (:class:`~controllers.viz.viewer_server.ViewerServer`), the animation playing in real time.

What the scene holds (meshcat paths under ``/meshcat/armguard``, world axes of the robot, SI):

- ``robot/visuals/<geometry name>``: the robot's URDF visuals, named as in the model's
  ``visual_model`` (primitives for the thesis arms, meshes for UR5 and Panda);
- ``obstacles/<name>``: every wall as a translucent slab on its forbidden side, every sphere as
  a translucent ball, animated when they move;
- ``paths/reference`` (blue) and ``paths/executed`` (red): the tool's reference and its
  executed path, as lines;
- ``points/<k>``: each checked point as a small ball, with two halos that switch on and off with
  the local controller's rows: ``points/<k>/rows_on`` (amber) while one of its distance rows is
  switched on, ``points/<k>/binding`` (red) while one of them is binding: why the arm deviates.

The scene root ``/meshcat/armguard`` is turned so that gravity points down the screen (the
planar arm, whose gravity is world -y, is shown in its vertical plane) and shifted so that the
middle of the motion sits at the origin, where the camera looks (:mod:`.framing`).

Visualisation stays out of the control loop: it only reads a recorded result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.geometry import Obstacle, Point, Sphere, Wall, tool_point
from avoidance.points import PointSet
from avoidance.shapes import ConvexSolid
from controllers.scenarios import Scenario, get
from controllers.simulation import SimulationResult
from controllers.viz.framing import Framing, framing, keyframes, wall_axes
from controllers.viz.meshcat_import import Animation, mg
from controllers.viz.solids import solid_geometry, solid_placement
from controllers.viz.static_html import SceneRecorder
from controllers.viz.viewer_server import LOOPBACK, ViewerServer
from robots.errors import InvalidParameter
from robots.loading import load
from robots.robot import Robot
from robots.validate import as_scalar

__all__ = ["COLORS", "ROOT", "Playback"]

#: The scene's root node (meshcat path, under ``/meshcat``).
ROOT = "armguard"

#: Colours of the scene (0xRRGGBB).
COLORS = {
    "reference": 0x1F5FD0,
    "executed": 0xD02020,
    "wall": 0xE08A1E,
    "sphere": 0xE08A1E,
    "solid": 0xE08A1E,
    "point": 0x2E9E44,
    "rows_on": 0xF2B705,
    "binding": 0xE0115F,
}


def _robot_of(result: SimulationResult) -> Robot:
    """The robot a result's metadata names."""
    name = result.metadata.get("robot")
    if not name:
        raise InvalidParameter("robot", None, "a Robot, or a result whose metadata names its robot")
    return load(name)


class Playback:
    """A recorded run as a meshcat scene with its animation.

    Args:
        result: The recorded run (``controllers.run`` or ``controllers.simulate``).
        scenario: Its scenario (obstacles, checked points); default the registered scenario
            named in ``result.metadata["scenario"]``; None there means no obstacles and the tool
            point only.
        robot: The robot; default ``robots.load(result.metadata["robot"])``.
        obstacles: Override the scenario's obstacles.
        points: Override the scenario's checked points.
        fps: Keyframes per second of simulated time (1 to 240); the animation plays in real time.

    Attributes:
        recorder: The recorded scene (:class:`~controllers.viz.static_html.SceneRecorder`).
        frame_ticks: Index of the recorded tick each keyframe shows, shape (F,).
        frame_times: Animation time of each keyframe (s), shape (F,); ``frame_times[k]`` equals
            ``result.t[frame_ticks[k]]``.
        duration: Length of the animation (s).
        root_transform: Placement of the robot's world in meshcat's world (4 x 4).
        framing: The scene's root and camera (:class:`~controllers.viz.framing.Framing`).
        nodes: The meshcat paths of the robot's visual nodes, by geometry name.
    """

    def __init__(
        self,
        result: SimulationResult,
        *,
        scenario: Scenario | str | None = None,
        robot: Robot | None = None,
        obstacles: Sequence[Obstacle] | None = None,
        points: Sequence[Point] | None = None,
        fps: float = 30.0,
    ) -> None:
        if not isinstance(result, SimulationResult):
            raise InvalidParameter("result", type(result).__name__, "a SimulationResult")
        self.fps = as_scalar("fps", fps, low=1.0, high=240.0)
        if scenario is None and result.metadata.get("scenario"):
            scenario = result.metadata["scenario"]
        self.scenario = get(scenario) if isinstance(scenario, str) else scenario
        if robot is None:
            robot = self.scenario.load_robot() if self.scenario else _robot_of(result)
        if robot.nq != result.q.shape[1]:
            want = f"the robot of the result (nq = {result.q.shape[1]})"
            raise InvalidParameter("robot", robot.name, want)
        if robot.visual_model is None:
            raise InvalidParameter("robot", robot.name, "a robot with a visual model")
        self.robot, self.result = robot, result
        sc = self.scenario
        self.obstacles = list(obstacles if obstacles is not None else (sc.walls if sc else ()))
        pts = points if points is not None else (sc.points if sc else None)
        self.points = list(pts) if pts is not None else [tool_point(robot)]
        self.frame_ticks, self.frame_times = keyframes(result.t, self.fps)
        self.duration = float(self.frame_times[-1])
        self._frame(framing(robot, result.q[self.frame_ticks], self._framed()))
        self._states = self._point_states(len(self.points))
        self.recorder = SceneRecorder()
        self._build(self.recorder.visualizer())

    def _framed(self) -> list[np.ndarray]:
        """The framed points besides the arm's (m, (k, 3) each): the reference, the centres."""
        ref = self.result.ee_ref
        extra = [ref[np.all(np.isfinite(ref), axis=1)]]
        solid = (Sphere, ConvexSolid)
        return extra + [ob.center.reshape(1, 3) for ob in self.obstacles if isinstance(ob, solid)]

    def _frame(self, framed: Framing) -> None:
        self.framing = framed
        self.span, self.root_transform = framed.span, framed.root_transform
        self.planar, self.camera = framed.planar, framed.camera

    # ------------------------------------------------------------------ public
    def html(self) -> str:
        """The scene and its animation as one self-contained HTML page."""
        return self.recorder.html(**self._page())

    def _page(self) -> dict[str, str]:
        """The page's title and legend."""
        title = _title(self.result, self.robot)
        states = self._states is not None
        meta = self.result.metadata
        return dict(title=title, overlay=_legend(title, self.duration, self.robot, meta, states))

    def _repr_html_(self) -> str:
        """In a notebook: the playback inline (the page in an iframe, no server)."""
        page = self.html().replace("&", "&amp;").replace('"', "&quot;")
        return f'<iframe srcdoc="{page}" style="width: 100%; height: 480px; border: none"></iframe>'

    def save_html(self, path: str | FilePath) -> FilePath:
        """Write :meth:`html` to ``path`` (e.g. ``out/fig4_7/playback.html``); returns it."""
        path = FilePath(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.recorder.write_html(path, **self._page())
        return path

    def serve(
        self, *, host: str = LOOPBACK, port: int | None = None, loop: bool = False
    ) -> ViewerServer:
        """Start a live meshcat viewer and send it the scene; the animation plays on load.

        Args:
            host: Interface the viewer's HTTP server listens on: the loopback interface by
                default; ``"0.0.0.0"`` exposes it to the network (say so to your users).
            port: HTTP port (default: 7000 or the next free one).
            loop: Repeat the animation forever instead of playing it once.

        Returns:
            The running server (a context manager; ``close()`` stops it). Open ``server.url``.
        """
        server = ViewerServer(host=host, port=port)
        try:
            self.send(server.visualizer, loop=loop)
        except BaseException:
            server.close()
            raise
        return server

    def send(self, visualizer: Any, *, loop: bool = False) -> None:
        """Send the scene to a connected ``meshcat.Visualizer`` (any meshcat server)."""
        self.recorder.replay(visualizer)
        if loop:
            visualizer.set_animation(self._animation, play=True, repetitions=math.inf)

    def _key(self, k: int) -> float:
        """Meshcat's frame number of keyframe ``k``: its recorded time times fps (fractional)."""
        return float(self.frame_times[k]) * self.fps

    # ------------------------------------------------------------------ the scene
    def _build(self, vis: Any) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        robot, root = self.robot, vis[ROOT]
        root.set_transform(self.root_transform)
        x, y, z = self.camera
        vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])
        # meshcat's axes at the robot's world origin; its grid on the robot's floor (none under
        # a planar arm, whose plane is vertical: the grid would cut through it)
        vis["/Axes"].set_transform(self.root_transform)
        if self.planar:
            vis["/Grid"].set_property("visible", False)
        else:
            floor = np.eye(4)
            floor[2, 3] = self.root_transform[2, 3]
            vis["/Grid"].set_transform(floor)
        viz = MeshcatVisualizer(robot.model, None, robot.visual_model)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=f"{ROOT}/robot")
        visual_model, visual_data = robot.visual_model, viz.visual_data
        geoms = visual_model.geometryObjects
        self.nodes = {g.name: f"{ROOT}/robot/visuals/{g.name}" for g in geoms}
        anim = Animation(default_framerate=self.fps)
        model, data = robot.model, viz.data
        # keyframes of the robot
        for k, tick in enumerate(self.frame_ticks):
            pin.forwardKinematics(model, data, self.result.q[tick])
            pin.updateGeometryPlacements(model, data, visual_model, visual_data)
            frame = anim.at_frame(vis, self._key(k))
            for gid, g in enumerate(visual_model.geometryObjects):
                frame[self.nodes[g.name]].set_transform(visual_data.oMg[gid].homogeneous)
            if k == 0:  # the static pose carries the mesh scale; the tracks keep it
                for gid, g in enumerate(visual_model.geometryObjects):
                    T = visual_data.oMg[gid].homogeneous @ np.diag([*g.meshScale, 1.0])
                    vis[self.nodes[g.name]].set_transform(T)
        self._obstacles(vis, anim)
        self._paths(vis)
        self._points(vis, anim)
        vis.set_animation(anim, play=True, repetitions=1)
        self._animation = anim

    def _obstacles(self, vis: Any, anim: Animation) -> None:
        size, depth = 1.2 * self.span, 0.2 * self.span
        # a planar motion is seen square on: a thin slab shows the wall as a band, not a box
        across = 0.25 * self.span if self.planar else size
        centre, plane = self.framing.centre, self.framing.plane_normal
        for i, ob in enumerate(self.obstacles):
            path = f"{ROOT}/obstacles/{_node_name(ob.name, i)}"
            R = wall_axes(ob.normal, plane) if isinstance(ob, Wall) else None
            placement = _obstacle_node(vis[path], ob, R, centre, (depth, size, across))
            if placement is None:  # a user's own obstacle type: nothing we know how to draw
                continue
            vis[path].set_transform(placement(0.0))
            if getattr(ob, "moving", False):
                for k, tick in enumerate(self.frame_ticks):
                    frame = anim.at_frame(vis, self._key(k))
                    frame[path].set_transform(placement(float(self.result.t[tick])))

    def _paths(self, vis: Any) -> None:
        ref = self.result.ee_ref
        ref = ref[np.all(np.isfinite(ref), axis=1)]
        for name, P in (("reference", ref), ("executed", self.result.ee)):
            if len(P) < 2:
                continue
            step = max(1, len(P) // 4000)
            P = np.asarray(P[::step], dtype=np.float32).T
            vis[f"{ROOT}/paths/{name}"].set_object(
                mg.Line(mg.PointsGeometry(P), mg.LineBasicMaterial(color=COLORS[name]))
            )

    def _points(self, vis: Any, anim: Animation) -> None:
        robot = self.robot
        pts = PointSet(robot, self.points)
        data = robot.model.createData()
        radius = max(0.01 * self.span, 0.004)
        on_top = {"depthTest": False}  # drawn through the robot's meshes and the walls
        state = self._states
        nodes = []
        for i, p in enumerate(self.points):
            base = f"{ROOT}/points/{i}"
            r = max(p.radius, radius)
            vis[base].set_object(
                mg.Sphere(r), mg.MeshLambertMaterial(color=COLORS["point"], **on_top)
            )
            for halo, scale in (("rows_on", 1.8), ("binding", 2.4)):
                vis[f"{base}/{halo}"].set_object(
                    mg.Sphere(scale * r),
                    mg.MeshLambertMaterial(
                        color=COLORS[halo], opacity=0.55, transparent=True, **on_top
                    ),
                )
                vis[f"{base}/{halo}"].set_property("visible", False)
            nodes.append(base)
        for k, tick in enumerate(self.frame_ticks):
            qk = self.result.q[tick]
            pin.forwardKinematics(robot.model, data, qk)
            pin.updateFramePlacements(robot.model, data)
            frame = anim.at_frame(vis, self._key(k))
            for i, fid in enumerate(pts.frame_ids):
                T = np.eye(4)
                T[:3, 3] = data.oMf[fid].act(pts.offsets[i])
                frame[nodes[i]].set_transform(T)
                if k == 0:
                    vis[nodes[i]].set_transform(T)
                if state is not None:
                    s = int(state[tick, i])
                    frame[f"{nodes[i]}/rows_on"].set_property("visible", "boolean", s == 1)
                    frame[f"{nodes[i]}/binding"].set_property("visible", "boolean", s == 2)

    def _point_states(self, m: int) -> np.ndarray | None:
        """Per tick and point: 0 free, 1 rows on, 2 binding (worst over the obstacles)."""
        diag = self.result.diagnostics.get("pair_state")
        n_ob = len(self.obstacles)
        if diag is None or n_ob == 0 or diag.ndim != 2 or diag.shape[1] < m * n_ob:
            return None
        points = diag[:, : m * n_ob]  # the collision geometry's pairs follow the points'
        return points.reshape(len(diag), m, n_ob).max(axis=2).astype(int)


def _title(result: SimulationResult, robot: Robot) -> str:
    """The page's title: the scenario (or robot) and the method."""
    meta = result.metadata
    name = meta.get("scenario") or robot.name
    method = meta.get("method")
    return f"armguard: {name}" + (f" ({method})" if method else "")


def _legend(title: str, duration: float, robot: Robot, meta: dict, states: bool) -> str:
    """The page's legend (HTML): the colours, the run, how to replay."""

    def swatch(key: str) -> str:
        return f'<span class="swatch" style="background:#{COLORS[key]:06x}"></span>'

    lines = [
        f"<b>{title}</b>",
        f"{swatch('reference')}reference &nbsp; {swatch('executed')}executed path",
        f"{swatch('wall')}obstacle &nbsp; {swatch('point')}checked point",
    ]
    if states:
        lines.append(f"{swatch('rows_on')}its rows on &nbsp; {swatch('binding')}binding")
    dt = f", dt {meta['dt'] * 1e3:g} ms" if "dt" in meta else ""
    lines.append(f"{duration:.2f} s, robot {robot.name}{dt}")
    lines.append("Open Controls &gt; Animations to pause, seek or replay")
    return "<br>".join(lines)


def _obstacle_node(node: Any, ob: Any, R: np.ndarray | None, centre: np.ndarray, box: tuple):
    """Set ``node``'s object for ``ob``; returns its placement ``t -> T`` (or None)."""
    if isinstance(ob, Wall):
        depth = box[0]
        material = mg.MeshLambertMaterial(color=COLORS["wall"], opacity=0.3, transparent=True)
        node.set_object(mg.Box(list(box)), material)

        def wall_at(t: float) -> np.ndarray:
            n = ob.normal
            foot = centre + (ob.offset_at(t) - centre @ n) * n
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = foot - 0.5 * depth * n
            return T

        return wall_at
    if isinstance(ob, Sphere):
        material = mg.MeshLambertMaterial(color=COLORS["sphere"], opacity=0.45, transparent=True)
        node.set_object(mg.Sphere(ob.radius), material)

        def sphere_at(t: float) -> np.ndarray:
            T = np.eye(4)
            T[:3, 3] = ob.center_at(t)
            return T

        return sphere_at
    if isinstance(ob, ConvexSolid):
        geometry, fixed = solid_geometry(ob)
        material = mg.MeshLambertMaterial(color=COLORS["solid"], opacity=0.45, transparent=True)
        node.set_object(geometry, material)
        return lambda t: solid_placement(ob, t, fixed)
    return None


def _node_name(name: str, index: int) -> str:
    clean = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
    return f"{index}_{clean}" if clean else str(index)
