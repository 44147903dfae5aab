"""Brake-safe trajectories: after a lock at speed every joint can brake inside a free box."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from ft_ompl.cli import main
from ft_ompl.methods.run import plan
from ft_ompl.planfile.format import PlanFileError, plan_to_json, read_plan_data
from ft_ompl.plans.validator import make_validator
from ft_ompl.runtime.brake_safety import (braking_reach, brake_check, brake_safe_trajectory,
                                          time_optimal_trajectory)
from ft_ompl.runtime.recovery import recover_from
from ft_ompl.scenario.definition import load_scenario

SCENARIOS = Path(__file__).parent.parent / "scenarios"


@pytest.fixture(scope="module")
def far_start():
    result = plan(load_scenario(SCENARIOS / "planar3r_far_start.toml"))
    optimal, optimal_check = time_optimal_trajectory(result)
    safe, safe_check, factor = brake_safe_trajectory(result)
    return result, optimal, optimal_check, safe, safe_check


def _with(result, trajectory):
    out = copy.copy(result)
    out.trajectory = trajectory
    return out


def test_the_time_optimal_timing_is_not_brake_safe_and_the_capped_one_is(far_start):
    _, optimal, optimal_check, safe, safe_check = far_start
    assert optimal.timing == "time_optimal" and not optimal_check.brake_safe
    assert any(j == 2 and a <= 0.66 and b >= 0.53 for j, a, b in optimal_check.unsafe_intervals())
    assert safe.timing == "brake_safe" and safe_check.brake_safe and safe.brake["brake_safe"]
    assert 1.0 < safe.duration / optimal.duration < 1.6


def test_a_lock_at_speed_is_recovered_on_the_brake_safe_trajectory_only(far_start):
    """Joint 3 locked around t = 0.6 s of the time-optimal trajectory (joint 2 at about 60 deg/s):
    braking collides. On the brake-safe trajectory every lock of a grid of times is recovered."""
    result, optimal, _, safe, _ = far_start
    fast = _with(result, optimal)
    lost = [t for t in np.linspace(0.5, 0.7, 21) if recover_from(fast, 2, time=float(t)).status == "not_found"]
    assert lost and "braking" in recover_from(fast, 2, time=float(lost[0])).reason
    slow = _with(result, safe)
    for joint in result.scenario.robot.failure_prone:
        for t in np.linspace(0.0, safe.duration, 25):
            rec = recover_from(slow, joint, time=float(t))
            assert rec.status in ("certified", "replanned"), (joint, t, rec.reason)
            assert np.all(rec.trajectory.q[:, joint] == rec.trajectory.q[0, joint])  # the lock holds


def test_every_braking_box_the_check_passes_is_free(far_start):
    """Independently: random configurations inside the braking boxes of passing samples (from
    the sample to the braking stop, the locked joint at its value) and their corners, checked by
    a validator of the real geometry."""
    result, optimal, optimal_check, _, _ = far_start
    sc = result.scenario
    validator = make_validator(sc, conservative=False)
    rng = np.random.default_rng(4)
    checked = 0
    for i, joint in enumerate(optimal_check.joints):
        rows = np.flatnonzero(optimal_check.safe[:, i])
        for k in rng.choice(rows, size=min(15, len(rows)), replace=False):
            reach = braking_reach(optimal, joint)[k]
            box = optimal.q[k] + rng.uniform(0.0, 1.0, size=(60, sc.robot.n)) * reach
            corners = optimal.q[k] + np.array(np.meshgrid(*[[0, 1]] * sc.robot.n)).reshape(sc.robot.n, -1).T * reach
            assert validator.states_valid(np.vstack([box, corners])).all(), (joint, k)
            checked += 1
    assert checked >= 30


def test_brake_safe_trajectories_keep_the_limits_and_are_continuous(far_start):
    _, _, _, safe, _ = far_start
    lim = safe.limits
    assert (np.abs(safe.qd) <= lim.velocity * (1 + 1e-9)).all()
    assert (np.abs(safe.qdd) <= lim.acceleration * (1 + 1e-6)).all()
    dt = np.diff(safe.t)
    step = np.abs(np.diff(safe.q, axis=0))
    assert (step <= (lim.velocity * (1 + 1e-6))[None, :] * dt[:, None] + 1e-12).all()  # no jump in position
    dv = np.abs(np.diff(safe.qd, axis=0))
    assert (dv <= (lim.acceleration * (1 + 1e-6))[None, :] * dt[:, None] + 1e-9).all()  # no jump in velocity
    assert np.allclose(safe.qd[[0, -1]], 0.0)


def test_plan_files_carry_the_timing_and_its_check(far_start, tmp_path):
    result, _, _, safe, _ = far_start
    data = plan_to_json(_with(result, safe))
    assert data["trajectory"]["timing"] == "brake_safe" and data["trajectory"]["brake_check"]["brake_safe"]
    back = read_plan_data(json.loads(json.dumps(data)), origin="p.json").result.trajectory
    assert back.timing == "brake_safe" and back.brake == safe.brake
    data["trajectory"]["timing"] = "fast"
    with pytest.raises(PlanFileError, match="trajectory"):
        read_plan_data(data, origin="p.json")


def test_cli_trajectories_are_brake_safe_unless_asked(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", str(SCENARIOS / "planar3r_far_start.toml"), "--trajectory", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "brake-safe timing" in text and "brake-safe at every sample" in text
    assert main(["plan", str(SCENARIOS / "planar3r_far_start.toml"), "--trajectory", "--time-optimal"]) == 0
    assert "not brake-safe" in capsys.readouterr().out
    assert main(["plan", str(SCENARIOS / "planar3r_far_start.toml"), "--time-optimal"]) == 2
    assert json.loads(out.read_text())["trajectory"]["timing"] == "brake_safe"


def test_the_check_of_a_spatial_plan(request):
    """The check runs on a spatial arm too (off-chain capsules, self-collision groups)."""
    result = plan(load_scenario(SCENARIOS / "iiwa_pick_place.toml"))
    safe, check, _ = brake_safe_trajectory(result)
    assert check.brake_safe and brake_check(result.scenario, safe).brake_safe
