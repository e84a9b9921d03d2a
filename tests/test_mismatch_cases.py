"""Cases the adversarial search found on the mismatched plant (issue 33), pinned.

``benchmarks/falsify.py`` on the mismatched plant (+20 % mass and inertia, 0.5 N m s/rad, the
state a tick late) found both on-line forms going into the adversarial wall from starts its
witness (the plain brake with the observer) keeps clear, with the gate told only
``stop_model_error = 0.2``: the CRS arm up to 4.4 mm in (``crs_mismatch_single_step_case.toml``)
and 3.6 mm (``crs_mismatch_local_case.toml``); with a share of 0.6, 3.2 mm
(``crs_mismatch_single_step_case_2.toml``) and the planar arm's look-ahead form 2.3 mm
(``planar_mismatch_local_case.toml``). Two causes:

- the late state: the observer paired each velocity change with the torque after the one that
  made it, and followed the backup's own torque jumps. Told the delay (``state_delay = 1``: the
  state brought forward, the observer paired right and at 600 rad/s) the CRS cases keep out;
- the first backup, the plain brake, counted on a plant 20 % heavier by lengthening its whole
  approach 1.2 times: 1.2 m over 0.3 s on the planar case, 133 mm into the wall, so the gate
  had no stop to keep. Rolled out on the heavier plant itself it keeps clear, and so does the
  look-ahead form (1.0 mm). Told the delay but still lengthening the brake's approach, the
  single-step form went 18.8 mm and 10.3 mm into the wall from two fast planar starts
  (``planar_mismatch_single_step_case.toml``, ``_2``) the witness keeps 12.0 and 9.9 mm clear.

What is left, strict xfails: the observer's lag. Told everything, the search still found the
CRS arm's single-step form 1.7 mm in (``crs_mismatch_single_step_case_3.toml``, a wall 17.2 mm
past the witness) and the look-ahead form 0.084 mm (``crs_mismatch_local_case_2.toml``). While
a stop decelerates the arm the disturbance ramps (the friction, 0.5 N m s/rad at 220 rad/s^2),
and the estimate followed it 3.2 periods behind, 0.28 N m off on the CRS arm's light, coupled
elbow: 70 rad/s^2 there, and the heavier arm did 0.74 of a 15 ms stop's deceleration and
overshot its end. The wider Panda search then found the look-ahead form 0.43 mm in
(``panda_mismatch_local_case.toml``; the single-step form 0.28 mm from another,
``panda_mismatch_single_step_case.toml``) from a start the witness keeps only 0.048 mm clear: the
first backup, the brake rolled out on the heavier plant, goes 2.7 mm in, the gate sends it
throughout, and the arm carried out by the observer at 600 rad/s and the predicted state ends
0.48 mm deeper than the witness's brake (the observer at 150, the late state as it is). Within
the margin the docs state for the mismatched plant (``MISMATCH_MARGIN``, 2 mm) all four hold,
and that is an ordinary test.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import controllers
from controllers import LocalSettings, SingleStepSettings
from controllers.experiments.scenario_files import read_scenario

DATA = Path(__file__).parent / "data"
PENETRATION = 0.05e-3  # m
GATE = {"stop_model_error": 0.2, "stop_torque_share": 0.6}
TOLD = {"state_delay": 1, "disturbance_bandwidth": 600.0}  # with GATE: benchmarks/falsify.py's
#: How far into an obstacle the told mismatched plant may go (m): docs/guides/verified-stop.md.
MISMATCH_MARGIN = 2e-3


def _run(name: str, form: str, **gate) -> float:
    """The smallest clearance (m) of ``form`` on the case ``name``, the mismatched plant."""
    sc = read_scenario(DATA / f"{name}.toml")
    kind = LocalSettings if form == "local" else SingleStepSettings
    case = dataclasses.replace(sc, settings=kind(**gate))
    return controllers.run(case, method=form, plant="mismatch").metrics["min_clearance"]


CASES = [
    ("crs_mismatch_single_step_case", "single-step", {"stop_model_error": 0.2}),
    ("crs_mismatch_local_case", "local", {"stop_model_error": 0.2}),
    ("crs_mismatch_single_step_case_2", "single-step", GATE),
    ("planar_mismatch_local_case", "local", GATE),
    ("planar_mismatch_single_step_case", "single-step", GATE),
    ("planar_mismatch_single_step_case_2", "single-step", GATE),
    ("crs_mismatch_local_case_4", "local", GATE),  # 18.9 mm in with the level at the brake's
]


def test_the_level_stays_at_0_where_the_heavier_count_puts_the_first_brake_in(monkeypatch):
    """The first backup, the brake counted on a plant 20 % heavier, goes 46.7 mm in; the
    observed brake keeps 0.74 mm clear. With the level anchored at the brake's figure the
    look-ahead form went 18.9 mm in on the mismatched plant; held at 0 it keeps out."""
    from controllers.online.single_step.gate import Gatekeeper

    first = Gatekeeper._first
    anchors = []

    def watched(self, q, v, t):
        first(self, q, v, t)
        anchors.append((self.backup.clearance, self.anchor))

    monkeypatch.setattr(Gatekeeper, "_first", watched)
    assert _run("crs_mismatch_local_case_4", "local", **GATE, **TOLD) >= 0.0
    clearance, anchor = anchors[0]
    assert clearance < -0.04 and anchor == 0.0


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_the_witness_keeps_the_case_clear(name):
    """The plain brake with the on-line forms' observer, on the same plant, keeps clear."""
    sc = read_scenario(DATA / f"{name}.toml")
    brake = controllers.run(sc, method="observed-brake", plant="mismatch")
    assert brake.metrics["min_clearance"] >= 0.0


