"""The registry of methods, scenario settings for any method, the settings validator and its
aliases, the tick report as a mapping, and 0.1's module paths."""

from __future__ import annotations

import dataclasses
import importlib
import sys

import numpy as np
import pytest

import controllers
from avoidance import OptimizeSettings
from controllers import (
    METHODS,
    ComputedTorque,
    LocalAvoidance,
    LocalSettings,
    SingleStepSettings,
    TickReport,
    run,
    scenarios,
)
from controllers.experiments import Method, method, method_names
from controllers.experiments.methods import Built
from controllers.experiments.variants import apply_variant
from robots.errors import InvalidParameter


def test_every_method_is_registered_with_its_settings_and_levels():
    assert METHODS == (
        "global-clip",
        "global-optimize",
        "local",
        "horizon",
        "single-step",
        "thesis-local",
        "plain-brake",
        "observed-brake",
    )
    assert method_names() == list(METHODS)
    assert method("plain-brake").kind == "law" and not method("plain-brake").walls_only
    assert method("local").settings is LocalSettings and method("local").levels[0] == "qp"
    assert method("single-step").settings is SingleStepSettings
    assert "previous" not in method("single-step").levels
    assert method("horizon").settings is LocalSettings and "previous" in method("horizon").levels
    assert method("local").levels == method("single-step").levels  # its tick is the single step
    assert method("global-optimize").settings is OptimizeSettings
    with pytest.raises(InvalidParameter, match="thesis-local"):
        method("no-such-method")


def test_a_registered_method_runs_through_controllers_run(monkeypatch):
    """A method of one's own, added to the registry, runs like the built-in ones."""

    def hold_still(run):
        law = ComputedTorque(run.robot, kp=run.kp, kv=run.kv)
        q_hold = run.robot.q0.copy()

        def policy(t, q, v):
            return law.torque(q, v, q_hold, np.zeros_like(v), np.zeros_like(v))

        return Built(policy, {"held": True}, {"my_figure": 1.5})

    mine = Method("hold-still", "law", None, (), "loop", True, hold_still, "holds q0")
    registry = importlib.import_module("controllers.experiments.methods")
    monkeypatch.setitem(registry._REGISTRY, "hold-still", mine)
    sc = dataclasses.replace(scenarios.get("fig4_7"), hold=0.05)
    result = run(sc, "hold-still")
    assert result.metadata["method"] == "hold-still" and result.metadata["held"] is True
    assert result.metrics["my_figure"] == 1.5
    np.testing.assert_allclose(result.q[-1], result.q[0], atol=1e-6)


def test_a_scenario_carries_settings_for_any_method():
    sc = dataclasses.replace(
        scenarios.get("fig4_7"),
        settings=(LocalSettings(horizon=4), SingleStepSettings(safety_distance=0.03)),
    )
    assert sc.settings_for(SingleStepSettings).safety_distance == 0.03
    assert sc.settings_for(LocalSettings).horizon == 4
    assert sc.settings_for(OptimizeSettings) is None

    def nearest(result):
        return result.ee[result.t >= sc.hold, 0].min() - 0.3  # the wall x = 0.3 m

    kept = nearest(run(sc, "single-step"))
    plain = nearest(run(dataclasses.replace(sc, settings=None), "single-step"))
    assert kept >= 0.03 - 0.05e-3 and kept > plain + 0.01  # the 30 mm of the scenario kept
    with pytest.raises(InvalidParameter, match="SingleStepSettings"):
        run(sc, "single-step", settings=LocalSettings())


def test_one_validator_for_every_settings_class():
    for cls, field in (
        (LocalSettings, "horizon_step"),
        (SingleStepSettings, "eps"),
        (OptimizeSettings, "eps"),
    ):
        with pytest.raises(InvalidParameter, match=field):
            cls(**{field: -1.0})
        assert all("kind" in f.metadata for f in dataclasses.fields(cls))
    with pytest.raises(InvalidParameter, match="max_iterations"):
        OptimizeSettings(max_iterations=0)
    with pytest.raises(InvalidParameter, match="polish"):
        LocalSettings(polish="yes")


