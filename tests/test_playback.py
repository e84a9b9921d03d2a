"""meshcat playback: the scene and its animation against Pinocchio, offline HTML and the live
viewer in a real headless Chromium, the viewer server's listening address and lifecycle."""

from __future__ import annotations

import fcntl
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from browser import Page, launch, playwright
from conftest import interruptible

import robots
from avoidance.geometry import Point, Sphere, Wall
from avoidance.shapes import Box, Capsule, ConvexMesh, Cylinder
from controllers import scenarios
from controllers.experiments.runner import run
from controllers.online import LocalSettings
from controllers.simulation import simulate
from controllers.viz.playback import ROOT, Playback
from controllers.viz.viewer_server import ViewerServer
from robots.errors import InvalidParameter

ARMS = ("planar_2link", "crs_3dof", "panda")


# ---------------------------------------------------------------------------------- recordings
def _swing(robot: robots.Robot, duration: float = 1.0, dt: float = 0.004):
    """A recorded swing of every joint (computed torque on a sinusoid): a cheap recording."""
    q0 = robot.neutral() if robot.name not in ("planar_2link", "crs_3dof") else None
    q0 = np.zeros(robot.nq) if q0 is None else q0
    amp = 0.4 * np.ones(robot.nv)

    def policy(t, q, v):
        qd = q0 + amp * np.sin(2.0 * t)
        vd, ad = 2.0 * amp * np.cos(2.0 * t), -4.0 * amp * np.sin(2.0 * t)
        return robot.inverse_dynamics(q, v, ad + 100.0 * (qd - q) + 20.0 * (vd - v))

    return simulate(robot, policy, duration=duration, dt=dt, q0=q0)


@pytest.fixture(scope="module")
def planar_local():
    """fig4_7 with a 1 s hold, run by the look-ahead QP solved every tick: its rows switch on
    and bind (LocalAvoidance's tick rows, which the plan keeps clear, seldom bind)."""
    sc = replace(scenarios.get("fig4_7"), hold=1.0)
    return sc, run(sc, "horizon")


@pytest.fixture(scope="module")
def crs_local():
    sc = replace(scenarios.get("fig4_12"), hold=1.0)
    return sc, run(sc)


@pytest.fixture(scope="module")
def playbacks(planar_local, crs_local):
    """A playback per arm: the thesis arms' real runs, the Panda's recorded swing."""
    panda = robots.load("panda")
    wall = Wall((0, -1, 0), -0.45, name="wall y <= 0.45 m")
    return {
        "planar_2link": Playback(planar_local[1], scenario=planar_local[0]),
        "crs_3dof": Playback(crs_local[1], scenario=crs_local[0]),
        "panda": Playback(
            _swing(panda),
            robot=panda,
            obstacles=[wall],
            points=[Point("panda_hand_tcp"), Point("panda_link4", radius=0.06)],
        ),
    }


@pytest.fixture(scope="module")
def html_files(playbacks, tmp_path_factory):
    folder = tmp_path_factory.mktemp("playback")
    return {arm: pb.save_html(folder / f"{arm}.html") for arm, pb in playbacks.items()}


@pytest.fixture(scope="module")
def pw():
    with playwright() as p:
        yield p


@pytest.fixture(scope="module")
def browser(pw):
    b = launch(pw)
    yield b
    b.close()


def _unpack_tree(pb: Playback):
    """Walk the recorded scene: path -> unpacked set_object / set_transform / properties."""
    out = {}
    for kind, path, packed in pb.recorder.commands:
        out.setdefault("/".join(path), {}).setdefault(kind, []).append(umsgpack.unpackb(packed))
    return out


def _track(pb: Playback, path: str, prop: str) -> list:
    anim = umsgpack.unpackb(pb.recorder.tree.animation)
    for entry in anim["animations"]:
        if entry["path"] == "/meshcat/" + path:
            for track in entry["clip"]["tracks"]:
                if track["name"] == "." + prop:
                    return [(k["time"] / entry["clip"]["fps"], k["value"]) for k in track["keys"]]
    raise KeyError(f"{path}.{prop}")


