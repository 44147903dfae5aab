"""The stages of the Paredis–Khosla fixed-path method that work on one path point or one locked
joint (docs/design.md §8): the discretised Cartesian path, locked-arm tracking (compiled,
`pk_kernels.track_locked_batch`), the preimage of a path point and its nearest-sample
lookup on the torus, and batched alternate trajectories. The search and the certificate are in
`ft_ompl.methods.pk.planner`.

Units: radians; the scenario's length unit; task errors unitless (positions over the reach).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pinocchio as pin
from scipy.spatial import cKDTree

from ft_ompl.methods.pk import kernels as pk_kernels
from ft_ompl.methods.pk.segments import data_rows, segments_valid
from ft_ompl.angles import TWO_PI
from ft_ompl.robot.kinematics import TaskPoint
from ft_ompl.robot.model import Robot
from ft_ompl.selfmotion.manifolds import TaskManifolds
from ft_ompl.checking.validation import PathValidator

__all__ = ["TRACK_TOL", "cartesian_path", "track_locked", "PathPreimage", "Lookup", "Counters", "lock_meets",
           "alternate_trajectories"]

TRACK_TOL = 1e-10  # unitless task error of a tracking step (positions relative to the reach)


# --- the Cartesian path --------------------------------------------------------------------------


def cartesian_path(points: Sequence[TaskPoint], step: float, *, angle_step: float = math.radians(1.0)) -> list[TaskPoint]:
    """The polyline through `points` (start, waypoints…, goal) split so consecutive points are at
    most `step` apart (length unit) and, for poses, turn at most `angle_step` (rad, geodesic
    interpolation of the rotation). The first and last points are the given ones exactly."""
    if step <= 0:
        raise ValueError("cartesian step must be > 0")
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        length = float(np.linalg.norm(b.position - a.position))
        turn = None
        if a.rotation is not None and b.rotation is not None:
            turn = pin.log3(a.rotation.T @ b.rotation)
        count = max(1, math.ceil(length / step - 1e-12))
        if turn is not None:
            count = max(count, math.ceil(float(np.linalg.norm(turn)) / angle_step - 1e-12))
        for s in np.arange(1, count + 1) / count:
            if s == 1.0:
                out.append(b)
                continue
            rot = None if turn is None else a.rotation @ pin.exp3(s * turn)
            out.append(TaskPoint(position=a.position + s * (b.position - a.position), rotation=rot))
    return out


# --- locked-arm tracking ---------------------------------------------------------------------------


def track_locked(robot: Robot, q: np.ndarray, locked: np.ndarray | int, target: TaskPoint, *, tol: float = TRACK_TOL,
                 iterations: int = 12, max_step: float = 0.5, damping: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Damped least-squares IK of many arms at once, each with joint `locked[b]` frozen
    (-1: none), from configurations q (B, n) to one target. Returns the configurations (B, n)
    and a converged flag (B,) (unitless task error below `tol`). The locked joints keep their
    values exactly. For r = 1 the locked arm is non-redundant, so from a nearby seed this is
    the continuous continuation of its IK solution (Newton steps once the error is small).
    Compiled (`pk_kernels.track_locked_planar`; spatial arms `pk_kernels.track_locked_pose`)."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
    locked = np.array(np.broadcast_to(np.asarray(locked, dtype=np.int64), (len(q),)))  # writable: one kernel type
    data = robot.kernel_data
    if data.planar:
        tp = np.ascontiguousarray(target.position, dtype=float)
        return pk_kernels.track_locked_planar(q, locked, data.links, tp, data.scale, tol, iterations, max_step,
                                              damping)
    return pk_kernels.track_locked_pose(q, locked, *data.chain, *target.kernel_target(), tol, iterations,
                                        max_step, damping)


# --- preimages along the path -----------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class PathPreimage:
    """The self-motion samples of one path point, all manifolds concatenated.

    q: (N, n) samples (radians, unwrapped along each manifold); succ: (N,) index of the next
    sample along its manifold (-1 at the end of an open curve); succ_shift: (N, n) what to add
    to q[succ] to continue the curve (2π multiples at the seam of a closed curve); free: (N,);
    clearance: (N,) in the length unit (-inf outside the limits), or None if not computed.
    """

    q: np.ndarray
    succ: np.ndarray
    succ_shift: np.ndarray
    free: np.ndarray
    clearance: np.ndarray | None = None

    def with_clearance(self, c: np.ndarray) -> PathPreimage:
        """A copy with the clearances c of the samples (free also needs clearance > 0)."""
        return PathPreimage(q=self.q, succ=self.succ, succ_shift=self.succ_shift, free=self.free & (c > 0), clearance=c)

    @staticmethod
    def from_manifolds(tm: TaskManifolds, n: int) -> PathPreimage:
        qs, succ, shift, free = [], [], [], []
        offset = 0
        for m, f in zip(tm.manifolds, tm.free):
            count = len(m.samples)
            nxt = np.arange(1, count + 1) + offset
            sh = np.zeros((count, n))
            if m.closed and count > 1:
                nxt[-1] = offset
                sh[-1] = m.shift
            else:
                nxt[-1] = -1
            qs.append(m.samples)
            succ.append(nxt)
            shift.append(sh)
            free.append(np.asarray(f, dtype=bool))
            offset += count
        if not qs:
            return PathPreimage(q=np.zeros((0, n)), succ=np.zeros(0, int), succ_shift=np.zeros((0, n)),
                                free=np.zeros(0, bool))
        return PathPreimage(q=np.vstack(qs), succ=np.concatenate(succ), succ_shift=np.vstack(shift),
                            free=np.concatenate(free))

    def __len__(self) -> int:
        return len(self.q)


class Lookup:
    """Nearest preimage samples on the torus (a k-d tree with periodic axes for joints that wrap;
    limited joints get a period far larger than any joint range, which changes no distance)."""

    _LARGE = 1e6

    def __init__(self, samples: np.ndarray, robot: Robot) -> None:
        self.count = len(samples)
        self._offset = np.where(robot.wraps, 0.0, -robot.limits[:, 0])
        self._box = np.where(robot.wraps, TWO_PI, self._LARGE)
        self._tree = cKDTree(self._map(samples), boxsize=self._box) if self.count else None

    def _map(self, q: np.ndarray) -> np.ndarray:
        x = np.mod(q + self._offset, self._box)
        return np.where(x >= self._box, 0.0, x)  # rounding can give exactly the period

    def query(self, q: np.ndarray, count: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Indices (B, c) and distances (B, c) of the c = min(count, N) nearest samples."""
        c = min(count, self.count)
        if c == 0:
            return np.zeros((len(q), 0), int), np.zeros((len(q), 0))
        dist, idx = self._tree.query(self._map(np.atleast_2d(q)), k=c)
        return idx.reshape(len(q), c), dist.reshape(len(q), c)


