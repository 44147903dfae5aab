"""The failure-tolerant planner end to end: certificates, recovery, fault injection."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ft_ompl.checking.collision import FclCollisionChecker, Sphere
from ft_ompl.robot.kinematics import TaskPoint, task_errors_batch
from ft_ompl.methods.run import plan
from ft_ompl.planfile.format import plan_from_json, plan_to_json
from ft_ompl.plans.result import PlanStatus
from ft_ompl.scenario.definition import load_scenario, scenario_from_dict
from ft_ompl.checking.validation import densify
from ft_ompl.verification.verify import verify_plan

SCENARIOS = Path(__file__).parent.parent / "scenarios"
CERTIFIED = ["planar3r_corridor.toml", "planar3r_scattered.toml", "planar3r_far_start.toml"]


@pytest.fixture(scope="module")
def certified_plans():
    out = {}
    for name in CERTIFIED:
        result = plan(load_scenario(SCENARIOS / name))
        assert result.status is PlanStatus.CERTIFIED, (name, result.reason)
        out[name] = result
    return out


def test_surface_paths_are_free_at_four_times_finer_resolution(certified_plans):
    for name, result in certified_plans.items():
        sc = result.scenario
        fcl = FclCollisionChecker(sc.robot, sc.obstacles)
        fine = sc.planner.collision_resolution / 4
        data = plan_to_json(result, full=True)
        paths = [np.array(p) for p in data["surface"]["paths"]] + [np.array(data["nominal_path"])]
        for q in paths:
            # Sampled at the collision resolution, as the file format promises.
            assert np.abs(np.diff(q, axis=0)).max() <= sc.planner.collision_resolution + 1e-12
            dense = densify(q, fine)
            assert fcl.is_free_batch(dense).all(), name
            assert sc.robot.within_limits(dense).all()
        # Every path is monotone in every joint (no interior extremum).
        for q in paths:
            d = np.diff(q, axis=0)
            assert ((d >= -1e-12).all(axis=0) | (d <= 1e-12).all(axis=0)).all()


def test_recover_keeps_the_joint_constant_is_free_and_ends_on_the_goal(certified_plans):
    rng = np.random.default_rng(3)
    for name, result in certified_plans.items():
        sc = result.scenario
        fcl = FclCollisionChecker(sc.robot, sc.obstacles)
        for _ in range(200):
            joint = int(rng.choice(sc.robot.failure_prone))
            t = float(rng.uniform())
            rec = result.certificate.recover(t, joint)
            q = rec.configurations
            assert rec.valid, (name, t, joint, rec.reason)
            assert np.all(q[:, joint] == q[0, joint])  # exactly constant
            assert task_errors_batch(sc.robot, q[-1:], sc.goal)[0] < 1e-6
            assert fcl.is_free_batch(densify(q, sc.planner.collision_resolution / 2)).all()
            assert sc.robot.within_limits(q).all()
        # Failures at the very start and the very end are recoverable too.
        for joint in sc.robot.failure_prone:
            for t in (0.0, 1.0):
                assert result.certificate.recover(t, joint).valid


def test_locks_within_a_hair_of_the_start_are_recovered_on_the_surface(certified_plans):
    """A lock a hair past θs: its level set runs along the surface's start edge and climbs to
    the goal edge within a sliver of v that twenty halvings of v cannot resolve (far_start at
    t = 1e-9 jumped across the surface into an obstacle before the walk learnt to halve in u)."""
    for name, result in certified_plans.items():
        sc = result.scenario
        fcl = FclCollisionChecker(sc.robot, sc.obstacles)
        for t in (1e-12, 1e-9, 1e-6, 1e-4, 1.0 - 1e-9):
            for joint in sc.robot.failure_prone:
                rec = result.certificate.recover(t, int(joint))
                q = rec.configurations
                assert rec.valid, (name, t, joint, rec.reason)
                assert np.all(q[:, joint] == q[0, joint])
                assert task_errors_batch(sc.robot, q[-1:], sc.goal)[0] < 1e-6
                assert fcl.is_free_batch(densify(q, sc.planner.collision_resolution / 2)).all(), (name, t, joint)


def test_certified_plans_survive_fault_injection_and_rrtconnect_plans_often_do_not(certified_plans):
    rates = {}
    for name, result in certified_plans.items():
        report = verify_plan(result, injections=60, seed=1, time_limit=1.0)
        assert report.survived, (name, report.to_json()["failures"][:3])
        assert report.recovered == report.certificate_recovered == 60
        plain = plan(result.scenario, "rrtconnect")
        assert plain.status is PlanStatus.UNPROTECTED
        rates[name] = verify_plan(plain, injections=40, seed=1, time_limit=0.3).to_json()["failure_rate"]
    print("RRTConnect fault-injection failure rates:", rates)
    assert max(rates.values()) > 0  # an unprotected plan is not failure tolerant


def test_same_seed_same_plan(certified_plans):
    name = CERTIFIED[1]
    again = plan(load_scenario(SCENARIOS / name))
    a, b = plan_to_json(certified_plans[name]), plan_to_json(again)
    a.pop("timings_ms"), b.pop("timings_ms")
    assert json.dumps(a) == json.dumps(b)


def test_plan_file_round_trip(certified_plans):
    result = certified_plans[CERTIFIED[0]]
    back = plan_from_json(json.loads(json.dumps(plan_to_json(result))))
    assert back.status is PlanStatus.CERTIFIED
    assert np.array_equal(back.path, result.path)
    a, b = result.certificate.recover(0.37, 1), back.certificate.recover(0.37, 1)
    assert np.array_equal(a.configurations, b.configurations)


def _planar(goal, obstacles=(), links=(100, 100, 100), **robot):
    data = {"name": "t", "robot": {"model": "planar", "links": list(links), **robot},
            "task": {"start": [150, 0], "goal": list(goal)},
            "obstacles": [{"center": list(c), "radius": r} for c, r in obstacles]}
    return scenario_from_dict(data)


def test_unreachable_and_blocked_scenarios_get_a_status_not_an_exception():
    # Outside the workspace (built directly: the file loader would reject it).
    sc = _planar([100, 50])
    far = replace(sc, goal=TaskPoint(position=[400.0, 0.0]))
    for method in ("surface", "rrtconnect"):
        assert plan(far, method).status is PlanStatus.UNREACHABLE
    # Within reach of the links but not of the joint limits.
    limited = _planar([-150, 0], physical_limits_deg=[[-30, 30], [-30, 30], [-30, 30]])
    result = plan(limited)
    assert result.status is PlanStatus.UNREACHABLE
    # the reason says what the search found, not that no solution exists (here the planar 3R's
    # closed form; other arms search from random IK seeds)
    assert result.reason == "no inverse-kinematics solution of the start was found within the limits"
    # The whole start manifold is in collision (a disk over the base).
    blocked = _planar([100, 50], obstacles=[((0, 0), 30)])
    result = plan(blocked)
    assert result.status is PlanStatus.NO_FEASIBLE_START and "collides" in result.reason
    assert plan(blocked, "rrtconnect").status is PlanStatus.NO_PATH


def test_failure_prone_joint_without_self_motion_is_explained(catalog, caplog):
    """The PA-10's elbow never moves on a pose manifold: listing it as failure prone is hopeless."""
    data = {"name": "pa10-elbow", "robot": {"model": "pa10", "failure_prone": [1, 2, 3, 4, 5, 6, 7]},
            "task": {"start": {"position": [0.5, 0.2, 0.4], "orientation_rpy_deg": [180, 0, 0]},
                     "goal": {"position": [0.4, -0.3, 0.45], "orientation_rpy_deg": [180, 0, 0]}}}
    result = plan(scenario_from_dict(data))
    assert result.status is PlanStatus.NO_FEASIBLE_START
    assert "[4]" in result.reason and "self-motion" in result.reason
    assert any("no self-motion" in r.message for r in caplog.records if r.levelname == "WARNING")


def test_necessary_condition_can_hold_without_a_surface():
    result = plan(load_scenario(SCENARIOS / "planar3r_no_surface.toml"))
    assert result.status is PlanStatus.NO_SURFACE
    assert result.stats["nc_satisfied"] and result.stats["windows_tried"] > 0
    assert result.path is None and result.certificate is None


def test_conservative_mode_certifies_the_continuum():
    sc = load_scenario(SCENARIOS / "planar3r_scattered.toml")
    sc = replace(sc, planner=replace(sc.planner, conservative=True))
    result = plan(sc)
    assert result.status is PlanStatus.CERTIFIED and result.certificate.conservative
    # Not only the checked samples: random points anywhere on the surface are free.
    rng = np.random.default_rng(0)
    u, v = rng.uniform(0, 1, 20000), rng.uniform(0, 1, 20000)
    q = result.certificate.surface.evaluate(u, v)
    assert FclCollisionChecker(sc.robot, sc.obstacles).is_free_batch(q).all()
