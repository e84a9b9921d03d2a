"""meshcat, imported once and quietly.

meshcat 0.3.2 imports ``zmq.eventloop.ioloop``, a pyzmq < 17 shim that warns with a
DeprecationWarning on every import; nothing in armguard or its users' code can act on it, so it
is silenced here, for this import only. Every armguard module takes meshcat from here.
"""

import warnings

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation
    from meshcat.servers.tree import SceneTree, find_node, walk
    from meshcat.servers.zmqserver import VIEWER_ROOT, ZMQWebSocketBridge, create_command

__all__ = [
    "VIEWER_ROOT",
    "Animation",
    "SceneTree",
    "ZMQWebSocketBridge",
    "create_command",
    "find_node",
    "meshcat",
    "mg",
    "walk",
]
