"""Cases the adversarial search found on the mismatched plant (issue 33), pinned.

``benchmarks/falsify.py`` on the mismatched plant (+20 % mass and inertia, 0.5 N m s/rad, the
state a tick late; the gate told ``stop_model_error = 0.2``) finds both on-line forms going
into the adversarial wall from starts its witness (the plain brake with the observer) keeps
clear. The gate's backup is verified on the model and carried out on a plant that is not.
With the default torque share (0.8) the CRS arm went up to 4.4 mm in
(``crs_mismatch_reactive_case.toml``) and 3.6 mm (``crs_mismatch_local_case.toml``). With a
share of 0.6 the search found more: the CRS arm 3.2 mm (``crs_mismatch_reactive_case_2.toml``)
and the planar arm's look-ahead form 2.3 mm in (``planar_mismatch_local_case.toml``). Strict
xfails until the gate counts the plant's tracking error.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import controllers
from controllers import LocalSettings, ReactiveSettings
from controllers.experiments.scenario_files import read_scenario

DATA = Path(__file__).parent / "data"
PENETRATION = 0.05e-3  # m
GATE = {"stop_model_error": 0.2, "stop_torque_share": 0.6}  # benchmarks/falsify.py's


def _run(name: str, form: str, **gate) -> float:
    """The smallest clearance (m) of ``form`` on the case ``name``, the mismatched plant."""
    sc = read_scenario(DATA / f"{name}.toml")
    kind = LocalSettings if form == "local" else ReactiveSettings
    case = dataclasses.replace(sc, settings=kind(**gate))
    return controllers.run(case, method=form, plant="mismatch").metrics["min_clearance"]


CASES = [
    ("crs_mismatch_reactive_case", "reactive", {"stop_model_error": 0.2}),
    ("crs_mismatch_local_case", "local", {"stop_model_error": 0.2}),
    ("crs_mismatch_reactive_case_2", "reactive", GATE),
    ("planar_mismatch_local_case", "local", GATE),
]


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_the_witness_keeps_the_case_clear(name):
    """The plain brake with the on-line forms' observer, on the same plant, keeps clear."""
    sc = read_scenario(DATA / f"{name}.toml")
    brake = controllers.run(sc, method="observed-brake", plant="mismatch")
    assert brake.metrics["min_clearance"] >= 0.0


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="issue 33: the plant's tracking")
@pytest.mark.parametrize(("name", "form", "gate"), CASES)
def test_the_gate_keeps_the_mismatched_arm_out(name, form, gate):
    assert _run(name, form, **gate) >= -PENETRATION
