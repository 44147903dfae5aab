"""Lazy recoverability as an OMPL planner (docs/design.md §14 "Spatial arms").

`plan_lazy` repeats, until a candidate is certified or the termination condition fires:

1. a candidate path: a straight one between start and goal samples, else by OMPL's RRTConnect
   from the free start samples to the goal manifold under the necessary-condition checker
   (`FailureToleranceValidityChecker`) that also rejects every forbidden ball (`ForbiddenBalls`),
   in the box of the condition's intervals that holds the most start-goal pairs
   (`_admissible_box`), simplified by OMPL's path simplifier under the same checks;
2. densified at the collision resolution, every state checked for recoverability after a lock
   of every failure-prone joint (`ft_ompl.methods.lazy.check.RecoverabilityCheck`; its replans are
   RRTConnect in the reduced space, `reduced_setup`, each within `LazyOptions.recovery_time`
   CPU seconds);
3. the first unrecoverable state becomes a forbidden ball (or grows the ball it fell into
   again), so the next candidate routes around it.

A certified candidate is the nominal path of a `LazyPlan` (`ft_ompl.methods.lazy.certificate`). Statuses:
`certified`; `no_feasible_start` (no free start sample meets the necessary condition);
`no_tolerant_path` (no start and goal sample share a box, so no candidate exists; RRTConnect found
no candidate around the balls; or every feasible start lies in one); `budget_exhausted` (the
budget ran out before a candidate was certified).

`LazyRecoverabilityPlanner` is the OMPL `Planner` around it (like `FailureSurfacePlanner`).
"""

from __future__ import annotations

import math
import time

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ft_ompl.angles import TWO_PI, torus_difference
from ft_ompl.methods.lazy.certificate import LazyOptions, LazyPlan
from ft_ompl.methods.lazy.check import LazyCounters, RecoverabilityCheck
from ft_ompl.ompl_bridge.checkers import FailureToleranceValidityChecker
from ft_ompl.ompl_bridge.goals import SelfMotionGoal
from ft_ompl.ompl_bridge.motion import MonotonicMotionValidator
from ft_ompl.ompl_bridge.planners import termination_condition
from ft_ompl.ompl_bridge.setup import reduced_setup
from ft_ompl.ompl_bridge.space import joint_bounds, joint_space, set_state
from ft_ompl.selfmotion.scenario_manifolds import free_samples, scenario_manifolds
from ft_ompl.plans.validator import make_validator
from ft_ompl.plans.result import PlanResult, PlanStatus
from ft_ompl.scenario.definition import Scenario
from ft_ompl.selfmotion.manifolds import TaskManifolds
from ft_ompl.selfmotion.sets import SelfMotionSet
from ft_ompl.checking.validation import PathValidator, densify

__all__ = ["ForbiddenBalls", "LazyRecoverabilityPlanner", "plan_lazy"]


class ForbiddenBalls:
    """Joint-space balls (centre, radius in rad, Euclidean) a candidate path must avoid."""

    def __init__(self) -> None:
        self.centers = np.zeros((0, 0))
        self.radii = np.zeros(0)

    def __len__(self) -> int:
        return len(self.radii)

    def outside(self, q: np.ndarray) -> np.ndarray:
        """(N,) bool: configurations (N, n) outside every ball."""
        q = np.atleast_2d(q)
        if not len(self.radii):
            return np.ones(len(q), dtype=bool)
        d2 = ((q[:, None, :] - self.centers[None]) ** 2).sum(axis=-1)
        return (d2 >= self.radii**2).all(axis=1)

    def add(self, q: np.ndarray, radius: float, growth: float) -> None:
        """Forbid the neighbourhood of q: grow the ball q falls near (within 1.5 radii; the
        candidate went round it too closely), else add a ball of `radius`."""
        q = np.asarray(q, dtype=float)
        if len(self.radii):
            d = np.linalg.norm(self.centers - q, axis=1)
            near = np.nonzero(d < 1.5 * self.radii)[0]
            if near.size:
                b = int(near[np.argmin(d[near])])
                self.radii[b] *= growth
                return
            self.centers = np.vstack([self.centers, q])
        else:
            self.centers = q[None].copy()
        self.radii = np.append(self.radii, radius)


