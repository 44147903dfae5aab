"""The per-state checks of lazy recoverability: is every state of a candidate path recoverable
after a lock of every failure-prone joint? (docs/design.md §14 "Spatial arms".)

`RecoverabilityCheck.check(path)` walks the states of a densified candidate in order. For each
state q_k and failure-prone joint J it tries, cheapest first:

1. **reuse**: the recovery of the previous state q_{k-1} (lock value one resolution step away,
   or less) projected to the lock value q_k[J] (`ft_ompl.methods.lazy.certificate.project_recovery`): its interior
   waypoints with J set to q_k[J], its goal end moved onto the new post-failure goal by
   locked-joint IK warm-started at the old end (one batched IK call for all joints of a state),
   and the whole batch of projected polylines collision checked in one call;
2. **straight**: a straight line in the reduced space to one of the nearest post-failure goal
   configurations (`ft_ompl.selfmotion.post_failure.post_failure_configurations`);
3. **replan**: a time-bounded reduced-space planner (`replan`, given by the caller: OMPL's
   RRTConnect in `ft_ompl.methods.lazy.planner`) to all of them.

The first (state, joint) that none of them recovers ends the check: the caller forbids its
neighbourhood for the next candidate. Pure computation (the OMPL planner comes in as `replan`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable, Sequence

import numpy as np

from ft_ompl.robot.kinematics import task_errors_batch
from ft_ompl.methods.lazy.certificate import GOAL_TOL, LazyOptions, locked_ik_batch, project_recovery
from ft_ompl.selfmotion.post_failure import post_failure_configurations
from ft_ompl.scenario.definition import Scenario
from ft_ompl.selfmotion.manifolds import SelfMotionManifold
from ft_ompl.selfmotion.sets import SelfMotionSet
from ft_ompl.checking.validation import PathValidator, densify

__all__ = ["LazyCounters", "CandidateOutcome", "RecoverabilityCheck", "Replan"]

# replan(q_fail (n,), joint, targets (M, n), seconds) -> waypoints (W, n) from q_fail to a target, or None
Replan = Callable[[np.ndarray, int, np.ndarray, float], "np.ndarray | None"]


@dataclass
class LazyCounters:
    """What a lazy search did (the `lazy_*` keys of a plan's stats)."""

    candidates: int = 0  # candidate paths planned
    straight_candidates: int = 0  # of which straight lines from a start to a goal sample
    states_checked: int = 0  # candidate states whose recoveries were looked for
    recoveries_reused: int = 0  # neighbour's recovery projected to the new lock value, valid
    recoveries_straight: int = 0  # straight reduced-space line to a post-failure goal configuration
    recoveries_planned: int = 0  # reduced-space planner runs that found a recovery
    recoveries_failed: int = 0  # (state, joint) pairs nothing recovered (each forbids a ball)
    target_sets: int = 0  # post-failure goal sets computed (IK from the goal manifolds' crossings)
    forbidden_balls: int = 0  # balls in the candidate planner's validity checker at the end

    def to_json(self) -> dict:
        return {f"lazy_{f.name}": getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True, kw_only=True)
class CandidateOutcome:
    """waypoints[k][i]: the recovery of state k for joint i of the failure-prone joints (all
    states recovered), or None with the failing state and joint (or neither: stopped)."""

    waypoints: tuple[tuple[np.ndarray, ...], ...] | None
    failed_state: int | None = None
    failed_joint: int | None = None
    reason: str = ""


class RecoverabilityCheck:
    """Checks candidate paths of one scenario (see the module docstring)."""

    def __init__(self, scenario: Scenario, validator: PathValidator, goal_manifolds: Sequence[SelfMotionManifold],
                 replan: Replan, options: LazyOptions, counters: LazyCounters) -> None:
        self.scenario = scenario
        self.robot = scenario.robot
        self.validator = validator
        self.manifolds = goal_manifolds if isinstance(goal_manifolds, SelfMotionSet) else list(goal_manifolds)
        self.replan = replan
        self.options = options
        self.counters = counters
        self.joints = tuple(self.robot.failure_prone)

    def polylines_valid(self, polylines: list[np.ndarray]) -> np.ndarray:
        """(P,) bool: each polyline (W, n), densified at the resolution, is free and within the
        limits at every state — all of them in one batched check."""
        if not polylines:
            return np.zeros(0, dtype=bool)
        dense = [densify(w, self.validator.resolution) for w in polylines]
        sizes = np.array([len(d) for d in dense])
        ok = self.validator.states_valid(np.vstack(dense))
        return np.logical_and.reduceat(ok, np.concatenate([[0], np.cumsum(sizes)[:-1]]))

    def _reuse(self, q: np.ndarray, prev: list) -> list:
        """The neighbour's recoveries projected to q's lock values, where valid (else None)."""
        todo = [i for i, w in enumerate(prev) if w is not None]
        out: list = [None] * len(prev)
        if not todo:
            return out
        joints = np.array([self.joints[i] for i in todo])
        seeds = np.array([prev[i][-1] for i in todo])
        seeds[np.arange(len(todo)), joints] = q[joints]
        ends, converged = locked_ik_batch(self.robot, self.scenario.goal, seeds, joints)
        cand = [(i, project_recovery(prev[i], q, self.joints[i], e)) for i, e, ok in zip(todo, ends, converged) if ok]
        valid = self.polylines_valid([w for _, w in cand])
        for (i, w), ok in zip(cand, valid):
            if ok:
                out[i] = w
                self.counters.recoveries_reused += 1
        return out

    def _fresh(self, q: np.ndarray, joint: int) -> tuple[np.ndarray | None, str]:
        """A recovery from q after `joint` locks, without a neighbour: straight, then replanned."""
        targets = post_failure_configurations(self.robot, self.scenario.goal, self.manifolds, joint, float(q[joint]),
                                              self.validator, reference=q)
        self.counters.target_sets += 1
        if len(targets) == 0:
            return None, "no free goal configuration with the joint locked there"
        order = np.argsort(np.abs(targets - q).max(axis=1), kind="stable")
        straight = [np.vstack([q, targets[m]]) for m in order[: self.options.straight_targets]]
        ok = self.polylines_valid(straight)
        if ok.any():
            self.counters.recoveries_straight += 1
            return straight[int(np.argmax(ok))], ""
        w = self.replan(q, joint, targets[order], self.options.recovery_time)
        if w is None:
            return None, f"no reduced-space recovery found in {self.options.recovery_time:g} CPU s"
        w = np.array(w, dtype=float)
        w[0] = q
        w[:, joint] = q[joint]
        self.counters.recoveries_planned += 1
        return w, ""

    def check(self, path: np.ndarray, should_stop: Callable[[], bool]) -> CandidateOutcome:
        """Recoveries for every state of `path` (M, n; densified at the resolution) and every
        failure-prone joint, or where the first unrecoverable one is."""
        goal = self.scenario.goal
        on_goal = task_errors_batch(self.robot, path, goal) < GOAL_TOL
        prev: list = [None] * len(self.joints)
        out = []
        for k, q in enumerate(path):
            if should_stop():
                return CandidateOutcome(waypoints=None, reason="time limit")
            self.counters.states_checked += 1
            if on_goal[k]:  # already there: the recovery is to stay
                cur = [q[None].copy() for _ in self.joints]
            else:
                cur = self._reuse(q, prev)
                for i, joint in enumerate(self.joints):
                    if cur[i] is None:
                        cur[i], why = self._fresh(q, joint)
                        if cur[i] is None:
                            self.counters.recoveries_failed += 1
                            return CandidateOutcome(waypoints=None, failed_state=k, failed_joint=joint,
                                                    reason=f"state {k}, joint {joint + 1}: {why}")
            out.append(tuple(cur))
            prev = cur
        return CandidateOutcome(waypoints=tuple(out))
