"""The post-failure goal set (docs/design.md §2, §7): after joint j locks at value c, the
targets of a recovery are the goal manifolds ∩ H_j(c) = {q_j = c}.

Pure computation (no OMPL): fault injection hands these configurations to OMPL as a
`GoalStates` (`ft_ompl.ompl_bridge.goals.post_failure_goal`), the viewers draw them.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ft_ompl.angles import nearest_representative
from ft_ompl.robot.kinematics import Kinematics, TaskPoint, task_errors_batch
from ft_ompl.selfmotion.necessary import crossing_events
from ft_ompl.robot.model import Robot
from ft_ompl.selfmotion.manifolds import SelfMotionManifold
from ft_ompl.selfmotion.sets import SelfMotionSet
from ft_ompl.checking.validation import PathValidator

__all__ = ["post_failure_configurations"]


def post_failure_configurations(robot: Robot, goal: TaskPoint, manifolds: Sequence[SelfMotionManifold] | SelfMotionSet,
                                joint: int, value: float, validator: PathValidator, *, reference: np.ndarray,
                                limit: int = 64) -> np.ndarray:
    """Free goal configurations with q[joint] = value exactly, (M, n), representatives near
    `reference` for wrapping joints (the locked joint keeps `value`): every crossing of the
    traced goal manifolds, or for a sampled set of r >= 2 (a post-failure set of dimension
    r − 1) its `limit` samples nearest `reference`."""
    if isinstance(manifolds, SelfMotionSet):
        return manifolds.post_failure_configurations(joint, value, valid=validator.states_valid, reference=reference,
                                                     limit=limit)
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