# ---------------------------------------------------------------------------------- the scene
def test_keyframes_sample_the_recording_at_the_playback_rate(playbacks):
    for pb in playbacks.values():
        t = pb.result.t
        np.testing.assert_allclose(pb.frame_times, t[pb.frame_ticks] - t[0], atol=1e-12)
        steps = np.diff(pb.frame_times)
        dt = t[1] - t[0]
        assert np.all(np.abs(steps - 1.0 / pb.fps) <= dt + 1e-9)
        assert pb.duration == pytest.approx(t[-1] - t[0], abs=1.0 / pb.fps + dt)
        # the keyframes of a visual node are those frames, at those times
        times = [k for k, _ in _track(pb, next(iter(pb.nodes.values())), "position")]
        np.testing.assert_allclose(times, pb.frame_times, atol=1e-12)


@pytest.mark.parametrize("arm", ARMS)
def test_the_root_turns_gravity_down_the_screen(playbacks, arm):
    pb = playbacks[arm]
    g = pb.robot.model.gravity.linear
    down = pb.root_transform[:3, :3] @ (g / np.linalg.norm(g))
    np.testing.assert_allclose(down, [0.0, 0.0, -1.0], atol=1e-12)
    # the planar arm's camera looks square onto its plane of motion (world z, turned to -y)
    if arm == "planar_2link":
        assert pb.planar
        view = pb.camera / np.linalg.norm(pb.camera)
        np.testing.assert_allclose(np.abs(view), [0.0, 1.0, 0.0], atol=1e-9)


def test_the_static_robot_pose_is_forward_kinematics_with_the_mesh_scale(playbacks):
    for pb in playbacks.values():
        tree = _unpack_tree(pb)
        model, data = pb.robot.model, pb.robot.model.createData()
        gdata = pin.GeometryData(pb.robot.visual_model)
        pin.forwardKinematics(model, data, pb.result.q[pb.frame_ticks[0]])
        pin.updateGeometryPlacements(model, data, pb.robot.visual_model, gdata)
        for gid, g in enumerate(pb.robot.visual_model.geometryObjects):
            sent = tree["meshcat/" + pb.nodes[g.name]]["set_transform"][-1]["matrix"]
            T = np.array(sent, dtype=float).reshape(4, 4).T
            expected = gdata.oMg[gid].homogeneous @ np.diag([*g.meshScale, 1.0])
            np.testing.assert_allclose(T, expected, atol=1e-6)


def test_a_wall_is_a_slab_on_its_forbidden_side_and_a_moving_wall_moves(planar):
    moving = Wall((1, 0, 0), lambda t: 0.3 + 0.1 * t, name="advancing")
    tilted = Wall((1, 1, 0), 0.5, name="tilted")
    ball = Sphere(lambda t: (0.6 + 0.05 * t, 0.2, 0.0), 0.05, name="ball")
    pb = Playback(_swing(planar, 1.0), robot=planar, obstacles=[moving, tilted, ball])
    tree = _unpack_tree(pb)
    for i, wall in enumerate((moving, tilted)):
        path = f"{ROOT}/obstacles/{i}_{wall.name}"
        obj = tree["meshcat/" + path]["set_object"][-1]["object"]
        depth = obj["geometries"][0]["width"]  # the slab's x axis is the wall normal
        T = np.array(tree["meshcat/" + path]["set_transform"][-1]["matrix"]).reshape(4, 4).T
        np.testing.assert_allclose(T[:3, 0], wall.normal, atol=1e-9)
        centre = T[:3, 3]
        assert centre @ wall.normal - wall.offset == pytest.approx(-0.5 * depth, abs=1e-9)
    keys = _track(pb, f"{ROOT}/obstacles/0_advancing", "position")
    assert len(keys) == len(pb.frame_ticks)
    for (t, p), tick in zip(keys, pb.frame_ticks, strict=True):
        assert t == pytest.approx(pb.result.t[tick] - pb.result.t[0], abs=1e-12)
        face = np.asarray(p) @ moving.normal + 0.5 * depth
        assert face == pytest.approx(moving.offset_at(pb.result.t[tick]), abs=1e-6)
    keys = _track(pb, f"{ROOT}/obstacles/2_ball", "position")
    for (_, p), tick in zip(keys, pb.frame_ticks, strict=True):
        np.testing.assert_allclose(p, ball.center_at(pb.result.t[tick]), atol=1e-6)


