"""A meshcat scene recorded in memory and written as one self-contained HTML page.

:class:`SceneRecorder` stands in for meshcat's ``ViewerWindow``: a ``meshcat.Visualizer`` built on
it records every command (objects, transforms, properties, the animation) into meshcat's own
scene tree instead of sending it to a server, and :meth:`SceneRecorder.html` turns the tree into
the page meshcat's ``static_html()`` makes: the viewer's JavaScript inlined, every command a
``data:`` URL, nothing fetched from anywhere. No server process, no port.

The same commands can be replayed into a live viewer (:meth:`SceneRecorder.replay`), so the
offline page and the live viewer show one scene.
"""

from __future__ import annotations

import html as html_escape
from pathlib import Path
from typing import Any

import umsgpack

from controllers.viz.meshcat_import import (
    VIEWER_ROOT,
    SceneTree,
    create_command,
    find_node,
    meshcat,
    walk,
)

__all__ = ["SceneRecorder"]


class SceneRecorder:
    """A ``ViewerWindow`` look-alike that keeps the scene instead of serving it.

    Attributes:
        tree: meshcat's scene tree (``meshcat.servers.tree``) holding the packed commands.
        commands: Every command received, in order, as ``(type, path, packed bytes)``.
        web_url: None (there is no server); kept because ``Visualizer.url()`` reads it.
    """

    web_url = None

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.commands: list[tuple[str, list[str], bytes]] = []

    def visualizer(self) -> meshcat.Visualizer:
        """A ``meshcat.Visualizer`` whose commands land in this recorder."""
        return meshcat.Visualizer(window=self)

    def send(self, command: Any) -> None:
        """Record one meshcat command (what ``ViewerWindow.send`` would push to the server)."""
        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        self.commands.append((kind, path, packed))
        # the tree update of meshcat's ZMQWebSocketBridge.handle_zmq
        if kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def replay(self, visualizer: meshcat.Visualizer) -> None:
        """Send the recorded scene (its final state, in tree order) to a live viewer."""
        window = visualizer.window
        for node in walk(self.tree):
            for packed in _node_commands(node):
                data = umsgpack.unpackb(packed)
                window.zmq_socket.send_multipart(
                    [data["type"].encode(), data["path"].encode(), packed]
                )
                window.zmq_socket.recv()

    def html(self, *, title: str = "armguard playback", overlay: str = "") -> str:
        """The scene as one self-contained HTML page.

        Args:
            title: The page title.
            overlay: HTML shown in a small box over the top-left corner of the viewer (a legend).
        """
        commands = "".join(
            create_command(packed) for node in walk(self.tree) for packed in _node_commands(node)
        )
        script = (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
        box = f'<div id="armguard-legend">{overlay}</div>' if overlay else ""
        return _PAGE.format(
            title=html_escape.escape(title), mainminjs=script, commands=commands, overlay=box
        )

    def write_html(self, path: str | Path, **kwargs: Any) -> Path:
        """Write :meth:`html` to ``path``; returns the path."""
        path = Path(path)
        path.write_text(self.html(**kwargs), encoding="utf-8")
        return path


def _node_commands(node: Any) -> list[bytes]:
    out = [] if node.object is None else [node.object]
    out += node.properties
    if node.transform is not None:
        out.append(node.transform)
    if node.animation is not None:
        out.append(node.animation)
    return out


# meshcat's static page (meshcat/servers/zmqserver.py, get_scene), with a title and a legend box
_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#armguard-legend {{ position: absolute; top: 8px; left: 8px; padding: 6px 10px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; font: 13px sans-serif;
  pointer-events: none; }}
#armguard-legend span.swatch {{ display: inline-block; width: 10px; height: 10px;
  margin-right: 4px; border-radius: 2px; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
{overlay}
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
</script>
</body>
</html>
"""
