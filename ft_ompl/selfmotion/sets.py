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

Every neighbour query goes through `SampleTree`, which cuts a wrapping joint open where the
samples leave it a wide enough gap (a plain KD-tree is half the cost of a periodic one).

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
from scipy.spatial import cKDTree

from ft_ompl.angles import TWO_PI, circle_union_length, nearest_representative, union_length
from ft_ompl.kernels.entries import greedy_keep
from ft_ompl.robot.kinematics import TaskPoint, jacobians_batch, solve_ik_batch, task_errors_batch
from ft_ompl.robot.model import Robot, TaskKind
from ft_ompl.selfmotion.manifolds import discover_seeds

__all__ = ["SelfMotionSet", "SetComponent", "SampleTree", "sample_self_motion_set", "circular_range", "LINK",
           "SET_STEP"]

SET_STEP = math.radians(8.0)  # the resolution planners sample a set at

LINK = 2.5  # samples closer than LINK · h (max-norm) belong to one component
KEEP = 0.5  # a corrected step is new when farther than KEEP · h from every kept sample
PRE_KEEP = 0.5  # a step is not corrected when it lands within PRE_KEEP · h of a kept sample or an earlier step
BOX = 1e4  # the "period" of a coordinate that does not wrap, for the KD-tree


class SampleTree:
    """A KD-tree of joint-space samples under the max-norm on the torus of the wrapping joints.

    scipy's periodic KD-tree costs about twice its plain one, and the sets of an arm without
    joint limits are large (30,000 samples for the PA-10). So a wrapping joint is cut open where
    its samples leave a gap wider than `gap` (rad), in the gap's middle. Two values whose short
    arc crosses the cut are then farther apart than `gap` if both are samples, and farther than
    `gap` / 2 if one is; every shorter distance is the same on the line as on the circle. So the
    tree is exact for distances between samples below `gap`, and from any point below `gap` / 2.
    Joints without such a gap stay periodic; joints that do not wrap are shifted into [0, BOX)."""

    def __init__(self, robot: Robot, q: np.ndarray, gap: float = math.inf) -> None:
        q = np.asarray(q, dtype=float).reshape(-1, robot.n)
        self.circle = robot.wraps
        self.periodic = robot.wraps.copy()
        self.cut = np.where(robot.wraps, 0.0, -0.5 * BOX)
        if len(q) and 0.0 < gap and 5.0 * gap < TWO_PI:
            # Bins of about gap / 4 (a histogram, not a sort: the sampler rebuilds its tree every
            # expansion round): a run of 5 empty bins is wider than gap, and its middle is farther
            # than gap / 2 from every sample.
            bins = math.floor(TWO_PI / (0.25 * gap))
            width = TWO_PI / bins
            for i in np.flatnonzero(robot.wraps):
                at = np.minimum((np.mod(q[:, i], TWO_PI) / width).astype(np.int64), bins - 1)
                run = _longest_empty_run(np.bincount(at, minlength=bins) > 0)
                if run is not None and run[1] >= 5:
                    self.periodic[i], self.cut[i] = False, (run[0] + 0.5 * run[1]) * width
        self.tree = cKDTree(self.embed(q), boxsize=np.where(self.periodic, TWO_PI, BOX))

    def embed(self, q: np.ndarray) -> np.ndarray:
        """The tree's coordinates of q (N, n): a wrapping joint modulo 2π from its cut (0 where it
        stays periodic), a joint that does not wrap shifted into [0, BOX)."""
        out = np.where(self.circle, np.mod(q - self.cut, TWO_PI), q - self.cut)
        return np.minimum(out, np.where(self.circle, np.nextafter(TWO_PI, 0), BOX))

    def pairs(self, distance: float) -> np.ndarray:
        """(P, 2) int64 index pairs i < j of samples within `distance` (<= gap) of each other."""
        return self.tree.query_pairs(distance, p=np.inf, output_type="ndarray").astype(np.int64)

    def near(self, q: np.ndarray, distance: float) -> np.ndarray:
        """(N,) bool: which of q lie within `distance` (<= gap / 2) of a sample."""
        d, _ = self.tree.query(self.embed(q), k=1, p=np.inf, distance_upper_bound=distance)
        return np.isfinite(d)

    def nearest(self, q: np.ndarray) -> np.ndarray:
        """(N,) the distance from each q to its nearest sample (exact below gap / 2)."""
        return self.tree.query(self.embed(q), k=1, p=np.inf)[0]


def _longest_empty_run(filled: np.ndarray) -> tuple[int, int] | None:
    """(first bin, length) of the longest circular run of False in `filled`, None if all False."""
    if not filled.any():
        return None
    k = int(np.argmax(filled))
    ring = np.concatenate([filled[k:], filled[:k], [True]])  # starts and ends on a filled bin
    edges = np.flatnonzero(ring)
    lengths = np.diff(edges) - 1
    j = int(np.argmax(lengths))
    return (k + int(edges[j]) + 1) % len(filled), int(lengths[j])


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
    """(N, n, r) orthonormal bases of the task Jacobians' null spaces (the last r right singular
    vectors)."""
    jac = task_jacobians(robot, q)
    _, _, vt = np.linalg.svd(jac, full_matrices=True)
    return vt[:, robot.m:, :].transpose(0, 2, 1)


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
    pairs = SampleTree(robot, q, distance).pairs(distance) if len(q) else np.zeros((0, 2), dtype=np.int64)
    return coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(q), len(q))).tocsr()


def _thin(robot: Robot, q: np.ndarray, distance: float) -> np.ndarray:
    """q without the samples closer than `distance` to an earlier one (greedy, in order)."""
    if len(q) < 2:
        return q
    pairs = SampleTree(robot, q, distance).pairs(distance)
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
        tree = SampleTree(robot, kept, 2.0 * max(PRE_KEEP, KEEP) * step)
        # Steps that land near a kept sample (such as the step back to where a frontier sample
        # came from) or near an earlier step are not corrected: the correction, O(h²), moves a step
        # little, so most of them would be dropped after it; what they would have added lies within
        # about KEEP · h of a sample kept or about to be.
        guess = _thin(robot, guess[~tree.near(guess, PRE_KEEP * step)], PRE_KEEP * step)
        q, ok, _ = solve_ik_batch(robot, target, guess, max_iterations=20, step_norm="max", max_step=step)
        ok &= np.abs(q - guess).max(axis=1) < step
        ok &= ((q >= lo) | robot.wraps).all(axis=1) & ((q <= hi) | robot.wraps).all(axis=1)
        q = q[ok]
        if not len(q):
            break
        q = _thin(robot, q[~tree.near(q, KEEP * step)], KEEP * step)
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
