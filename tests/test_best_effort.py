"""Best protection: partial plans that tolerate the largest set of failure-prone joints found."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from ft_ompl.protection.best_effort import joint_shares, plan_best_effort
from ft_ompl.planfile.format import PlanFileError, plan_to_json, read_plan_data
from ft_ompl.plans.result import PlanStatus
from ft_ompl.plans.validator import make_validator
from ft_ompl.robot.kinematics import task_errors_batch
from ft_ompl.runtime.recovery import recover_from
from ft_ompl.scenario.definition import scenario_from_dict
from ft_ompl.selfmotion.necessary import arc_ranges, joint_nc, tolerance_ceiling
from ft_ompl.selfmotion.scenario_manifolds import scenario_manifolds
from ft_ompl.verification.verify import verify_plan

# A planar 3R far out on one side of its base, then on the other: joint 1 turns about 180 deg
# between the two self-motion sets, so no lock of it at the start can meet the goal.
HALF_TURN = {"name": "half-turn", "robot": {"model": "planar", "links": [100, 100, 100]},
             "task": {"start": [250, 0], "goal": [-250, 0]}}


@pytest.fixture(scope="module")
def half_turn():
    sc = scenario_from_dict(HALF_TURN, origin="test")
    return sc, plan_best_effort(sc)


def test_a_joint_whose_lock_never_meets_the_goal_is_left_out(half_turn):
    sc, result = half_turn
    assert result.status is PlanStatus.PARTIAL
    assert result.tolerance.requested == (0, 1, 2) and result.tolerance.tolerated() == (1, 2)
    assert result.scenario.robot.failure_prone == (1, 2)  # the certificate is about joints 2 and 3
    (u,) = result.tolerance.untolerated
    assert u.joint == 0 and u.reason.startswith("joint 1: its lock values on the free start set")
    # The reason, checked independently: joint 1's values on the free start samples and on the
    # free goal arcs (modulo 2 pi) do not overlap.
    found = scenario_manifolds(sc, make_validator(sc))
    start = np.mod(found.starts[:, 0], 2 * np.pi)
    for arc in found.goal.arcs:
        lo, hi = arc_ranges(arc)[0]
        rel = np.mod(start - lo, 2 * np.pi)
        assert (rel > hi - lo).all()
    shares, reasons = joint_shares(sc)
    assert shares[0] == 0.0 and shares[1] > 0 and shares[2] > 0 and set(reasons) == {0}
    # The ceiling: joints 2 and 3 at most, from some start; and per start, joint_nc against the
    # hyperplane test done sample by sample on the goal arcs' own samples (each arc's range is
    # the span of its samples, so a value inside it lies between two samples of one arc).
    assert tolerance_ceiling(found.starts, found.goal.arcs, [0, 1, 2], sc.robot.wraps) == 2
    mask = joint_nc(found.starts, found.goal.arcs, [0, 1, 2], sc.robot.wraps)
    for j in (1, 2):
        brute = np.zeros(len(found.starts), dtype=bool)
        for arc in found.goal.arcs:
            values = np.unwrap(arc.samples[:, j])
            lo, hi = values.min(), values.max()
            rel = np.mod(found.starts[:, j] - lo, 2 * np.pi)
            brute |= rel <= hi - lo
        assert np.array_equal(mask[:, j], brute)
    assert not mask[:, 0].any()


def test_without_a_free_start_or_goal_every_joint_gets_that_reason(half_turn):
    from types import SimpleNamespace

    sc, _ = half_turn
    found = scenario_manifolds(sc, make_validator(sc))
    for empty in (SimpleNamespace(starts=found.starts[:0], goal=found.goal),
                  SimpleNamespace(starts=found.starts, goal=SimpleNamespace(arcs=[]))):
        shares, reasons = joint_shares(sc, empty)
        assert shares == {0: 0.0, 1: 0.0, 2: 0.0}
        assert set(reasons) == {0, 1, 2} and all("no free configuration" in r for r in reasons.values())


def test_the_tolerated_joints_are_certified(half_turn):
    _, result = half_turn
    robot = result.scenario.robot
    for joint in (1, 2):
        for t in np.linspace(0, 1, 7):
            rec = result.certificate.recover(float(t), joint)
            assert rec.valid, rec.reason
            q = rec.configurations
            assert np.all(q[:, joint] == q[0, joint])
            assert task_errors_batch(robot, q[-1:], result.scenario.goal)[0] < 1e-6


def test_coverage_is_measured_by_injection_and_agrees_with_the_stated_one(half_turn):
    _, result = half_turn
    (u,) = result.tolerance.untolerated
    assert u.checked == 20 and 0.0 <= u.coverage <= 1.0
    report = verify_plan(result, injections=30, seed=3, time_limit=0.2)
    assert report.survived and {i.joint for i in report.injections} == {1, 2}  # the verdict: T only
    assert len(report.untolerated) == 15 and {i.joint for i in report.untolerated} == {0}
    assert abs(report.coverage()[0] - u.coverage) <= 0.2
    assert "untolerated_coverage" in report.to_json()


def test_a_partial_plan_file_round_trips_and_is_checked_as_untrusted_input(half_turn):
    _, result = half_turn
    data = plan_to_json(result)
    back = read_plan_data(json.loads(json.dumps(data)), origin="p.json").result
    assert back.status is PlanStatus.PARTIAL and back.tolerance == result.tolerance
    assert back.scenario.robot.failure_prone == (1, 2)

    def broken(change):
        d = json.loads(json.dumps(data))
        change(d)
        with pytest.raises(PlanFileError) as exc:
            read_plan_data(d, origin="p.json")
        return str(exc.value)

    assert "tolerance" in broken(lambda d: d.pop("tolerance"))
    assert "tolerance" in broken(lambda d: d.update(status="certified"))
    assert "coverage" in broken(lambda d: d["tolerance"]["untolerated"][0].update(coverage=1.5))
    assert "is tolerated" in broken(lambda d: d["tolerance"]["untolerated"][0].update(joint=2))
    assert "requested" in broken(lambda d: d["tolerance"].update(requested=[1, 2, 9]))
    assert "make up" in broken(lambda d: d["tolerance"].update(requested=[1, 2]))


def test_the_untolerated_joint_is_named_at_run_time(half_turn):
    _, result = half_turn
    q = result.path[len(result.path) // 3]
    rec = recover_from(result, 0, q=q)
    assert rec.status in ("replanned", "not_found") and "joint 1 is not tolerated here" in rec.reason
    assert recover_from(result, 1, q=q).status == "certified"


def test_a_plan_that_tolerates_every_joint_stays_certified():
    sc = scenario_from_dict({"name": "free", "robot": {"model": "planar", "links": [100, 100, 100]},
                             "task": {"start": [150, 0], "goal": [0, 150]}}, origin="test")
    result = plan_best_effort(sc)
    assert result.status is PlanStatus.CERTIFIED and result.tolerance is None


def test_best_effort_input_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[robot]\nmodel = "planar"\nlinks = [1, 1, 1]\n[task]\nstart = [1.5, 0]\ngoal = [0, 1.5]\n'
                   '[planner]\nbest_effort = "yes"\n')
    out = subprocess.run([sys.executable, "-m", "ft_ompl.cli", "plan", str(bad)], capture_output=True, text=True)
    assert out.returncode == 2 and "planner.best_effort" in out.stderr and "Traceback" not in out.stderr
    good = tmp_path / "good.toml"
    good.write_text('[robot]\nmodel = "planar"\nlinks = [1, 1, 1]\n[task]\nstart = [1.5, 0]\ngoal = [0, 1.5]\n')
    out = subprocess.run([sys.executable, "-m", "ft_ompl.cli", "plan", str(good), "--best-effort", "--method", "grid"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "best effort" in out.stderr and "Traceback" not in out.stderr


def test_the_viewer_colours_the_nominal_path_by_the_joints_covered(half_turn):
    import meshcat
    import umsgpack

    from ft_ompl.viz.content import view_content
    from ft_ompl.viz.meshcat_scene import RecordingWindow, build_scene

    _, result = half_turn
    content = view_content(result.scenario, result)
    covered = content.covered_joints()
    (u,) = result.tolerance.untolerated
    assert covered.min() == 2 and covered.max() == (3 if u.recovered_at else 2)
    window = RecordingWindow()
    info = build_scene(meshcat.Visualizer(window=window), content)
    commands = [umsgpack.unpackb(c) for c in window.commands()]
    runs = {c["path"] for c in commands if c["type"] == "set_object" and "/traces/nominal/run" in c["path"]}
    assert len(runs) == 1 + int(np.count_nonzero(np.diff(covered)))
    assert any("2 of 3 failure-prone joints" in text for _, text in info.legend)


def test_best_effort_goes_on_after_a_budget_stop_and_does_not_call_a_stopped_set_impossible(half_turn):
    from ft_ompl.protection.best_effort import best_effort
    from ft_ompl.methods.run import plan
    from ft_ompl.plans.result import PlanResult

    sc, _ = half_turn
    full = plan(sc)
    full.status, full.reason = PlanStatus.BUDGET_EXHAUSTED, "time limit reached"  # as if its budget stopped it

    def plan_subset(sub):
        if sub.robot.failure_prone == (1, 2):  # the largest set the necessary condition leaves: stopped too
            return PlanResult(status=PlanStatus.BUDGET_EXHAUSTED, method=full.method, scenario=sub,
                              reason="time limit reached")
        return plan(sub)

    out = best_effort(full, plan_subset, coverage_states=4)
    assert out.status is PlanStatus.PARTIAL and len(out.tolerance.tolerated()) == 1
    reasons = {u.joint: u.reason for u in out.tolerance.untolerated}
    assert reasons[0].startswith("joint 1: its lock values on the free start set")  # a proof: unchanged
    (other,) = set(reasons) - {0}
    assert reasons[other] == (f"joint {other + 1}: no plan of the surface method was found with it and the tolerated "
                              "joints; 2 of the 2 larger sets with it tried stopped at the budget, so it is not shown "
                              "impossible")
