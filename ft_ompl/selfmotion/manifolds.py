"""Self-motion manifolds of a task point for redundancy r = 1, and their free arcs.

A self-motion manifold M(x) is a connected component of {q : f(q) = x} inside the physical
limits. For r = 1 it is a closed curve (on the torus, for joints without limits) or a curve
that ends on joint limits. It is sampled at a joint-space step h (default 2°).

Two ways to get it:
- `trace_manifolds(..., method="continuation")`: predictor–corrector continuation along the
  null vector of the task Jacobian, for any robot with r = 1 (docs/design.md §4);
- the closed form of the planar 3R (`planar3r_manifolds`), parameterised by the end-link
  angle φ = q1 + q2 + q3 with both elbow branches: the fast path and the test oracle.

Free arcs are maximal runs of collision-free, within-limits samples (`free_arcs`).

Redundancy other than one is rejected with `RedundancyError`: the planner's guarantees are
stated for one-dimensional manifolds.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ft_ompl.angles import TWO_PI, nearest_representative, wrap_to_pi
from ft_ompl.kernels import chain as chain_kernels
from ft_ompl.kernels import entries as kernels
from ft_ompl.robot import planar3r
from ft_ompl.robot.kinematics import TaskPoint, solve_ik_batch
from ft_ompl.robot.model import Robot

__all__ = [
    "SelfMotionManifold",
    "FreeArc",
    "RedundancyError",
    "trace_manifolds",
    "trace_manifold",
    "planar3r_manifolds",
    "free_arcs",
    "discover_seeds",
    "TaskManifolds",
    "task_manifolds",
]

log = logging.getLogger(__name__)

_IK_TOL = 1e-12  # unitless task error of every sample (positions relative to the reach)


class RedundancyError(ValueError):
    """The robot/task pair does not have redundancy one."""


@dataclass(frozen=True, kw_only=True, eq=False)
class SelfMotionManifold:
    """One connected self-motion manifold, sampled.

    samples: (N, n) configurations in radians, continuous (unwrapped), consecutive samples
        about `step` apart in joint space.
    closed: the curve closes on itself: after samples[-1] comes samples[0] + shift.
    shift: (n,) multiples of 2π (wrapping joints only) picked up going once around.
    ends: for open curves, why each end stops ("limit" or "singular"); ("", "") when closed.
    """

    samples: np.ndarray
    closed: bool
    shift: np.ndarray
    step: float
    ends: tuple[str, str] = ("", "")

    def __post_init__(self) -> None:
        self.samples.setflags(write=False)
        self.shift.setflags(write=False)

    @property
    def degenerate(self) -> bool:
        """A single configuration (e.g. a task point on the workspace boundary)."""
        return len(self.samples) == 1

    def closed_samples(self) -> np.ndarray:
        """Samples with the first one repeated (shifted) at the end when the curve is closed."""
        if not self.closed:
            return self.samples
        return np.vstack([self.samples, self.samples[:1] + self.shift])

    @property
    def length(self) -> float:
        """Joint-space length in radians (Euclidean chords, closing chord included)."""
        pts = self.closed_samples()
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())

    def joint_ranges(self) -> np.ndarray:
        """(n, 2) [min, max] of each joint over the (unwrapped) samples."""
        return np.column_stack([self.samples.min(axis=0), self.samples.max(axis=0)])


@dataclass(frozen=True, kw_only=True, eq=False)
class FreeArc:
    """A maximal run of free samples of one manifold, in order, continuous (unwrapped).

    `indices` index the manifold's samples (they may run across the seam of a closed curve);
    `closed` is True when the whole closed manifold is free (then samples[-1] is followed by
    samples[0] + manifold.shift).
    """

    manifold: SelfMotionManifold
    indices: np.ndarray
    samples: np.ndarray
    closed: bool = False

    @property
    def length(self) -> float:
        pts = self.samples if not self.closed else np.vstack([self.samples, self.samples[:1] + self.manifold.shift])
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0


def _check_redundancy(robot: Robot) -> None:
    if robot.r != 1:
        raise RedundancyError(
            f"{robot.name} has redundancy r = {robot.r} for its {robot.task.value} task; self-motion "
            "manifolds (and the failure-tolerance guarantees built on them) are supported for r = 1 only"
        )


# --- predictor–corrector continuation ------------------------------------------------------------


class _Tracer:
    """Continuation along the manifolds of one target (compiled kernels in `chain_kernels`)."""

    def __init__(self, robot: Robot, target: TaskPoint, step: float, max_samples: int = 20000) -> None:
        self.robot = robot
        self.step = float(step)
        self.max_samples = max_samples
        data = robot.kernel_data
        self.wraps, self.lo, self.hi = data.wraps, data.lo, data.hi
        self.args = data.chain + target.kernel_target(robot.tool_axis)
        self._buffer = np.empty((max_samples, robot.n))

    def tangent(self, q: np.ndarray) -> np.ndarray | None:
        t, ok = kernels.initial_tangent(np.ascontiguousarray(q, dtype=float), *self.args)
        return t if ok else None

    def run(self, q0: np.ndarray, t0: np.ndarray) -> tuple[np.ndarray, str]:
        count, reason = kernels.trace_run(
            np.ascontiguousarray(q0, dtype=float), t0, self.step, self.max_samples, self.wraps, self.lo, self.hi,
            *self.args, self._buffer)
        if reason == chain_kernels.REASON_MAX:
            log.warning("self-motion tracing stopped after %d samples without closing", self.max_samples)
        return self._buffer[:count].copy(), _REASONS[reason]

    def limit_crossing(self, q_in: np.ndarray, q_out: np.ndarray) -> np.ndarray:
        return kernels.limit_crossing(np.ascontiguousarray(q_in, dtype=float),
                                      np.ascontiguousarray(q_out, dtype=float), self.lo, self.hi, *self.args)


_REASONS = {chain_kernels.REASON_CLOSED: "closed", chain_kernels.REASON_LIMIT: "limit",
            chain_kernels.REASON_SINGULAR: "singular", chain_kernels.REASON_MAX: "singular"}


def _point(q0: np.ndarray, step: float) -> SelfMotionManifold:
    return SelfMotionManifold(samples=q0[None].copy(), closed=False, shift=np.zeros(len(q0)), step=step,
                              ends=("singular", "singular"))


def trace_manifold(robot: Robot, target: TaskPoint, q0: np.ndarray, *, step: float,
                   max_samples: int = 20000, tracer: _Tracer | None = None) -> SelfMotionManifold:
    """Trace the manifold through q0 (which must satisfy f(q0) = target) by continuation:
    forward along the oriented null vector until the curve closes, and if it does not close,
    backward too, joining the two runs."""
    tracer = tracer or _Tracer(robot, target, step, max_samples)
    wraps = tracer.wraps
    t0 = tracer.tangent(q0)
    if t0 is None:
        return _point(q0, step)
    forward, reason = tracer.run(q0, t0)
    if reason == "closed":
        pts = forward
        ref = nearest_representative(pts[0], pts[-1], wraps)
        # The closing gap must be a proper step too: drop a last sample that crowds the first.
        if len(pts) > 3 and np.linalg.norm(ref - pts[-1]) < 0.5 * step:
            pts = pts[:-1]
        shift = np.where(wraps, np.round((ref - pts[0]) / TWO_PI) * TWO_PI, 0.0)
        return SelfMotionManifold(samples=pts, closed=True, shift=shift, step=step)
    backward, back_reason = tracer.run(q0, -t0)
    if len(forward) == 1 and len(backward) == 1:
        return _point(q0, step)
    pts = np.vstack([backward[::-1][:-1], forward])
    return SelfMotionManifold(samples=pts, closed=False, shift=np.zeros(len(q0)), step=step,
                              ends=(back_reason, reason))


def _in_limits_representative(robot: Robot, q: np.ndarray) -> np.ndarray | None:
    """q with wrapping joints in [-π, π) and limited joints shifted by 2πk into their limits
    (None if a limited joint has no representative inside)."""
    out = np.where(robot.wraps, wrap_to_pi(q), q)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    lim = ~robot.wraps
    k = np.ceil((lo - out) / TWO_PI)
    shifted = out + k * TWO_PI
    ok = shifted <= hi + 1e-12
    if not ok[lim].all():
        return None
    return np.where(lim, shifted, out)


def discover_seeds(robot: Robot, target: TaskPoint, *, count: int, rng: np.random.Generator) -> np.ndarray:
    """IK solutions of `target` from `count` random seeds, inside the limits (M, n)."""
    lo = np.where(robot.wraps, -np.pi, robot.limits[:, 0])
    hi = np.where(robot.wraps, np.pi, robot.limits[:, 1])
    seeds = rng.uniform(lo, hi, (count, robot.n))
    if np.isfinite(robot.limits).any():
        # Half the seeds clipped into the limits as they go, so small pieces inside them are found.
        half = count // 2
        q1, ok1, _ = solve_ik_batch(robot, target, seeds[:half], clamp_to_limits=True)
        q2, ok2, _ = solve_ik_batch(robot, target, seeds[half:])
        q, ok = np.vstack([q1, q2]), np.concatenate([ok1, ok2])
    else:
        q, ok, _ = solve_ik_batch(robot, target, seeds)
    out = []
    for x in q[ok]:
        rep = _in_limits_representative(robot, x)
        if rep is not None:
            out.append(rep)
    return np.array(out).reshape(-1, robot.n)


def _on_manifold(manifold: SelfMotionManifold, q: np.ndarray, wraps: np.ndarray) -> np.ndarray:
    """(K,) bool: which configurations q (K, n) lie on the traced curve, i.e. within half a step
    of its polyline on the torus."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
    return kernels.near_polyline(q, np.ascontiguousarray(manifold.closed_samples()),
                                 np.ascontiguousarray(wraps), 0.5 * manifold.step)


