"""Robot descriptions: an immutable serial revolute arm on top of a pinocchio model.

A `Robot` holds what never changes while planning: the pinocchio model (reduced to the
revolute chain from the base to the tip frame), the task kind, physical joint limits, the
failure-prone joints and one collision capsule per link. Scratch buffers live elsewhere
(`ft_ompl.robot.kinematics.Kinematics`), following pinocchio's model/data split.

Units: radians and the model's length unit (metres for spatial arms, the scenario's unit for
planar arms). Joint indices are 0-based in code; files and printed tables use 1-based numbers.
"""

from __future__ import annotations

import enum
from functools import cached_property
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import pinocchio as pin

from ft_ompl.robot import urdf_geometry
from ft_ompl.robot.geometry import LinkCapsule, segment_segment_distance
from ft_ompl.robot.kernel_data import TASK_AXIS, TASK_PLANAR, TASK_POSE, TASK_POSITION, KernelData

__all__ = [
    "TaskKind",
    "LinkCapsule",
    "Robot",
    "RobotError",
    "planar_robot",
    "dh_robot",
    "urdf_robot",
    "with_link_capsules",
]

_ZERO_LENGTH = 1e-9


class RobotError(ValueError):
    """A robot description that cannot be built (bad links, limits, URDF, tip frame…)."""


class TaskKind(enum.Enum):
    """What the task constrains. `dim` is the task dimension m."""

    PLANAR = "planar"  # (x, y) of the tip in the arm's plane, m = 2
    POSITION = "position"  # (x, y, z) of the tip, m = 3
    POSE = "pose"  # position and orientation of the tip frame, m = 6
    # the tool point's position and the direction of the tool axis (`Robot.tool_axis`), its roll
    # about that axis free: an axis-symmetric tool (suction cup, drill, nozzle), m = 5
    AXIS = "axis"

    @property
    def dim(self) -> int:
        return {TaskKind.PLANAR: 2, TaskKind.POSITION: 3, TaskKind.AXIS: 5, TaskKind.POSE: 6}[self]

    @property
    def oriented(self) -> bool:
        """Whether the task constrains the tip's orientation (pose, axis): its targets carry one."""
        return self in (TaskKind.POSE, TaskKind.AXIS)


