"""Shared fixtures: the thesis arms, the SPEC test vectors, seeded random states."""

from __future__ import annotations

import json
import signal
from pathlib import Path

import fast
import numpy as np
import pytest

import robots
from avoidance.paths import Path as _Path

DATA = Path(__file__).parent / "data"
N_STATES = 250  # random states per arm for the Pinocchio vs closed-form comparisons
_DURATIONS: dict[str, float] = {}  # test id -> seconds, for --record-durations


@pytest.fixture(scope="session")
def vectors() -> dict:
    """shared/spec/vectors.json, copied into tests/data/."""
    return json.loads((DATA / "vectors.json").read_text())


@pytest.fixture(scope="session")
def planar() -> robots.Robot:
    return robots.load("planar_2link")


@pytest.fixture(scope="session")
def crs() -> robots.Robot:
    return robots.load("crs_3dof")


@pytest.fixture(scope="session")
def thesis_arms(planar, crs):
    """(name, Pinocchio robot, closed-form oracle) for both thesis arms."""
    return [
        ("planar_2link", planar, robots.analytic.planar_2link),
        ("crs_3dof", crs, robots.analytic.crs_3dof),
    ]


def random_states(n: int, dof: int, seed: int, speed: float = 4.0):
    """``n`` seeded (q, v, a) triples: q in [-pi, pi], v and a in [-speed, speed]."""
    rng = np.random.default_rng(seed)
    return [
        (
            rng.uniform(-np.pi, np.pi, dof),
            rng.uniform(-speed, speed, dof),
            rng.uniform(-speed, speed, dof),
        )
        for _ in range(n)
    ]


def interruptible() -> None:
    """A ``preexec_fn`` for command subprocesses that the tests stop with SIGINT.

    A shell without job control starts background commands with SIGINT ignored, and Python
    then installs no KeyboardInterrupt handler: a suite run that way (``.ci/run &``) would see
    the command ignore the tests' Ctrl-C. The child gets the default disposition back.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class JumpReference(_Path):
    """A tool reference at ``start`` until ``at`` s, then at ``target``: it jumps in one tick
    (the known way to push peers' arms through their barriers)."""

    def __init__(self, start, target, at: float, duration: float) -> None:
        self.a, self.b = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
        self.at, self.duration = float(at), float(duration)

    def _sample(self, t: float):
        return (self.a if t < self.at else self.b).copy(), np.zeros(3), np.zeros(3)


# ----------------------------------------------------------------------------- the fast loop
def pytest_addoption(parser) -> None:
    group = parser.getgroup("armguard")
    group.addoption("--fast", action="store_true", help="leave out the slow tests (tests/fast.py)")
    group.addoption(
        "--record-durations", metavar="PATH", help="write each test's duration (s) as JSON"
    )


def pytest_collection_modifyitems(config, items) -> None:
    if not config.getoption("--fast"):
        return
    record = fast.recorded()
    out = {item.nodeid for item in items if fast.left_out(item.nodeid, record)}
    if out:
        config.hook.pytest_deselected(items=[item for item in items if item.nodeid in out])
        items[:] = [item for item in items if item.nodeid not in out]


def pytest_runtest_logreport(report) -> None:
    _DURATIONS[report.nodeid] = _DURATIONS.get(report.nodeid, 0.0) + report.duration


def pytest_sessionfinish(session) -> None:
    path = session.config.getoption("--record-durations")
    if path and not hasattr(session.config, "workerinput"):  # xdist's controller writes it
        fast.write_record(Path(path), _DURATIONS)
