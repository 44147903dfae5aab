"""Self-motion sets of redundancy r >= 2, sampled (docs/design.md §21).

With r = n − m >= 2 the configurations that reach one task point form r-dimensional sets: no
curve to trace. They are represented by samples, each on the task (Newton-corrected to 1e-12,
so within 1e-9 of the task point) and inside the limits:

1. IK solutions from many random seeds (`discover_seeds`);
2. expansion: from every new sample, steps of the resolution h (max-norm) along ± each vector
   of an orthonormal basis of the Jacobian's null space and along one random null direction,
   each corrected back onto the task by Newton steps; a corrected step is kept when it stays
   within the limits, moved less than h in the correction, and lies farther than h/2 (max-norm,
   on the torus for wrapping joints) from every sample already kept. The expansion ends when a
   round keeps nothing, or at `max_samples` (then `truncated`).
3. components: samples closer than `LINK` · h are joined (on the torus).

Every neighbour query (near a kept sample, close pairs of a batch, the components' links) is a
compiled kernel that bins the samples on a grid of cells as wide as the query distance
(`ft_ompl.kernels.neighbours`).

Per component and joint the range of the joint's values is an interval — on the circle for a
wrapping joint, the whole circle when no gap wider than the linking distance is left — the
values a lock of that joint can take and still be on the component. Everything here is to the
resolution: the sampled range can fall short of the true one by up to about h at each end.

`SelfMotionSet` answers what the failure-tolerance tests ask of it: κ per joint (the measure of
the union of the ranges, `kappa`), the necessary condition at start samples (`reaches`), and the
post-failure goal set of a lock (`post_failure_configurations`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components

from ft_ompl.angles import TWO_PI, circle_union_length, nearest_representative, union_length
from ft_ompl.kernels.entries import close_pairs, greedy_keep, near_grid, null_spaces, sample_grid
from ft_ompl.robot.kinematics import TaskPoint, jacobians_batch, solve_ik_batch, task_errors_batch
from ft_ompl.robot.model import Robot, TaskKind
from ft_ompl.selfmotion.manifolds import discover_seeds

__all__ = ["SelfMotionSet", "SetComponent", "sample_self_motion_set", "circular_range", "close_pairs_of",
           "SampleGrid", "LINK", "SET_STEP"]

SET_STEP = math.radians(8.0)  # the resolution planners sample a set at

LINK = 2.5  # samples closer than LINK · h (max-norm) belong to one component
KEEP = 0.5  # a corrected step is new when farther than KEEP · h from every kept sample
PRE_KEEP = 0.5  # a step is not corrected when it lands within PRE_KEEP · h of a kept sample or an earlier step


def close_pairs_of(robot: Robot, q: np.ndarray, distance: float) -> np.ndarray:
    """(P, 2) int64, the index pairs i < j (in no particular order) of configurations q (N, n)
    within `distance` (rad, max-norm, on the circle for the wrapping joints)."""
    return close_pairs(np.ascontiguousarray(q, dtype=float), robot.wraps, float(distance))


class SampleGrid:
    """Samples (N, n) binned on a grid of cells `distance` (rad) wide, for the queries of
    `near` within that distance (max-norm, on the circle for the wrapping joints): the expansion
    builds one per round, over every sample kept so far."""

    def __init__(self, robot: Robot, samples: np.ndarray, distance: float) -> None:
        self.wraps = robot.wraps
        self.samples = np.ascontiguousarray(samples, dtype=float).reshape(-1, robot.n)
        self.distance = float(distance)
        self._grid = sample_grid(self.samples, self.wraps, self.distance)

    def near(self, q: np.ndarray, distance: float) -> np.ndarray:
        """(M,) bool: which configurations q (M, n) lie within `distance` (<= the grid's) of a
        sample."""
        if distance > self.distance:
            raise ValueError(f"a grid of {self.distance} rad cells answers queries within that distance, "
                             f"not {distance}")
        return near_grid(self.samples, *self._grid, np.ascontiguousarray(q, dtype=float), self.wraps, float(distance))


def task_jacobians(robot: Robot, q: np.ndarray) -> np.ndarray:
    """(N, m, n) task Jacobians whose null space is the self-motion tangent: position rows, and
    for pose tasks the angular rows, for axis tasks the two tilt rows of the tool axis."""
    _, rot, jac = jacobians_batch(robot, q)
    if robot.task is TaskKind.AXIS:
        # The tilt rows (t × b_k)ᵀ J_ω span the rows of (I − t tᵀ) J_ω: the same null space, and
        # (I − t tᵀ) needs no basis per sample. Six rows of rank 5: the last n − 5 right singular
        # vectors still span the null space.
        tool = rot @ np.asarray(robot.tool_axis, dtype=float)
        across = np.eye(3) - tool[:, :, None] * tool[:, None, :]
        return np.concatenate([jac[:, :3], across @ jac[:, 3:]], axis=1)
    return jac


def null_bases(robot: Robot, q: np.ndarray) -> np.ndarray:
    """(N, n, r) orthonormal bases of the task Jacobians' null spaces (the span of the last r
    right singular vectors; compiled, `kernels.small_linalg.null_spaces`)."""
    return null_spaces(np.ascontiguousarray(task_jacobians(robot, q), dtype=float), robot.r)


def circular_range(values: np.ndarray, gap: float) -> tuple[float, float]:
    """(lo, hi) of angles on the circle, hi − lo <= 2π: the complement of their largest gap, or
    (lo, lo + 2π) when no gap is wider than `gap` (rad)."""
    v = np.sort(np.mod(values, TWO_PI))
    gaps = np.diff(np.concatenate([v, v[:1] + TWO_PI]))
    k = int(np.argmax(gaps))
    if gaps[k] <= gap:
        return float(v[0]), float(v[0] + TWO_PI)
    lo, hi = float(v[(k + 1) % len(v)]), float(v[k])  # from the gap's far end round to its near end
    return lo, hi if hi >= lo else hi + TWO_PI


@dataclass(frozen=True, kw_only=True, eq=False)
class SetComponent:
    """A free component of a sampled set: its samples and its lock ranges (n, 2), the role a
    free arc plays for r = 1 in the necessary condition."""

    samples: np.ndarray
    range: np.ndarray

    def ranges(self) -> np.ndarray:
        return self.range


@dataclass(frozen=True, kw_only=True, eq=False)
class SelfMotionSet:
    """The sampled self-motion set of one task point (module docstring). samples (N, n) rad;
    component (N,) its component index; free (N,) collision free and within the limits (all
    True when no check was given); step h (rad); links the (N, N) sparse graph of the samples
    within LINK · h that the components were found on (the free components reuse it)."""

    robot: Robot
    target: TaskPoint
    samples: np.ndarray
    component: np.ndarray
    free: np.ndarray
    step: float
    truncated: bool = False
    timings: dict = field(default_factory=dict)
    links: csr_matrix = field(repr=False)

    @property
    def components(self) -> int:
        return int(self.component.max()) + 1 if len(self.component) else 0

    # --- what planners ask of a task set (the traced `TaskManifolds` answers the same) ----------
    @property
    def reachable(self) -> bool:
        return len(self.samples) > 0

    @property
    def trace_time(self) -> float:
        return float(self.timings.get("sample", 0.0))

    @property
    def check_time(self) -> float:
        return float(self.timings.get("check", 0.0))

    @property
    def free_fraction(self) -> float:
        return float(self.free.mean()) if len(self.free) else 0.0

    def free_configurations(self) -> np.ndarray:
        """(S, n) the free samples."""
        return self.samples[self.free]

    @cached_property
    def arcs(self) -> list[SetComponent]:
        """The free components with their lock ranges (what the necessary condition reads)."""
        return [SetComponent(samples=self.samples[idx], range=r)
                for idx, r in zip(self._free_parts, self.ranges(free_only=True))]

    def ranges(self, *, free_only: bool = False) -> list[np.ndarray]:
        """Per component, (n, 2) [lo, hi] of each joint (rad; a wrapping joint's on the circle,
        hi − lo = 2π for the whole circle); `free_only`: over the free samples, each free
        component (joined at the linking distance) on its own."""
        parts = self._free_parts if free_only else [np.flatnonzero(self.component == c)
                                                     for c in range(self.components)]
        out = []
        for idx in parts:
            pts = self.samples[idx]
            r = np.empty((self.robot.n, 2))
            for i in range(self.robot.n):
                if self.robot.wraps[i]:
                    r[i] = circular_range(pts[:, i], LINK * self.step)
                else:
                    r[i] = pts[:, i].min(), pts[:, i].max()
            out.append(r)
        return out

    @cached_property
    def _free_parts(self) -> list[np.ndarray]:
        idx = np.flatnonzero(self.free)
        if not len(idx):
            return []
        # the free samples' links are the set's links between free samples
        labels = connected_components(self.links[idx][:, idx], directed=False)[1]
        return [idx[labels == c] for c in range(int(labels.max()) + 1)]

    def kappa(self) -> np.ndarray:
        """(n,) κ_i (rad): the measure of the union over components of joint i's range."""
        rs = self.ranges()
        out = np.zeros(self.robot.n)
        for i in range(self.robot.n):
            intervals = [(float(r[i, 0]), float(r[i, 1])) for r in rs]
            out[i] = circle_union_length(intervals) if self.robot.wraps[i] else union_length(intervals)
        return out

    def reaches(self, theta: np.ndarray, joints) -> np.ndarray:
        """(S,) bool, the necessary condition at start configurations θ (S, n): for every joint
        in `joints`, some free component's range of that joint holds θ's value (a lock at the
        very start must still meet the goal set)."""
        theta = np.atleast_2d(theta)
        ok = np.ones(len(theta), dtype=bool)
        ranges = [a.range for a in self.arcs]
        for i in joints:
            hit = np.zeros(len(theta), dtype=bool)
            for r in ranges:
                lo, hi = r[i]
                if self.robot.wraps[i]:
                    hit |= np.mod(theta[:, i] - lo, TWO_PI) <= hi - lo
                else:
                    hit |= (theta[:, i] >= lo) & (theta[:, i] <= hi)
            ok &= hit
        return ok

    def post_failure_configurations(self, joint: int, value: float, *, valid=None, reference: np.ndarray | None = None,
                                    limit: int | None = None) -> np.ndarray:
        """Configurations of the set with q[joint] = value exactly (M, n): the post-failure goal
        set of that lock (dimension r − 1), sampled from the free samples within LINK · h of the
        hyperplane, Newton-corrected with the joint locked, kept when on the task (1e-9), inside
        the limits and `valid` (a (K, n) -> (K,) bool check); one per KEEP · h. Representatives
        near `reference` for wrapping joints; the `limit` nearest to it when given."""
        robot = self.robot
        pts = self.samples[self.free]
        if robot.wraps[joint]:
            off = np.abs(np.mod(pts[:, joint] - value + math.pi, TWO_PI) - math.pi)
        else:
            off = np.abs(pts[:, joint] - value)
        seeds = pts[off <= LINK * self.step].copy()
        if not len(seeds):
            return np.zeros((0, robot.n))
        seeds[:, joint] = value
        q, ok, _ = solve_ik_batch(robot, self.target, seeds, locked=np.full(len(seeds), joint), max_iterations=40,
                                  step_norm="max", max_step=self.step)
        q = q[ok]
        q[:, joint] = value
        if reference is not None:
            q = nearest_representative(q, reference, robot.wraps)
            q[:, joint] = value
        lo, hi = robot.limits[:, 0], robot.limits[:, 1]
        keep = ((q >= lo) | robot.wraps).all(axis=1) & ((q <= hi) | robot.wraps).all(axis=1)
        keep &= task_errors_batch(robot, q, self.target) < 1e-9
        q = q[keep]
        if valid is not None and len(q):
            q = q[np.asarray(valid(q), dtype=bool)]
        q = _thin(robot, q, KEEP * self.step)
        if limit is not None and reference is not None and len(q) > limit:
            q = q[np.argsort(np.abs(q - reference).max(axis=1))[:limit]]
        return q


