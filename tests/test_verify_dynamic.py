"""`verify --dynamic`: locks at speed along a plan's trajectory, braking and recovery checked
independently; and trajectories that stay on the space their paths were checked in."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from ft_ompl.cli import main
from ft_ompl.methods.run import plan
from ft_ompl.planfile.format import plan_to_json
from ft_ompl.plans.validator import make_validator
from ft_ompl.robot.motion_limits import scenario_limits
from ft_ompl.runtime.brake_safety import brake_safe_trajectory, time_optimal_trajectory
from ft_ompl.runtime.trajectory import parametrize_free
from ft_ompl.scenario.definition import load_scenario
from ft_ompl.runtime.trajectory import braking_positions
from ft_ompl.verification.dynamic import check_braking
from ft_ompl.verification.verify import verify_plan

SCENARIOS = Path(__file__).parent.parent / "scenarios"


def _with(result, trajectory):
    out = copy.copy(result)
    out.trajectory = trajectory
    return out


@pytest.fixture(scope="module")
def far_start():
    result = plan(load_scenario(SCENARIOS / "planar3r_far_start.toml"))
    return result, brake_safe_trajectory(result)[0], time_optimal_trajectory(result)[0]


@pytest.fixture(scope="module")
def files(far_start, tmp_path_factory):
    result, safe, optimal = far_start
    folder = tmp_path_factory.mktemp("dynamic")
    out = {}
    for name, traj in (("safe", safe), ("optimal", optimal)):
        out[name] = folder / f"{name}.json"
        out[name].write_text(json.dumps(plan_to_json(_with(result, traj))))
    return out


def test_every_lock_at_speed_on_the_brake_safe_trajectory_recovers(files):
    report = verify_plan(files["safe"], injections=0, dynamic=120, seed=3)
    d = report.dynamic
    assert d.timing == "brake_safe" and d.stored and d.continuum
    assert d.claimed_brake_safe and d.rechecked_brake_safe and d.claim_holds and not d.trajectory_problems
    assert len(d.locks) == 120 and all(x.outcome == "recovered" and x.recovery == "certified" for x in d.locks)
    assert max(x.speed for x in d.locks) > np.radians(30)  # the locks are at speed
    assert report.verdict == "survived" and report.survived


def test_the_time_optimal_trajectory_fails_where_braking_collides(files):
    """About 3 % of moving locks of the time-optimal timing cannot brake (joint 3 around
    t = 0.6 s); every other lock recovers, with a trajectory free at its samples."""
    d = verify_plan(files["optimal"], injections=0, dynamic=240, seed=3).dynamic
    failed = d.failures()
    assert d.timing == "time_optimal" and d.claimed_brake_safe is False and d.claim_holds
    assert 0.01 < len(failed) / len(d.locks) < 0.08
    assert all(x.braking == "collides" and x.joint == 2 and 0.45 < x.time < 0.75 for x in failed), \
        [x.to_json() for x in failed if x.braking != "collides"]


def test_a_braking_motion_found_colliding_collides_and_one_found_free_is_free(far_start):
    """Against a dense sampling of the closed-form braking motion (2,000 times)."""
    result, _, optimal = far_start
    sc = result.scenario
    limits = scenario_limits(sc)
    conservative, plain = make_validator(sc, conservative=True), make_validator(sc, conservative=False)
    verdicts = []
    for t in np.linspace(0.0, optimal.duration, 60):
        q, v = optimal.at(float(t))
        v[2] = 0.0
        verdict = check_braking(q, v, limits, conservative, continuum=True)
        stop = float((np.abs(v) / limits.acceleration).max())
        dense = plain.states_valid(braking_positions(q, v, limits, np.linspace(0.0, stop, 2000)))
        assert verdict != "free" or dense.all(), t
        assert verdict != "collides" or not dense.all(), t
        verdicts.append(verdict)
    assert "collides" in verdicts and verdicts.count("free") > 40


def test_the_braking_motion_brakes_at_the_limits(far_start):
    _, _, optimal = far_start
    limits = scenario_limits(far_start[0].scenario)
    q, v = optimal.at(0.6)
    tau = np.linspace(0.0, 2.0, 4001)
    path = braking_positions(q, v, limits, tau)
    speed = np.diff(path, axis=0) / np.diff(tau)[:, None]
    assert np.allclose(speed[0], v, atol=limits.acceleration.max() * 1e-3)
    assert np.allclose(path[-1], q + np.sign(v) * v * v / (2 * limits.acceleration))
    assert (np.abs(np.diff(speed, axis=0)) <= limits.acceleration * tau[1] * (1 + 1e-6) + 1e-12).all()


def test_a_false_brake_safe_claim_fails_the_plan(far_start, tmp_path):
    result, _, optimal = far_start
    data = plan_to_json(_with(result, optimal))
    data["trajectory"]["brake_check"] = {"brake_safe": True, "samples": len(optimal.t), "share_unsafe": 0.0,
                                         "unsafe": []}
    path = tmp_path / "claims.json"
    path.write_text(json.dumps(data))
    report = verify_plan(path, injections=0, dynamic=5)
    assert not report.dynamic.claim_holds and report.verdict == "failed"


def test_a_trajectory_above_the_limits_fails_the_plan(far_start, tmp_path):
    result, safe, _ = far_start
    data = plan_to_json(_with(result, safe))
    traj = data["trajectory"]
    traj["t"] = (np.asarray(traj["t"]) / 2).tolist()
    traj["qd"] = (np.asarray(traj["qd"]) * 2).tolist()
    path = tmp_path / "fast.json"
    path.write_text(json.dumps(data))
    report = verify_plan(path, injections=0, dynamic=5)
    assert any("velocity above the limits" in p for p in report.dynamic.trajectory_problems)
    assert report.verdict == "failed"


def test_the_same_file_and_seed_give_the_same_dynamic_report(files):
    a = verify_plan(files["safe"], injections=0, dynamic=40, seed=11).dynamic.to_json()
    b = verify_plan(files["safe"], injections=0, dynamic=40, seed=11).dynamic.to_json()
    assert a == b


def test_a_file_without_a_trajectory_is_checked_on_its_brake_safe_timing(far_start, tmp_path):
    result, safe, _ = far_start
    path = tmp_path / "plain.json"
    path.write_text(json.dumps(plan_to_json(result)))
    d = verify_plan(path, injections=0, dynamic=30).dynamic
    assert not d.stored and d.timing == "brake_safe" and abs(d.duration - safe.duration) < 1e-9
    assert all(x.outcome == "recovered" for x in d.locks)


def test_cli_dynamic(files, capsys):
    assert main(["verify", str(files["safe"]), "--injections", "0", "--dynamic", "20"]) == 0
    text = capsys.readouterr().out
    assert "20 locks at speed" in text and "20 recovered" in text and "verdict: survived" in text
    assert main(["verify", str(files["optimal"]), "--injections", "0", "--dynamic", "-1"]) == 2
    assert main(["verify", str(files["optimal"]), "--injections", "0"]) == 2


def test_a_timing_whose_blends_collide_follows_the_polyline_instead(far_start):
    """`parametrize_free` with a check that refuses any sample off the polyline: the last
    resort stops at every vertex and stays on the polyline, within the limits."""
    result = far_start[0]
    limits = scenario_limits(result.scenario)
    pts = result.path[:: max(1, len(result.path) // 12)]
    pts = np.vstack([pts, result.path[-1]])

    def on_polyline(q):
        a, b = pts[:-1], pts[1:]
        d = b - a
        u = np.clip(((q[:, None] - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0, 1)
        return bool((np.linalg.norm(a + u[..., None] * d - q[:, None], axis=-1).min(axis=1) < 1e-9).all())

    traj = parametrize_free(pts, limits, on_polyline, blend=np.radians(0.5))
    assert traj.blend == 0.0 and on_polyline(traj.q)
    assert np.allclose(traj.q[0], pts[0]) and np.allclose(traj.q[-1], pts[-1])
    assert (np.abs(traj.qd) <= limits.velocity * (1 + 1e-6)).all()
    assert (np.abs(traj.qdd) <= limits.acceleration * (1 + 1e-6)).all()
    blended = parametrize_free(pts, limits, lambda q: True, blend=np.radians(0.5))
    assert blended.duration < traj.duration  # the stops cost time; blends are kept where they are free