def trace_manifolds(
    robot: Robot,
    target: TaskPoint,
    *,
    step: float = math.radians(2.0),
    seeds: int = 64,
    rng: np.random.Generator | None = None,
    method: str = "auto",
) -> list[SelfMotionManifold]:
    """Every self-motion manifold of `target` (within the physical limits), sampled at `step` rad.

    method: "continuation" (any r = 1 robot), "closed_form" (planar 3R only) or "auto" (the
    closed form when it applies). Manifolds are discovered from `seeds` random IK seeds; a seed
    on an already traced curve adds nothing. Returns [] when the point is unreachable.
    """
    _check_redundancy(robot)
    if method not in ("auto", "continuation", "closed_form"):
        raise ValueError(f"unknown method {method!r}")
    planar3 = robot.is_planar and robot.link_lengths is not None and robot.n == 3
    if method == "closed_form" and not planar3:
        raise ValueError("the closed form is for planar 3R arms")
    if method == "closed_form" or (method == "auto" and planar3):
        return planar3r_manifolds(robot, target, step=step)
    rng = np.random.default_rng(0) if rng is None else rng
    tracer = _Tracer(robot, target, step)
    found: list[SelfMotionManifold] = []
    pending = discover_seeds(robot, target, count=seeds, rng=rng)
    while len(pending):
        manifold = trace_manifold(robot, target, pending[0], step=step, tracer=tracer)
        found.append(manifold)
        pending = pending[1:][~_on_manifold(manifold, pending[1:], robot.wraps)]
    return found


