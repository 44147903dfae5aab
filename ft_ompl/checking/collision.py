"""Obstacles and collision checking of link capsules, batched over configurations.

`CollisionChecker` answers `is_free` / `clearance` for one configuration, `is_free_batch` /
`clearance_batch` for an (N, n) array and `paths_free` for (P, U, n) paths. Spheres (disks for
planar arms), oriented boxes and capsule obstacles, and self-collision between non-adjacent
links, are computed analytically by compiled kernels (`ft_ompl.kernels.collision`, early exit at
the first contact). With backend="numpy" spheres and capsules go through numpy over
configurations × links × obstacles at once and boxes through python-fcl (the readable
reference). `FclCollisionChecker` does everything through python-fcl and is the independent
cross-check. Penetration depths: exact for spheres and capsules; a capsule intersecting a box
reports -radius (the kernel) or fcl's EPA estimate (numpy backend).

Clearance is the smallest signed distance between the robot's capsules and the obstacles (and
between non-adjacent capsules): positive when free, negative when penetrating. A configuration
is free when its clearance is > 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Iterable, Sequence, Union

import fcl
import numpy as np

from ft_ompl.kernels import collision as collision_kernels
from ft_ompl.kernels import entries as kernels
from ft_ompl.robot.geometry import segment_point_distance, segment_segment_distance
from ft_ompl.robot.kinematics import capsule_segments_batch
from ft_ompl.robot.model import Robot

__all__ = [
    "Sphere",
    "Box",
    "CapsuleObstacle",
    "Obstacle",
    "CollisionChecker",
    "FclCollisionChecker",
    "obstacle_from_json",
]

_CHUNK = 256  # configurations per numpy batch; larger temporaries get slower (OMPL2_NOTES §3)


@dataclass(frozen=True, kw_only=True)
class Sphere:
    """A sphere (a disk for planar arms). `center` has the workspace dimension (2 or 3)."""

    center: tuple[float, ...]
    radius: float

    def to_json(self) -> dict:
        return {"type": "sphere", "center": list(self.center), "radius": self.radius}


@dataclass(frozen=True, kw_only=True)
class Box:
    """An oriented box: `size` is the full edge lengths, `rotation` a 3x3 row-major matrix
    (for planar arms: a 2-D rectangle, rotated by the yaw of `rotation`)."""

    center: tuple[float, ...]
    size: tuple[float, ...]
    rotation: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    def to_json(self) -> dict:
        return {"type": "box", "center": list(self.center), "size": list(self.size),
                "rotation": [list(r) for r in self.rotation]}


@dataclass(frozen=True, kw_only=True)
class CapsuleObstacle:
    """A capsule obstacle: the segment [p0, p1] swept by a ball of `radius`."""

    p0: tuple[float, ...]
    p1: tuple[float, ...]
    radius: float

    def to_json(self) -> dict:
        return {"type": "capsule", "p0": list(self.p0), "p1": list(self.p1), "radius": self.radius}


Obstacle = Union[Sphere, Box, CapsuleObstacle]


def obstacle_from_json(d: dict) -> Obstacle:
    """Inverse of the obstacles' `to_json`."""
    kind = d["type"]
    if kind == "sphere":
        return Sphere(center=tuple(d["center"]), radius=float(d["radius"]))
    if kind == "box":
        return Box(center=tuple(d["center"]), size=tuple(d["size"]), rotation=tuple(tuple(r) for r in d["rotation"]))
    if kind == "capsule":
        return CapsuleObstacle(p0=tuple(d["p0"]), p1=tuple(d["p1"]), radius=float(d["radius"]))
    raise ValueError(f"unknown obstacle type {kind!r}")


