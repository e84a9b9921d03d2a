"""Still pictures of a playback page, rendered by a headless Chromium.

For figures in papers and READMEs, and for checks in CI: :func:`snapshot` opens a playback page
(a ``playback.html`` file or a live viewer's URL) in headless Chromium with WebGL on the CPU
(SwiftShader), seeks the animation and writes a PNG. It needs the ``playwright`` Python package
and a Chromium on the PATH (Debian: ``apt-get install chromium``); playwright's own browser
download is not used. The flags keep Chromium off the network (:data:`CHROMIUM_FLAGS`).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from robots.errors import ArmguardError, InvalidParameter

__all__ = ["CHROMIUM_FLAGS", "WEBGL_FLAGS", "BrowserMissing", "chromium_executable", "snapshot"]

#: Headless Chromium without traffic off the machine (no background services, no DNS).
CHROMIUM_FLAGS = (
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1, EXCLUDE localhost",
    "--disable-features=NetworkTimeServiceQuerying,AutofillServerCommunication,"
    "OptimizationHints,Translate,MediaRouter",
)
#: WebGL on the CPU, with no GPU (``--use-gl=swiftshader`` alone gives no WebGL).
WEBGL_FLAGS = ("--enable-unsafe-swiftshader", "--use-angle=swiftshader")

INSTALL = (
    "install Debian's Chromium (`apt-get install chromium`) and playwright "
    "(`pip install playwright`; no browser download needed)"
)


class BrowserMissing(ArmguardError):
    """No headless Chromium (or no playwright) on this machine."""


def chromium_executable() -> str:
    """The Chromium binary on the PATH, with playwright importable; else :class:`BrowserMissing`."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        import playwright  # noqa: F401
    except ImportError as exc:
        raise BrowserMissing(f"no playwright for headless Chromium: {INSTALL}") from exc
    if path is None:
        raise BrowserMissing(f"no Chromium on the PATH: {INSTALL}")
    return path


def snapshot(
    page: str | Path,
    png: str | Path,
    *,
    at: float | None = None,
    size: tuple[int, int] = (1280, 720),
    timeout: float = 120.0,
) -> Path:
    """Render a playback page to a PNG file.

    Args:
        page: A ``playback.html`` file, or a URL (``file:``, or a live viewer's ``http:``).
        png: The PNG to write.
        at: Animation time to show (s); default the start.
        size: Width and height (px).
        timeout: Seconds to wait for the scene to load.

    Returns:
        The PNG's path.

    Raises:
        BrowserMissing: no Chromium or playwright.
        InvalidParameter: a bad size or time.
    """
    if not (len(size) == 2 and all(isinstance(s, int) and 16 <= s <= 8192 for s in size)):
        raise InvalidParameter("size", size, "(width, height) in pixels, 16..8192")
    if at is not None and not at >= 0.0:
        raise InvalidParameter("at", at, "an animation time >= 0 (s)")
    url = page if isinstance(page, str) and "://" in page else Path(page).resolve().as_uri()
    executable = chromium_executable()
    from playwright.sync_api import sync_playwright

    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=executable, headless=True, args=[*CHROMIUM_FLAGS, *WEBGL_FLAGS]
        )
        try:
            view = browser.new_page(viewport={"width": size[0], "height": size[1]})
            view.goto(url, timeout=timeout * 1e3)
            view.wait_for_function(
                "() => typeof viewer !== 'undefined' && viewer.animator.duration > 0",
                timeout=timeout * 1e3,
            )
            _seek(view, 0.0 if at is None else float(at))
            view.screenshot(path=str(png))
        finally:
            browser.close()
    return png


def _seek(view: Any, t: float) -> None:
    view.evaluate(
        "t => new Promise(done => { const a = viewer.animator; a.play(); a.pause(); a.seek(t);"
        " requestAnimationFrame(() => requestAnimationFrame(done)); })",
        t,
    )