# --- the planar 3R closed form ------------------------------------------------------------------


def _resample(links, x, branches: list[tuple[np.ndarray, float]], step: float, closed: bool) -> np.ndarray:
    """Samples at equal joint-space arc length ~ step along the concatenated (φ, branch) pieces
    (`planar3r.resample`)."""
    phi = np.concatenate([p for p, _ in branches])
    elbow = np.concatenate([np.full(len(p), float(e)) for p, e in branches])
    return planar3r.resample(links, x, phi, elbow, step, closed)


def planar3r_manifolds(robot: Robot, target: TaskPoint, *, step: float = math.radians(2.0),
                       dense: int = 192) -> list[SelfMotionManifold]:
    """Self-motion manifolds of a planar 3R in closed form, sampled at about `step` rad.

    For each interval of admissible φ the two elbow branches meet at its ends (elbow straight
    or folded) and form one closed curve; when every φ is admissible each branch is a closed
    curve of its own. Physical limits cut the curves into open pieces ending on the limits.
    """
    _check_redundancy(robot)
    links = tuple(robot.link_lengths)  # type: ignore[arg-type]
    x = np.asarray(target.position, dtype=float)
    if planar3r.wrist_through_base(links, x):
        # Equal first links and |x| = l3: the wrist passes through the base, where q1 is free
        # and the closed form's parameterisation breaks down; continuation handles it.
        log.info("planar 3R closed form is degenerate at %s; using continuation", x)
        return trace_manifolds(robot, target, step=step, method="continuation")
    intervals = planar3r.phi_intervals(links, x)
    wraps = robot.wraps
    curves: list[SelfMotionManifold] = []
    if intervals is None:
        phi = np.linspace(0.0, TWO_PI, dense, endpoint=False)
        for elbow in (1.0, -1.0):
            pts = _resample(links, x, [(np.append(phi, TWO_PI), elbow)], step, closed=True)
            curves.append(_closed(pts, links, x, wraps, step, phi_end=TWO_PI, elbow=elbow))
    else:
        for a, b in intervals:
            if b - a < 1e-12:
                q = planar3r.configurations(links, x, np.array([a]), 1.0)
                curves.append(SelfMotionManifold(samples=q, closed=False, shift=np.zeros(3), step=step,
                                                 ends=("singular", "singular")))
                continue
            # Cluster the dense φ grid at the interval ends, where dq/dφ is unbounded.
            u = 0.5 * (1 - np.cos(np.linspace(0.0, np.pi, dense)))
            phi = a + (b - a) * u
            pts = _resample(links, x, [(phi, 1.0), (phi[::-1], -1.0)], step, closed=True)
            curves.append(_closed(pts, links, x, wraps, step))
    if np.isfinite(robot.limits).any():
        curves = [piece for c in curves for piece in _cut_at_limits(robot, c, target)]
    return curves


