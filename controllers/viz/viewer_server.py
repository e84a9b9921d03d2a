"""A meshcat viewer server that listens on the loopback interface, and its lifecycle.

meshcat 0.3.2's own server (``meshcat.servers.zmqserver``) binds its HTTP/websocket port on every
interface even though it prints a 127.0.0.1 URL: on a shared network anyone can watch, and drive,
the viewer. :class:`ViewerServer` runs meshcat's bridge in a child process with the HTTP server
bound to one address, loopback by default (``host="0.0.0.0"`` exposes it, on request only); its
command channel (ZeroMQ) is always on loopback.

The child process never outlives its owner: :meth:`ViewerServer.close` (also on exit, on
``with`` exit and on Ctrl-C in :meth:`ViewerServer.wait`) stops it, and the child itself exits
within a second when its parent process is gone (killed by a signal, say), so no orphan server
keeps the port.

Run by hand: ``python -m controllers.viz.viewer_server [--host H] [--port P]``.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import re
import signal
import subprocess
import sys
import threading
import time
from types import TracebackType
from typing import Any

from robots.errors import ArmguardError, InvalidParameter

__all__ = ["LOOPBACK", "ViewerServer", "ViewerServerError"]

#: The default listening address: the IPv4 loopback interface only.
LOOPBACK = "127.0.0.1"


class ViewerServerError(ArmguardError):
    """The meshcat viewer server could not be started."""


class ViewerServer:
    """A running meshcat server (child process) and a client connected to it.

    Args:
        host: Address the HTTP/websocket server binds (default loopback only). ``"0.0.0.0"``
            listens on every interface: anyone on the network can then open the viewer.
        port: HTTP port; default 7000 or the next free one.
        timeout: Seconds to wait for the server to start.

    Attributes:
        url: The viewer's URL (``http://127.0.0.1:PORT/static/``).
        port: The HTTP port.
        host: The bound address.
        zmq_url: The command channel (``tcp://127.0.0.1:PORT``).
        visualizer: A ``meshcat.Visualizer`` connected to the server.
        process: The server's ``subprocess.Popen``.
    """

    def __init__(
        self, *, host: str = LOOPBACK, port: int | None = None, timeout: float = 30.0
    ) -> None:
        if not isinstance(host, str) or not re.fullmatch(r"[0-9A-Za-z.:\-]+", host):
            raise InvalidParameter("host", host, "an interface address such as '127.0.0.1'")
        if port is not None and (not isinstance(port, int) or not 0 < port < 65536):
            raise InvalidParameter("port", port, "an integer port in 1..65535")
        self.host = host
        args = [
            sys.executable,
            "-u",
            "-m",
            "controllers.viz.viewer_server",
            "--host",
            host,
            "--parent",
            str(os.getpid()),
        ]
        if port is not None:
            args += ["--port", str(port)]
        self.process = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
        )
        self._closed = False
        atexit.register(self.close)
        try:
            self.zmq_url, self.url = self._handshake(timeout)
        except BaseException:
            self.close()
            raise
        self.port = int(self.url.rsplit(":", 1)[1].split("/", 1)[0])
        from controllers.viz.meshcat_import import meshcat

        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL; we return it
            self.visualizer = meshcat.Visualizer(zmq_url=self.zmq_url)

    def _handshake(self, timeout: float) -> tuple[str, str]:
        lines: list[str] = []

        def read() -> None:
            assert self.process.stdout is not None
            for raw in self.process.stdout:
                lines.append(raw.decode("utf-8", "replace").strip())
                if lines[-1].startswith("web_url="):
                    return

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        reader.join(timeout)
        found = dict(line.split("=", 1) for line in lines if "=" in line)
        if "zmq_url" not in found or "web_url" not in found:
            code = self.process.poll()
            err = b""
            if code is not None and self.process.stderr is not None:
                err = self.process.stderr.read()
            last = err.decode("utf-8", "replace").strip().splitlines()[-1:] or ["no output"]
            why = f"exited with code {code}" if code is not None else f"silent for {timeout:g} s"
            raise ViewerServerError(f"the meshcat viewer server {why}: {last[0]}")
        return found["zmq_url"], found["web_url"]

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return not self._closed and self.process.poll() is None

    def wait(self, seconds: float | None = None) -> None:
        """Block until ``seconds`` have passed (None: forever) or Ctrl-C; then :meth:`close`."""
        deadline = None if seconds is None else time.monotonic() + seconds
        try:
            while self.running and (deadline is None or time.monotonic() < deadline):
                time.sleep(0.1 if deadline is None else min(0.1, deadline - time.monotonic()))
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self) -> None:
        """Stop the server (SIGTERM, then SIGKILL after 5 s) and free its ports; idempotent."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(Exception):
            self.visualizer.window.zmq_socket.close(linger=0)
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(5.0)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                stream.close()
        atexit.unregister(self.close)

    def __enter__(self) -> ViewerServer:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.running else "closed"
        return f"ViewerServer({self.url!r}, host={self.host!r}, {state})"


def _serve(host: str, port: int | None, parent: int | None) -> None:
    """The child process: meshcat's bridge with its HTTP server bound to ``host``."""
    import tornado.ioloop

    from controllers.viz.meshcat_import import ZMQWebSocketBridge

    class Bridge(ZMQWebSocketBridge):
        def make_app(self) -> Any:
            app = super().make_app()
            listen = app.listen
            app.listen = lambda p, **kw: listen(p, address=host, **kw)
            return app

    bridge = Bridge(host=LOOPBACK, port=port)  # zmq and the printed URL on loopback
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    if parent is not None:

        def check_parent() -> None:
            if os.getppid() != parent:  # re-parented: the owner is gone
                tornado.ioloop.IOLoop.current().stop()

        tornado.ioloop.PeriodicCallback(check_parent, 500).start()
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


def main(argv: list[str] | None = None) -> None:
    """``python -m controllers.viz.viewer_server``: run a loopback-bound meshcat server."""
    import argparse

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--host", default=LOOPBACK, help="HTTP address (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=None, help="HTTP port (default 7000+)")
    parser.add_argument("--parent", type=int, default=None, help="exit when this pid is gone")
    args = parser.parse_args(argv)
    _serve(args.host, args.port, args.parent)


if __name__ == "__main__":
    main()
