"""Per-link displacement bounds for continuum certificates (DESIGN.md section 15).

While joint j turns by |Δq_j|, a point of capsule k moves at most ρ_jk |Δq_j|, where ρ_jk is the
largest distance from joint j's axis to capsule k (0 when the capsule comes before joint j).
Between configurations a and b whose joint values bound every configuration in between (a
monotone path; a surface cell inside its corners' box), capsule k's points stay within
D_k = Σ_j ρ_jk |b_j − a_j| of where they are at a (or at b): move the joints one at a time, each
step stays in the box. Clearance is 1-Lipschitz in that displacement, so capsule k is free all
the way when clearance_k(a) + clearance_k(b) > D_k; a self-collision pair (k, l) when its
distance at a plus at b exceeds D_k + D_l.

ρ_jk here holds for every configuration: the distance from joint j's origin (a point of its
axis) to the capsule's far end along the chain, plus the capsule radius. Segment lengths between
chain points are constants of the chain, so this is exact for the planar arms' fully stretched
posture and an upper bound for spatial arms (planar and spatial alike: read off the chain).

Groups ("columns") are what `CollisionChecker.link_clearance_batch` returns: L capsules against
the obstacles, then S self-collision pairs. `LinkBounds.bound(a, b)` gives each group's
displacement bound, in the robot's length unit, for joint differences in radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ft_ompl.robot import Robot

__all__ = ["LinkBounds", "link_levers"]


def link_levers(robot: Robot) -> np.ndarray:
    """(n, L) ρ_jk: an upper bound, valid in every configuration, on the distance from joint j's
    axis to any point of capsule k (0 when capsule k is not carried by joint j)."""
    pts = robot.chain_points_at(np.zeros(robot.n))
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])  # chain length to point p
    rho = np.zeros((robot.n, len(robot.capsules)))
    for k, cap in enumerate(robot.capsules):
        for j in range(robot.n):
            # Joint j's origin is chain point j + 1; the capsule moves with joint j iff a >= j + 1.
            if cap.a >= j + 1:
                rho[j, k] = cum[cap.b] - cum[j + 1] + cap.radius
    return rho


@dataclass(frozen=True, kw_only=True, eq=False)
class LinkBounds:
    """The displacement bounds of one robot's clearance groups.

    levers (n, L): ρ_jk; groups (n, L + S): ρ summed over the capsules of each group (a pair
    adds both capsules' bounds)."""

    levers: np.ndarray
    groups: np.ndarray

    @staticmethod
    def of(robot: Robot, self_collision: bool = True) -> LinkBounds:
        rho = link_levers(robot)
        pairs = robot.self_collision_pairs if self_collision else ()
        member = np.zeros((len(robot.capsules), len(robot.capsules) + len(pairs)))
        member[np.arange(len(robot.capsules)), np.arange(len(robot.capsules))] = 1.0
        for s, (i, j) in enumerate(pairs):
            member[i, len(robot.capsules) + s] = member[j, len(robot.capsules) + s] = 1.0
        return LinkBounds(levers=rho, groups=rho @ member)

    def bound(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(..., G) displacement bound of every group between configurations a and b (..., n)."""
        return np.abs(np.asarray(b) - np.asarray(a)) @ self.groups

    def bound_spread(self, spread: np.ndarray) -> np.ndarray:
        """(..., G) the bound for per-joint spreads (..., n) of a box of configurations."""
        return np.asarray(spread) @ self.groups

    def point_bound(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(..., L) the bound of each capsule's points alone (no pairs)."""
        return np.abs(np.asarray(b) - np.asarray(a)) @ self.levers
