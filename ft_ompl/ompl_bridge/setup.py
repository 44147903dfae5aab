"""OMPL problems of a scenario: the full joint space (`scenario_setup`) and the reduced space
after a joint locks (`reduced_setup`). Every `SimpleSetup` of the package is assembled here.

Both spaces carry the same two adapters over the core `PathValidator`: the collision checker
(`CollisionValidityChecker`) and the monotonic motion validator, so stock planners and ours
check states and motions the same way. OMPL keeps raw pointers to Python subclasses, so each
setup holds references (`keep`) to everything it was given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from ft_ompl.ompl_bridge.checkers import CollisionValidityChecker
from ft_ompl.ompl_bridge.goals import SelfMotionGoal, post_failure_goal
from ft_ompl.ompl_bridge.motion import MonotonicMotionValidator
from ft_ompl.ompl_bridge.space import joint_bounds, joint_space, set_state
from ft_ompl.plans.validator import make_validator
from ft_ompl.selfmotion.scenario_manifolds import scenario_manifolds
from ft_ompl.robot.model import Robot
from ft_ompl.scenario.definition import Scenario
from ft_ompl.selfmotion.manifolds import TaskManifolds
from ft_ompl.checking.validation import PathValidator

__all__ = ["ScenarioSetup", "scenario_setup", "ReducedSetup", "reduced_setup", "space_information"]


def space_information(bounds: np.ndarray, validator: PathValidator, *,
                      embed: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[ob.SpaceInformation, list]:
    """A set-up SpaceInformation over `bounds` (k, 2) with the collision checker and the
    monotonic motion validator of `validator` (`embed` maps a reduced state to a full
    configuration); also the objects it points to, which the caller must keep alive."""
    space = joint_space(bounds)
    si = ob.SpaceInformation(space)
    checker = CollisionValidityChecker(si, validator, embed=embed)
    motion = MonotonicMotionValidator(si, validator, embed=embed)
    si.setStateValidityChecker(checker)
    si.setMotionValidator(motion)
    si.setup()
    return si, [space, checker, motion]


def _add_start(setup: og.SimpleSetup, si: ob.SpaceInformation, q: np.ndarray) -> None:
    st = si.allocState()
    set_state(st, q)
    setup.addStartState(st)


@dataclass
class ScenarioSetup:
    """An OMPL SimpleSetup for a scenario: joint space, collision checker, monotonic motion
    validator, the free start samples as start states and the self-motion goal."""

    scenario: Scenario
    setup: og.SimpleSetup
    si: ob.SpaceInformation
    validator: PathValidator
    start_manifolds: TaskManifolds
    goal_manifolds: TaskManifolds
    starts: np.ndarray
    goal: SelfMotionGoal
    # OMPL keeps raw pointers to Python subclasses: they must live as long as the setup.
    keep: list


# The start states a plan on a sampled set of r >= 2 hands OMPL (every sample of a traced curve
# for r = 1): enough to spread over the set, few enough for RRTConnect's start tree.
MAX_SET_STARTS = 256


def scenario_setup(scenario: Scenario, *, validator: PathValidator | None = None,
                   rng: np.random.Generator | None = None) -> ScenarioSetup:
    """Trace the start and goal manifolds and build the OMPL problem around them. Joints that
    wrap are bounded π beyond the traced samples (room for every representative a planner needs)."""
    validator = validator or make_validator(scenario)
    found = scenario_manifolds(scenario, validator, rng)
    starts, goals = found.starts, found.goals
    if scenario.robot.r >= 2 and len(starts) > MAX_SET_STARTS:  # a sampled set: thousands of samples
        pick = np.random.default_rng(scenario.planner.seed).choice(len(starts), MAX_SET_STARTS, replace=False)
        starts = starts[np.sort(pick)]
    si, keep = space_information(joint_bounds(scenario.robot, center=np.vstack([starts, goals]), wrap_span=math.pi),
                                 validator)
    ss = og.SimpleSetup(si)
    for q in starts:
        _add_start(ss, si, q)
    goal = SelfMotionGoal(si, scenario.robot, scenario.goal, goals, seed=scenario.planner.seed)
    goal.task_manifolds = found.goal
    ss.setGoal(goal)
    return ScenarioSetup(scenario=scenario, setup=ss, si=si, validator=validator, start_manifolds=found.start,
                         goal_manifolds=found.goal, starts=starts, goal=goal, keep=keep)


@dataclass
class ReducedSetup:
    """An OMPL SimpleSetup over the joints that remain after `joint` locks at `value`: start
    state the failure configuration, goal the post-failure configurations."""

    setup: og.SimpleSetup
    si: ob.SpaceInformation
    joint: int
    value: float
    keep: list  # see ScenarioSetup.keep


def reduced_setup(robot: Robot, validator: PathValidator, q_fail: np.ndarray, joint: int,
                  targets: np.ndarray) -> ReducedSetup:
    """The recovery problem after `joint` (0-based) locks at q_fail[joint]: from q_fail to the
    full configurations `targets` (M, n), in the space of the other joints (wrapping joints
    bounded ±2π around q_fail)."""
    value = float(q_fail[joint])
    free = [i for i in range(robot.n) if i != joint]

    def embed(x: np.ndarray) -> np.ndarray:
        q = np.empty(robot.n)
        q[free] = x
        q[joint] = value
        return q

    si, keep = space_information(joint_bounds(robot, center=q_fail, joints=free), validator, embed=embed)
    ss = og.SimpleSetup(si)
    _add_start(ss, si, q_fail[free])
    goal = post_failure_goal(si, targets, joint)
    ss.setGoal(goal)
    return ReducedSetup(setup=ss, si=si, joint=joint, value=value, keep=[*keep, goal])