def _closed(pts: np.ndarray, links, x, wraps, step, phi_end=None, elbow=None) -> SelfMotionManifold:
    """A closed curve from its samples: the shift is what the last sample's successor adds."""
    if phi_end is not None:
        end = planar3r.configurations(links, x, np.array([phi_end]), elbow)[0]
        end = nearest_representative(end, pts[-1], np.ones(3, dtype=bool))
        shift = np.round((end - pts[0]) / TWO_PI) * TWO_PI
    else:
        shift = np.round((nearest_representative(pts[0], pts[-1], np.ones(3, dtype=bool)) - pts[0]) / TWO_PI) * TWO_PI
    return SelfMotionManifold(samples=pts, closed=True, shift=shift, step=step)


def _cut_at_limits(robot: Robot, curve: SelfMotionManifold, target: TaskPoint) -> list[SelfMotionManifold]:
    """Pieces of a curve inside the physical limits, with exact end points on the limits.

    Limited joints are moved by multiples of 2π into their limits where a representative exists
    (joint ranges narrower than 2π have at most one)."""
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    lim = ~robot.wraps
    pts = curve.samples
    shift_k = np.where(lim, np.ceil((lo - pts) / TWO_PI), 0.0)
    reps = pts + shift_k * TWO_PI
    inside = ((reps <= hi) | ~lim).all(axis=1)
    if inside.all() and (not curve.closed or np.ptp(shift_k, axis=0).max() == 0):
        return [SelfMotionManifold(samples=reps, closed=curve.closed, shift=curve.shift, step=curve.step, ends=curve.ends)]
    if curve.closed:
        # Rotate so the sequence starts outside: no run crosses the seam.
        # The sequence also ends with its (outside) first sample, so every run has two exits.
        start = int(np.argmin(inside))
        pts = np.vstack([pts[start:], pts[: start + 1] + curve.shift])
        shift_k = np.where(lim, np.ceil((lo - pts) / TWO_PI), 0.0)
        reps = pts + shift_k * TWO_PI
        inside = ((reps <= hi) | ~lim).all(axis=1)
    tracer = _Tracer(robot, target, curve.step, max_samples=2)
    pieces = []
    k = 0
    while k < len(pts):
        if not inside[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(pts) and inside[j + 1]:
            j += 1
        offset = reps[k] - pts[k]  # one representative for the whole run
        run = [pts[i] + offset for i in range(k, j + 1)]
        if k > 0:
            run.insert(0, _limit_point(tracer, pts[k] + offset, pts[k - 1] + offset))
        if j + 1 < len(pts):
            run.append(_limit_point(tracer, pts[j] + offset, pts[j + 1] + offset))
        pieces.append(SelfMotionManifold(samples=np.array(run), closed=False, shift=np.zeros(robot.n),
                                         step=curve.step, ends=("limit", "limit")))
        k = j + 1
    return pieces


def _limit_point(tracer: _Tracer, q_in: np.ndarray, q_out: np.ndarray) -> np.ndarray:
    """The manifold point on the limit between q_in (inside) and q_out (outside)."""
    return tracer.limit_crossing(q_in, q_out)


# --- free arcs ----------------------------------------------------------------------------------------


def free_arcs(manifold: SelfMotionManifold, free: np.ndarray) -> list[FreeArc]:
    """Maximal runs of free samples (`free`: (N,) bool, e.g. collision free and within limits).

    Runs are joined across the seam of a closed curve; a wholly free closed curve is one closed arc.
    """
    free = np.asarray(free, dtype=bool)
    count = len(free)
    if count == 0 or not free.any():
        return []
    samples = manifold.samples
    if free.all():
        return [FreeArc(manifold=manifold, indices=np.arange(count), samples=samples, closed=manifold.closed)]
    start = 0
    if manifold.closed:
        start = int(np.argmin(free))  # begin at a blocked sample so no run crosses the seam
    order = np.r_[start:count, 0:start]
    arcs = []
    k = 0
    while k < count:
        if not free[order[k]]:
            k += 1
            continue
        j = k
        while j + 1 < count and free[order[j + 1]]:
            j += 1
        idx = order[k : j + 1]
        pts = samples[idx].copy()
        # Indices wrapped past the seam continue the curve: add the shift.
        wrapped = np.arange(k, j + 1) + start >= count
        pts[wrapped] += manifold.shift
        arcs.append(FreeArc(manifold=manifold, indices=idx, samples=pts))
        k = j + 1
    return arcs


# --- a task point's manifolds with their free arcs -------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class TaskManifolds:
    """Manifolds of one task point, their per-sample free flags and free arcs, and timings (s)."""

    target: TaskPoint
    manifolds: list[SelfMotionManifold]
    free: list[np.ndarray]
    arcs: list[FreeArc]
    trace_time: float
    check_time: float

    @property
    def length(self) -> float:
        """Total joint-space length of the manifolds (rad)."""
        return float(sum(m.length for m in self.manifolds))

    @property
    def reachable(self) -> bool:
        return bool(self.manifolds)

    @property
    def free_fraction(self) -> float:
        """Share of samples that are free (0 when there is no sample)."""
        total = sum(len(f) for f in self.free)
        return float(sum(int(f.sum()) for f in self.free) / total) if total else 0.0


def task_manifolds(robot: Robot, target: TaskPoint, is_valid, *, step: float, seeds: int = 64,
                   rng: np.random.Generator | None = None, method: str = "auto") -> TaskManifolds:
    """Trace every manifold of `target` and split it into free arcs.

    `is_valid` maps configurations (N, n) to (N,) bool (collision free and within limits)."""
    import time

    t0 = time.perf_counter()
    manifolds = trace_manifolds(robot, target, step=step, seeds=seeds, rng=rng, method=method)
    t1 = time.perf_counter()
    free = [np.asarray(is_valid(m.samples), dtype=bool) for m in manifolds]
    arcs = [arc for m, f in zip(manifolds, free) for arc in free_arcs(m, f)]
    t2 = time.perf_counter()
    return TaskManifolds(target=target, manifolds=manifolds, free=free, arcs=arcs,
                         trace_time=t1 - t0, check_time=t2 - t1)
