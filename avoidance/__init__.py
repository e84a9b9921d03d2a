"""armguard avoidance: obstacles, clearance and the off-line (global) avoidance planner.

It builds on :mod:`robots`; :mod:`controllers` builds on it.
"""

from robots.errors import ArmguardError, InvalidParameter

__all__ = ["ArmguardError", "InvalidParameter"]
