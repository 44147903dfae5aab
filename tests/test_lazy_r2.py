"""Lazy recoverability on tasks that leave r = 2 (sampled self-motion sets), on the planar 4R
test bed: every recovery of the certificate checked against the locked arm's closed form."""

import math
from pathlib import Path

import numpy as np
import pytest
from planar4r_closed_form import two_link

from ft_ompl.cli import main
from ft_ompl.methods.run import plan
from ft_ompl.plans.result import PlanStatus
from ft_ompl.plans.validator import make_validator
from ft_ompl.robot.kinematics import task_errors_batch
from ft_ompl.scenario.definition import load_scenario
from ft_ompl.verification.verify import verify_plan

SCENARIOS = Path(__file__).parent.parent / "scenarios"


@pytest.fixture(scope="module")
def planar4r():
    sc = load_scenario(SCENARIOS / "planar4r_reach.toml")
    return sc, plan(sc)  # lazy: the default for r = 2


def test_lazy_certifies_a_planar_4r_and_every_recovery_is_exact(planar4r):
    sc, result = planar4r
    assert sc.robot.r == 2 and result.status is PlanStatus.CERTIFIED, result.reason
    validator = make_validator(sc, conservative=False)
    cert = result.certificate
    checked = 0
    for k in range(len(cert.waypoints)):
        for joint in cert.joints:
            path = cert.recovery(k, joint)
            value = path[0, joint]
            assert np.all(path[:, joint] == value)  # the locked joint exactly constant
            assert validator.check_polyline(path)
            assert float(task_errors_batch(sc.robot, path[-1:], sc.goal)[0]) < 1e-9
            # On the locked arm's closed-form curve: its two other free joints, solved from the
            # locked one and the first free one as the recovery ends them, are the recovery's.
            b, d = [j for j in range(4) if j != joint][1:]
            exact = two_link(sc.robot.link_lengths, sc.goal.position, path[-1:], b, d)
            gap = np.abs(np.mod(exact - path[-1] + math.pi, 2 * math.pi) - math.pi).max(axis=1).min()
            assert gap < 1e-6, (joint, gap)
            checked += 1
    assert checked >= 3 * len(cert.waypoints)


def test_a_planar_4r_plan_survives_fault_injection(planar4r):
    _, result = planar4r
    report = verify_plan(result, injections=40, seed=2)
    assert report.verdict == "survived" and report.certificate_recovered == 40


def test_rrtconnect_plans_r2_unprotected_and_the_r1_methods_refuse_naming_lazy(planar4r, capsys):
    sc, _ = planar4r
    assert plan(sc, "rrtconnect").status is PlanStatus.UNPROTECTED
    path = SCENARIOS / "planar4r_reach.toml"
    for method in ("surface", "pk", "grid"):
        assert main(["plan", str(path), "--method", method]) == 2
        err = capsys.readouterr().err
        assert "r = 2: use --method lazy" in err and err.count("\n") == 1, err  # one line