def test_boxes_cylinders_capsules_and_meshes_are_drawn_where_they_are(planar):
    turn = pin.utils.rpyToMatrix(0.3, -0.2, 0.5)
    solids = [
        Box((0.6, 0.1, 0.0), (0.05, 0.1, 0.02), turn, name="box"),
        Cylinder((0.5, -0.3, 0.0), (0.0, 1.0, 1.0), 0.03, 0.1, name="post"),
        Capsule((0.4, 0.4, 0.0), (0.5, 0.45, 0.05), 0.03, motion=lambda t: (0.0, -0.1 * t, 0.0)),
        ConvexMesh(
            np.random.default_rng(1).normal(scale=0.05, size=(12, 3)) + np.r_[0.7, -0.2, 0.0]
        ),
    ]
    pb = Playback(_swing(planar, 1.0), robot=planar, obstacles=solids)
    tree = _unpack_tree(pb)
    for i, solid in enumerate(solids):
        node = tree["meshcat/" + f"{ROOT}/obstacles/{i}_{solid.name}"]
        T = np.array(node["set_transform"][-1]["matrix"]).reshape(4, 4).T
        geometry = node["set_object"][-1]["object"]["geometries"][0]
        if geometry["type"] == "BufferGeometry":  # a hull's triangles: every vertex on the skin
            packed = geometry["data"]["attributes"]["position"]["array"]  # float32, packed
            V = np.frombuffer(packed.data, dtype=np.float32).reshape(-1, 3).astype(float)
            skin = solid.distance(V @ T[:3, :3].T + T[:3, 3])
            np.testing.assert_allclose(skin, 0.0, atol=1e-6)
        elif geometry["type"] == "BoxGeometry":
            np.testing.assert_allclose(T[:3, :3], solid.rotation, atol=1e-12)
            np.testing.assert_allclose(T[:3, 3], solid.center, atol=1e-12)
            sides = [geometry["width"], geometry["height"], geometry["depth"]]
            np.testing.assert_allclose(sides, 2 * solid.half_extents)
        else:  # meshcat's cylinder lies along its y axis
            assert geometry["type"] == "CylinderGeometry"
            np.testing.assert_allclose(T[:3, 1], solid.axis, atol=1e-12)
            assert geometry["height"] == pytest.approx(2 * solid.half_length)
    keys = _track(pb, f"{ROOT}/obstacles/2_capsule", "position")
    for (_, p), tick in zip(keys, pb.frame_ticks, strict=True):
        np.testing.assert_allclose(p, solids[2].center_at(pb.result.t[tick]), atol=1e-6)


def test_point_halos_show_the_controllers_rows(planar_local):
    sc, result = planar_local
    state = result.diagnostics["pair_state"].astype(int)[:, 0]  # one point, one wall
    assert set(np.unique(state)) == {0, 1, 2}  # free, rows on, binding: all three happen
    # the activation rule: a pair closer than the activation distance has its rows on; a pair
    # has them on only if it is that close or gets there within the look-ahead (horizon plus
    # braking time) at its speed
    s = sc.settings or LocalSettings()
    act = s.activation_distance
    lookahead = s.horizon * s.horizon_step + s.braking_time
    d = np.array([sc.walls[0].distance(p) for p in result.ee])
    speed = np.linalg.norm(np.gradient(result.ee, result.t, axis=0), axis=1)
    assert np.all(state[d < act] > 0)
    assert np.all(d[state > 0] - speed[state > 0] * lookahead < act)
    # binding is stricter than on: some ticks have their rows on without any at its bound
    assert 0 < np.sum(state == 2) < np.sum(state > 0)
    assert np.all(d[state == 0] > 0.0)  # a free pair is never inside the wall
    pb = Playback(result, scenario=sc)
    on = _track(pb, f"{ROOT}/points/0/rows_on", "visible")
    binding = _track(pb, f"{ROOT}/points/0/binding", "visible")
    expected = state[pb.frame_ticks]
    assert [v for _, v in on] == list(expected == 1)
    assert [v for _, v in binding] == list(expected == 2)


