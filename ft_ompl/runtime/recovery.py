"""Run-time recovery: joint J has locked at a measured configuration (the arm
somewhere near its path, possibly moving) — a trajectory to the goal that never moves J.

`recover_from(plan_result, joint, q=... | time=..., velocity=..., budget=...)`:

0. Braking: with a measured velocity, each free joint brakes at its acceleration limit
   (`ft_ompl.runtime.trajectory.braking`: the least excursion; monotone in every joint); the locked joint's velocity is
   zero from the lock on (its measured velocity, if any, is ignored: the joint is braked). The
   braking segment is collision checked; towards a certified recovery the arm then comes back
   to the measured configuration straight when that segment is free (checked), else along the
   braking motion.
1. **On the certificate**: each method's record has a run-time hook (`MethodRecord.runtime_hook`,
   speaking `ft_ompl.plans.certified_path`) that finds the lock point of the certificate nearest the measured configuration — a point with
   q_J equal to the measured value exactly — and, when it is within `tolerance` (default: the
   plan's collision resolution, max-norm), returns the certified recovery from there: for a
   failure surface the level-set walk from S(·, v) (the nominal path and every window sample's
   path are searched), for the fixed-path baseline the alternate trajectory from its nominal
   path. The short connection measured configuration -> lock point (J constant) is checked
   like every path. Status `certified`.
2. **Otherwise** (off the certificate, no certificate, or the certified path fails its check):
   replanning in the reduced space (J fixed) to the post-failure goal — the goal manifolds with
   q_J = value — first straight to the nearest goal configurations, then OMPL's RRTConnect
   (`reduced_setup`), within `budget` seconds of wall-clock time for the replanning. Status `replanned`,
   which is *not certified* (a sampled path checked at the resolution, no guarantee that the
   rest of the neighbourhood recovers); the reason says why the certificate did not apply.
   Nothing found: status `not_found`, "no recovery found within the budget".

The answer always carries a time-parametrised trajectory (`ft_ompl.runtime.trajectory`) starting at the
measured configuration (and velocity), within the velocity and acceleration limits, on the
checked path (corner blends within half the resolution), ending at rest on the goal.

`RecoveryContext` holds what one plan's recoveries share (validator, kinematics, goal
manifolds, sampled surface paths, nominal trajectory); `recover_from` keeps one per plan.
A context, like `Kinematics`, belongs to one thread.
"""

from __future__ import annotations

import math
import time as _time
import weakref
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ft_ompl.methods.registry import METHODS
from ft_ompl.plans.certified_path import CertifiedPath
from ft_ompl.robot.kinematics import Kinematics, task_errors_batch
from ft_ompl.plans.validator import make_validator
from ft_ompl.plans.result import PlanResult
from ft_ompl.runtime.trajectory import (Trajectory, braking, parametrize, parametrize_free, path_tolerances, plan_trajectory,
                                        scenario_limits)
from ft_ompl.checking.validation import densify

__all__ = ["RecoveryInputError", "RuntimeRecovery", "RecoveryContext", "CertifiedPath", "recover_from", "context_for"]


class RecoveryInputError(ValueError):
    """Bad input to a run-time recovery (joint out of range, wrong length, a configuration in
    collision or outside the limits, a time outside the trajectory)."""


@dataclass(frozen=True, kw_only=True, eq=False)
class RuntimeRecovery:
    """The answer to one lock. status: `certified`, `replanned` (not certified) or `not_found`.
    `path` (M, n) rad runs from the measured configuration (through the braking samples, if
    any) to the goal; `trajectory` follows it in time (None only when nothing was found)."""

    status: str
    reason: str
    joint: int
    value: float
    measured: np.ndarray
    velocity: np.ndarray
    source: str = ""
    path: np.ndarray | None = None
    trajectory: Trajectory | None = None
    distance: float | None = None  # measured configuration -> certificate's lock point (rad)
    timings_ms: dict = field(default_factory=dict)

    @property
    def certified(self) -> bool:
        return self.status == "certified"

    @property
    def found(self) -> bool:
        return self.path is not None

    def to_json(self, *, samples: bool = True) -> dict:
        out = {"status": self.status, "certified": self.certified, "reason": self.reason, "source": self.source,
               "joint": self.joint + 1, "locked_value_deg": math.degrees(self.value),
               "measured": self.measured.tolist(), "velocity": self.velocity.tolist(),
               "distance_to_certificate_deg": None if self.distance is None else math.degrees(self.distance),
               "path": None if self.path is None else self.path.tolist(),
               "duration_s": None if self.trajectory is None else self.trajectory.duration,
               "timings_ms": self.timings_ms}
        if samples:
            out["trajectory"] = None if self.trajectory is None else self.trajectory.to_json()
        return out


