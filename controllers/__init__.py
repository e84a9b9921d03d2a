"""armguard controllers: computed torque, the on-line avoidance QP, simulation and the CLI.

It builds on :mod:`robots` and :mod:`avoidance`.
"""

from robots.errors import ArmguardError, InvalidParameter

__all__ = ["ArmguardError", "InvalidParameter"]
