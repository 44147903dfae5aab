"""Spatial 7-DOF arms with 6-D pose tasks: PA-10, Panda, iiwa 14, xArm7."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ft_ompl.robot.kinematics import orientation_error, tip_batch
from ft_ompl.methods.run import plan
from ft_ompl.plans.result import PlanStatus
from ft_ompl.scenario.definition import load_scenario
from ft_ompl.checking.validation import densify
from ft_ompl.verification.verify import verify_plan

SCENARIOS = Path(__file__).parent.parent / "scenarios"
# pa10_forward is left to its plan digest (tests/test_plan_outputs.py): its surface and the
# continuum re-check of it take 15 s each with the PA-10's real links.
SPATIAL = ["pa10_down.toml", "panda_pick_place.toml", "iiwa_pick_place.toml", "xarm7_pick_place.toml"]


@pytest.fixture(scope="module")
def spatial_plans():
    return {name: plan(load_scenario(SCENARIOS / name)) for name in SPATIAL}


def test_every_robot_model_has_a_certified_plan(spatial_plans):
    models = {}
    for name, result in spatial_plans.items():
        assert result.status is PlanStatus.CERTIFIED, (name, result.status, result.reason)
        models.setdefault(result.scenario.robot.name, []).append(name)
    assert set(models) == {"pa10", "panda", "iiwa14", "xarm7"}


def test_the_real_pa10_cannot_bend_its_elbow_as_far_as_the_thin_model():
    """pa10_arbitrary's goal needs 133 deg of elbow bend, where the real links' capsules of the
    upper arm and the forearm overlap: no free goal configuration. The thin chain model of the
    classic studies passes its links through each other there and certifies the scenario."""
    sc = load_scenario(SCENARIOS / "pa10_arbitrary.toml")
    real = plan(sc)
    assert real.status is PlanStatus.NO_FEASIBLE_START and "every goal configuration" in real.reason
    thin = plan(replace(sc, robot=sc.robot.with_options(link_radius=0.05)))
    assert thin.status is PlanStatus.CERTIFIED, thin.reason


# The PA-10's real links make its continuum re-check and replans the dearest: fewer locks there.
INJECTIONS = {"pa10_down.toml": 100}


@pytest.mark.parametrize("name", SPATIAL)
def test_certified_spatial_plans_survive_fault_injection(spatial_plans, name):
    result = spatial_plans[name]
    count = INJECTIONS.get(name, 200)
    report = verify_plan(result, injections=count, seed=2, time_limit=1.0)
    assert len(report.injections) == count
    assert report.survived, report.to_json()["failures"][:3]
    assert report.recovered == report.certificate_recovered == count


def test_goal_window_samples_reach_the_goal_pose(spatial_plans):
    for name, result in spatial_plans.items():
        sc = result.scenario
        window = result.certificate.surface.samples
        pos, rot = tip_batch(sc.robot, window)
        assert np.linalg.norm(pos - sc.goal.position, axis=1).max() < 1e-8, name  # metres
        assert np.linalg.norm(orientation_error(rot, sc.goal.rotation), axis=1).max() < 1e-8, name


def test_limits_hold_on_the_surface_and_every_recovery_path(spatial_plans):
    rng = np.random.default_rng(5)
    for name in ("panda_pick_place.toml", "iiwa_pick_place.toml", "xarm7_pick_place.toml"):
        result = spatial_plans[name]
        robot = result.scenario.robot
        assert np.isfinite(robot.limits).all()
        for q in result.certificate.surface.sample_paths(result.scenario.planner.collision_resolution):
            assert robot.within_limits(q).all(), name
        for _ in range(60):
            joint = int(rng.choice(robot.failure_prone))
            rec = result.certificate.recover(float(rng.uniform()), joint)
            assert rec.valid and robot.within_limits(densify(rec.configurations, 0.005)).all(), name


def test_pa10_and_iiwa_elbows_are_not_failure_prone_by_default(spatial_plans):
    for name in ("pa10_down.toml", "iiwa_pick_place.toml"):
        assert 3 not in spatial_plans[name].scenario.robot.failure_prone
    assert 3 in spatial_plans["panda_pick_place.toml"].scenario.robot.failure_prone