def lock_meets(values: np.ndarray, x: np.ndarray, step: float, wraps: bool) -> np.ndarray:
    """(B,) bool: x[b] lies within `step` (rad) of some entry of `values` (V,) — modulo 2π for a
    wrapping joint. The backward pass's necessary test before tracking a locked arm: its landing
    keeps the locked joint's value and must lie within `step` (joint-space distance, so also in
    that joint) of a sample tolerant to the lock at the next path point, so a lock value farther
    than `step` from every such sample's value of that joint cannot be tolerant. The comparison
    is widened by 1e-9 rad, so rounding never rejects a posture the full test would keep."""
    x = np.asarray(x, dtype=float)
    if values.size == 0:
        return np.zeros(x.shape, dtype=bool)
    v = np.sort(np.mod(values, TWO_PI) if wraps else np.asarray(values, dtype=float))
    xx = np.mod(x, TWO_PI) if wraps else x
    pos = np.searchsorted(v, xx)
    d = np.minimum(np.abs(xx - v[np.maximum(pos - 1, 0)]), np.abs(xx - v[np.minimum(pos, len(v) - 1)]))
    if wraps:  # across the seam
        d = np.minimum(d, np.minimum(np.abs(xx - (v[0] + TWO_PI)), np.abs(xx - (v[-1] - TWO_PI))))
    return d <= step + 1e-9


# --- alternate trajectories ---------------------------------------------------------------------------


@dataclass
class Counters:
    steps: int = 0  # locked-arm tracking steps (one path point each)
    trajectories: int = 0  # whole alternate trajectories validated


def alternate_trajectories(robot: Robot, points: Sequence[TaskPoint], starts: np.ndarray, next_point: np.ndarray,
                           joint: int, validator: PathValidator, *, max_joint_step: float,
                           counters: Counters | None = None) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Alternate trajectories after `joint` locks at each of the configurations `starts` (M, n):
    the locked arm tracks path points next_point[m] … P-1, all trajectories stepping together.

    Returns ok (M,), positions (M, P, n) (row m filled from next_point[m] on) and a reason per
    failed row ("" when ok)."""
    count = len(starts)
    P = len(points)
    pos = np.full((count, P, robot.n), np.nan)
    cur = np.array(starts, dtype=float)
    ok = np.ones(count, dtype=bool)
    # Data rows of cur (group clearances and levers, `pk_segments`): most segments are decided
    # from them; their smallest group clearance is cur's clearance.
    data = data_rows(validator, cur) if count else np.zeros((0, 0))
    clear = validator.links.clearance(data).min(axis=1) if count else np.zeros(0)
    why = [""] * count
    if counters is not None:
        counters.trajectories += count
    first = int(next_point.min()) if count else P
    for i in range(first, P):
        rows = np.nonzero(ok & (next_point <= i))[0]
        if rows.size == 0:
            continue
        new, conv = track_locked(robot, cur[rows], joint, points[i])
        if counters is not None:
            counters.steps += rows.size
        jump = np.abs(new - cur[rows]).max(axis=1)
        good = conv & (jump <= max_joint_step)
        for r in rows[~conv]:
            why[r] = f"the locked arm cannot reach path point {i}"
        for r in rows[conv & ~good]:
            why[r] = f"the locked arm jumps {math.degrees(float(np.abs(new[np.searchsorted(rows, r)] - cur[r]).max())):.1f} deg " \
                     f"before path point {i} (singular or leaving its workspace)"
        sel = np.nonzero(good)[0]
        if sel.size:
            data_b = data_rows(validator, new[sel])
            cb = validator.links.clearance(data_b).min(axis=1)
            valid = segments_valid(validator, cur[rows[sel]], new[sel], data[rows[sel]], data_b, clear_a=clear[rows[sel]],
                                   clear_b=cb)
            clear[rows[sel]] = cb
            data[rows[sel]] = data_b
            for s in sel[~valid]:
                why[rows[s]] = f"the alternate trajectory collides or leaves the limits before path point {i}"
            good[sel] = valid
        ok[rows[~good]] = False
        cur[rows[good]] = new[good]
        pos[rows[good], i] = new[good]
    return ok, pos, why