# --- the context of one plan ------------------------------------------------------------------------


class RecoveryContext:
    """What the recoveries of one plan share; built once per plan (`context_for`)."""

    def __init__(self, plan: PlanResult) -> None:
        self.plan = plan
        self.scenario = plan.scenario
        self.robot = plan.scenario.robot
        self.certificate = plan.certificate
        self.resolution = float(plan.scenario.planner.collision_resolution)
        self.limits = scenario_limits(plan.scenario)
        self.method = METHODS.get(plan.method)
        self.memo: dict = {}  # what the method's run-time hook prepares once per plan

    @cached_property
    def validator(self):
        return make_validator(self.scenario, conservative=False)

    @cached_property
    def kinematics(self) -> Kinematics:
        return Kinematics(self.robot)

    @cached_property
    def nominal_trajectory(self) -> Trajectory | None:
        if getattr(self.plan, "trajectory", None) is not None:
            return self.plan.trajectory
        return None if self.plan.path is None else plan_trajectory(self.plan)

    @cached_property
    def goal_manifolds(self):
        """The goal manifolds (a list), or for r >= 2 the sampled goal set (`recovery_goal`)."""
        from ft_ompl.selfmotion.scenario_manifolds import recovery_goal

        return recovery_goal(self.scenario, self.plan.goal_manifolds, self.validator)

    def warm_up(self) -> RecoveryContext:
        """Build everything a recovery needs now (validator, goal manifolds, paths, the nominal
        trajectory; toppra's import, the compiled kernels), so the first lock is as fast as the
        others."""
        _ = self.validator, self.kinematics, self.nominal_trajectory, self.goal_manifolds
        if self.certificate is not None and self.method is not None and self.method.runtime_warm_up is not None:
            self.method.runtime_warm_up(self)
        # A corner of 39 degrees: simplified (kept), blended and timed by TOPP-RA, as a recovery is.
        corner = np.zeros((3, self.robot.n))
        corner[1:, 0] = [self.resolution, 2.0 * self.resolution]
        corner[2, -1] = 0.8 * self.resolution
        parametrize(corner, self.limits, **path_tolerances(self.resolution))
        return self

    # --- input ----------------------------------------------------------------------------------
    def _measured(self, joint: int, q, time, velocity) -> tuple[np.ndarray, np.ndarray]:
        n = self.robot.n
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 0 <= int(joint) < n:
            raise RecoveryInputError(f"joint {joint!r} does not exist (0-based: the arm has joints 0..{n - 1})")
        if (q is None) == (time is None):
            raise RecoveryInputError("give the measured configuration q or the time along the nominal trajectory, not both")
        v = None if velocity is None else np.asarray(velocity, dtype=float).reshape(-1)
        if time is not None:
            traj = self.nominal_trajectory
            if traj is None:
                raise RecoveryInputError("the plan has no nominal path, so a time along it means nothing")
            time = float(time)
            if not (math.isfinite(time) and 0.0 <= time <= traj.duration):
                raise RecoveryInputError(f"time {time:g} s is outside the nominal trajectory [0, {traj.duration:.4g}] s")
            q, v_nominal = traj.at(time)
            if v is None:
                v = v_nominal
        q = np.asarray(q, dtype=float).reshape(-1)
        if len(q) != n:
            raise RecoveryInputError(f"the configuration has {len(q)} joint values, the arm has {n} joints")
        if not np.isfinite(q).all():
            raise RecoveryInputError("the configuration contains a non-finite value")
        if v is None:
            v = np.zeros(n)
        if len(v) != n or not np.isfinite(v).all():
            raise RecoveryInputError(f"the velocity needs {n} finite values, got {len(v)}")
        if not bool(self.validator.within_limits(q[None])[0]):
            raise RecoveryInputError("the configuration is outside the physical joint limits")
        if not bool(self.validator.states_valid(q[None])[0]):
            raise RecoveryInputError("the configuration is in collision")
        v = v.copy()
        v[joint] = 0.0  # the locked joint is braked
        return q, v

    # --- the call -----------------------------------------------------------------------------
    def recover(self, joint: int, *, q=None, time: float | None = None, velocity=None, budget: float = 0.5,
                tolerance: float | None = None) -> RuntimeRecovery:
        """See the module docstring. joint is 0-based; q (n,) rad; time s along the nominal
        trajectory; velocity (n,) rad/s; budget s for replanning; tolerance rad (max-norm)."""
        t0 = _time.perf_counter()
        if not budget > 0:
            raise RecoveryInputError("the budget must be > 0 s")
        q, v = self._measured(joint, q, time, velocity)
        joint = int(joint)
        tolerance = self.resolution if tolerance is None else float(tolerance)
        value = float(q[joint])
        timings: dict = {}

        def answer(status: str, reason: str, source: str = "", path=None, traj=None, distance=None) -> RuntimeRecovery:
            timings["total"] = 1e3 * (_time.perf_counter() - t0)
            return RuntimeRecovery(status=status, reason=reason, joint=joint, value=value, measured=q, velocity=v,
                                   source=source, path=path, trajectory=traj, distance=distance, timings_ms=timings)

        # 0. braking
        brake = braking(q, v, self.limits)
        q_stop = brake.q[-1]
        if brake.duration > 0 and not self.validator.check_polyline(brake.q):
            return answer("not_found", "braking from the measured velocity (every joint at its acceleration limit) "
                                       "collides or leaves the joint limits")
        timings["brake"] = 1e3 * (_time.perf_counter() - t0)

        # 1. the certificate
        why_not = "the plan has no certificate"
        hook = None
        if self.certificate is not None:
            hook = None if self.method is None else self.method.runtime_hook
            if hook is None:
                why_not = f"no run-time hook for {self.plan.method} certificates"
        tolerance_of = self.plan.tolerance
        untolerated = tolerance_of is not None and joint in {u.joint for u in tolerance_of.untolerated}
        if untolerated:  # the certificate says nothing about this joint
            hook, why_not = None, f"joint {joint + 1} is not tolerated here (a partial plan)"
        if hook is not None:
            t1 = _time.perf_counter()
            found = hook(self, q, joint, tolerance)
            timings["certificate"] = 1e3 * (_time.perf_counter() - t1)
            if found is not None and found.valid:
                # From the stop back to q, then the certified path: straight back when that segment is
                # free (a closed-form timing: no TOPP-RA for the way back), else along the braking motion.
                if brake.duration == 0:
                    after = found.path
                elif self.validator.check_polyline(np.stack([q_stop, q])):
                    after = np.vstack([q_stop, found.path])
                else:
                    after = np.vstack([brake.q[::-1], found.path[1:]])
                traj = self._trajectory(after, brake)
                timings["trajectory"] = 1e3 * (_time.perf_counter() - t1) - timings["certificate"]
                path = after if brake.duration == 0 else np.vstack([brake.q, after[1:]])
                return answer("certified", "", found.source, densify(path, self.resolution), traj, found.distance)
            if found is None:
                why_not = (f"the measured configuration is more than {math.degrees(tolerance):.3g} deg from the "
                           f"certificate's lock points for joint {joint + 1}")
            else:
                why_not = f"the certificate's recovery from here is not valid ({found.reason})"

        # 2. reduced-space replanning, within the budget
        t2 = _time.perf_counter()
        path, why = self._replan(q_stop, joint, budget)
        timings["replan"] = 1e3 * (_time.perf_counter() - t2)
        if path is None:
            if untolerated:
                return answer("not_found", f"no recovery: {why_not}, and none found within the budget ({budget:g} s): "
                                           f"{why}")
            return answer("not_found", f"no recovery found within the budget ({budget:g} s): {why}; "
                                       f"not on the certificate: {why_not}")
        traj = self._trajectory(path, brake)
        if brake.duration > 0:
            path = np.vstack([brake.q, path[1:]])
        return answer("replanned", f"not certified: {why_not}; replanned in the reduced space ({why}), a path "
                                   "checked at the resolution", "reduced-space replanning", densify(path, self.resolution),
                      traj)

    def _trajectory(self, path_from_stop: np.ndarray, brake: Trajectory) -> Trajectory:
        # the blends leave the checked path: the trajectory is checked too (at the resolution)
        traj = parametrize_free(path_from_stop, self.limits, self.validator.check_polyline,
                                **path_tolerances(self.resolution))
        return traj if brake.duration == 0 else brake.then(traj)

    def _replan(self, q_start: np.ndarray, joint: int, budget: float) -> tuple[np.ndarray | None, str]:
        """A path from q_start to the post-failure goal with `joint` fixed: straight to the
        nearest goal configurations first, then RRTConnect for the rest of the budget."""
        from ompl import geometric as og

        from ft_ompl.ompl_bridge.planners import termination_condition
        from ft_ompl.ompl_bridge.setup import reduced_setup
        from ft_ompl.selfmotion.post_failure import post_failure_configurations

        end = _time.perf_counter() + budget
        robot, value = self.robot, float(q_start[joint])
        targets = post_failure_configurations(robot, self.scenario.goal, self.goal_manifolds, joint, value,
                                              self.validator, reference=q_start)
        if len(targets) == 0:
            return None, f"no free goal configuration with joint {joint + 1} locked at {math.degrees(value):.2f} deg"
        order = np.argsort(np.abs(targets - q_start).max(axis=1))[:8]
        direct = self.validator.segments_valid(np.repeat(q_start[None], len(order), axis=0), targets[order])
        if direct.any():
            return np.vstack([q_start, targets[order[int(np.argmax(direct))]]]), "a straight line to the goal"
        remaining = end - _time.perf_counter()
        if remaining <= 0:
            return None, "the budget ran out before RRTConnect could start"
        problem = reduced_setup(robot, self.validator, q_start, joint, targets)
        ss = problem.setup
        ss.setPlanner(og.RRTConnect(problem.si))
        solved = ss.solve(termination_condition(remaining, "wall"))
        if not (bool(solved) and ss.haveExactSolutionPath()):
            return None, f"RRTConnect found no path in {remaining:.3g} s"
        left = end - _time.perf_counter()
        if left > 0:
            ss.simplifySolution(min(left, 0.05))
        states = ss.getSolutionPath().getStates()
        free = [i for i in range(robot.n) if i != joint]
        path = np.empty((len(states), robot.n))
        for k, s in enumerate(states):
            path[k, free] = [s[i] for i in range(len(free))]
        del states
        path[:, joint] = value
        path[0] = q_start
        if not self.validator.check_polyline(path):  # the motion validator checked every edge; say it twice
            return None, "the RRTConnect path failed its own check"
        if float(task_errors_batch(robot, path[-1:], self.scenario.goal)[0]) > 1e-6:
            return None, "the RRTConnect path does not end on the goal"
        return path, "RRTConnect"