def test_points_follow_their_frames(playbacks):
    pb = playbacks["panda"]
    data = pb.robot.model.createData()
    keys = _track(pb, f"{ROOT}/points/1", "position")
    fid = pb.robot.frame_id("panda_link4")
    for (_, p), tick in zip(keys, pb.frame_ticks, strict=True):
        pin.framesForwardKinematics(pb.robot.model, data, pb.result.q[tick])
        np.testing.assert_allclose(p, data.oMf[fid].translation, atol=1e-6)


@pytest.mark.parametrize(
    ("robot", "fps", "field"),
    [
        ("planar_2link", 0, "fps"),
        ("planar_2link", float("nan"), "fps"),
        ("planar_2link", "fast", "fps"),
        ("crs_3dof", 30.0, "robot"),
    ],
)
def test_bad_playback_options_name_the_field(planar, robot, fps, field):
    result = _swing(planar, 0.2)  # a planar arm's recording
    with pytest.raises(InvalidParameter) as err:
        Playback(result, robot=robots.load(robot), fps=fps)
    assert field in str(err.value)


def test_a_playback_needs_a_recorded_result():
    with pytest.raises(InvalidParameter, match="result"):
        Playback({"q": []})


def test_the_html_page_is_self_contained(html_files):
    for arm, path in html_files.items():
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"<(script|link|img)[^>]+(src|href)=", text), arm
        assert "data:application/octet-binary;base64," in text
    # sizes: the thesis arms are primitives (about 1 MB: the viewer's script), the Panda meshes
    assert html_files["planar_2link"].stat().st_size < 3e6
    assert html_files["panda"].stat().st_size < 40e6


# ---------------------------------------------------------------------------------- browser
@pytest.mark.parametrize("arm", ARMS)
def test_html_plays_offline_in_chromium(browser, playbacks, html_files, arm):
    pb = playbacks[arm]
    page = Page(browser, html_files[arm].as_uri(), allowed=("file:", "data:"))
    try:
        page.assert_renders()
        assert not page.errors, page.errors
        assert page.requests and all(u.startswith(("file:", "data:")) for u in page.requests)
        # the robot's visual nodes are named as the model's geometries; walls and both paths
        names = page.js("() => __ag.names(['meshcat', 'armguard', 'robot', 'visuals'])")
        assert sorted(names) == sorted(g.name for g in pb.robot.visual_model.geometryObjects)
        obstacles = page.js("() => __ag.names(['meshcat', 'armguard', 'obstacles'])")
        assert len(obstacles) == len(pb.obstacles)
        paths = page.js("() => __ag.names(['meshcat', 'armguard', 'paths'])")
        assert sorted(paths) == (["executed"] if arm == "panda" else ["executed", "reference"])
        # seeking puts every visual, and so the tool, where forward kinematics says
        model, data = pb.robot.model, pb.robot.model.createData()
        gdata = pin.GeometryData(pb.robot.visual_model)
        last = pb.robot.visual_model.geometryObjects[-1]
        gid = pb.robot.visual_model.getGeometryId(last.name)
        for k in np.linspace(0, len(pb.frame_ticks) - 1, 4).astype(int):
            q = pb.result.q[pb.frame_ticks[k]]
            page.js("t => __ag.seek(t)", float(pb.frame_times[k]))
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            pin.updateGeometryPlacements(model, data, pb.robot.visual_model, gdata)
            M = page.matrix(["meshcat", "armguard", "robot", "visuals", last.name])
            R = M[:3, :3] / np.asarray(last.meshScale)[None, :]
            oMg = gdata.oMg[gid]
            tool = data.oMf[pb.robot.ee_frame_id].translation
            tool_in_geometry = oMg.actInv(tool)
            seen = R @ tool_in_geometry + M[:3, 3]
            assert np.linalg.norm(seen - tool) < 1e-3, (k, seen, tool)  # millimetres
            assert np.linalg.norm(M[:3, 3] - oMg.translation) < 1e-3
        # the screenshot shows the robot: hiding it changes many pixels
        page.js("() => __ag.seek(0)")
        with_robot = page.screenshot()
        assert with_robot.std() > 10.0  # not a blank page
        page.js(
            "() => { __ag.node(['meshcat', 'armguard', 'robot']).object.visible = false;"
            " viewer.set_dirty(); }"
        )
        without = page.screenshot()
        changed = np.any(np.abs(with_robot - without) > 30, axis=2).sum()
        assert changed > 2000, changed
    finally:
        page.close()