@dataclass(frozen=True, kw_only=True, eq=False)
class Robot:
    """An immutable serial arm of n revolute joints with a task of dimension m.

    `limits` is an (n, 2) array of physical limits in radians; a row of (-inf, inf) means the
    joint has no limit and wraps (its values are equal modulo 2π).
    """

    name: str
    model: pin.Model
    tip_frame: int
    task: TaskKind
    limits: np.ndarray
    failure_prone: tuple[int, ...]
    capsules: tuple[LinkCapsule, ...]
    self_collision_pairs: tuple[tuple[int, int], ...]
    joint_names: tuple[str, ...]
    # "capsules": one chain capsule of `link_radius` per link (planar, DH and studies that want
    # it); "urdf": capsules that enclose the URDF's own collision geometry (`ft_ompl.robot.urdf_geometry`);
    # "fitted": capsules fitted to the arm's link meshes once, kept in the catalog (`with_link_capsules`).
    geometry: str = "capsules"
    padding: float = 0.0  # m: what the enclosing capsules hold to spare around the URDF geometry
    # Serial-chain constants read off the model once, for batched kinematics in numpy:
    # joint k sits at placement (R_k, p_k) in the frame of joint k-1 and turns about axes[k].
    placement_rotations: np.ndarray = field(repr=False)
    placement_translations: np.ndarray = field(repr=False)
    axes: np.ndarray = field(repr=False)
    tip_rotation: np.ndarray = field(repr=False)
    tip_translation: np.ndarray = field(repr=False)
    link_lengths: tuple[float, ...] | None = None  # planar arms only
    urdf_path: str | None = None  # for viewers that draw the URDF's meshes
    package_dirs: tuple[str, ...] = ()
    # axis tasks: the tool axis, a unit vector in the tip frame (default its z axis)
    tool_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        for arr in (self.limits, self.placement_rotations, self.placement_translations,
                    self.axes, self.tip_rotation, self.tip_translation):
            arr.setflags(write=False)

    # --- sizes -----------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints."""
        return self.model.nq

    @property
    def m(self) -> int:
        """Task dimension."""
        return self.task.dim

    @property
    def r(self) -> int:
        """Degree of redundancy n - m."""
        return self.n - self.m

    @property
    def is_planar(self) -> bool:
        return self.task is TaskKind.PLANAR

    @property
    def workspace_dim(self) -> int:
        """Dimension of the space the links and obstacles live in (2 for planar arms)."""
        return 2 if self.is_planar else 3

    @cached_property
    def wraps(self) -> np.ndarray:
        """(n,) bool: joints without limits, whose values are equal modulo 2π."""
        return ~np.isfinite(self.limits).all(axis=1)

    @cached_property
    def reach(self) -> float:
        """Upper bound on the distance from joint 1's origin to the tip (sum of link lengths)."""
        seg = np.linalg.norm(np.diff(self.chain_points_at(np.zeros(self.n)), axis=0), axis=1)
        return float(seg[1:].sum())

    @cached_property
    def kernel_data(self) -> KernelData:
        """The chain, capsules and limits as contiguous read-only arrays for the compiled
        kernels, built once per robot (see `ft_ompl.robot.kernel_data`)."""
        return _kernel_data(self)

    @property
    def scale(self) -> float:
        """A length that makes task-space errors unitless (the arm's reach, at least 1e-9)."""
        return max(self.reach, 1e-9)

    def within_limits(self, q: np.ndarray, tol: float = 0.0) -> np.ndarray | bool:
        """True where configurations lie inside the physical limits (widened by `tol` rad)."""
        q = np.asarray(q, dtype=float)
        ok = (q >= self.limits[:, 0] - tol) & (q <= self.limits[:, 1] + tol)
        return ok.all(axis=-1)

    def reference_configuration(self) -> np.ndarray:
        """Zero configuration clipped into the limits (used for the self-collision matrix)."""
        return np.clip(np.zeros(self.n), self.limits[:, 0], self.limits[:, 1])

    def chain_points_at(self, q: np.ndarray) -> np.ndarray:
        """(n + 2, 3) chain points of one configuration: base, joint origins 1..n, tip."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, np.asarray(q, dtype=float))
        pts = [np.zeros(3)] + [data.oMi[k].translation.copy() for k in range(1, self.n + 1)]
        pts.append(data.oMf[self.tip_frame].translation.copy())
        return np.array(pts)

    def capsule_segments_at(self, q: np.ndarray) -> np.ndarray:
        """(L, 2, 3) world end points of every capsule's segment in one configuration (pinocchio:
        independent of the compiled kernels)."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, np.asarray(q, dtype=float))
        pts = [np.zeros(3)] + [data.oMi[k].translation.copy() for k in range(1, self.n + 1)]
        pts.append(data.oMf[self.tip_frame].translation.copy())
        out = np.empty((len(self.capsules), 2, 3))
        for k, c in enumerate(self.capsules):
            if c.on_chain:
                out[k] = pts[c.a], pts[c.b]
            else:
                frame = data.oMi[c.a]
                out[k] = [np.asarray(frame.rotation) @ np.asarray(p) + np.asarray(frame.translation) for p in (c.p0, c.p1)]
        return out

    def capsule_local_segments(self) -> np.ndarray:
        """(L, 2, 3) every capsule's segment in the frame of the joint that carries it."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, np.zeros(self.n))
        world = self.capsule_segments_at(np.zeros(self.n))
        out = np.empty_like(world)
        for k, c in enumerate(self.capsules):
            if c.on_chain:
                frame = data.oMi[c.a]
                out[k] = (world[k] - np.asarray(frame.translation)) @ np.asarray(frame.rotation)
            else:
                out[k] = c.p0, c.p1
        return out

    def with_options(
        self,
        *,
        limits: np.ndarray | None = None,
        failure_prone: Sequence[int] | None = None,
        link_radius: float | None = None,
        geometry: str | None = None,
        padding: float | None = None,
        tool_axis: Sequence[float] | None = None,
    ) -> Robot:
        """A copy with other limits (radians), failure-prone joints (0-based), chain-capsule radius
        (m), collision geometry ("capsules", or "urdf" with `padding` m; see `geometry`), or tool
        axis (axis tasks: a direction in the tip frame, normalised here)."""
        robot = self
        if tool_axis is not None:
            axis = np.asarray(tool_axis, dtype=float)
            norm = float(np.linalg.norm(axis)) if axis.shape == (3,) and np.isfinite(axis).all() else 0.0
            if norm < 1e-9:
                raise RobotError(f"the tool axis must be a non-zero direction [x, y, z], got {np.asarray(tool_axis).tolist()}")
            robot = replace(robot, tool_axis=tuple(float(x) for x in axis / norm))
        if limits is not None:
            robot = replace(robot, limits=_check_limits(np.array(limits, dtype=float), robot.n))
        if failure_prone is not None:
            robot = replace(robot, failure_prone=_check_failure_prone(failure_prone, robot.n))
        if geometry == "urdf" or (geometry is None and robot.geometry == "urdf" and padding is not None):
            robot = _with_urdf_capsules(robot, robot.padding if padding is None else padding)
        elif geometry == "capsules" or link_radius is not None:
            robot = _with_capsules(robot, 0.05 if link_radius is None else link_radius)
        elif geometry is not None:
            raise RobotError(f"unknown geometry {geometry!r}: choose capsules or urdf")
        return robot


def _contiguous(x, dtype=np.float64) -> np.ndarray:
    return np.ascontiguousarray(np.array(x, dtype=dtype))


def _kernel_data(robot: Robot) -> KernelData:
    """The record of `robot` (`Robot.kernel_data` caches it)."""
    planar = bool(robot.is_planar and robot.link_lengths is not None)
    pairs = robot.self_collision_pairs
    # Chain capsules span chain points; the others get two extra robot points each.
    ends, ex_frame, ex_p = [], [], []
    for c in robot.capsules:
        if c.on_chain:
            ends.append((c.a, c.b))
        else:
            first = robot.n + 2 + len(ex_frame)
            ends.append((first, first + 1))
            ex_frame += [c.a, c.a]
            ex_p += [c.p0, c.p1]
    ends = np.array(ends, dtype=np.int64).reshape(-1, 2)
    return KernelData(
        planar=planar,
        links=_contiguous(robot.link_lengths if robot.link_lengths is not None else [0.0]),
        rot=_contiguous(robot.placement_rotations),
        trans=_contiguous(robot.placement_translations),
        axes=_contiguous(robot.axes),
        tip_rot=_contiguous(robot.tip_rotation),
        tip_trans=_contiguous(robot.tip_translation),
        task={"planar": TASK_PLANAR, "position": TASK_POSITION, "pose": TASK_POSE, "axis": TASK_AXIS}[robot.task.value],
        scale=float(robot.scale),
        dim=int(robot.workspace_dim),
        link_a=_contiguous(ends[:, 0], np.int64),
        link_b=_contiguous(ends[:, 1], np.int64),
        link_f=_contiguous([c.a for c in robot.capsules], np.int64),
        link_r=_contiguous([c.radius for c in robot.capsules]),
        ex_frame=_contiguous(ex_frame, np.int64) if ex_frame else None,
        ex_p=_contiguous(ex_p).reshape(-1, 3) if ex_frame else None,
        pair_i=_contiguous([p[0] for p in pairs], np.int64),
        pair_j=_contiguous([p[1] for p in pairs], np.int64),
        lo=_contiguous(robot.limits[:, 0]),
        hi=_contiguous(robot.limits[:, 1]),
        wraps=_contiguous(robot.wraps, bool),
    )


# --- construction ----------------------------------------------------------------------------


def _check_limits(limits: np.ndarray, n: int) -> np.ndarray:
    if limits.shape != (n, 2):
        raise RobotError(f"limits must have shape ({n}, 2), got {limits.shape}")
    if np.isnan(limits).any():
        raise RobotError("limits contain NaN")
    bad = np.nonzero(limits[:, 0] > limits[:, 1])[0]
    if bad.size:
        raise RobotError(f"joint {bad[0] + 1}: lower limit is above the upper limit")
    half_open = np.isfinite(limits[:, 0]) != np.isfinite(limits[:, 1])
    if half_open.any():
        raise RobotError(f"joint {np.nonzero(half_open)[0][0] + 1}: limits must be both finite or both absent")
    return limits


def _check_failure_prone(joints: Sequence[int], n: int) -> tuple[int, ...]:
    out = tuple(sorted(set(int(j) for j in joints)))
    bad = [j for j in out if not 0 <= j < n]
    if bad:
        raise RobotError(f"failure-prone joint {bad[0] + 1} does not exist (the arm has {n} joints)")
    return out


def _rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    return pin.exp3(np.asarray(axis, dtype=float) * angle)


def _joint_axis(joint: pin.JointModel) -> np.ndarray:
    kind = joint.shortname()
    axes = {"JointModelRX": [1.0, 0, 0], "JointModelRY": [0, 1.0, 0], "JointModelRZ": [0, 0, 1.0]}
    if kind in axes:
        return np.array(axes[kind])
    if kind == "JointModelRevoluteUnaligned":
        return np.array(joint.extract().axis, dtype=float)
    raise RobotError(f"joint type {kind} is not supported (only 1-DOF revolute joints with limits or none)")


def _self_collision_pairs(robot: Robot) -> tuple[tuple[int, int], ...]:
    """Non-adjacent capsule pairs that are apart at the reference configuration.

    Capsules next to each other in the chain always touch at their shared point, and pairs that
    already touch at the reference configuration are structural contacts (as in an SRDF's
    'Default' disabled pairs), so neither is checked.
    """
    if robot.is_planar or len(robot.capsules) < 3:
        return ()
    pts = robot.chain_points_at(robot.reference_configuration())
    pairs = []
    for i, ci in enumerate(robot.capsules):
        for j in range(i + 2, len(robot.capsules)):
            cj = robot.capsules[j]
            d = segment_segment_distance(pts[ci.a], pts[ci.b], pts[cj.a], pts[cj.b])
            if d > ci.radius + cj.radius:
                pairs.append((i, j))
    return tuple(pairs)


def _with_capsules(robot: Robot, radius: float | Sequence[float]) -> Robot:
    """One chain capsule per chain segment of non-zero length: `radius` (m, or the robot's length
    unit) for all, or one radius per such segment, in chain order."""
    pts = robot.chain_points_at(np.zeros(robot.n))
    segments = [k for k in range(robot.n + 1)
                if np.linalg.norm(pts[k + 1] - pts[k]) > _ZERO_LENGTH * max(1.0, robot.reach)]
    radii = np.broadcast_to(np.asarray(radius, dtype=float), (len(segments),)) if np.ndim(radius) == 0 else \
        np.asarray(radius, dtype=float)
    if radii.shape != (len(segments),):
        raise RobotError(f"link radius: expected one number or {len(segments)} (one per link segment), got {radii.size}")
    if not np.isfinite(radii).all() or (radii < 0).any():
        raise RobotError(f"link radius must be finite numbers >= 0, got {radii.tolist()}")
    caps = tuple(LinkCapsule(a=k, radius=float(r)) for k, r in zip(segments, radii))
    robot = replace(robot, capsules=caps, self_collision_pairs=(), geometry="capsules", padding=0.0)
    return replace(robot, self_collision_pairs=_self_collision_pairs(robot))


def with_link_capsules(robot: Robot, capsules: tuple[LinkCapsule, ...]) -> Robot:
    """The robot with these capsules (each with its `link` name, p0 and p1 in its joint's frame),
    fitted elsewhere to the arm's own link geometry (a catalog table), and the self-collision
    pairs they leave: capsules on frames more than one joint apart (on the same or adjacent
    frames they touch at a joint) that are apart at the reference configuration."""
    if any(c.on_chain or not c.link for c in capsules):
        raise RobotError("link capsules need their link name and both ends in their joint's frame")
    robot = replace(robot, capsules=tuple(capsules), self_collision_pairs=(), geometry="fitted", padding=0.0)
    adjacent = {frozenset((ci.link, cj.link)) for ci in capsules for cj in capsules if abs(ci.a - cj.a) == 1}
    pairs = urdf_geometry.self_collision_pairs(robot, robot.capsules, set(), adjacent)
    return replace(robot, self_collision_pairs=pairs)


def _with_urdf_capsules(robot: Robot, padding: float) -> Robot:
    """The robot with capsules enclosing its URDF's collision geometry (`padding` m to spare),
    and the self-collision pairs its SRDF (next to the URDF, `../srdf/NAME.srdf`, if there is
    one) and the URDF's adjacency leave."""
    padding = float(padding)
    if not np.isfinite(padding) or padding < 0:
        raise RobotError(f"padding must be a finite number >= 0 (m), got {padding}")
    if robot.urdf_path is None:
        raise RobotError(f"{robot.name} has no URDF: its geometry can only be capsules")
    try:
        caps = tuple(LinkCapsule(a=f.frame, radius=f.radius, p0=f.p0, p1=f.p1, link=f.link)
                     for f in urdf_geometry.enclosing_capsules(robot, padding))
    except ValueError as exc:
        raise RobotError(str(exc)) from None
    robot = replace(robot, capsules=caps, self_collision_pairs=(), geometry="urdf", padding=padding)
    urdf = Path(robot.urdf_path)
    srdf = urdf.parent.parent / "srdf" / (urdf.stem + ".srdf")
    pairs = urdf_geometry.self_collision_pairs(robot, caps, urdf_geometry.srdf_disabled_pairs(srdf),
                                               urdf_geometry.urdf_adjacent_pairs(urdf))
    return replace(robot, self_collision_pairs=pairs)


def _from_model(
    model: pin.Model,
    tip_frame: int,
    *,
    name: str,
    task: TaskKind,
    limits: np.ndarray | None,
    failure_prone: Sequence[int] | None,
    link_radius: float,
    link_lengths: tuple[float, ...] | None = None,
    urdf_path: str | None = None,
    package_dirs: tuple[str, ...] = (),
) -> Robot:
    n = model.nq
    if model.nv != n or model.njoints != n + 1:
        raise RobotError("the model must be a chain of 1-DOF revolute joints")
    for k in range(1, n + 1):
        if model.parents[k] != k - 1:
            raise RobotError("the model is not a serial chain")
    if model.frames[tip_frame].parentJoint != n:
        raise RobotError("the tip frame must be attached to the last joint")
    if n < task.dim:
        raise RobotError(f"{n} joints cannot do a task of dimension {task.dim}")
    axes = np.array([_joint_axis(model.joints[k]) for k in range(1, n + 1)])
    if limits is None:
        lo, hi = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
        # pinocchio stores "no limit" as ±max float; keep ±inf so wrapping is explicit.
        big = np.abs(lo) > 1e10
        lo[big], hi[big] = -np.inf, np.inf
        limits = np.column_stack([lo, hi])
    limits = _check_limits(np.array(limits, dtype=float), n)
    tip = model.frames[tip_frame].placement
    robot = Robot(
        name=name,
        model=model,
        tip_frame=tip_frame,
        task=task,
        limits=limits,
        failure_prone=_check_failure_prone(range(n) if failure_prone is None else failure_prone, n),
        capsules=(),
        self_collision_pairs=(),
        joint_names=tuple(model.names[k] for k in range(1, n + 1)),
        placement_rotations=np.array([model.jointPlacements[k].rotation for k in range(1, n + 1)]),
        placement_translations=np.array([model.jointPlacements[k].translation for k in range(1, n + 1)]),
        axes=axes,
        tip_rotation=np.array(tip.rotation),
        tip_translation=np.array(tip.translation),
        link_lengths=link_lengths,
        urdf_path=urdf_path,
        package_dirs=package_dirs,
    )
    return _with_capsules(robot, link_radius)


def _add_revolute_chain(
    placements: Sequence[pin.SE3], tip: pin.SE3, limits: np.ndarray | None
) -> tuple[pin.Model, int]:
    model = pin.Model()
    parent = 0
    for k, placement in enumerate(placements):
        lo, hi = (-np.inf, np.inf) if limits is None or not np.isfinite(limits[k]).all() else limits[k]
        parent = model.addJoint(
            parent,
            pin.JointModelRZ(),
            placement,
            f"j{k + 1}",
            max_effort=np.array([1e3]),
            max_velocity=np.array([1e3]),
            min_config=np.array([max(lo, -1e12)]),
            max_config=np.array([min(hi, 1e12)]),
        )
        model.appendBodyToJoint(parent, pin.Inertia.Identity(), pin.SE3.Identity())
    frame = model.addFrame(pin.Frame("tip", parent, tip, pin.FrameType.OP_FRAME))
    return model, frame


def planar_robot(
    links: Sequence[float],
    *,
    name: str | None = None,
    limits: np.ndarray | None = None,
    failure_prone: Sequence[int] | None = None,
    link_radius: float = 0.0,
) -> Robot:
    """Planar arm of len(links) revolute joints about z; link k has length links[k].

    At q = 0 the arm lies along +x. `limits` (n, 2) in radians, or None for no limits.
    """
    links = tuple(float(x) for x in links)
    if len(links) < 2:
        raise RobotError("a planar arm needs at least 2 links")
    for k, length in enumerate(links):
        if not np.isfinite(length) or length <= 0:
            raise RobotError(f"link {k + 1} must have a positive finite length, got {length}")
    placements = [pin.SE3(np.eye(3), np.array([links[k - 1] if k else 0.0, 0, 0])) for k in range(len(links))]
    tip = pin.SE3(np.eye(3), np.array([links[-1], 0.0, 0.0]))
    lim = None if limits is None else _check_limits(np.array(limits, dtype=float), len(links))
    model, frame = _add_revolute_chain(placements, tip, lim)
    return _from_model(
        model,
        frame,
        name=name or f"planar{len(links)}r",
        task=TaskKind.PLANAR,
        limits=lim if lim is not None else np.tile([-np.inf, np.inf], (len(links), 1)),
        failure_prone=failure_prone,
        link_radius=link_radius,
        link_lengths=links,
    )


def dh_robot(
    *,
    a: Sequence[float],
    d: Sequence[float],
    alpha: Sequence[float],
    offset: Sequence[float] | None = None,
    name: str = "dh",
    task: TaskKind = TaskKind.POSE,
    limits: np.ndarray | None = None,
    failure_prone: Sequence[int] | None = None,
    link_radius: float = 0.0,
) -> Robot:
    """Arm from a standard Denavit–Hartenberg table: T_k = Rz(q_k + offset_k) Tz(d_k) Tx(a_k) Rx(alpha_k).

    Angles in radians, lengths in metres. The tip frame is frame n of the table.
    """
    a, d, alpha = (np.asarray(v, dtype=float) for v in (a, d, alpha))
    n = len(a)
    offset = np.zeros(n) if offset is None else np.asarray(offset, dtype=float)
    if not (len(d) == len(alpha) == len(offset) == n) or n < 2:
        raise RobotError("DH columns a, d, alpha (and offset) must have the same length >= 2")
    if not np.isfinite(np.concatenate([a, d, alpha, offset])).all():
        raise RobotError("DH table contains a non-finite number")

    def const_part(k: int) -> pin.SE3:
        rot = _rotation_about([0, 0, 1], offset[k]) @ _rotation_about([1, 0, 0], alpha[k])
        trans = _rotation_about([0, 0, 1], offset[k]) @ np.array([a[k], 0.0, d[k]])
        return pin.SE3(rot, trans)

    placements = [pin.SE3.Identity()] + [const_part(k) for k in range(n - 1)]
    lim = None if limits is None else _check_limits(np.array(limits, dtype=float), n)
    model, frame = _add_revolute_chain(placements, const_part(n - 1), lim)
    return _from_model(
        model,
        frame,
        name=name,
        task=task,
        limits=lim if lim is not None else np.tile([-np.inf, np.inf], (n, 1)),
        failure_prone=failure_prone,
        link_radius=link_radius,
    )


def urdf_robot(
    path: str | Path,
    tip_frame: str,
    *,
    name: str | None = None,
    package_dirs: Sequence[str] = (),
    task: TaskKind = TaskKind.POSE,
    limits: np.ndarray | None = None,
    failure_prone: Sequence[int] | None = None,
    link_radius: float = 0.05,
    geometry: str | None = None,
    padding: float = 0.0,
) -> Robot:
    """Arm from a URDF: the revolute chain from the root to `tip_frame`; other joints are locked
    at their neutral value (clipped into their limits). Limits default to the URDF's.

    `geometry` "urdf" (the default when the URDF has collision elements) encloses every link's
    collision geometry — the hand and fingers included — in capsules with `padding` (m) to spare;
    "capsules" models each chain segment as a capsule of `link_radius` (m), which is thinner than
    most real arms: a plan free for it is not known free for the arm."""
    path = Path(path)
    if geometry is None:
        geometry = "urdf" if "<collision" in path.read_text(encoding="utf-8", errors="replace") else "capsules"
    if geometry not in ("urdf", "capsules"):
        raise RobotError(f"unknown geometry {geometry!r}: choose urdf or capsules")
    if not path.is_file():
        raise RobotError(f"URDF file not found: {path}")
    try:
        full = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # pinocchio raises RuntimeError/ValueError with its own text
        raise RobotError(f"cannot read URDF {path}: {exc}") from None
    if not full.existFrame(tip_frame):
        raise RobotError(f"URDF {path} has no frame named {tip_frame!r}")
    fid = full.getFrameId(tip_frame)
    chain = []
    j = full.frames[fid].parentJoint
    while j > 0:
        chain.append(j)
        j = full.parents[j]
    lock = [k for k in range(1, full.njoints) if k not in chain]
    q0 = np.clip(pin.neutral(full), full.lowerPositionLimit, full.upperPositionLimit)
    model = pin.buildReducedModel(full, lock, q0) if lock else full
    robot = _from_model(
        model,
        model.getFrameId(tip_frame),
        name=name or path.stem,
        task=task,
        limits=limits,
        failure_prone=failure_prone,
        link_radius=link_radius,
        urdf_path=str(path),
        package_dirs=tuple(package_dirs),
    )
    return _with_urdf_capsules(robot, padding) if geometry == "urdf" else robot