def _links(robot: Robot, q: np.ndarray, distance: float) -> csr_matrix:
    """(N, N) sparse graph joining the samples within `distance` of each other (max-norm, torus)."""
    pairs = close_pairs_of(robot, q, distance)
    return coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(q), len(q))).tocsr()


def _thin(robot: Robot, q: np.ndarray, distance: float) -> np.ndarray:
    """q without the samples closer than `distance` to an earlier one (greedy, in order)."""
    if len(q) < 2:
        return q
    pairs = close_pairs_of(robot, q, distance)
    return q[greedy_keep(np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1]), len(q))]


def sample_self_motion_set(robot: Robot, target: TaskPoint, *, step: float = math.radians(5.0), seeds: int = 64,
                           rng: np.random.Generator | None = None, valid=None,
                           max_samples: int = 60_000) -> SelfMotionSet:
    """The self-motion set of `target` for an arm with r >= 2, sampled at resolution `step` (rad)
    as the module docstring says; `valid` ((N, n) -> (N,) bool) marks the free samples."""
    import time

    if robot.r < 2:
        raise ValueError(f"{robot.name}'s task leaves r = {robot.r}: trace its self-motion manifolds instead")
    t0 = time.perf_counter()
    rng = np.random.default_rng(0) if rng is None else rng
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    found = discover_seeds(robot, target, count=seeds, rng=rng)
    kept = _thin(robot, found, KEEP * step) if len(found) else found
    frontier = kept
    truncated = False
    while len(frontier) and not truncated:
        basis = null_bases(robot, frontier)  # (F, n, r)
        extra = basis @ rng.normal(size=(len(frontier), robot.r, 1))  # one random null direction
        dirs = np.concatenate([basis, -basis, extra], axis=2).transpose(0, 2, 1)  # (F, 2r + 1, n)
        dirs /= np.maximum(np.abs(dirs).max(axis=2, keepdims=True), 1e-300)
        start = np.repeat(frontier, dirs.shape[1], axis=0)
        guess = start + step * dirs.reshape(-1, robot.n)
        grid = SampleGrid(robot, kept, max(PRE_KEEP, KEEP) * step)
        # Steps that land near a kept sample (such as the step back to where a frontier sample
        # came from) or near an earlier step are not corrected: the correction, O(h²), moves a step
        # little, so most of them would be dropped after it; what they would have added lies within
        # about KEEP · h of a sample kept or about to be.
        guess = _thin(robot, guess[~grid.near(guess, PRE_KEEP * step)], PRE_KEEP * step)
        q, ok, _ = solve_ik_batch(robot, target, guess, max_iterations=20, step_norm="max", max_step=step)
        ok &= np.abs(q - guess).max(axis=1) < step
        ok &= ((q >= lo) | robot.wraps).all(axis=1) & ((q <= hi) | robot.wraps).all(axis=1)
        q = q[ok]
        if not len(q):
            break
        q = _thin(robot, q[~grid.near(q, KEEP * step)], KEEP * step)
        if len(kept) + len(q) > max_samples:
            q, truncated = q[: max_samples - len(kept)], True
        kept = np.vstack([kept, q])
        frontier = q
    samples = np.asarray(kept, dtype=float).reshape(-1, robot.n)
    t1 = time.perf_counter()
    links = _links(robot, samples, LINK * step)
    component = connected_components(links, directed=False)[1]
    free = np.ones(len(samples), dtype=bool) if valid is None or not len(samples) else \
        np.asarray(valid(samples), dtype=bool)
    t2 = time.perf_counter()
    return SelfMotionSet(robot=robot, target=target, samples=samples, component=component, free=free, step=step,
                         truncated=truncated, timings={"sample": t1 - t0, "check": t2 - t1}, links=links)
