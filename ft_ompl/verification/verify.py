"""Independent verification of a plan by fault injection (docs/design.md §7).

For a plan of any method: lock a joint at a random time along its nominal path, and plan a
recovery in the reduced joint space (that joint fixed) with a stock OMPL planner (RRTConnect)
to the post-failure goal — the goal manifolds ∩ {q_j = locked value}. A certified plan must
recover every time, and its own `recover()` path must also be valid: the locked joint exactly
constant, collision free and within limits, ending on the goal task point.

A plan file is untrusted input, so before injecting anything `verify_plan` also checks
- consistency: what the file stores (dense surface paths, the nominal path, pk alternate
  trajectories) equals what the certificate's parameters regenerate (`ft_ompl.planfile.format`); an
  inconsistent plan fails (verdict "inconsistent");
- the stored paths themselves: collision free and within the limits, linearly interpolated at
  the scenario's collision resolution;
- the certificate as regenerated: surface — every window sample's path and the paths between
  neighbouring samples (the continuity rule, docs/design.md §6); pk — the alternate trajectory
  of every node posture (locked joint constant, free, ending on the goal); lazy — every stored
  recovery of every checked state (locked joint exactly constant, free, ending on the goal).

The lazy certificate holds at its checked states only, so each injection's certificate
recovery is taken at the checked state nearest the injection time (the independent replan
stays at the injection time itself).

A replan that runs out of its budget is not evidence that the lock is unrecoverable: it gets a
second draw with ESCALATION × the budget. A lock that is still not replanned is
- failed, for a plan without a certificate (nothing else shows the lock recoverable), or when
  the certificate's own recovery for it does not hold either;
- unconfirmed, when the certificate's own recovery for it holds (valid, the locked joint
  constant, from the failure to the goal): nothing was shown wrong, the independent check just
  did not reproduce it.

The verdict (`VerifyReport.verdict`, docs/design.md §13): "inconsistent" (the stored paths are
not what the certificate regenerates), "failed" (something shown wrong: a stored path that
collides or leaves the limits, a regenerated certificate that fails its re-check, a continuum
claim that does not hold, a certificate recovery that is invalid, or a failed lock as above),
"unconfirmed" (nothing failed, but some lock is unconfirmed), "survived" (every injected lock
recovered), "no injections" (nothing failed and nothing was injected).

OMPL's random numbers: `verify_plan` seeds OMPL's seed generator before each injection's
replans, from `seed` and the injection's index (`seed_ompl`); OMPL then restarts its seed
sequence, and the planners and samplers created afterwards draw the same numbers whatever ran
before in the process, so the same plan and seed give the same report, and one replan's draws
do not depend on how long the previous ones ran.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from ft_ompl.robot.kinematics import task_errors_batch
from ft_ompl.ompl_bridge.planners import seed_ompl, termination_condition
from ft_ompl.ompl_bridge.setup import reduced_setup
from ft_ompl.methods.registry import METHODS
from ft_ompl.plans.validator import make_validator
from ft_ompl.verification.continuum import ContinuumCheck, recheck_continuum
from ft_ompl.verification.dynamic import DynamicReport, verify_dynamic
from ft_ompl.verification.meshes import MeshChecker, MeshContact
from ft_ompl.verification.verdicts import ESCALATION, VERDICTS
from ft_ompl.selfmotion.post_failure import post_failure_configurations
from ft_ompl.planfile.format import PlanFile, read_plan_file
from ft_ompl.plans.reader import Inconsistency, compare_paths
from ft_ompl.plans.result import PlanResult, PlanStatus
from ft_ompl.selfmotion.manifolds import SelfMotionManifold
from ft_ompl.selfmotion.scenario_manifolds import recovery_goal
from ft_ompl.selfmotion.sets import SelfMotionSet
from ft_ompl.checking.validation import PathValidator, point_at_fraction

__all__ = ["lock_recovered", "plan_goal_manifolds", "Injection", "VerifyReport", "verify_plan", "seed_ompl", "VERDICTS", "ESCALATION"]



@dataclass(frozen=True, kw_only=True)
class Injection:
    """One injected failure: joint (0-based) locked at `value` at fraction `t` of the path."""

    t: float
    joint: int
    value: float
    recovered: bool  # reduced-space OMPL replanning reached the post-failure goal (within either draw)
    why: str = ""
    certificate_recovered: bool | None = None  # the plan's own recover() path (certified plans)
    certificate_why: str = ""
    draws: int = 1  # replans run: 2 when the first ran out of its budget

    @property
    def outcome(self) -> str:
        """"recovered", "unconfirmed" (not replanned, but the certificate's own recovery holds)
        or "failed" (see the module docstring)."""
        if self.certificate_recovered is False:
            return "failed"
        if self.recovered:
            return "recovered"
        return "unconfirmed" if self.certificate_recovered else "failed"

    def to_json(self) -> dict:
        out = {"time": self.t, "joint": self.joint + 1, "value": self.value, "recovered": self.recovered,
               "outcome": self.outcome, "draws": self.draws}
        if self.why:
            out["why"] = self.why
        if self.certificate_recovered is not None:
            out["certificate_recovered"] = self.certificate_recovered
            if self.certificate_why:
                out["certificate_why"] = self.certificate_why
        return out


@dataclass
class VerifyReport:
    """What fault injection and the checks before it found (see the module docstring).

    inconsistencies: stored values the certificate does not regenerate; path_failures: stored
    paths (plan-file keys) that collide or leave the limits; certificate_valid: the regenerated
    certificate's own paths check out (None: no certificate)."""

    status: str
    method: str
    injections: list[Injection] = field(default_factory=list)
    time_s: float = 0.0
    continuum: ContinuumCheck | None = None  # the re-check of a continuum claim (plans that make one)
    inconsistencies: list[Inconsistency] = field(default_factory=list)
    paths_checked: int = 0
    path_failures: list[Inconsistency] = field(default_factory=list)
    certificate_valid: bool | None = None
    certificate_why: str = ""
    # contacts of the robot's own URDF collision geometry with the obstacles, on the stored paths
    # and the certificate's recoveries (None: not a URDF arm, nothing to check against)
    mesh_contacts: list[MeshContact] | None = None
    mesh_paths_checked: int = 0
    # a partial plan: locks of the joints it does not tolerate, replanned (no certificate to
    # check, not part of the verdict): their measured coverage
    untolerated: list[Injection] = field(default_factory=list)
    # locks at speed along the plan's trajectory (`verify --dynamic`), None when none were asked for
    dynamic: DynamicReport | None = None

    def coverage(self) -> dict[int, float]:
        """Per joint the partial plan does not tolerate (0-based): the share of its injected
        locks that a replan recovered."""
        out: dict[int, list[bool]] = {}
        for i in self.untolerated:
            out.setdefault(i.joint, []).append(i.recovered)
        return {j: sum(v) / len(v) for j, v in sorted(out.items())}

    @property
    def consistent(self) -> bool:
        return not self.inconsistencies

    @property
    def verdict(self) -> str:
        """One of VERDICTS (their meanings there and in the module docstring)."""
        if self.inconsistencies:
            return "inconsistent"
        if (self.path_failures or self.certificate_valid is False or self.failures() or self.mesh_contacts
                or (self.continuum is not None and not self.continuum.ok)
                or (self.dynamic is not None and self.dynamic.failed)):
            return "failed"
        if self.unconfirmed() or (self.dynamic is not None and self.dynamic.unconfirmed()):
            return "unconfirmed"
        return "survived" if self.injections or (self.dynamic is not None and self.dynamic.locks) else "no injections"

    @property
    def recovered(self) -> int:
        return sum(i.recovered for i in self.injections)

    @property
    def certificate_recovered(self) -> int | None:
        checked = [i.certificate_recovered for i in self.injections if i.certificate_recovered is not None]
        return sum(checked) if checked else None

    @property
    def survived(self) -> bool:
        """Consistent, every stored path and the certificate valid, every injection recovered (and
        along the certificate's own paths, when there is one), and a continuum claim holds on
        re-check."""
        return (self.consistent and not self.path_failures and self.certificate_valid is not False
                and all(i.recovered and i.certificate_recovered is not False for i in self.injections)
                and not self.mesh_contacts and (self.continuum is None or self.continuum.ok)
                and (self.dynamic is None or not (self.dynamic.failed or self.dynamic.unconfirmed())))

    def failures(self) -> list[Injection]:
        """The injections shown unrecovered (outcome "failed")."""
        return [i for i in self.injections if i.outcome == "failed"]

    def unconfirmed(self) -> list[Injection]:
        """The injections the replan did not reproduce but the certificate's recovery holds for."""
        return [i for i in self.injections if i.outcome == "unconfirmed"]

    def to_json(self) -> dict:
        out = {
            "status": self.status,
            "method": self.method,
            "injections": len(self.injections),
            "recovered": self.recovered,
            "certificate_recovered": self.certificate_recovered,
            "survived": self.survived,
            "verdict": self.verdict,
            "consistent": self.consistent,
            "inconsistencies": [x.to_json() for x in self.inconsistencies],
            "paths_checked": self.paths_checked,
            "path_failures": [x.to_json() for x in self.path_failures],
            "certificate_valid": self.certificate_valid,
            "certificate_why": self.certificate_why,
            "failure_rate": 1.0 - self.recovered / len(self.injections) if self.injections else 0.0,
            "failures": [{"time": i.t, "joint": i.joint + 1, "why": i.certificate_why or i.why} for i in self.failures()],
            "unconfirmed": [{"time": i.t, "joint": i.joint + 1, "why": i.why} for i in self.unconfirmed()],
            "details": [i.to_json() for i in self.injections],
            "time_s": self.time_s,
        }
        if self.continuum is not None:
            out["continuum"] = self.continuum.to_json()
        if self.mesh_contacts is not None:
            out["mesh_contacts"] = [c.to_json() for c in self.mesh_contacts]
            out["mesh_paths_checked"] = self.mesh_paths_checked
        if self.dynamic is not None:
            out["dynamic"] = self.dynamic.to_json()
        if self.untolerated:
            out["untolerated_coverage"] = {str(j + 1): share for j, share in self.coverage().items()}
            out["untolerated_details"] = [i.to_json() for i in self.untolerated]
        return out


# The wall-clock safety net of a CPU-time replanning budget: a process starved for this long
# (a stopped or swapped-out process, not mere load) still ends each replan.
WALL_SAFETY_FACTOR = 20.0


def replan_budget(time_limit: float, clock: str = "cpu") -> ob.PlannerTerminationCondition:
    """The termination condition of one recovery replan: `time_limit` seconds of this process's
    CPU time (clock="cpu", the default: the verdict does not depend on the machine's load), with a
    wall-clock safety net of WALL_SAFETY_FACTOR × time_limit; or of wall-clock time (clock="wall")."""
    if clock == "wall":
        return termination_condition(time_limit, "wall")
    return ob.plannerOrTerminationCondition(termination_condition(time_limit, clock),
                                            termination_condition(WALL_SAFETY_FACTOR * time_limit, "wall"))


def _replan(result: PlanResult, validator, goal_manifolds: list[SelfMotionManifold], q_fail: np.ndarray, joint: int,
            time_limit: float, clock: str = "cpu") -> tuple[bool, str, int]:
    """RRTConnect in the reduced space from q_fail to the post-failure goal: (found, why, draws).
    A draw that runs out of its budget is followed by one of ESCALATION × the budget."""
    sc = result.scenario
    robot = sc.robot
    value = float(q_fail[joint])
    targets = post_failure_configurations(robot, sc.goal, goal_manifolds, joint, value, validator, reference=q_fail)
    if len(targets) == 0:
        return False, f"no free goal configuration with joint {joint + 1} locked at {np.degrees(value):.2f} deg", 0
    budgets = (time_limit, ESCALATION * time_limit)
    for draw, budget in enumerate(budgets, start=1):
        problem = reduced_setup(robot, validator, q_fail, joint, targets)
        ss = problem.setup
        ss.setPlanner(og.RRTConnect(problem.si))
        solved = ss.solve(replan_budget(budget, clock))
        if bool(solved) and ss.haveExactSolutionPath():
            return True, "", draw
        if solved.getStatus() not in (ob.PlannerStatus.TIMEOUT, ob.PlannerStatus.APPROXIMATE_SOLUTION):
            return False, f"RRTConnect: {solved.asString()}", draw
    return False, ("RRTConnect found no recovery path in " + " s nor in ".join(f"{b:g}" for b in budgets)
                   + f" s ({clock} time)"), len(budgets)


def plan_goal_manifolds(result: PlanResult) -> list[SelfMotionManifold] | SelfMotionSet:
    """The goal manifolds of a plan, or for r >= 2 its sampled goal set: its own, or generated
    again from its seed (`recovery_goal`)."""
    sc = result.scenario
    again = result.goal_manifolds is None and sc.robot.r >= 2  # only a sampled set needs the check
    return recovery_goal(sc, result.goal_manifolds, make_validator(sc, conservative=False) if again else None)


def lock_recovered(result: PlanResult, validator: PathValidator, q: np.ndarray, joint: int, time_limit: float, *,
                   goal_manifolds: list[SelfMotionManifold] | None = None, clock: str = "cpu") -> bool:
    """Whether a lock of `joint` at configuration q is recovered by a reduced-space RRTConnect
    replan to the plan's post-failure goal (`time_limit` s per draw, escalated once): a sample of
    recoverability, as one injection of `verify_plan` (without the certificate)."""
    if goal_manifolds is None:
        goal_manifolds = plan_goal_manifolds(result)
    return _replan(result, validator, goal_manifolds, np.asarray(q, dtype=float), joint, time_limit, clock)[0]


def _check_certificate(result: PlanResult, validator: PathValidator) -> tuple[bool | None, str]:
    """The regenerated certificate's own paths, re-checked by its method (module docstring);
    (None, "") without a certificate or a method re-check."""
    record = METHODS.get(result.method)
    if result.certificate is None or record is None or record.recheck is None:
        return None, ""
    return record.recheck(result.certificate, validator)


def verify_plan(plan: PlanResult | PlanFile | str | Path, *, injections: int = 200, seed: int = 0, time_limit: float = 0.5,
                joints: list[int] | None = None, check_certificate: bool = True, progress: bool = False,
                clock: str = "cpu", dynamic: int = 0) -> VerifyReport:
    """Check a plan (a plan file's path or `PlanFile` as read, with what it stores, or an
    in-memory result: then only its nominal path is stored), then inject `injections`
    single-joint locks at random times along its nominal path. A bad file raises `PlanFileError`.

    Joints (0-based, default: the failure-prone ones) are cycled; times are uniform in [0, 1].
    Each recovery gets `time_limit` seconds of this process's CPU time (the default, so the verdict
    does not depend on the machine's load; a wall-clock safety net of WALL_SAFETY_FACTOR ×
    time_limit still ends a starved replan) or, with clock="wall", of wall-clock time; one that
    runs out of it gets a second draw of ESCALATION × time_limit. `seed` draws the injection
    times and, with the injection's index, seeds OMPL (`seed_ompl`) before each injection's replans.

    dynamic: that many locks at speed along the plan's trajectory (`ft_ompl.verification.dynamic`;
    the file's trajectory, else the brake-safe timing of its path), each run-time recovery given
    `time_limit` s of wall-clock time to replan off the certificate.
    """
    t_start = time.perf_counter()
    if isinstance(plan, (str, Path)):
        plan = read_plan_file(plan)
    if isinstance(plan, PlanFile):
        result, stored, found = plan.result, dict(plan.stored_paths), list(plan.inconsistencies)
    else:
        result, found = plan, []
        stored = {} if plan.path is None else {"nominal_path": plan.path}
        if plan.path is not None and plan.certificate is not None:
            found = [x for x in [compare_paths(plan.path, plan.certificate.nominal_path(), "nominal_path")] if x]
    report = VerifyReport(status=result.status.value, method=result.method, inconsistencies=found)
    sc = result.scenario
    robot = sc.robot
    validator = make_validator(sc, conservative=False)
    claims_continuum = result.certificate is not None and result.certificate.guarantee.continuum
    if claims_continuum and result.status.has_certificate:
        report.continuum = recheck_continuum(result)
    # The certificate's own recoveries are checked as the plan claims: in the continuum or at samples.
    cert_validator = make_validator(sc, conservative=True) if claims_continuum else validator
    for key, q in stored.items():
        report.paths_checked += 1
        if not validator.check_polyline(q):
            report.path_failures.append(Inconsistency(key, "collides or leaves the joint limits (linear interpolation "
                                                           "at the collision resolution)"))
    report.certificate_valid, report.certificate_why = _check_certificate(result, validator)
    meshes = MeshChecker(robot, sc.obstacles) if robot.urdf_path is not None else None
    if meshes is not None and meshes.available:
        report.mesh_contacts = []
        record = METHODS.get(result.method)
        regenerated = [] if result.certificate is None or record is None or record.continuum_paths is None else \
            record.continuum_paths(result.certificate, validator)  # the certificate's paths (surface, alternates)
        for key, q in [*stored.items(), *regenerated]:
            report.mesh_contacts += meshes.path_contacts(key, q, validator.resolution)
            report.mesh_paths_checked += 1
    if result.path is None:
        report.time_s = time.perf_counter() - t_start
        return report
    if dynamic > 0:
        certified_plan = result.certificate is not None and result.status.has_certificate
        report.dynamic = verify_dynamic(result, dynamic, validator=cert_validator, checker=validator,
                                        continuum=claims_continuum and certified_plan, seed=seed, budget=time_limit,
                                        joints=joints, progress=progress)
    rng = np.random.default_rng(seed)
    goal_manifolds = plan_goal_manifolds(result)
    joints = list(robot.failure_prone) if joints is None else list(joints)
    if not joints:
        return report
    certified = result.certificate is not None and result.status.has_certificate
    items = range(injections)
    if progress and injections:
        from tqdm import tqdm

        items = tqdm(items, desc="fault injection", unit="lock")
    for k in items:
        joint = joints[k % len(joints)]
        t = float(rng.uniform())
        q_fail, _ = point_at_fraction(result.path, t)
        seed_ompl(seed * 100_003 + k)  # before this injection's planners exist (module docstring)
        ok, why, draws = _replan(result, validator, goal_manifolds, q_fail, joint, time_limit, clock)
        cert_ok, cert_why = None, ""
        if certified and check_certificate:
            # A certificate that holds at checked states only (lazy) is checked where it
            # holds: at the checked state nearest t (the replan above stays at t).
            t_cert = result.certificate.certified_time(t)
            if t_cert != t:
                q_fail, _ = point_at_fraction(result.path, t_cert)
            try:
                rec = result.certificate.recover(t_cert, joint, validator=cert_validator)
            except (ValueError, IndexError, ArithmeticError) as exc:  # a certificate that cannot recover fails
                cert_ok, cert_why = False, f"recover() failed ({exc.__class__.__name__}: {exc})"
            else:
                q = rec.configurations
                constant = bool(np.all(q[:, joint] == q[0, joint]))
                at_goal = float(task_errors_batch(robot, q[-1:], sc.goal)[0]) < 1e-6
                starts_at_failure = float(np.abs(q[0] - q_fail).max()) < 1e-6
                # the recovery's own check is re-done here: a file's certificate is untrusted
                free = rec.valid and bool(cert_validator.check_polyline(q))
                cert_ok = free and constant and at_goal and starts_at_failure
                touching = []
                if meshes is not None and meshes.available:  # the real arm, not only its capsules
                    touching = meshes.path_contacts(f"recovery at t={t_cert:.6f}, joint {joint + 1}", q,
                                                    validator.resolution)
                    report.mesh_contacts += touching
                    report.mesh_paths_checked += 1
                if not cert_ok:
                    cert_why = (rec.reason or "collides or leaves the joint limits" if not free else
                                "locked joint moved" if not constant else "does not end on the goal"
                                if not at_goal else "does not start at the failure")
                elif touching:
                    cert_ok, cert_why = False, (f"the recovery's {touching[0].link} touches obstacle "
                                                f"{touching[0].obstacle + 1} (URDF collision geometry)")
        report.injections.append(Injection(t=t, joint=joint, value=float(q_fail[joint]), recovered=ok, why=why,
                                           certificate_recovered=cert_ok, certificate_why=cert_why, draws=draws))
    if result.tolerance is not None:  # as many locks per untolerated joint as per tolerated one
        per_joint = max(1, injections // max(len(joints), 1))
        for u in result.tolerance.untolerated:
            for k in range(per_joint):
                t = float(rng.uniform())
                q_fail, _ = point_at_fraction(result.path, t)
                seed_ompl(seed * 100_003 + injections + u.joint * per_joint + k)
                ok, why, draws = _replan(result, validator, goal_manifolds, q_fail, u.joint, time_limit, clock)
                report.untolerated.append(Injection(t=t, joint=u.joint, value=float(q_fail[u.joint]), recovered=ok,
                                                    why=why, draws=draws))
    report.time_s = time.perf_counter() - t_start
    return report