def test_renamed_reactive_fields_keep_their_old_names():
    s = SingleStepSettings(braking_time=0.2, slack_weight=5.0, check_tolerance=1e-4)
    assert (s.activation_time, s.acceleration_slack_weight, s.violation_tolerance) == (
        0.2,
        5.0,
        1e-4,
    )
    assert (s.braking_time, s.slack_weight, s.check_tolerance) == (0.2, 5.0, 1e-4)
    assert dataclasses.replace(s, slack_weight=7.0).acceleration_slack_weight == 7.0
    _, kwargs = apply_variant(
        scenarios.get("fig4_7"), {"method": "single-step", "braking_time": 0.3}
    )
    assert kwargs["settings"].activation_time == 0.3


def test_the_tick_report_is_a_frozen_mapping(planar):
    from avoidance import Wall

    ctl = LocalAvoidance(planar, obstacles=[Wall((1, 0, 0), 0.3)], kp=95.0)
    assert ctl.diagnostics == {}
    ctl.torque([-1.19, 2.37], [0.0, 0.0], [0.75, 0.0, 0.0])
    report = ctl.diagnostics
    assert isinstance(report, TickReport) and report is ctl.diagnostics  # made once, on demand
    assert report["fallback"] == report.fallback == "qp" and report.get("missing", 7) == 7
    assert set(report) == set(report.as_dict()) and len(report) == len(report.as_dict())
    assert {"status", "osqp_status", "update_time", "pair_state"} <= set(report)
    assert {"plan_age", "plan_time", "plan_wait", "plan_delay", "plans"} <= set(report)
    assert report.plan_age == np.inf and report.plans == 0  # the first plan is due 10 ticks on
    with pytest.raises(KeyError):
        report["missing"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.status = 3


@pytest.mark.parametrize(
    ("old", "name"),
    [
        ("controllers.local_avoidance", "LocalAvoidance"),
        ("controllers.local_avoidance", "clearance_criterion"),
        ("controllers.reactive", "SingleStepAvoidance"),
        ("controllers.static_html", "SceneRecorder"),
        ("controllers.snapshot", "snapshot"),
        ("controllers.runner", "run"),
        ("controllers.metrics", "point_clearances"),
        ("controllers.sweeps", "sweep"),
        ("avoidance.planner", "plan"),
        ("avoidance.sparse", "csc_with_map"),
    ],
)
def test_the_module_paths_of_0_1_still_import_and_warn(old, name, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)  # imported before: import it again
    new = {"local_avoidance": "online", "single-step": "online", "planner": "planning"}
    with pytest.warns(DeprecationWarning, match=r"since armguard 0\.2") as seen:
        module = importlib.import_module(old)
    assert callable(getattr(module, name))
    tail = old.rsplit(".", 1)[1]
    assert new.get(tail, "") in str(seen[0].message)
    if old == "controllers.local_avoidance":  # the name that changed meaning says so
        assert "HorizonAvoidance" in str(seen[0].message)


@pytest.mark.parametrize(
    ("old", "new", "name"),
    [
        ("reactive", "single_step.controller", "SingleStepAvoidance"),
        ("gatekeeper", "single_step.gate", "Gatekeeper"),
        ("fused", "single_step.fill", "FusedFill"),
        ("plan_stops", "single_step.tracked_plan", "offset_stop"),
        ("horizon_qp", "horizon.qp", "HorizonAvoidance"),
        ("plan", "horizon.plan", "JointPlan"),
        ("local", "two_rate.controller", "LocalAvoidance"),
        ("planners", "two_rate.planners", "WorkerPlanner"),
    ],
)
def test_the_module_paths_of_0_2_import_the_forms_folders_and_warn(old, new, name, monkeypatch):
    """0.3 gave each on-line form a folder: the 0.2 path is the same module, and warns."""
    old, new = f"controllers.online.{old}", f"controllers.online.{new}"
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning, match=r"since armguard 0\.3") as seen:
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)
    assert new in str(seen[0].message) and callable(getattr(module, name))