def test_point_halos_switch_in_the_page(browser, playbacks, html_files):
    pb = playbacks["planar_2link"]
    state = pb.result.diagnostics["pair_state"].astype(int)[pb.frame_ticks, 0]
    page = Page(browser, html_files["planar_2link"].as_uri(), allowed=("file:", "data:"))
    try:
        page.wait_for_scene()
        for want in (0, 1, 2):
            k = int(np.flatnonzero(state == want)[0])
            # a quarter frame late: the page's key times are float32, a boolean key is a step
            page.js("t => __ag.seek(t)", float(pb.frame_times[k]) + 0.25 / pb.fps)
            shown = [
                page.js("p => __ag.visible(p)", ["meshcat", ROOT, "points", "0", halo])
                for halo in ("rows_on", "binding")
            ]
            assert shown == [want == 1, want == 2], (want, shown)
    finally:
        page.close()


def test_without_webgl_the_render_check_fails(pw, html_files):
    """The negative: the same checks in a Chromium with WebGL disabled must fail."""
    b = launch(pw, webgl=False)
    try:
        page = Page(b, html_files["planar_2link"].as_uri(), allowed=("file:", "data:"))
        with pytest.raises(Exception):  # noqa: B017 - whichever check trips first
            page.assert_renders(timeout_ms=8000)
        assert not page.js("() => __ag.webgl()")
        assert any("WebGL" in e for e in page.errors), page.errors
    finally:
        b.close()


# ---------------------------------------------------------------------------------- live server
def _interface_addresses() -> list[str]:
    """The machine's IPv4 addresses other than loopback (SIOCGIFADDR per interface)."""
    out = []
    for _, name in socket.if_nameindex():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                raw = fcntl.ioctl(s.fileno(), 0x8915, struct.pack("256s", name[:15].encode()))
            except OSError:
                continue
        addr = socket.inet_ntoa(raw[20:24])
        if not addr.startswith("127."):
            out.append(addr)
    return out