@pytest.mark.parametrize(("name", "form", "gate"), CASES)
def test_told_the_delay_the_gate_keeps_the_mismatched_arm_out(name, form, gate):
    assert _run(name, form, **gate, **TOLD) >= -PENETRATION


def test_untold_the_delay_the_first_case_goes_in():
    """The defect the delay cures: the same case, the gate not told, goes 4.4 mm in."""
    assert _run("crs_mismatch_single_step_case", "single-step", stop_model_error=0.2) < -1e-3


LAGGED = [
    ("crs_mismatch_single_step_case_3", "single-step"),
    ("crs_mismatch_local_case_2", "local"),
    ("panda_mismatch_local_case", "local"),
    ("panda_mismatch_single_step_case", "single-step"),
]


@pytest.mark.parametrize(("name", "form"), LAGGED)
def test_the_witness_keeps_the_lagged_cases_clear(name, form):
    sc = read_scenario(DATA / f"{name}.toml")
    brake = controllers.run(sc, method="observed-brake", plant="mismatch")
    assert brake.metrics["min_clearance"] >= 0.0


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="issue 33: the observer's lag")
@pytest.mark.parametrize(("name", "form"), LAGGED)
def test_the_gate_keeps_the_arm_out_despite_the_observers_lag(name, form):
    assert _run(name, form, **GATE, **TOLD) >= -PENETRATION


@pytest.mark.parametrize(("name", "form"), LAGGED)
def test_the_lagged_cases_stay_within_the_stated_margin(name, form):
    assert _run(name, form, **GATE, **TOLD) >= -MISMATCH_MARGIN


def test_the_witness_keeps_the_case_past_the_margin_clear():
    sc = read_scenario(DATA / "crs_mismatch_single_step_case_4.toml")
    brake = controllers.run(sc, method="observed-brake", plant="mismatch")
    assert brake.metrics["min_clearance"] >= 0.0


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="issue 33: past the stated margin")
def test_the_single_step_form_keeps_the_crs_case_4_within_the_margin():
    """The fresh search on the final gate (seed 8): 3.78 mm in, the observed brake 0.21 mm
    clear. It kept out (+0.004 mm) with the level at the first brake's figure, the rule that let
    ``crs_mismatch_local_case_4`` 18.9 mm in: holding the level at 0 sends the gate's brake,
    which on this plant goes in."""
    assert (
        _run("crs_mismatch_single_step_case_4", "single-step", **GATE, **TOLD) >= -MISMATCH_MARGIN
    )
