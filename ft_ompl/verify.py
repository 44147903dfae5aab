"""Independent verification of a plan by fault injection (DESIGN.md section 7).

For a plan of any method: lock a joint at a random time along its nominal path, and plan a
recovery in the reduced joint space (that joint fixed) with a stock OMPL planner (RRTConnect)
to the post-failure goal — the goal manifolds ∩ {q_j = locked value}. A certified plan must
recover every time, and its own `recover()` path must also be valid: the locked joint exactly
constant, collision free and within limits, ending on the goal task point.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from ft_ompl.continuum import ContinuumCheck, recheck_continuum
from ft_ompl.kinematics import task_errors_batch
from ft_ompl.ompl_bridge import CollisionValidityChecker, MonotonicMotionValidator, joint_space
from ft_ompl.ompl_bridge.goals import post_failure_configurations, post_failure_goal
from ft_ompl.ompl_bridge.planners import termination_condition
from ft_ompl.ompl_bridge.space import joint_bounds
from ft_ompl.pipeline import PlanResult, PlanStatus, make_validator
from ft_ompl.selfmotion import SelfMotionManifold, trace_manifolds
from ft_ompl.validation import point_at_fraction

__all__ = ["Injection", "VerifyReport", "verify_plan"]


@dataclass(frozen=True, kw_only=True)
class Injection:
    """One injected failure: joint (0-based) locked at `value` at fraction `t` of the path."""

    t: float
    joint: int
    value: float
    recovered: bool  # reduced-space OMPL replanning reached the post-failure goal
    why: str = ""
    certificate_recovered: bool | None = None  # the plan's own recover() path (certified plans)
    certificate_why: str = ""

    def to_json(self) -> dict:
        out = {"time": self.t, "joint": self.joint + 1, "value": self.value, "recovered": self.recovered}
        if self.why:
            out["why"] = self.why
        if self.certificate_recovered is not None:
            out["certificate_recovered"] = self.certificate_recovered
            if self.certificate_why:
                out["certificate_why"] = self.certificate_why
        return out


@dataclass
class VerifyReport:
    status: str
    method: str
    injections: list[Injection] = field(default_factory=list)
    time_s: float = 0.0
    continuum: ContinuumCheck | None = None  # the re-check of a continuum claim (plans that make one)

    @property
    def recovered(self) -> int:
        return sum(i.recovered for i in self.injections)

    @property
    def certificate_recovered(self) -> int | None:
        checked = [i.certificate_recovered for i in self.injections if i.certificate_recovered is not None]
        return sum(checked) if checked else None

    @property
    def survived(self) -> bool:
        """Every injection recovered (and the certificate's own paths, when there is one), and a
        continuum claim holds on re-check."""
        return (all(i.recovered and i.certificate_recovered is not False for i in self.injections)
                and (self.continuum is None or self.continuum.ok))

    def failures(self) -> list[Injection]:
        return [i for i in self.injections if not i.recovered or i.certificate_recovered is False]

    def to_json(self) -> dict:
        out = {
            "status": self.status,
            "method": self.method,
            "injections": len(self.injections),
            "recovered": self.recovered,
            "certificate_recovered": self.certificate_recovered,
            "survived": self.survived,
            "failure_rate": 1.0 - self.recovered / len(self.injections) if self.injections else 0.0,
            "failures": [{"time": i.t, "joint": i.joint + 1, "why": i.why or i.certificate_why} for i in self.failures()],
            "details": [i.to_json() for i in self.injections],
            "time_s": self.time_s,
        }
        if self.continuum is not None:
            out["continuum"] = self.continuum.to_json()
        return out


def _replan(result: PlanResult, validator, goal_manifolds: list[SelfMotionManifold], q_fail: np.ndarray, joint: int,
            time_limit: float, clock: str = "wall") -> tuple[bool, str]:
    """RRTConnect in the reduced space from q_fail to the post-failure goal."""
    sc = result.scenario
    robot = sc.robot
    value = float(q_fail[joint])
    targets = post_failure_configurations(robot, sc.goal, goal_manifolds, joint, value, validator, reference=q_fail)
    if len(targets) == 0:
        return False, f"no free goal configuration with joint {joint + 1} locked at {np.degrees(value):.2f} deg"
    keep = [i for i in range(robot.n) if i != joint]

    def embed(x: np.ndarray) -> np.ndarray:
        q = np.empty(robot.n)
        q[keep] = x
        q[joint] = value
        return q

    space = joint_space(joint_bounds(robot, center=q_fail, joints=keep))
    si = ob.SpaceInformation(space)
    checker = CollisionValidityChecker(si, validator, embed=embed)
    motion = MonotonicMotionValidator(si, validator, embed=embed)
    si.setStateValidityChecker(checker)
    si.setMotionValidator(motion)
    si.setup()
    ss = og.SimpleSetup(si)
    start = si.allocState()
    start[0 : len(keep)] = [float(x) for x in q_fail[keep]]
    ss.addStartState(start)
    goal = post_failure_goal(si, targets, joint)
    ss.setGoal(goal)
    planner = og.RRTConnect(si)
    ss.setPlanner(planner)
    solved = ss.solve(termination_condition(time_limit, clock))
    ok = bool(solved) and ss.haveExactSolutionPath()
    return ok, "" if ok else f"RRTConnect found no recovery path in {time_limit:g} s"


def verify_plan(result: PlanResult, *, injections: int = 200, seed: int = 0, time_limit: float = 0.5,
                joints: list[int] | None = None, check_certificate: bool = True, progress: bool = False,
                clock: str = "wall") -> VerifyReport:
    """Inject `injections` single-joint locks at random times along the plan's nominal path.

    Joints (0-based, default: the failure-prone ones) are cycled; times are uniform in [0, 1].
    Each recovery gets `time_limit` seconds of wall-clock or (clock="cpu") CPU time.
    """
    t_start = time.perf_counter()
    report = VerifyReport(status=result.status.value, method=result.method)
    if result.path is None:
        return report
    sc = result.scenario
    robot = sc.robot
    rng = np.random.default_rng(seed)
    validator = make_validator(sc, conservative=False)
    claims_continuum = (getattr(result.plan, "guarantee", None) or {}).get("kind") == "continuum"
    if claims_continuum and result.status is PlanStatus.CERTIFIED:
        report.continuum = recheck_continuum(result)
    # The certificate's own recoveries are checked as the plan claims: in the continuum or at samples.
    cert_validator = make_validator(sc, conservative=True) if claims_continuum else validator
    goal_manifolds = (result.goal_manifolds.manifolds if result.goal_manifolds is not None else
                      trace_manifolds(robot, sc.goal, step=sc.planner.manifold_step, seeds=sc.planner.ik_seeds,
                                      rng=np.random.default_rng(sc.planner.seed)))
    joints = list(robot.failure_prone) if joints is None else list(joints)
    if not joints:
        return report
    certified = result.plan is not None and result.status is PlanStatus.CERTIFIED
    items = range(injections)
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc="fault injection", unit="lock")
    for k in items:
        joint = joints[k % len(joints)]
        t = float(rng.uniform())
        q_fail, _ = point_at_fraction(result.path, t)
        ok, why = _replan(result, validator, goal_manifolds, q_fail, joint, time_limit, clock)
        cert_ok, cert_why = None, ""
        if certified and check_certificate:
            rec = result.plan.recover(t, joint, validator=cert_validator)
            q = rec.configurations
            constant = bool(np.all(q[:, joint] == q[0, joint]))
            at_goal = float(task_errors_batch(robot, q[-1:], sc.goal)[0]) < 1e-6
            starts_at_failure = float(np.abs(q[0] - q_fail).max()) < 1e-6
            cert_ok = rec.valid and constant and at_goal and starts_at_failure
            if not cert_ok:
                cert_why = rec.reason or ("locked joint moved" if not constant else
                                          "does not end on the goal" if not at_goal else "does not start at the failure")
        report.injections.append(Injection(t=t, joint=joint, value=float(q_fail[joint]), recovered=ok, why=why,
                                           certificate_recovered=cert_ok, certificate_why=cert_why))
    report.time_s = time.perf_counter() - t_start
    return report
