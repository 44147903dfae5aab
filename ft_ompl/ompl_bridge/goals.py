"""Goals: the self-motion manifold of the goal (sampleable), and the post-failure goal.

`SelfMotionGoal` samples free goal-manifold configurations (representatives next to a
reference configuration for joints that wrap); `distanceGoal` is the task-space error in the
robot's length unit (orientation errors scaled by the reach), so OMPL's threshold test asks for
the goal task point itself.

`post_failure_goal` builds the targets of recovery planning after joint j locks at value c:
the goal manifolds ∩ {q_j = c}, each point projected exactly onto the manifold with the joint
locked, collision checked, as an OMPL `GoalStates` over the reduced space.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from ompl import base as ob

from ft_ompl.angles import nearest_representative
from ft_ompl.kinematics import Kinematics, TaskPoint, task_errors_batch
from ft_ompl.necessary import crossing_events
from ft_ompl.robot import Robot
from ft_ompl.selfmotion import SelfMotionManifold
from ft_ompl.validation import PathValidator

__all__ = ["SelfMotionGoal", "post_failure_goal", "post_failure_configurations"]


class SelfMotionGoal(ob.GoalSampleableRegion):
    """Goal region f(q) = x_g, sampled from free goal-manifold samples (in a seeded order)."""

    def __init__(self, si: ob.SpaceInformation, robot: Robot, target: TaskPoint, samples: np.ndarray,
                 *, reference: np.ndarray | None = None, seed: int = 0) -> None:
        super().__init__(si)
        self.robot = robot
        self.target = target
        samples = np.atleast_2d(samples)
        if reference is not None:
            samples = nearest_representative(samples, reference, robot.wraps)
        self.samples = samples
        self.dim = robot.n
        self._order = np.random.default_rng(seed).permutation(len(samples)) if len(samples) else np.zeros(0, int)
        self._next = 0
        self.setThreshold(1e-6 * robot.scale)

    def sampleGoal(self, state) -> None:  # noqa: N802
        q = self.samples[self._order[self._next % len(self._order)]]
        self._next += 1
        state[0 : self.dim] = [float(x) for x in q]

    def maxSampleCount(self) -> int:  # noqa: N802
        return int(len(self.samples))

    def distanceGoal(self, state) -> float:  # noqa: N802
        q = np.array(state[0 : self.dim])[None]
        return float(task_errors_batch(self.robot, q, self.target)[0] * self.robot.scale)


def post_failure_configurations(robot: Robot, goal: TaskPoint, manifolds: Sequence[SelfMotionManifold], joint: int,
                                value: float, validator: PathValidator, *, reference: np.ndarray) -> np.ndarray:
    """Free goal configurations with q[joint] = value exactly, (M, n), representatives near
    `reference` for wrapping joints (the locked joint keeps `value`)."""
    kin = Kinematics(robot)
    theta = np.zeros(robot.n)
    theta[joint] = value
    out = []
    for m in manifolds:
        poly = m.closed_samples()
        events = crossing_events(poly, theta, [joint], robot.wraps)
        for p, level in zip(events.position, events.level):
            k = min(int(np.floor(p)), len(poly) - 2)
            q = poly[k] + (p - k) * (poly[k + 1] - poly[k])
            q[joint] = level
            result = kin.solve_ik(goal, q, locked_joint=joint, max_iterations=40)
            if result.converged:
                out.append(result.q)
    if not out:
        return np.zeros((0, robot.n))
    q = np.array(out)
    q = nearest_representative(q, reference, robot.wraps)
    q[:, joint] = value
    ok = validator.states_valid(q) & (task_errors_batch(robot, q, goal) < 1e-9)
    return q[ok]


def post_failure_goal(si: ob.SpaceInformation, configurations: np.ndarray, joint: int) -> ob.GoalStates:
    """GoalStates over the reduced space (joint removed) from full configurations (M, n)."""
    goal = ob.GoalStates(si)
    keep = [i for i in range(configurations.shape[1]) if i != joint]
    for q in configurations:
        st = si.allocState()
        st[0 : len(keep)] = [float(x) for x in q[keep]]
        goal.addState(st)
    return goal