def _box_arrays(boxes: list, d: int) -> tuple[np.ndarray | None, ...]:
    """Centres (B, d), world-from-box rotations (B, d, d), half extents (B, d) and bounding
    radii (B,) of boxes, for the kernels (planar boxes: the x-y block of the rotation). Without
    boxes all four are None: the kernels then prune their box code before compiling it (about
    1.5 s of a cold cache's compiling for the box distance alone)."""
    if not boxes:
        return (None, None, None, None)
    centers = np.array([b.center for b in boxes], dtype=float).reshape(-1, d)
    rots = np.array([np.array(b.rotation, dtype=float)[:d, :d] for b in boxes]).reshape(-1, d, d)
    half = 0.5 * np.array([b.size[:d] for b in boxes], dtype=float).reshape(-1, d)
    return (np.ascontiguousarray(centers), np.ascontiguousarray(rots), np.ascontiguousarray(half),
            np.ascontiguousarray(np.linalg.norm(half, axis=1)))


def _kernel_states(q: np.ndarray) -> np.ndarray:
    """q as the kernels take configurations: (N, n) float64, C-contiguous and writable. numba
    compiles a kernel once per argument type, and writable and read-only arrays are different
    types: the (few) read-only batches, the manifold samples, are copied so that these kernels
    and the `chain_points` inside them (also called on the kernels' own writable scratch
    configurations) compile once."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
    return q if q.flags.writeable else q.copy()


@lru_cache(maxsize=4096)
def _coarse_first(length: int) -> np.ndarray:
    """0..length-1 with every 4th index first: colliding paths are usually caught early."""
    coarse = np.arange(0, length, 4)
    return np.concatenate([coarse, np.setdiff1d(np.arange(length), coarse)])


def _pad3(x: Sequence[float]) -> np.ndarray:
    out = np.zeros(3)
    out[: len(x)] = x
    return out


# A planar box is a prism; it must be taller than any link so the capsule never passes over it.
_PLANAR_BOX_HEIGHT = 1e6


class _FclRobot:
    """python-fcl objects for the robot's capsules, posed from their segments."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        seg = robot.capsule_segments_at(np.zeros(robot.n))
        self.objects = [
            fcl.CollisionObject(fcl.Capsule(c.radius, float(np.linalg.norm(s[1] - s[0]))), fcl.Transform())
            for c, s in zip(robot.capsules, seg)
        ]

    def place(self, segments: np.ndarray) -> None:
        """Pose every capsule from one configuration's capsule segments (L, 2, d)."""
        seg = segments if segments.shape[-1] == 3 else np.pad(segments, ((0, 0), (0, 0), (0, 1)))
        for obj, (p0, p1) in zip(self.objects, seg):
            obj.setTransform(fcl.Transform(_rotation_z_to(p1 - p0), 0.5 * (p0 + p1)))