def test_no_exported_controller_is_a_baseline_and_the_old_name_warns():
    """``controllers.__all__`` offers the controllers that hold the wall; the look-ahead QP
    alone (a baseline: it goes into the wall on straight moves) is still reachable, warned."""
    import controllers
    from controllers.online.horizon.qp import HorizonAvoidance

    assert "HorizonAvoidance" not in controllers.__all__
    assert "HorizonAvoidance" not in controllers.online.__all__
    with pytest.warns(FutureWarning, match="baseline"):
        assert controllers.HorizonAvoidance is HorizonAvoidance
    with pytest.raises(AttributeError):
        controllers.NoSuchController  # noqa: B018


@pytest.mark.parametrize(
    "package",
    ["controllers", "controllers.online", None],  # None: each name's own module
)
@pytest.mark.parametrize(
    ("old", "new", "home"),
    [
        ("ReactiveAvoidance", "SingleStepAvoidance", "controllers.online.single_step.controller"),
        ("ReactiveSettings", "SingleStepSettings", "controllers.online.settings"),
        ("REACTIVE_FALLBACKS", "SINGLE_STEP_FALLBACKS", "controllers.online.report"),
    ],
)
def test_the_single_step_form_s_0_2_names_are_its_new_ones_and_warn(package, old, new, home):
    """0.3 calls the single-step form so everywhere: 0.2's names give the same objects, warned."""
    module = importlib.import_module(package or home)
    with pytest.warns(DeprecationWarning, match=f"{old} is .*{new} since armguard 0.3"):
        given = getattr(module, old)
    assert given is getattr(importlib.import_module(home), new)
    assert old not in getattr(module, "__all__", ())


def test_the_method_reactive_runs_as_single_step_and_warns():
    """0.2's method name gives 0.3's method; a run records the new name."""
    with pytest.warns(DeprecationWarning, match="'reactive' is 'single-step'"):
        assert method("reactive") is method("single-step")
    assert "reactive" not in method_names()
    with pytest.warns(DeprecationWarning, match="'reactive' is 'single-step'"):
        result = controllers.run("fig4_5", "reactive")
    assert result.metadata["method"] == "single-step"
    again = controllers.run("fig4_5", "single-step")
    np.testing.assert_array_equal(result.tau, again.tau)  # the same run (times aside)


@pytest.mark.parametrize("form", ["SingleStepAvoidance", "LocalAvoidance", "HorizonAvoidance"])
def test_every_form_takes_the_shared_arguments_with_setup_s_defaults(form):
    """The arguments the forms share are declared once, in ``Setup.check``: each form's own
    signature takes every one of them (but ``reach`` and ``look_ahead``, which come from its
    settings), keyword-only and with the same default."""
    import inspect

    from controllers.online.horizon.qp import HorizonAvoidance
    from controllers.online.setup import Setup

    cls = {"HorizonAvoidance": HorizonAvoidance}.get(form) or getattr(controllers, form)
    shared = inspect.signature(Setup.check).parameters
    own = inspect.signature(cls.__init__).parameters
    for name, p in shared.items():
        if name in ("cls", "robot", "reach", "look_ahead"):
            continue
        assert own[name].kind is inspect.Parameter.KEYWORD_ONLY, name
        assert own[name].default == p.default, (name, own[name].default, p.default)


def test_a_setting_shared_by_both_forms_has_one_unit():
    """A setting named in both forms' settings is one quantity: the same unit in each (the
    look-ahead's ``nullspace_gain`` said rad/s^2 where the single-step's said 1/s^2)."""
    import dataclasses

    from controllers import LocalSettings, SingleStepSettings

    units = [
        {f.name: f.metadata.get("unit") for f in dataclasses.fields(kind)}
        for kind in (LocalSettings, SingleStepSettings)
    ]
    shared = set(units[0]) & set(units[1])
    assert len(shared) > 10
    assert {n: (units[0][n], units[1][n]) for n in shared if units[0][n] != units[1][n]} == {}