def _listening(port: int) -> set[str]:
    """Addresses with a TCP socket listening on ``port`` (from /proc/net/tcp and tcp6)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, hexport = local.split(":")
            if state == "0A" and int(hexport, 16) == port:  # 0A: LISTEN
                if len(addr) == 8:
                    found.add(socket.inet_ntoa(struct.pack("<I", int(addr, 16))))
                else:
                    found.add(socket.inet_ntop(socket.AF_INET6, bytes.fromhex(addr)[::-1]))
    return found


def _reachable(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=2.0):
            return True
    except OSError:
        return False


def test_live_viewer_serves_the_scene_on_loopback_only(browser, playbacks):
    pb = playbacks["planar_2link"]
    with pb.serve() as server:
        assert server.url.startswith("http://127.0.0.1:")
        assert _listening(server.port) == {"127.0.0.1"}
        with urllib.request.urlopen(server.url, timeout=10) as reply:
            assert reply.status == 200
        for addr in _interface_addresses():
            assert not _reachable(addr, server.port), addr
        page = Page(browser, server.url, allowed=("http://127.0.0.1", "ws://127.0.0.1", "data:"))
        try:
            page.wait_for_scene()
            names = page.js("() => __ag.names(['meshcat', 'armguard', 'robot', 'visuals'])")
            assert sorted(names) == sorted(pb.nodes)
            assert page.js("() => __ag.webgl()")
            k = len(pb.frame_ticks) // 2
            page.js("t => __ag.seek(t)", float(pb.frame_times[k]))
            tool = pb.robot.ee_position(pb.result.q[pb.frame_ticks[k]])
            M = page.matrix(["meshcat", ROOT, "points", "0"])  # the tool point's marker
            assert np.linalg.norm(M[:3, 3] - tool) < 1e-3
        finally:
            page.close()
    assert not server.running
    assert not _reachable("127.0.0.1", server.port)


def test_live_viewer_exposed_only_when_asked():
    with ViewerServer(host="0.0.0.0") as server:
        assert _listening(server.port) & {"0.0.0.0", "::"}
        for addr in _interface_addresses():
            assert _reachable(addr, server.port), addr
    with pytest.raises(InvalidParameter, match="host"):
        ViewerServer(host="127.0.0.1; rm -rf /")
    with pytest.raises(InvalidParameter, match="port"):
        ViewerServer(port=70000)


def test_the_server_dies_with_its_owner():
    """A process killed by a signal leaves no viewer server holding the port."""
    code = (
        "from controllers.viz.viewer_server import ViewerServer; import time; "
        "s = ViewerServer(); print(s.process.pid, s.port, flush=True); time.sleep(60)"
    )
    owner = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    pid, port = map(int, owner.stdout.readline().split())
    assert _reachable("127.0.0.1", port)
    owner.send_signal(signal.SIGKILL)
    owner.wait(10)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and _alive(pid):
        time.sleep(0.1)
    assert not _alive(pid)
    assert not _reachable("127.0.0.1", port)


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def _armguard(*args: str, **kwargs) -> subprocess.Popen:
    exe = Path(sys.executable).with_name("armguard")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "controllers.cli"]
    return subprocess.Popen(
        [*cmd, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=interruptible,
        **kwargs,
    )


def test_cli_meshcat_serves_until_ctrl_c_then_frees_the_port(tmp_path):
    proc = _armguard(
        "run", "fig4_5", "--method", "global-clip", "--no-plot", "--meshcat", "--out", str(tmp_path)
    )
    url = None
    try:
        deadline = time.monotonic() + 240.0
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith("meshcat viewer: "):
                url = line.split()[2].rstrip(";")
                break
        assert url is not None, proc.stderr.read()
        port = int(url.rsplit(":", 1)[1].split("/")[0])
        with urllib.request.urlopen(url, timeout=10) as reply:
            assert reply.status == 200
        assert _listening(port) == {"127.0.0.1"}
        servers = _viewer_servers(proc.pid)
        assert len(servers) == 1
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "meshcat viewer stopped" in out
    assert "Traceback" not in err
    assert not _reachable("127.0.0.1", port)
    assert not any(_alive(pid) for pid in servers)


def _viewer_servers(parent: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmd = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"controllers.viz.viewer_server" in cmd and str(parent).encode() in cmd:
                out.append(int(entry.name))
    return out


def test_cli_html_writes_the_playback(tmp_path):
    proc = _armguard(
        "run", "fig4_5", "--method", "global-clip", "--no-plot", "--html", "--out", str(tmp_path)
    )
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    page = tmp_path / "fig4_5" / "playback.html"
    assert page.stat().st_size > 100_000
    assert str(page) in out


@pytest.mark.parametrize(
    "args",
    [
        ("--loop",),
        ("--serve-for", "3"),
        ("--host", "0.0.0.0"),
        ("--port", "7100"),
        ("--meshcat", "--serve-for", "-1"),
        ("--html", "--fps", "0"),
    ],
)
def test_cli_viewer_option_errors_are_one_line(tmp_path, args):
    proc = _armguard(
        "run", "fig4_5", "--method", "global-clip", "--no-plot", "--out", str(tmp_path), *args
    )
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("armguard: error:"), err
