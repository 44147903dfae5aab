"""The certified recoverability map of a planar 3R (DESIGN.md section 14).

`RecoverabilityMap.build` classifies every closed box of side ≤ h of the joint space in two
modes:

- *conservative*: the box is free (every configuration in it is collision free), and for every
  failure-prone joint i the box belongs to a component of the free boxes of its slab (the boxes
  sharing its range [a, b] of q_i) that holds a goal configuration with q_i = c for *every* lock
  value c in [a, b]. Every configuration of a conservative FT box is failure tolerant: after a
  lock of joint i at c the arm can reach the goal inside the slice q_i = c (the union of the
  component's boxes at q_i = c is connected, since closed boxes that touch share a point).
- *optimistic*: the box is not provably blocked, and for every failure-prone joint its slab
  component (of not provably blocked boxes) meets a box that a goal configuration of the slab
  could lie in. A box that is not optimistic FT holds no failure-tolerant configuration.

Conservative ⊆ optimistic, box by box. Arrays are uint8 (1 byte a box: 4.7·10⁷ boxes at 1°,
about 190 MB for the four arrays).

Goal configurations come from the closed-form goal manifold sampled at h/8 (each polyline
segment clipped to the slabs it crosses); the conservative coverage test uses segments whose
both ends lie in the component, the optimistic one every box within `goal_tol` grid units of a
segment.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ft_ompl.collision import Sphere
from ft_ompl.kinematics import TaskPoint
from ft_ompl.recoverability import kernels
from ft_ompl.recoverability.boxes import GridSpec, grid_spec
from ft_ompl.robot import Robot
from ft_ompl.selfmotion import SelfMotionManifold, planar3r_manifolds

__all__ = ["MapOptions", "RecoverabilityMap", "check_supported"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class MapOptions:
    """Resolution of the map. h: box side (rad, default 1°); manifold_step: sampling step of the
    start and goal manifolds as a fraction of h; goal_tol: how far (grid units) around a goal or
    start polyline the optimistic mode looks for boxes the curve could pass through."""

    h: float = math.radians(1.0)
    manifold_step: float = 1.0 / 8.0
    goal_tol: float = 0.1


def check_supported(robot: Robot, obstacles) -> None:
    """The grid is for planar 3R arms among disks; raise ValueError otherwise."""
    if not (robot.is_planar and robot.link_lengths is not None and robot.n == 3):
        raise ValueError(f"the recoverability grid is for planar 3R arms, not {robot.name}")
    for o in obstacles:
        if not isinstance(o, Sphere):
            raise ValueError(f"the recoverability grid handles disk obstacles only, not {type(o).__name__}")


def _segments(manifolds: list[SelfMotionManifold]) -> tuple[np.ndarray, np.ndarray]:
    p0, p1 = [], []
    for m in manifolds:
        pts = m.closed_samples()
        if len(pts) == 1:
            pts = np.vstack([pts, pts])
        p0.append(pts[:-1])
        p1.append(pts[1:])
    if not p0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.ascontiguousarray(np.vstack(p0)), np.ascontiguousarray(np.vstack(p1))


def _slab_cover(p0: np.ndarray, p1: np.ndarray, joint: int, spec: GridSpec) -> int:
    """Number of slabs of `joint` that goal-manifold sample points fall in (a cheap estimate)."""
    if not len(p0):
        return 0
    return len(np.unique(spec.box_of(p0)[:, joint]))


@dataclass(eq=False)
class RecoverabilityMap:
    """Free and FT bits of every box, both modes (see the module doc).

    free_cons, free_opt, ft_cons, ft_opt: uint8 arrays of `spec.shape`. start_manifolds and
    goal_manifolds are the closed-form manifolds sampled at h·manifold_step."""

    robot: Robot
    obstacles: tuple
    start: TaskPoint
    goal: TaskPoint
    options: MapOptions
    spec: GridSpec
    free_cons: np.ndarray
    free_opt: np.ndarray
    ft_cons: np.ndarray
    ft_opt: np.ndarray
    start_manifolds: list[SelfMotionManifold]
    goal_manifolds: list[SelfMotionManifold]
    timings_ms: dict = field(default_factory=dict)

    @classmethod
    def build(cls, robot: Robot, obstacles, start: TaskPoint, goal: TaskPoint,
              options: MapOptions = MapOptions()) -> RecoverabilityMap:
        """Classify every box (free tests, then recoverability per failure-prone joint)."""
        check_supported(robot, obstacles)
        t0 = time.perf_counter()
        spec = grid_spec(robot, options.h)
        links = np.array(robot.link_lengths, dtype=float)
        radius = max((c.radius for c in robot.capsules), default=0.0)
        centers = np.array([o.center for o in obstacles], dtype=float).reshape(-1, 2)
        radii = np.array([o.radius for o in obstacles], dtype=float)
        free_cons = np.empty(spec.shape, np.uint8)
        free_opt = np.empty(spec.shape, np.uint8)
        kernels.classify_free(spec.origin, spec.step, spec.count, spec.wraps, links, float(radius),
                              np.ascontiguousarray(centers[:, 0]), np.ascontiguousarray(centers[:, 1]),
                              radii, free_cons, free_opt)
        t1 = time.perf_counter()
        step = options.h * options.manifold_step
        ms = planar3r_manifolds(robot, start, step=step)
        mg = planar3r_manifolds(robot, goal, step=step)
        t2 = time.perf_counter()
        ft_cons = free_cons.copy()
        ft_opt = free_opt.copy()
        p0, p1 = _segments(mg)
        # The joint whose goal-manifold lock values cover the fewest slabs first: it clears the
        # most boxes, and later joints skip slabs left without FT boxes.
        order = sorted(robot.failure_prone, key=lambda j: _slab_cover(p0, p1, j, spec))
        for joint in order:
            segs = kernels.goal_segments(p0, p1, joint, spec.origin, spec.step, spec.count, spec.wraps)
            kernels.apply_recoverability(free_cons, ft_cons, joint, spec.count, spec.wraps, segs, True, 0.0)
            kernels.apply_recoverability(free_opt, ft_opt, joint, spec.count, spec.wraps, segs, False,
                                         options.goal_tol)
        t3 = time.perf_counter()
        timings = {"free_tests": 1e3 * (t1 - t0), "manifolds": 1e3 * (t2 - t1), "recoverability": 1e3 * (t3 - t2)}
        return cls(robot=robot, obstacles=tuple(obstacles), start=start, goal=goal, options=options, spec=spec,
                   free_cons=free_cons, free_opt=free_opt, ft_cons=ft_cons, ft_opt=ft_opt,
                   start_manifolds=ms, goal_manifolds=mg, timings_ms=timings)

    # --- queries ----------------------------------------------------------------------------
    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.free_cons, self.free_opt, self.ft_cons, self.ft_opt))

    def boxes_containing(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """(K, 3) every box whose closed set contains configuration q (within tol grid units)."""
        u = self.spec.to_grid(q)
        axes = []
        for k in range(3):
            r = math.floor(u[k] + 0.5)
            cand = [r - 1, r] if abs(u[k] - r) <= tol else [math.floor(u[k])]
            n = int(self.spec.count[k])
            if self.spec.wraps[k]:
                cand = [c % n for c in cand]
            else:
                cand = [c for c in cand if 0 <= c < n] or ([n - 1] if abs(u[k] - n) <= tol else [])
            axes.append(cand)
        return np.array([(a, b, c) for a in axes[0] for b in axes[1] for c in axes[2]], dtype=np.int64).reshape(-1, 3)

    def is_ft(self, q: np.ndarray, *, conservative: bool = True) -> np.ndarray:
        """(N,) bool: the (floor) box of each configuration (N, 3) is FT in the given mode."""
        q = np.atleast_2d(q)
        idx = self.spec.box_of(q)
        inside = (idx >= 0).all(axis=1)
        arr = self.ft_cons if conservative else self.ft_opt
        out = np.zeros(len(q), dtype=bool)
        out[inside] = arr[idx[inside, 0], idx[inside, 1], idx[inside, 2]] != 0
        return out

    def is_free_box(self, q: np.ndarray, *, conservative: bool = True) -> np.ndarray:
        """(N,) bool: the (floor) box of each configuration is free in the given mode."""
        q = np.atleast_2d(q)
        idx = self.spec.box_of(q)
        inside = (idx >= 0).all(axis=1)
        arr = self.free_cons if conservative else self.free_opt
        out = np.zeros(len(q), dtype=bool)
        out[inside] = arr[idx[inside, 0], idx[inside, 1], idx[inside, 2]] != 0
        return out

    def segment_ok(self, a: np.ndarray, b: np.ndarray, *, conservative: bool = True) -> bool:
        """Every closed box the straight joint-space segment a → b (rad) meets is FT."""
        arr = self.ft_cons if conservative else self.ft_opt
        return bool(kernels.segment_ok(arr, self.spec.count, self.spec.wraps, self.spec.to_grid(a),
                                       self.spec.to_grid(b), -1, -1))

    def manifold_boxes(self, which: str, *, conservative: bool) -> tuple[np.ndarray, np.ndarray]:
        """Boxes (flat indices) of the start or goal manifold that are FT in the mode, and one
        manifold sample in each (conservative) — for optimistic mode every box within goal_tol
        grid units of a sample, so a curve passing a box corner between samples is not missed."""
        manifolds = self.start_manifolds if which == "start" else self.goal_manifolds
        if not manifolds:
            return np.zeros(0, np.int64), np.zeros((0, 3))
        q = np.vstack([m.samples for m in manifolds])
        if conservative:
            idx = self.spec.box_of(q)
            ok = (idx >= 0).all(axis=1)
            idx, q = idx[ok], q[ok]
            keep = self.ft_cons[idx[:, 0], idx[:, 1], idx[:, 2]] != 0
            flat, first = np.unique(self.spec.flat(idx[keep]), return_index=True)
            return flat, q[keep][first]
        tol = self.options.goal_tol * self.spec.step
        flats = []
        for offset in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T:
            idx = self.spec.box_of(q + offset * tol)
            ok = (idx >= 0).all(axis=1)
            flats.append(self.spec.flat(idx[ok]))
        flat = np.unique(np.concatenate(flats))
        idx = self.spec.unflat(flat)
        keep = self.ft_opt[idx[:, 0], idx[:, 1], idx[:, 2]] != 0
        return flat[keep], np.zeros((0, 3))

    def counts(self) -> dict:
        """Numbers of free and FT boxes in both modes."""
        return {"boxes": self.spec.size,
                "free_conservative": int(np.count_nonzero(self.free_cons)),
                "free_optimistic": int(np.count_nonzero(self.free_opt)),
                "ft_conservative": int(np.count_nonzero(self.ft_cons)),
                "ft_optimistic": int(np.count_nonzero(self.ft_opt))}
