"""Headless Chromium for the playback tests (Python playwright driving Debian's chromium).

Outside CI a missing Chromium skips the browser tests with how to install it; with ``CI=true``
it fails them. The flags are armguard's own (``controllers.viz.snapshot``): WebGL on the CPU
(SwiftShader) and no traffic off the machine.
"""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from controllers.viz.snapshot import (
    CHROMIUM_FLAGS,
    WEBGL_FLAGS,
    BrowserMissing,
    chromium_executable,
)

NO_WEBGL = ("--disable-webgl", "--disable-3d-apis")

#: Page helpers: walk meshcat's scene tree without creating nodes, read placements.
HELPERS = """
window.__ag = {
  node(path) {
    let n = viewer.scene_tree;
    for (const p of path) { n = n.children[p]; if (n === undefined) return null; }
    return n;
  },
  names(path) { const n = this.node(path); return n === null ? null : Object.keys(n.children); },
  relative(path) {  // placement of a node in the robot's world (the armguard root's frame)
    viewer.scene.updateMatrixWorld(true);
    const root = this.node(["meshcat", "armguard"]).object;
    const inv = root.matrixWorld.clone();
    if (inv.invert) inv.invert(); else inv.getInverse(root.matrixWorld.clone());
    return inv.multiply(this.node(path).object.matrixWorld).elements;
  },
  seek(t) {
    const a = viewer.animator;
    if (!this.played) { a.play(); a.pause(); this.played = true; }
    a.seek(t);
    viewer.scene.updateMatrixWorld(true);
  },
  visible(path) { return this.node(path).object.visible; },
  webgl() {
    try {
      const gl = viewer.renderer.getContext();
      return !!gl && !gl.isContextLost();
    } catch (e) { return false; }
  },
};
"""


def chromium_path() -> str:
    """The Chromium binary; skips (or, under ``CI=true``, fails) the test when it is missing."""
    try:
        return chromium_executable()
    except BrowserMissing as exc:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"the browser tests need a headless Chromium: {exc}")
        pytest.skip(f"browser test skipped: {exc}")


@contextmanager
def playwright() -> Iterator[object]:
    """Playwright's sync API (one per thread: launch every browser from it)."""
    chromium_path()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        yield pw


def launch(pw: object, *, webgl: bool = True) -> object:
    """A headless Chromium (playwright ``Browser``) with WebGL on SwiftShader, or without it.

    Playwright gives every launch a fresh temporary profile.
    """
    flags = [*CHROMIUM_FLAGS, *(WEBGL_FLAGS if webgl else NO_WEBGL)]
    return pw.chromium.launch(
        executable_path=chromium_path(), headless=True, timeout=120_000, args=flags
    )


class Page:
    """A page of the viewer, with the URLs it requested and its console errors."""

    def __init__(self, browser: object, url: str, *, allowed: tuple[str, ...]) -> None:
        self.requests: list[str] = []
        self.errors: list[str] = []
        self.page = browser.new_page(viewport={"width": 1280, "height": 720})
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        # refuse anything but the allowed schemes, so a stray fetch fails loudly
        self.page.route(
            "**/*",
            lambda route: (
                route.continue_() if route.request.url.startswith(allowed) else route.abort()
            ),
        )
        self.page.goto(url, timeout=120_000)
        self.page.add_script_tag(content=HELPERS)

    def wait_for_scene(self, timeout_ms: float = 120_000) -> None:
        """Wait until the robot's visuals are in the scene tree and the animation is loaded."""
        self.page.wait_for_function(
            "() => { const n = __ag.node(['meshcat', 'armguard', 'robot', 'visuals']);"
            " return n !== null && Object.keys(n.children).length > 0"
            " && viewer.animator.duration > 0; }",
            timeout=timeout_ms,
        )

    def assert_renders(self, timeout_ms: float = 120_000) -> np.ndarray:
        """The scene loaded, WebGL alive, a non-blank picture; returns the screenshot."""
        self.wait_for_scene(timeout_ms)
        assert self.js("() => __ag.webgl()"), "WebGL did not start"
        picture = self.screenshot()
        assert picture.std() > 10.0, "the page is blank"
        return picture

    def js(self, expression: str, arg: object = None) -> object:
        return self.page.evaluate(expression, arg)

    def matrix(self, path: list[str]) -> np.ndarray:
        """A node's placement in the robot's world, 4 x 4 (three.js is column-major)."""
        return np.array(self.js("p => __ag.relative(p)", path), dtype=float).reshape(4, 4).T

    def screenshot(self) -> np.ndarray:
        """The page as an RGB array, (720, 1280, 3), after two rendered frames."""
        from PIL import Image

        self.js("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        png = self.page.screenshot()
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)

    def close(self) -> None:
        self.page.close()
