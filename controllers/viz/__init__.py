"""What users look at: figures of a run, and meshcat playback.

Figures (:mod:`.plots`); meshcat playback (:mod:`.playback`) as a self-contained HTML file
(:mod:`.static_html`) or in a live viewer (:mod:`.viewer_server`); screenshots of it in headless
Chromium (:mod:`.snapshot`).
"""

from controllers.viz.playback import Playback
from controllers.viz.viewer_server import LOOPBACK, ViewerServer

__all__ = ["LOOPBACK", "Playback", "ViewerServer"]
