"""Steps 1-2 of every method (docs/design.md §3): the start and goal self-motion manifolds of a
scenario, traced at its step and IK seeds, with their free arcs (collision free, within limits);
for a task that leaves r >= 2, its sampled self-motion sets (§21), which answer the same
questions (free configurations, free pieces with lock ranges, post-failure configurations)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import numpy as np

from ft_ompl.checking.validation import PathValidator
from ft_ompl.robot.kinematics import TaskPoint
from ft_ompl.scenario.definition import Scenario
from ft_ompl.selfmotion.manifolds import SelfMotionManifold, TaskManifolds, task_manifolds
from ft_ompl.selfmotion.sets import SET_STEP, SelfMotionSet, sample_self_motion_set

__all__ = ["TaskSet", "trace_target", "free_samples", "goal_set", "recovery_goal", "ScenarioManifolds",
           "scenario_manifolds"]


TaskSet = TaskManifolds | SelfMotionSet  # what a task point's self-motion is, by redundancy


def trace_target(scenario: Scenario, target: TaskPoint, valid: Callable[[np.ndarray], np.ndarray],
                 rng: np.random.Generator) -> TaskSet:
    """The self-motion manifolds of one task point at the scenario's step and IK seeds, their
    samples checked with `valid` ((N, n) radians -> (N,) bool); for r >= 2 its set sampled at
    `SET_STEP`."""
    settings = scenario.planner
    if scenario.robot.r >= 2:
        return sample_self_motion_set(scenario.robot, target, step=SET_STEP, seeds=settings.ik_seeds, rng=rng,
                                      valid=valid)
    return task_manifolds(scenario.robot, target, valid, step=settings.manifold_step, seeds=settings.ik_seeds, rng=rng)


def free_samples(tm: TaskSet, n: int) -> np.ndarray:
    """The free samples of every manifold, stacked: (S, n) radians (S may be 0)."""
    if isinstance(tm, SelfMotionSet):
        return tm.free_configurations()
    parts = [m.samples[f] for m, f in zip(tm.manifolds, tm.free)]
    return np.vstack(parts) if parts else np.zeros((0, n))


@dataclass(frozen=True, kw_only=True, eq=False)
class ScenarioManifolds:
    """Steps 1-2 of a scenario: its start and goal self-motion manifolds with their free arcs."""

    start: TaskSet
    goal: TaskSet
    n: int

    @cached_property
    def starts(self) -> np.ndarray:
        """Free start-manifold samples (S, n): the candidate starts."""
        return free_samples(self.start, self.n)

    @cached_property
    def goals(self) -> np.ndarray:
        """Free goal-manifold samples (G, n)."""
        return free_samples(self.goal, self.n)

    @property
    def unreachable_reason(self) -> str | None:
        """Why the plan cannot start (the start or goal has no manifold), or None."""
        if self.start.reachable and self.goal.reachable:
            return None
        which = "start" if not self.start.reachable else "goal"
        return f"no inverse-kinematics solution of the {which} was found within the limits"


def scenario_manifolds(scenario: Scenario, validator: PathValidator,
                       rng: np.random.Generator | None = None) -> ScenarioManifolds:
    """Trace the start, then the goal manifolds (one generator, in this order: plans depend on
    it), their samples checked by `validator` (collision and limits). `rng` defaults to the
    scenario's seed."""
    rng = np.random.default_rng(scenario.planner.seed) if rng is None else rng
    start = trace_target(scenario, scenario.start, validator.states_valid, rng)
    goal = trace_target(scenario, scenario.goal, validator.states_valid, rng)
    return ScenarioManifolds(start=start, goal=goal, n=scenario.robot.n)


def goal_set(scenario: Scenario, validator: PathValidator | None = None) -> TaskSet:
    """The goal's self-motion set as a plan's checker regenerates it (verification, run-time
    recovery): traced, or sampled for r >= 2, from the scenario's seed; `validator` marks the free
    samples (None: all are taken as free, as for a bare trace)."""
    rng = np.random.default_rng(scenario.planner.seed)
    if scenario.robot.r >= 2:
        valid = None if validator is None else validator.states_valid
        return sample_self_motion_set(scenario.robot, scenario.goal, step=SET_STEP, seeds=scenario.planner.ik_seeds,
                                      rng=rng, valid=valid)
    from ft_ompl.selfmotion.manifolds import trace_manifolds

    manifolds = trace_manifolds(scenario.robot, scenario.goal, step=scenario.planner.manifold_step,
                                seeds=scenario.planner.ik_seeds, rng=rng)
    return TaskManifolds(target=scenario.goal, manifolds=manifolds, free=[np.ones(len(m.samples), bool) for m in manifolds],
                         arcs=[], trace_time=0.0, check_time=0.0)


def recovery_goal(scenario: Scenario, stored: TaskSet | None,
                  validator: PathValidator | None = None) -> list[SelfMotionManifold] | SelfMotionSet:
    """What a recovery after a lock plans to (verification, run-time recovery): the goal
    manifolds (a list), or for r >= 2 the sampled goal set, of the plan itself (`stored`: its
    goal TaskSet) or, for a plan read from a file, regenerated from the scenario's seed
    (`goal_set`, with `validator` marking a sampled set's free samples)."""
    found = stored if stored is not None else goal_set(scenario, validator)
    return found if isinstance(found, SelfMotionSet) else found.manifolds