_CONTEXTS: dict[int, tuple[weakref.ref, RecoveryContext]] = {}


def context_for(plan: PlanResult) -> RecoveryContext:
    """The recovery context of a plan result, built and warmed up on the first call (validator,
    goal manifolds, nominal trajectory: a one-off cost, not part of a recovery's latency)."""
    key = id(plan)
    hit = _CONTEXTS.get(key)
    if hit is not None and hit[0]() is plan:
        return hit[1]
    ctx = RecoveryContext(plan).warm_up()
    _CONTEXTS[key] = (weakref.ref(plan, lambda _, k=key, d=_CONTEXTS: d.pop(k, None)), ctx)
    return ctx


def recover_from(plan_result: PlanResult, joint: int, *, q=None, time: float | None = None, velocity=None,
                 budget: float = 0.5, tolerance: float | None = None) -> RuntimeRecovery:
    """Joint `joint` (0-based) has locked at the measured configuration q (n,) rad — or at
    `time` s along the plan's nominal trajectory — moving at `velocity` (n,) rad/s (default: at
    rest for q, the nominal trajectory's velocity for `time`): the recovery and its trajectory.
    See the module docstring. Raises RecoveryInputError on bad input."""
    return context_for(plan_result).recover(joint, q=q, time=time, velocity=velocity, budget=budget,
                                            tolerance=tolerance)
