"""Global failure-tolerance measures of a task point (docs/design.md §4).

κ_i is how much of joint i's range still lets the arm reach the task point: the measure (rad)
of the union, over all self-motion manifolds of the point, of the manifold's projection on
joint i — on the circle for joints without limits (so at most 2π), on the line otherwise. If
joint i locks at a value outside that set, the point cannot be reached any more; κ_i ≡ 0 means
joint i has no self-motion at all (the arm is globally intolerant to it).

κ_min = min κ_i (worst case), κ_ave = ‖κ‖₂, κ_ratio = min/max, κ_prod = Π κ_i.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ft_ompl.angles import TWO_PI, circle_union_length, union_length
from ft_ompl.robot.kinematics import TaskPoint
from ft_ompl.robot.model import Robot
from ft_ompl.selfmotion.manifolds import SelfMotionManifold, trace_manifolds

__all__ = ["ToleranceMeasures", "joint_excursions", "tolerance_measures", "kappa_map"]


@dataclass(frozen=True, kw_only=True)
class ToleranceMeasures:
    """κ per joint (rad) and the global measures; `reachable` is False without any manifold."""

    kappa: np.ndarray
    kappa_min: float
    kappa_ave: float
    kappa_ratio: float
    kappa_prod: float
    manifolds: int
    reachable: bool

    def globally_intolerant(self, tol: float = 1e-8) -> list[int]:
        """0-based joints with no self-motion (κ_i below `tol` rad)."""
        return [i for i, k in enumerate(self.kappa) if k < tol]

    def to_json(self) -> dict:
        return {
            "kappa": self.kappa.tolist(),
            "kappa_deg": np.degrees(self.kappa).tolist(),
            "kappa_min": self.kappa_min,
            "kappa_ave": self.kappa_ave,
            "kappa_ratio": self.kappa_ratio,
            "kappa_prod": self.kappa_prod,
            "manifolds": self.manifolds,
            "reachable": self.reachable,
            "globally_intolerant": [i + 1 for i in self.globally_intolerant()],
        }


def joint_excursions(robot: Robot, manifolds: Sequence[SelfMotionManifold]) -> np.ndarray:
    """κ_i (rad) of every joint over the given manifolds (see the module docstring)."""
    kappa = np.zeros(robot.n)
    for i in range(robot.n):
        intervals = []
        for m in manifolds:
            lo, hi = float(m.samples[:, i].min()), float(m.samples[:, i].max())
            if m.closed and m.shift[i] != 0:
                hi = lo + TWO_PI  # the curve winds once around joint i's circle
            intervals.append((lo, hi))
        kappa[i] = circle_union_length(intervals) if robot.wraps[i] else union_length(intervals)
    return kappa


def tolerance_measures(robot: Robot, target: TaskPoint, *, step: float = math.radians(2.0),
                       seeds: int = 64, rng: np.random.Generator | None = None,
                       manifolds: Sequence[SelfMotionManifold] | None = None) -> ToleranceMeasures:
    """Global failure-tolerance measures of `target` (traces its manifolds unless given; for
    r >= 2 samples its self-motion set at `step`, κ over its components, `manifolds` counting
    the components)."""
    if robot.r >= 2 and manifolds is None:
        from ft_ompl.selfmotion.sets import sample_self_motion_set

        found = sample_self_motion_set(robot, target, step=step, seeds=seeds, rng=rng)
        return _measures(found.kappa(), found.components)
    if manifolds is None:
        manifolds = trace_manifolds(robot, target, step=step, seeds=seeds, rng=rng)
    return _measures(joint_excursions(robot, manifolds), len(manifolds))


def _measures(kappa: np.ndarray, count: int) -> ToleranceMeasures:
    top = float(kappa.max()) if len(kappa) else 0.0
    return ToleranceMeasures(
        kappa=kappa,
        kappa_min=float(kappa.min()),
        kappa_ave=float(np.linalg.norm(kappa)),
        kappa_ratio=float(kappa.min() / top) if top > 0 else 0.0,
        kappa_prod=float(np.prod(kappa)),
        manifolds=count,
        reachable=bool(count),
    )


def kappa_map(robot: Robot, xs: np.ndarray, ys: np.ndarray, *, step: float = math.radians(2.0),
              rng: np.random.Generator | None = None, progress: bool = False) -> np.ndarray:
    """κ_min (rad) over a grid of task points of a planar arm: array (len(ys), len(xs)),
    NaN where the point is unreachable."""
    if not robot.is_planar:
        raise ValueError("kappa_map is for planar arms (a task point is (x, y))")
    out = np.full((len(ys), len(xs)), np.nan)
    cells = [(j, i) for j in range(len(ys)) for i in range(len(xs))]
    if progress:
        from tqdm import tqdm

        cells = tqdm(cells, desc="kappa map", unit="pt")
    for j, i in cells:
        m = tolerance_measures(robot, TaskPoint(position=[xs[i], ys[j]]), step=step, rng=rng)
        if m.reachable:
            out[j, i] = m.kappa_min
    return out
