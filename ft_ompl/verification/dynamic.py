"""Dynamic fault injection: locks at speed along a plan's trajectory (docs/design.md §19).

`verify --dynamic N` locks a joint at N random times along the plan's nominal trajectory, at
the trajectory's velocity there, and checks what follows independently of the plan file:

- the braking motion, simulated at the acceleration limits (the locked joint stops at once,
  every other joint decelerates at its limit), sampled at most the collision resolution apart
  (max-norm). Every joint's braking motion is monotone, so between two samples the arm stays in
  their box; for a plan that claims the continuum each such box is certified by the clearances
  at its corners (the rule `PathValidator.covered` applies to a segment's box, whatever moves
  inside it), bisected in time where it does not cover; otherwise the samples are checked. A
  sample in collision or outside the limits: the braking motion `collides`; a box still not
  covered after bisection: `unproven`.
- the run-time recovery from that lock (`ft_ompl.runtime.recovery`, the code a controller
  calls): its path starts at the lock, keeps the locked joint exactly constant, is collision
  free (in the continuum when the plan claims it) and ends on the goal; its trajectory starts at
  the lock's velocity, keeps the limits, is continuous in position and velocity, is free at its
  samples and ends at rest on the goal.

A lock `failed` when its braking collides, no recovery was found or a check of the recovery
does not hold; `unconfirmed` when only the continuum proof of its braking was not found;
`recovered` otherwise. The stored trajectory is checked too (its limits, collision free at its
samples, from the path's start to its end), and a `brake_check` claim in the file is re-run:
a brake-safe claim that does not hold on re-check fails the plan.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from ft_ompl.checking.validation import PathValidator
from ft_ompl.ompl_bridge.planners import seed_ompl
from ft_ompl.plans.result import PlanResult
from ft_ompl.robot.kinematics import task_errors_batch
from ft_ompl.robot.motion_limits import MotionLimits, scenario_limits
from ft_ompl.runtime.brake_safety import brake_check, brake_safe_trajectory
from ft_ompl.runtime.recovery import RecoveryContext, RecoveryInputError
from ft_ompl.runtime.trajectory import Trajectory, braking_positions

__all__ = ["DynamicLock", "DynamicReport", "check_braking", "verify_dynamic"]

# Relative slack on the limits and the continuity of sampled trajectories (round-off of TOPP-RA's
# grid and of the Hermite evaluation at a lock time between samples).
SLACK = 1e-6


@dataclass(frozen=True, kw_only=True)
class DynamicLock:
    """One lock at speed: joint (0-based) locked at `time` s along the trajectory, moving at
    `speed` rad/s (the largest joint speed there)."""

    time: float
    joint: int
    value: float
    speed: float
    braking: str  # "free", "unproven" or "collides"
    recovery: str  # the run-time recovery's status: certified, replanned or not_found
    problem: str = ""  # why no recovery was found, or the first check of the found one that failed

    @property
    def outcome(self) -> str:
        if self.braking == "collides" or self.recovery == "not_found" or self.problem:
            return "failed"
        return "unconfirmed" if self.braking == "unproven" else "recovered"

    @property
    def why(self) -> str:
        if self.braking == "collides":
            return "the braking motion collides or leaves the limits"
        if self.problem:
            return self.problem
        return "no continuum proof of the braking motion at the bisection depth" if self.braking == "unproven" else ""

    def to_json(self) -> dict:
        out = {"time_s": self.time, "joint": self.joint + 1, "value_deg": math.degrees(self.value),
               "speed_deg_s": math.degrees(self.speed), "braking": self.braking, "recovery": self.recovery,
               "outcome": self.outcome}
        if self.why:
            out["why"] = self.why
        return out


@dataclass
class DynamicReport:
    """What `verify_dynamic` found (module docstring)."""

    timing: str
    stored: bool  # the trajectory came from the plan file (else it was timed here, brake-safe)
    duration: float
    continuum: bool  # braking motions and recoveries were checked in the continuum
    claimed_brake_safe: bool | None  # the file's brake_check claim (None: it makes none)
    rechecked_brake_safe: bool
    rechecked_share_unsafe: float
    trajectory_problems: list[str] = field(default_factory=list)
    locks: list[DynamicLock] = field(default_factory=list)

    @property
    def claim_holds(self) -> bool:
        return not (self.claimed_brake_safe and not self.rechecked_brake_safe)

    def failures(self) -> list[DynamicLock]:
        return [x for x in self.locks if x.outcome == "failed"]

    def unconfirmed(self) -> list[DynamicLock]:
        return [x for x in self.locks if x.outcome == "unconfirmed"]

    @property
    def failed(self) -> bool:
        return bool(self.failures() or self.trajectory_problems or not self.claim_holds)

    def to_json(self) -> dict:
        recovered = [x for x in self.locks if x.outcome == "recovered"]
        counts = {s: sum(x.recovery == s for x in recovered) for s in ("certified", "replanned")}
        return {"timing": self.timing, "trajectory_from_file": self.stored, "duration_s": self.duration,
                "continuum": self.continuum, "claimed_brake_safe": self.claimed_brake_safe,
                "rechecked_brake_safe": self.rechecked_brake_safe,
                "rechecked_share_unsafe": self.rechecked_share_unsafe, "claim_holds": self.claim_holds,
                "trajectory_problems": self.trajectory_problems, "locks": len(self.locks),
                "recovered": len(recovered),
                "unconfirmed": len(self.unconfirmed()), "failed": len(self.failures()),
                "recoveries": counts,
                "max_speed_deg_s": max((math.degrees(x.speed) for x in self.locks), default=0.0),
                "failures": [x.to_json() for x in self.failures()[:20]],
                "unconfirmed_locks": [x.to_json() for x in self.unconfirmed()[:20]]}


# --- braking ---------------------------------------------------------------------------------


def check_braking(q0: np.ndarray, v0: np.ndarray, limits: MotionLimits, validator: PathValidator, *,
                  continuum: bool, depth: int = 10) -> str:
    """"free", "unproven" or "collides" for the braking motion from (q0, v0) (module docstring).
    The validator gives the geometry and the resolution; `continuum` certifies the boxes
    between samples, bisecting each in time up to `depth` times."""
    q0, v0 = np.asarray(q0, dtype=float), np.asarray(v0, dtype=float)
    acc = np.asarray(limits.acceleration, dtype=float)
    stop = float((np.abs(v0) / acc).max(initial=0.0))
    speed = float(np.abs(v0).max(initial=0.0))
    count = 2 if stop <= 0.0 else max(2, int(math.ceil(stop * speed / validator.resolution)) + 1)
    tau = np.linspace(0.0, stop, count)
    q = braking_positions(q0, v0, limits, tau)
    if not continuum:
        return "free" if bool(validator.states_valid(q).all()) else "collides"
    data = validator.group_clearance(q)
    if not validator.links.free(data).all():
        return "collides"
    ta, tb, qa, qb, ca, cb = tau[:-1], tau[1:], q[:-1], q[1:], data[:-1], data[1:]
    for _ in range(depth + 1):
        todo = ~validator.covered(qa, qb, ca, cb)
        if not todo.any():
            return "free"
        ta, tb, qa, qb, ca, cb = ta[todo], tb[todo], qa[todo], qb[todo], ca[todo], cb[todo]
        tm = 0.5 * (ta + tb)
        qm = braking_positions(q0, v0, limits, tm)
        cm = validator.group_clearance(qm)
        if not validator.links.free(cm).all():
            return "collides"
        ta, tb = np.concatenate([ta, tm]), np.concatenate([tm, tb])
        qa, qb = np.vstack([qa, qm]), np.vstack([qm, qb])
        ca, cb = np.vstack([ca, cm]), np.vstack([cm, cb])
    return "unproven"


# --- trajectories ----------------------------------------------------------------------------


def _timing_problems(traj: Trajectory, limits: MotionLimits, what: str) -> list[str]:
    """What a sampled trajectory breaks: the limits, and continuity in position and velocity
    (a step between samples no larger than the limits allow)."""
    out = []
    vel, acc = np.asarray(limits.velocity), np.asarray(limits.acceleration)
    if (np.abs(traj.qd) > vel * (1 + SLACK) + 1e-12).any():
        out.append(f"{what}: a velocity above the limits")
    if (np.abs(traj.qdd) > acc * (1 + SLACK) + 1e-12).any():
        out.append(f"{what}: an acceleration above the limits")
    if len(traj.t) > 1:
        dt = np.diff(traj.t)[:, None]
        if (dt < 0).any():
            out.append(f"{what}: times go backwards")
        elif (np.abs(np.diff(traj.q, axis=0)) > vel * dt * (1 + SLACK) + 1e-9).any():
            out.append(f"{what}: a jump in position")
        elif (np.abs(np.diff(traj.qd, axis=0)) > acc * dt * (1 + SLACK) + 1e-9).any():
            out.append(f"{what}: a jump in velocity")
    return out


def _recovery_problem(rec, q: np.ndarray, joint: int, result: PlanResult, validator: PathValidator,
                      checker: PathValidator, limits: MotionLimits) -> str:
    """The first independent check a found recovery fails ("" when all hold). `validator`
    checks the path (in the continuum when the plan claims it), `checker` the trajectory's
    samples."""
    goal = result.scenario.goal
    path, traj, value = rec.path, rec.trajectory, float(q[joint])
    if path is None or traj is None:
        return "no path or no trajectory"
    if not (np.all(path[:, joint] == value) and np.all(traj.q[:, joint] == value)):
        return "the locked joint moves"
    if float(np.abs(path[0] - q).max()) > 1e-9 or float(np.abs(traj.q[0] - q).max()) > 1e-9:
        return "the recovery does not start at the lock"
    if float(task_errors_batch(result.scenario.robot, np.vstack([path[-1], traj.q[-1]]), goal).max()) > 1e-6:
        return "the recovery does not end on the goal"
    if np.any(traj.qd[-1] != 0.0):
        return "the recovery does not end at rest"
    v0 = rec.velocity
    if float(np.abs(traj.qd[0] - v0).max()) > 1e-9:
        return "the recovery does not start at the lock's velocity"
    timing = _timing_problems(traj, limits, "the recovery trajectory")
    if timing:
        return timing[0]
    # a certified recovery is checked as the plan claims it; a replanned one was checked at samples
    if not (validator if rec.status == "certified" else checker).check_polyline(path):
        return "the recovery path collides or leaves the limits"
    if not bool(checker.states_valid(traj.q).all()):
        return "a sample of the recovery trajectory collides or leaves the limits"
    return ""


def verify_dynamic(result: PlanResult, locks: int, *, validator: PathValidator, checker: PathValidator,
                   continuum: bool, seed: int = 0, budget: float = 0.5, joints: list[int] | None = None,
                   progress: bool = False) -> DynamicReport:
    """`locks` locks at speed along `result`'s trajectory (the stored one; else its brake-safe
    timing, `plan --trajectory`'s default), checked as the module docstring says. `validator`
    checks braking motions and recovery paths (conservative when `continuum`), `checker` samples;
    `budget` s of wall-clock time per run-time replanning (locks off the certificate); `seed`
    draws the lock times and seeds OMPL before each lock's recovery."""
    sc = result.scenario
    stored = result.trajectory is not None
    traj = result.trajectory if stored else brake_safe_trajectory(result)[0]
    limits = scenario_limits(sc)
    recheck = brake_check(sc, traj)
    claimed = None if traj.brake is None else bool(traj.brake["brake_safe"])
    report = DynamicReport(timing=traj.timing, stored=stored, duration=traj.duration, continuum=continuum,
                           claimed_brake_safe=claimed, rechecked_brake_safe=recheck.brake_safe,
                           rechecked_share_unsafe=recheck.share_unsafe())
    if (np.asarray(traj.limits.velocity) > np.asarray(limits.velocity) * (1 + SLACK)).any() or \
            (np.asarray(traj.limits.acceleration) > np.asarray(limits.acceleration) * (1 + SLACK)).any():
        report.trajectory_problems.append("the trajectory was timed under limits above the scenario's")
    report.trajectory_problems += _timing_problems(traj, limits, "the trajectory")
    if result.path is not None and (float(np.abs(traj.q[0] - result.path[0]).max()) > 1e-6
                                    or float(np.abs(traj.q[-1] - result.path[-1]).max()) > 1e-6):
        report.trajectory_problems.append("the trajectory does not run from the path's start to its end")
    if not bool(checker.states_valid(traj.q).all()):
        report.trajectory_problems.append("a sample of the trajectory collides or leaves the limits")
    joints = list(sc.robot.failure_prone) if joints is None else list(joints)
    if not joints or locks <= 0:
        return report
    if not stored:
        result = copy.copy(result)
        result.trajectory = traj
    context = RecoveryContext(result).warm_up()
    rng = np.random.default_rng([seed, 29])
    items = range(locks)
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc="locks at speed", unit="lock")
    for k in items:
        joint = joints[k % len(joints)]
        t = float(rng.uniform(0.0, traj.duration))
        q, v = traj.at(t)
        v[joint] = 0.0
        braking = check_braking(q, v, limits, validator, continuum=continuum)
        seed_ompl(seed * 100_003 + 50_000_000 + k)
        try:
            rec = context.recover(joint, time=t, budget=budget)
        except RecoveryInputError as exc:  # the trajectory itself is in collision there
            report.locks.append(DynamicLock(time=t, joint=joint, value=float(q[joint]), speed=float(np.abs(v).max()),
                                            braking=braking, recovery="not_found", problem=str(exc)))
            continue
        problem = rec.reason if rec.status == "not_found" else _recovery_problem(rec, q, joint, result, validator,
                                                                                checker, limits)
        report.locks.append(DynamicLock(time=t, joint=joint, value=float(q[joint]), speed=float(np.abs(v).max()),
                                        braking=braking, recovery=rec.status, problem=problem))
    return report
