"""Planar 3R designs for the failure-tolerant workspace: links, physical limits B, artificial
limits A and the failure-prone set F (radians)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ft_ompl.angles import TWO_PI
from ft_ompl.robot import Robot

# Limit comparisons are widened by this much (rad): a preimage point exactly on a limit counts,
# whatever the rounding of the arithmetic that put it there.
TOL = 1e-9


class WorkspaceError(ValueError):
    """A design the workspace methods cannot handle (not a planar 3R, bad limits, …)."""


def _limits_array(limits: np.ndarray | Sequence[Sequence[float]] | None, name: str) -> np.ndarray:
    if limits is None:
        return np.tile([-np.inf, np.inf], (3, 1))
    arr = np.array(limits, dtype=float)
    if arr.shape != (3, 2):
        raise WorkspaceError(f"{name} must have shape (3, 2), got {arr.shape}")
    if np.isnan(arr).any():
        raise WorkspaceError(f"{name} contain NaN")
    return arr


def _normalise_limits(arr: np.ndarray, name: str) -> np.ndarray:
    """Rows covering the full circle become (−inf, inf); others must lie in [−π, π]."""
    out = arr.copy()
    for k, (lo, hi) in enumerate(arr):
        if lo > hi:
            raise WorkspaceError(f"{name}: joint {k + 1}: lower limit is above the upper limit")
        if hi - lo >= TWO_PI - 1e-12 or not (np.isfinite(lo) and np.isfinite(hi)):
            if np.isfinite(lo) != np.isfinite(hi):
                raise WorkspaceError(f"{name}: joint {k + 1}: limits must be both finite or both absent")
            out[k] = (-np.inf, np.inf)
        elif lo < -math.pi - 1e-12 or hi > math.pi + 1e-12:
            raise WorkspaceError(
                f"{name}: joint {k + 1}: limits must lie within [-180, 180] deg or cover the full circle, "
                f"got [{math.degrees(lo):g}, {math.degrees(hi):g}] deg"
            )
    return out


@dataclass(frozen=True, kw_only=True, eq=False)
class WorkspaceDesign:
    """A planar 3R design: link lengths, physical limits B, artificial limits A, failure-prone set F.

    `physical_limits` and `artificial_limits` are (3, 2) arrays in radians; a row (−inf, inf) (or
    any row covering the full circle) means no limit — the joint wraps. Every A_i must lie in B_i.
    `failure_prone` holds 0-based joint indices (default: all three).
    """

    links: tuple[float, float, float]
    physical_limits: np.ndarray
    artificial_limits: np.ndarray
    failure_prone: tuple[int, ...] = (0, 1, 2)

    def __post_init__(self) -> None:
        links = tuple(float(x) for x in self.links)
        if len(links) != 3:
            raise WorkspaceError(
                f"the workspace methods handle planar arms of 3 joints (closed-form preimage); got {len(links)} links"
            )
        for k, length in enumerate(links):
            if not math.isfinite(length) or length <= 0:
                raise WorkspaceError(f"link {k + 1} must have a positive finite length, got {length}")
        phys = _normalise_limits(_limits_array(self.physical_limits, "physical limits"), "physical limits")
        art = _normalise_limits(_limits_array(self.artificial_limits, "artificial limits"), "artificial limits")
        for k in range(3):
            if np.isfinite(phys[k]).all() and not (
                art[k, 0] >= phys[k, 0] - 1e-12 and art[k, 1] <= phys[k, 1] + 1e-12
            ):
                raise WorkspaceError(
                    f"joint {k + 1}: artificial limits [{math.degrees(art[k, 0]):g}, {math.degrees(art[k, 1]):g}] deg "
                    f"are not inside the physical limits [{math.degrees(phys[k, 0]):g}, {math.degrees(phys[k, 1]):g}] deg"
                )
        prone = tuple(sorted(set(int(j) for j in self.failure_prone)))
        bad = [j for j in prone if not 0 <= j < 3]
        if bad:
            raise WorkspaceError(f"failure-prone joint {bad[0] + 1} does not exist (the arm has 3 joints)")
        phys.setflags(write=False)
        art.setflags(write=False)
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "physical_limits", phys)
        object.__setattr__(self, "artificial_limits", art)
        object.__setattr__(self, "failure_prone", prone)

    # --- constructors ------------------------------------------------------------------------
    @classmethod
    def symmetric(
        cls,
        links: Sequence[float],
        artificial: Sequence[float | None],
        physical: Sequence[float | None] | None = None,
        failure_prone: Sequence[int] | None = None,
    ) -> WorkspaceDesign:
        """Design with symmetric limits A_i = [−a_i, a_i], B_i = [−b_i, b_i] from half-ranges in
        radians. A physical half-range None (or ≥ π) means no physical limit (`physical=None`: none
        at all); an artificial half-range None means no artificial limit: A_i = B_i."""
        phys = _symmetric_rows(physical, "physical")
        art = _symmetric_rows(artificial, "artificial")
        for k, a in enumerate(artificial):
            if a is None:
                art[k] = phys[k]
        return cls(
            links=tuple(links),
            physical_limits=phys,
            artificial_limits=art,
            failure_prone=(0, 1, 2) if failure_prone is None else tuple(failure_prone),
        )

    @classmethod
    def from_robot(cls, robot: Robot, artificial: Sequence[float | None]) -> WorkspaceDesign:
        """Design from a planar `Robot` (its links, physical limits and failure-prone joints) and
        symmetric artificial half-ranges in radians (None: A_i = B_i)."""
        if not robot.is_planar or robot.link_lengths is None:
            raise WorkspaceError(f"robot {robot.name!r} is not a planar arm")
        if robot.n != 3:
            raise WorkspaceError(f"the workspace methods handle planar arms of 3 joints; {robot.name!r} has {robot.n}")
        if len(artificial) != 3:
            raise WorkspaceError(f"artificial half-ranges: need 3 values, got {len(artificial)}")
        art = np.array(robot.limits, dtype=float).copy()
        for k, a in enumerate(artificial):
            if a is not None:
                art[k] = (-float(a), float(a))
        return cls(links=robot.link_lengths, physical_limits=robot.limits, artificial_limits=art,
                   failure_prone=robot.failure_prone)

    def with_artificial(self, artificial: Sequence[float | None]) -> WorkspaceDesign:
        """Same arm, other symmetric artificial half-ranges (radians; None: A_i = B_i)."""
        art = _symmetric_rows(artificial, "artificial")
        for k, a in enumerate(artificial):
            if a is None:
                art[k] = self.physical_limits[k]
        return WorkspaceDesign(links=self.links, physical_limits=self.physical_limits,
                               artificial_limits=art, failure_prone=self.failure_prone)

    def with_links(self, links: Sequence[float]) -> WorkspaceDesign:
        """Same limits and failure-prone joints, other link lengths."""
        return WorkspaceDesign(links=tuple(links), physical_limits=self.physical_limits,
                               artificial_limits=self.artificial_limits, failure_prone=self.failure_prone)

    # --- views -------------------------------------------------------------------------------
    @property
    def reach(self) -> float:
        """l1 + l2 + l3: radius of the disk that holds every reachable point."""
        return float(sum(self.links))

    @property
    def physical_wraps(self) -> np.ndarray:
        """(3,) bool: joints without physical limit."""
        return ~np.isfinite(self.physical_limits[:, 0])

    @property
    def artificial_wraps(self) -> np.ndarray:
        """(3,) bool: joints without artificial limit (A_i is the full circle)."""
        return ~np.isfinite(self.artificial_limits[:, 0])

    def artificial_half_ranges(self) -> np.ndarray:
        """(3,) half-widths of A in radians (π where A_i is the full circle)."""
        a = self.artificial_limits
        return np.where(self.artificial_wraps, math.pi, (a[:, 1] - a[:, 0]) / 2)

    def to_json(self) -> dict:
        """Links, limits as [lo, hi] rows in degrees (None: no limit), 1-based failure-prone joints."""

        def rows(lim: np.ndarray) -> list:
            return [None if not np.isfinite(r).all() else [math.degrees(r[0]), math.degrees(r[1])] for r in lim]

        return {
            "links": list(self.links),
            "artificial_limits_deg": rows(self.artificial_limits),
            "physical_limits_deg": rows(self.physical_limits),
            "failure_prone": [j + 1 for j in self.failure_prone],
        }


def _symmetric_rows(half: Sequence[float | None] | None, name: str) -> np.ndarray:
    if half is None:
        return np.tile([-np.inf, np.inf], (3, 1))
    half = list(half)
    if len(half) != 3:
        raise WorkspaceError(f"{name} half-ranges: need 3 values (one per joint), got {len(half)}")
    rows = []
    for k, h in enumerate(half):
        if h is None or (math.isfinite(h) and h >= math.pi - 1e-12) or h == math.inf:
            rows.append((-np.inf, np.inf))
        elif not math.isfinite(h) or h < 0:
            raise WorkspaceError(f"{name} half-range of joint {k + 1} must be in [0, 180] deg, got {h!r} rad")
        else:
            rows.append((-h, h))
    return np.array(rows, dtype=float)
