"""The validator factory every method uses: a scenario's collision checker, joint limits and
collision resolution as one `PathValidator` (docs/design.md §15 for the continuum mode)."""

from __future__ import annotations

import numpy as np

from ft_ompl.checking.collision import CollisionChecker
from ft_ompl.checking.validation import PathValidator
from ft_ompl.scenario.definition import Scenario

__all__ = ["make_validator"]


def make_validator(scenario: Scenario, *, conservative: bool | None = None, warm_up: bool = True) -> PathValidator:
    """The core path validator of a scenario (collision checker + limits + resolution), its
    compiled kernels warmed up (so no planner's time limit pays for compiling them; warm_up=False
    leaves that to the caller, as `ft_ompl.methods.warmup` does step by step). `conservative`
    (default: the scenario's) certifies the continuum instead of the samples."""
    checker = CollisionChecker(scenario.robot, scenario.obstacles)
    validator = PathValidator(robot=scenario.robot, checker=checker, resolution=scenario.planner.collision_resolution,
                              conservative=scenario.planner.conservative if conservative is None else conservative)
    if warm_up:
        validator.warm_up(np.zeros((1, scenario.robot.n)))
    return validator