class _CandidateChecker(FailureToleranceValidityChecker):
    """The necessary-condition checker that also rejects the forbidden balls. Its test is the
    parent's (`tolerant`: for every failure-prone joint some goal arc's range holds q_J, on the
    circle for wrapping joints), over all arcs and joints in one array operation."""

    def __init__(self, si, validator, arcs, failure_prone, balls: ForbiddenBalls) -> None:
        super().__init__(si, validator, arcs, failure_prone)
        self.balls = balls
        joints = list(self.failure_prone)
        ranges = np.array(self.ranges, dtype=float).reshape(len(self.ranges), validator.robot.n, 2)[:, joints]  # (A, F, 2)
        self._joints = joints
        self._lo = ranges[..., 0]
        self._span = ranges[..., 1] - ranges[..., 0]
        self._wrap = np.asarray(self.wraps)[joints]
        self._full = self._wrap & (self._span >= TWO_PI)

    def _offsets(self, q: np.ndarray) -> np.ndarray:
        """(N, A, F) each failure-prone coordinate of q (N, n) past each goal arc's range start
        (on the circle, in [0, 2π), for a wrapping joint)."""
        t = q[:, None, self._joints] - self._lo
        return np.where(self._wrap, np.mod(t, TWO_PI), t)

    def arcs_holding(self, q: np.ndarray) -> np.ndarray:
        """(N, A, F) bool: goal arc a's range holds failure-prone coordinate f of q (N, n)."""
        rel = self._offsets(q)
        return self._full | ((rel >= 0) & (rel <= self._span))

    def tolerant(self, q: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(q)
        if not self._joints:
            return np.ones(len(q), dtype=bool)
        if not len(self._lo):
            return np.zeros(len(q), dtype=bool)
        return self.arcs_holding(q).any(axis=1).all(axis=1)

    def margin(self, q: np.ndarray) -> np.ndarray:
        """(N,) how deep (rad) the shallowest failure-prone coordinate of q lies inside the best
        goal arc's range (negative: the necessary condition fails); π for no joints."""
        q = np.atleast_2d(q)
        if not self._joints or not len(self._lo):
            return np.full(len(q), np.pi if not self._joints else -np.inf)
        rel = self._offsets(q)
        depth = np.where(self._full, np.pi, np.minimum(rel, self._span - rel))
        return depth.max(axis=1).min(axis=1)

    def admissible(self, q: np.ndarray) -> np.ndarray:
        """(N,) bool: the necessary condition holds and no ball holds the configuration."""
        q = np.atleast_2d(q)
        ok = self.balls.outside(q)
        if ok.any():
            ok[ok] = self.tolerant(q[ok])
        return ok

    def isValid(self, state) -> bool:  # noqa: N802 (OMPL's name)
        self.calls += 1
        q = np.array(state[0 : self.dim])[None]
        return bool(self.admissible(q)[0] and self.validator.states_valid(q)[0])


_NO_BOX = "no box"
_NO_BOX_REASON = ("no path from a start sample to a goal sample keeps the necessary condition at every state: "
                  "for every pair, some failure-prone joint has its two values in intervals of the condition "
                  "more than a resolution apart")


def _interval_labels(lo: np.ndarray, span: np.ndarray, wrap: bool, gap: float) -> np.ndarray:
    """(A,) labels of arcs' ranges [lo, lo + span] of one joint, equal for ranges that overlap
    or lie at most `gap` apart, directly or through others (on the circle for a wrapping joint)."""
    if wrap:
        near = (np.mod(lo[None, :] - lo[:, None], TWO_PI) <= span[:, None] + gap)  # b starts inside a (+ gap)
    else:
        near = (lo[None, :] >= lo[:, None]) & (lo[None, :] <= lo[:, None] + span[:, None] + gap)
    return connected_components(csr_matrix(near | near.T), directed=False)[1]


def _admissible_box(checker: _CandidateChecker, bounds: np.ndarray, starts: np.ndarray, goals: np.ndarray,
                    gap: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str | None:
    """Bounds (n, 2) of the box the candidate search runs in, and which starts and goals lie in
    it; None if the condition does not tell any starts or goals apart; `_NO_BOX` if it leaves no
    start-goal pair.

    The necessary condition is a product over the failure-prone joints: each joint's value in
    the union of the goal arcs' ranges for it. A candidate's states are at most `gap` (the
    resolution) apart in every joint and each must pass the condition, so every failure-prone
    joint stays in one interval of that union (on the circle for a wrapping joint), intervals
    at most `gap` apart merged. A candidate therefore joins a start and a goal whose values
    share the interval of every such joint, and it lies in the box of those intervals, where
    every configuration passes the condition. If no start shares a box with any goal, no
    candidate exists (the caller says so instead of searching until the budget ends). Sampling
    the box instead of the whole space matters on arms with tight limits, where the condition
    leaves a sliver (a Panda elbow interval of 7° of its 172°). Of the boxes that hold a start
    and a goal, the one with the most (start, goal) pairs. A wrapping joint's bounds stay as
    they are: its interval tells starts and goals apart but is an arc of the circle."""
    if not len(starts) or not len(goals) or not len(checker._lo):
        return None
    points = np.vstack([starts, goals])
    holding = checker.arcs_holding(points)  # (N, A, F), the condition's own arithmetic
    box = np.array(bounds, dtype=float)
    keys, narrowed = [], []  # narrowed: (index, joint, column of keys, arc labels) of the limited joints
    for f, j in enumerate(checker._joints):
        labels = _interval_labels(checker._lo[:, f], checker._span[:, f], bool(checker._wrap[f]), gap)
        if labels.max() == 0 and checker._wrap[f]:
            continue  # one interval on the circle: nothing to tell apart, no bound to narrow
        # Every start and goal passes the condition, so some arc holds each value.
        keys.append(labels[np.argmax(holding[:, :, f], axis=1)])
        if not checker._wrap[f]:
            narrowed.append((f, j, len(keys) - 1, labels))
    if not keys:
        return None
    keys = np.stack(keys, axis=1)
    found, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    in_starts = np.bincount(inverse[: len(starts)], minlength=len(found))
    pairs = in_starts * (counts - in_starts)
    if pairs.max() == 0:
        return _NO_BOX
    best = int(np.argmax(pairs))
    chosen = inverse == best
    for f, j, column, labels in narrowed:
        arcs = labels == found[best, column]
        lo, hi = checker._lo[arcs, f].min(), (checker._lo[arcs, f] + checker._span[arcs, f]).max()
        # The class's own values too: the condition tests v - lo <= span, which can hold for a
        # value one rounding step past lo + span, and OMPL skips a start or goal out of bounds.
        held = points[chosen, j]
        box[j] = (max(box[j, 0], min(lo, held.min())), min(box[j, 1], max(hi, held.max())))
    return box, chosen[: len(starts)], chosen[len(starts):]


class _CandidateMotion(MonotonicMotionValidator):
    """The motion validator of candidate paths: every state at the resolution admissible
    (`_CandidateChecker.admissible`), tested coarse to fine (most motions a tree planner tries
    fail early), then collision free (the core check)."""

    def __init__(self, si, validator: PathValidator, checker: _CandidateChecker) -> None:
        super().__init__(si, validator)
        self.checker = checker

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
        a = np.array(s1[0 : self.dim])
        b = np.array(s2[0 : self.dim])
        dense = densify(np.vstack([a, b]), self.core.resolution)
        for stride in (16, 1):
            if not self.checker.admissible(dense[::stride]).all():
                return False
        return bool(self.core.check_motion(a, b))


def _candidate_space(bounds: np.ndarray, validator: PathValidator, arcs, failure_prone,
                     balls: ForbiddenBalls) -> tuple[ob.SpaceInformation, _CandidateChecker]:
    """The space candidates are searched in (joint bounds (n, 2)) under the candidate checks."""
    si = ob.SpaceInformation(joint_space(bounds))
    checker = _CandidateChecker(si, validator, arcs, failure_prone, balls)
    si.setStateValidityChecker(checker)
    si.setMotionValidator(_CandidateMotion(si, validator, checker))
    si.setup()
    return si, checker


def _path_array(ss: og.SimpleSetup, dim: int) -> np.ndarray:
    path = ss.getSolutionPath()
    q = np.array([s[0:dim] for s in path.getStates()], dtype=float)
    del path
    return q


def _straight_candidate(starts: np.ndarray, goals: np.ndarray, checker: _CandidateChecker, validator: PathValidator,
                        pairs: int, *, sample: int = 256, full_checks: int = 512,
                        margin_weight: float = 2.0, should_stop=lambda: False) -> np.ndarray | None:
    """The shortest straight joint-space path, densified at the resolution, whose every state
    passes the candidate checks (necessary condition, balls, collision, limits), among the
    `pairs` nearest (start, goal) pairs of at most `sample` evenly spaced samples of each; None
    if none does. The pairs are screened at 9 points each in one vectorised call, the
    survivors checked in full, nearest first (at most `full_checks` of them). A short
    candidate is what makes the recoverability checks cheap: each of its states needs a
    recovery per joint, and recoveries run about as long as the rest of the path."""
    if pairs <= 0 or not len(starts) or not len(goals) or should_stop():
        return None
    s = starts[np.linspace(0, len(starts) - 1, min(sample, len(starts))).astype(int)]
    g = goals[np.linspace(0, len(goals) - 1, min(sample, len(goals))).astype(int)]
    # Nearest first, a start deep inside the necessary condition preferred (a shallow one is
    # near states whose locks barely meet the goal arcs: the recoveries are long or missing).
    # Wrapping joints: toward the goal sample's representative nearest the start (the same
    # configuration, reached the short way round).
    delta = torus_difference(g[None, :, :], s[:, None, :], checker.wraps)  # (S, G, n)
    d = np.abs(delta).max(axis=-1) - margin_weight * checker.margin(s)[:, None]
    order = np.argsort(d, axis=None, kind="stable")[:pairs]
    a, b = np.unravel_index(order, d.shape)
    step = delta[a, b]  # (P, n)
    u = np.linspace(0.0, 1.0, 9)[None, :, None]
    left = full_checks
    for start in range(0, len(a), _SCREEN_CHUNK):  # nearest first, in batches between looks at the clock
        if should_stop():  # the budget ends the search (the caller then stops too)
            return None
        part = np.arange(start, min(start + _SCREEN_CHUNK, len(a)))
        coarse = s[a[part]][:, None, :] + u * step[part][:, None, :]  # (B, 9, n)
        ok = checker.admissible(coarse.reshape(-1, coarse.shape[-1])).reshape(len(part), -1).all(axis=1)
        for m in part[ok][:left]:
            if should_stop():
                return None
            path = densify(np.vstack([s[a[m]], s[a[m]] + step[m]]), validator.resolution)
            if checker.admissible(path).all() and validator.states_valid(path).all():
                return path
        left -= min(left, int(ok.sum()))
        if left == 0:
            break
    return None


_SCREEN_CHUNK = 256  # straight candidates screened per batch


def _reduced_replanner(scenario: Scenario, validator: PathValidator, options: LazyOptions, should_stop=None):
    """The `Replan` of `RecoverabilityCheck`: RRTConnect in the reduced space (CPU-time bounded,
    and ended by `should_stop`, the whole method's budget), its path simplified, as full
    configurations."""
    robot = scenario.robot

    def replan(q: np.ndarray, joint: int, targets: np.ndarray, seconds: float) -> np.ndarray | None:
        problem = reduced_setup(robot, validator, q, joint, targets)
        ss = problem.setup
        ss.setPlanner(og.RRTConnect(problem.si))
        ptc = termination_condition(seconds, "cpu")
        if should_stop is not None:
            ptc = ob.plannerOrTerminationCondition(ptc, ob.PlannerTerminationCondition(lambda: bool(should_stop())))
        solved = ss.solve(ptc)
        if not (bool(solved) and ss.haveExactSolutionPath()):
            return None
        if options.recovery_simplify_time > 0:
            ss.simplifySolution(options.recovery_simplify_time)
        x = _path_array(ss, robot.n - 1)
        full = np.empty((len(x), robot.n))
        full[:, [i for i in range(robot.n) if i != joint]] = x
        full[:, joint] = q[joint]
        return full

    return replan


def plan_lazy(scenario: Scenario, *, validator: PathValidator | None = None, should_stop=None, starts=None,
              start_manifolds: TaskManifolds | None = None, goal_manifolds: TaskManifolds | None = None,
              options: LazyOptions | None = None) -> PlanResult:
    """Lazy recoverability (module docstring). `validator` must check samples (a conservative
    one is replaced: the guarantee is at the checked states); starts: the free start samples
    (default: from the start manifolds, traced if not given); should_stop: the termination test."""
    t0, c0 = time.perf_counter(), time.process_time()
    options = options or LazyOptions()
    should_stop = should_stop or (lambda: False)
    if validator is None or validator.conservative:
        validator = make_validator(scenario, conservative=False)
    robot, res = scenario.robot, scenario.planner.collision_resolution
    if goal_manifolds is None or (starts is None and start_manifolds is None):
        found = scenario_manifolds(scenario, validator)
        start_manifolds, goal_manifolds = start_manifolds or found.start, goal_manifolds or found.goal
    starts = free_samples(start_manifolds, robot.n) if starts is None else np.atleast_2d(starts)
    goals = free_samples(goal_manifolds, robot.n)
    counters = LazyCounters()
    check_start = validator.stats.check_time
    result = PlanResult(status=PlanStatus.NO_TOLERANT_PATH, method="lazy", scenario=scenario,
                        start_manifolds=start_manifolds, goal_manifolds=goal_manifolds)
    balls = ForbiddenBalls()
    bounds = joint_bounds(robot, center=np.vstack([starts, goals]) if len(starts) and len(goals) else None,
                          wrap_span=math.pi)
    si, checker = _candidate_space(bounds, validator, goal_manifolds.arcs, robot.failure_prone, balls)
    feasible = starts[checker.admissible(starts) & validator.states_valid(starts)] if len(starts) else starts
    goal_ok = goals[checker.admissible(goals)] if len(goals) else goals
    timings = {"candidates": 0.0, "checks": 0.0}
    if not len(feasible) or not len(goal_ok):
        result.status = PlanStatus.NO_FEASIBLE_START
        result.reason = ("no free start sample meets the necessary condition" if not len(feasible)
                         else "no free goal sample meets the necessary condition")
        cut = [name for name, tm in (("start", start_manifolds), ("goal", goal_manifolds))
               if isinstance(tm, SelfMotionSet) and tm.truncated]
        if cut:  # the sampled ranges fall short of the sets': not a proof that no start exists
            result.reason += f" (on samples of the {' and '.join(cut)} set truncated at the sample limit)"
    else:
        ptc = ob.PlannerTerminationCondition(lambda: bool(should_stop()))
        targets = goal_manifolds if isinstance(goal_manifolds, SelfMotionSet) else goal_manifolds.manifolds
        check = RecoverabilityCheck(scenario, validator, targets,
                                    _reduced_replanner(scenario, validator, options, should_stop), options, counters)
        result.status = PlanStatus.BUDGET_EXHAUSTED  # unless certified, or the search ends on its own
        result.reason = "the budget ran out before a candidate was certified"
        while not should_stop():
            counters.candidates += 1
            tc = time.perf_counter()
            path = _straight_candidate(feasible, goal_ok, checker, validator, options.straight_pairs,
                                       should_stop=should_stop)
            if path is None:
                allowed = feasible[checker.admissible(feasible)]  # the balls may hold some starts
                if not len(allowed):
                    result.status = PlanStatus.NO_TOLERANT_PATH
                    result.reason = f"every feasible start lies in one of {len(balls)} forbidden ball(s)"
                    break
                box = _admissible_box(checker, bounds, allowed, goal_ok, res)
                if box is _NO_BOX:
                    result.status = PlanStatus.NO_TOLERANT_PATH
                    result.reason = _NO_BOX_REASON + (f" outside {len(balls)} forbidden ball(s)" if len(balls) else "")
                    break
                if box is None:
                    search, search_starts, search_goals = si, allowed, goal_ok
                else:
                    search = _candidate_space(box[0], validator, goal_manifolds.arcs, robot.failure_prone, balls)[0]
                    search_starts, search_goals = allowed[box[1]], goal_ok[box[2]]
                ss = og.SimpleSetup(search)
                ss.setGoal(SelfMotionGoal(search, robot, scenario.goal, search_goals, seed=scenario.planner.seed))
                for q in search_starts:
                    st = search.allocState()
                    set_state(st, q)
                    ss.addStartState(st)
                ss.setPlanner(og.RRTConnect(search))
                solved = ss.solve(ptc)
                if not (bool(solved) and ss.haveExactSolutionPath()):
                    timings["candidates"] += time.perf_counter() - tc
                    if not should_stop():
                        result.status = PlanStatus.NO_TOLERANT_PATH
                        result.reason = f"RRTConnect found no candidate path around {len(balls)} forbidden ball(s)"
                    break
                if options.simplify_time > 0:
                    ss.simplifySolution(options.simplify_time)
                path = densify(_path_array(ss, robot.n), res)
                del ss
            else:
                counters.straight_candidates += 1
            tk = time.perf_counter()
            timings["candidates"] += tk - tc
            outcome = check.check(path, should_stop)
            timings["checks"] += time.perf_counter() - tk
            if outcome.waypoints is not None:
                result.status, result.reason, result.path = PlanStatus.CERTIFIED, "", path
                result.certificate = LazyPlan(scenario=scenario, path=path, joints=tuple(robot.failure_prone),
                                              waypoints=outcome.waypoints, resolution=res)
                break
            if outcome.failed_state is None:
                break
            balls.add(path[outcome.failed_state], options.ball_radius, options.ball_growth)
            result.reason = f"last candidate unrecoverable at {outcome.reason}; budget ran out"
    counters.forbidden_balls = len(balls)
    result.stats = counters.to_json()
    result.timings_ms = {"total": 1e3 * (time.perf_counter() - t0), "cpu": 1e3 * (time.process_time() - c0),
                         **{k: 1e3 * v for k, v in timings.items()}}
    validator.report_into(result.stats, result.timings_ms, check_start)
    return result
