"""Cases the adversarial search found on the exact plant (issue 33), pinned.

``benchmarks/falsify.py`` (CMA-ES, 450 cases a search) found the Panda's look-ahead form going
0.057 mm into the adversarial wall (``panda_exact_local_case.toml``) from a fast start that the
plain brake keeps 7.1 mm clear, and its single-step form 0.059 mm from a start near rest that
the brake keeps 0.106 mm clear (``panda_exact_single_step_case.toml``). The arm slid along the
wall at the safety distance, and the gate's level was the last backup's clearance: a new stop is
verified to its level less ``stop_tolerance`` (10 um), so each new backup could keep 10 um less
than the one before, and the kept clearance walked down, -0.012, -0.024 ... -0.059 mm. The level
now never goes below the first backup's clearance (``Gatekeeper.anchor``).
"""

from __future__ import annotations

from pathlib import Path

import pytest

import controllers
from controllers.experiments.scenario_files import read_scenario
from controllers.online.single_step.gate import Gatekeeper

DATA = Path(__file__).parent / "data"
PENETRATION = 0.05e-3  # m


CASES = ["panda_exact_local_case", "panda_exact_single_step_case"]


def _case(name: str = CASES[0]):
    return read_scenario(DATA / f"{name}.toml")


@pytest.mark.parametrize("name", CASES)
def test_the_witness_keeps_the_case_clear(name):
    brake = controllers.run(_case(name), method="plain-brake")
    assert brake.metrics["min_clearance"] > 0.1e-3


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("form", ["local", "single-step"])
def test_both_forms_keep_out_of_the_wall(name, form):
    run = controllers.run(_case(name), method=form)
    assert run.metrics["min_clearance"] >= -PENETRATION


def test_the_kept_level_never_walks_below_the_first_backups(monkeypatch):
    """The defect: the level as the last backup's clearance walks down, 10 um a backup.

    With it the look-ahead form went 0.057 mm into the wall on this case; since a stop may sit
    at a joint's limit to the solver's tolerance (``avoidance.stops.kernels.broken_limit``) the
    run takes other backups and stays within a micrometre of it, but the level still walks
    below -0.04 mm, where a stop verified to it may go. The anchored level does not.
    """
    seen, kept = [], []
    levels = Gatekeeper._level

    def walking(self, t):  # the level before the anchor: the last backup's, down it goes
        level = min(self.s.safety_distance, self.backup.clearance)
        seen.append(level)
        return level

    def anchored(self, t):
        level = levels(self, t)
        kept.append((level, self.anchor - self.s.stop_tolerance))
        return level

    monkeypatch.setattr(Gatekeeper, "_level", walking)
    run = controllers.run(_case(), method="local")
    assert min(seen) < -4e-5  # several tolerances below where it started
    assert run.metrics["min_clearance"] < 0.01e-3
    monkeypatch.setattr(Gatekeeper, "_level", anchored)
    controllers.run(_case(), method="local")
    assert all(level >= floor - 1e-12 for level, floor in kept)
    assert min(level for level, _ in kept) > -0.011e-3