def _rotation_z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis to the direction of `axis` (Rodrigues, z × u form)."""
    x, y, z = (float(c) for c in axis)
    length = (x * x + y * y + z * z) ** 0.5
    if length == 0.0:
        return np.eye(3)
    x, y, z = x / length, y / length, z / length
    if z < -1.0 + 1e-12:
        return np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
    k = 1.0 / (1.0 + z)
    return np.array([[1.0 - k * x * x, -k * x * y, x], [-k * x * y, 1.0 - k * y * y, y], [-x, -y, z]])


def _fcl_obstacle(obs: Obstacle, planar: bool) -> fcl.CollisionObject:
    if isinstance(obs, Sphere):
        return fcl.CollisionObject(fcl.Sphere(obs.radius), fcl.Transform(_pad3(obs.center)))
    if isinstance(obs, CapsuleObstacle):
        p0, p1 = _pad3(obs.p0), _pad3(obs.p1)
        length = float(np.linalg.norm(p1 - p0))
        return fcl.CollisionObject(fcl.Capsule(obs.radius, length), fcl.Transform(_rotation_z_to(p1 - p0), 0.5 * (p0 + p1)))
    size = list(obs.size) + ([_PLANAR_BOX_HEIGHT] if planar else [])
    return fcl.CollisionObject(fcl.Box(*size), fcl.Transform(np.array(obs.rotation, dtype=float), _pad3(obs.center)))


_UNSIGNED = fcl.DistanceRequest()
_SIGNED = fcl.DistanceRequest(enable_signed_distance=True)


def _signed_distance(o1: fcl.CollisionObject, o2: fcl.CollisionObject) -> float:
    # fcl's unsigned distance uses exact shape-pair routines; its signed mode runs GJK/EPA even
    # when apart (errors ~1e-5), so ask for the penetration depth only when the shapes overlap.
    d = float(fcl.distance(o1, o2, _UNSIGNED, fcl.DistanceResult()))
    if d > 0:
        return d
    return min(float(fcl.distance(o1, o2, _SIGNED, fcl.DistanceResult())), 0.0)


class CollisionChecker:
    """Collision and clearance of a robot among obstacles, batched.

    Each instance owns its scratch (python-fcl objects for boxes); make one per thread.
    """

    def __init__(self, robot: Robot, obstacles: Iterable[Obstacle] = (), *, self_collision: bool = True,
                 backend: str = "kernel") -> None:
        if backend not in ("kernel", "numpy"):
            raise ValueError(f"unknown backend {backend!r}")
        self.robot = robot
        self.backend = backend
        self.self_collision = bool(self_collision and robot.self_collision_pairs)
        self.obstacles = tuple(obstacles)
        d = robot.workspace_dim
        spheres = [o for o in self.obstacles if isinstance(o, Sphere)]
        capsules = [o for o in self.obstacles if isinstance(o, CapsuleObstacle)]
        self._boxes = [o for o in self.obstacles if isinstance(o, Box)]
        self._sphere_c = np.array([o.center for o in spheres], dtype=float).reshape(-1, d)
        self._sphere_r = np.array([o.radius for o in spheres], dtype=float)
        self._cap_p0 = np.array([o.p0 for o in capsules], dtype=float).reshape(-1, d)
        self._cap_p1 = np.array([o.p1 for o in capsules], dtype=float).reshape(-1, d)
        self._cap_r = np.array([o.radius for o in capsules], dtype=float)
        data = robot.kernel_data
        self._link_r = data.link_r
        _, _, _, self._pair_i, self._pair_j = data.capsules(self_collision)
        if self._boxes:
            self._fcl_robot = _FclRobot(robot)
            self._fcl_boxes = [_fcl_obstacle(b, robot.is_planar) for b in self._boxes]
        self.checks = 0  # configurations checked, for statistics
        c = np.ascontiguousarray
        # The kernels' arguments: the robot's record (chain, capsules), then the obstacles. Kinds
        # that are absent are None, so the kernels compile no code for them: no box
        # distance without boxes, no segment-segment distance without capsule obstacles and
        # self-collision pairs (planar arms have none).
        pairs = self._pair_i.size > 0
        bc, brot, bhalf, bradius = _box_arrays(self._boxes, d)
        self._kernel = (*data.points, *collision_kernels.SceneArgs(
            d=data.dim, link_a=data.link_a, link_b=data.link_b, link_f=data.link_f, link_r=self._link_r,
            pair_i=self._pair_i if pairs else None, pair_j=self._pair_j if pairs else None,
            sc=c(self._sphere_c), sr=c(self._sphere_r),
            c0=c(self._cap_p0) if capsules else None, c1=c(self._cap_p1) if capsules else None,
            cr=c(self._cap_r) if capsules else None, bc=bc, brot=brot, bhalf=bhalf, bradius=bradius))

    @property
    def has_geometry(self) -> bool:
        """Any obstacle or self-collision pair to check (without, every configuration is free)."""
        return bool(self.obstacles) or self._pair_i.size > 0

    # --- single configuration ----------------------------------------------------------------
    def is_free(self, q: np.ndarray) -> bool:
        return bool(self.clearance(q) > 0.0)

    def clearance(self, q: np.ndarray) -> float:
        return float(self.clearance_batch(np.asarray(q, dtype=float)[None])[0])

    def compile_state_check(self) -> None:
        """Compile (or load) the kernels' shared per-state check alone
        (`collision_kernels.compile_state_check`); nothing with the numpy backend or when the
        batch kernels run ahead-of-time code for this scene (`ft_ompl.kernels.ahead_of_time`)."""
        q = np.zeros((1, self.robot.n))
        if self.backend == "kernel" and not kernels.states_clearance.resolves_compiled(q, True, *self._kernel):
            collision_kernels.compile_state_check(self.robot.n, *self._kernel)

    # --- batches -----------------------------------------------------------------------------
    def is_free_batch(self, q: np.ndarray) -> np.ndarray:
        """(N,) bool for configurations (N, n)."""
        q = _kernel_states(q)
        if self.backend == "numpy":
            return self.clearance_batch(q) > 0.0
        self.checks += q.shape[0]
        return kernels.states_clearance(q, True, *self._kernel) > 0.0

    def clearance_batch(self, q: np.ndarray) -> np.ndarray:
        """(N,) smallest signed distance for configurations (N, n), in the robot's length unit."""
        q = _kernel_states(q)
        self.checks += q.shape[0]
        if self.backend == "kernel":
            return kernels.states_clearance(q, False, *self._kernel)
        out = np.empty(q.shape[0])
        for start in range(0, q.shape[0], _CHUNK):
            seg = capsule_segments_batch(self.robot, q[start : start + _CHUNK])
            out[start : start + _CHUNK] = self.clearance_of_segments(seg)
        return out

    def link_clearance_batch(self, q: np.ndarray) -> np.ndarray:
        """(N, L + S + n·L) for configurations (N, n): the clearance per capsule (against the
        obstacles) and per self-collision pair (the minimum of these is `clearance_batch`'s
        value), then the distance from each joint's axis to each capsule (the continuum
        bounds' levers); see `collision_kernels.states_link_clearance` (kernel backend for every
        obstacle kind)."""
        q = _kernel_states(q)
        self.checks += q.shape[0]
        return kernels.states_link_clearance(q, *self._kernel)

    def paths_free(self, states: np.ndarray, order: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        """(P,) bool for paths of states (P, U, n), visiting states in `order` (default: every
        4th first, then the rest) and stopping at a path's first contact; and the number of
        states checked."""
        states = np.ascontiguousarray(states, dtype=float)
        count, length, n = states.shape
        if order is None:
            order = _coarse_first(length)
        if self.backend == "numpy":
            free = (self.clearance_batch(states.reshape(-1, n)) > 0).reshape(count, length).all(axis=1)
            return free, count * length
        free, checked = kernels.paths_free(states, np.ascontiguousarray(order), *self._kernel)
        self.checks += checked
        return free, checked

    def monotone_paths_free(self, theta: np.ndarray, goals: np.ndarray, shape_joint: np.ndarray, s0: np.ndarray,
                            s1: np.ndarray, count: int, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, int]:
        """(P,) bool for monotone paths from θ to goals (P, n) (shapes as in `ft_ompl.checking.monotonic`),
        sampled at `count` states (every 4th first), within [lo, hi] and collision free; and the
        number of states checked. The kernel backend generates the states on the fly."""
        c = np.ascontiguousarray
        if self.backend == "numpy":
            from ft_ompl.checking.monotonic import Shapes, path_states

            states = path_states(theta, goals, Shapes(joint=shape_joint, s0=s0, s1=s1), np.linspace(0.0, 1.0, count))
            inside = ((states >= lo) & (states <= hi)).all(axis=(1, 2))
            free, checked = self.paths_free(states)
            return free & inside, checked
        free, checked = kernels.monotone_paths_free(
            c(theta, dtype=float), c(goals, dtype=float), c(shape_joint, dtype=np.int64), c(s0, dtype=float),
            c(s1, dtype=float), int(count), c(_coarse_first(count)), c(lo, dtype=float), c(hi, dtype=float),
            *self._kernel)
        self.checks += checked
        return free, checked

    def _box_clearance(self, seg: np.ndarray, best: np.ndarray) -> np.ndarray:
        """best lowered by the distances to the boxes (python-fcl), from capsule segments (N, L, 2, d)."""
        best = best.copy()
        for k in range(seg.shape[0]):
            self._fcl_robot.place(seg[k])
            for box in self._fcl_boxes:
                for link in self._fcl_robot.objects:
                    best[k] = min(best[k], _signed_distance(link, box))
        return best

    def clearance_of_segments(self, seg: np.ndarray) -> np.ndarray:
        """(N,) clearance from capsule segments (N, L, 2, d) (see `capsule_segments_batch`)."""
        count = seg.shape[0]
        best = np.full(count, np.inf)
        if self._link_r.size == 0:
            return best
        a = seg[:, :, 0]  # (N, L, d)
        b = seg[:, :, 1]
        if self._sphere_r.size:
            dist = segment_point_distance(a[:, :, None], b[:, :, None], self._sphere_c[None, None])
            dist -= self._link_r[:, None] + self._sphere_r[None, :]
            best = np.minimum(best, dist.min(axis=(1, 2)))
        if self._cap_r.size:
            dist = segment_segment_distance(a[:, :, None], b[:, :, None], self._cap_p0[None, None], self._cap_p1[None, None])
            dist -= self._link_r[:, None] + self._cap_r[None, :]
            best = np.minimum(best, dist.min(axis=(1, 2)))
        if self._pair_i.size:
            dist = segment_segment_distance(a[:, self._pair_i], b[:, self._pair_i], a[:, self._pair_j], b[:, self._pair_j])
            dist -= self._link_r[self._pair_i] + self._link_r[self._pair_j]
            best = np.minimum(best, dist.min(axis=1))
        if self._boxes:
            best = self._box_clearance(seg, best)
        return best


class FclCollisionChecker:
    """Everything through python-fcl: the cross-check of `CollisionChecker` (slower)."""

    def __init__(self, robot: Robot, obstacles: Iterable[Obstacle] = (), *, self_collision: bool = True) -> None:
        self.robot = robot
        self._robot = _FclRobot(robot)
        self._obstacles = [_fcl_obstacle(o, robot.is_planar) for o in obstacles]
        self._pairs = robot.self_collision_pairs if self_collision else ()
        self._request = fcl.CollisionRequest()
        # Broad-phase managers, as fcl users would set them up for boolean queries.
        self._obstacle_manager = fcl.DynamicAABBTreeCollisionManager()
        self._obstacle_manager.registerObjects(self._obstacles)
        self._obstacle_manager.setup()
        self._robot_manager = fcl.DynamicAABBTreeCollisionManager()
        self._robot_manager.registerObjects(self._robot.objects)
        self._robot_manager.setup()

    def clearance_batch(self, q: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = np.full(q.shape[0], np.inf)
        links = self._robot.objects
        for k in range(q.shape[0]):
            self._robot.place(self.robot.capsule_segments_at(q[k])[..., : self.robot.workspace_dim])
            for link in links:
                for obs in self._obstacles:
                    out[k] = min(out[k], _signed_distance(link, obs))
            for i, j in self._pairs:
                out[k] = min(out[k], _signed_distance(links[i], links[j]))
        return out

    def is_free_batch(self, q: np.ndarray) -> np.ndarray:
        """(N,) bool from fcl's boolean collision test (no distances)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = np.ones(q.shape[0], dtype=bool)
        links = self._robot.objects
        for k in range(q.shape[0]):
            self._robot.place(self.robot.capsule_segments_at(q[k])[..., : self.robot.workspace_dim])
            hit = False
            if self._obstacles:
                self._robot_manager.update()
                data = fcl.CollisionData()
                self._robot_manager.collide(self._obstacle_manager, data, fcl.defaultCollisionCallback)
                hit = data.result.is_collision
            hit = hit or any(fcl.collide(links[i], links[j], self._request, fcl.CollisionResult())
                             for i, j in self._pairs)
            out[k] = not hit
        return out
