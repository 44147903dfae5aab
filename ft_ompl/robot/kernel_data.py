"""The constants of a `Robot` packed once for the compiled kernels (`KernelData`).

Every compiled kernel (forward kinematics, task error and Jacobian, tracing, locked-arm
tracking, collision) takes the chain as plain contiguous arrays. `Robot.kernel_data`
(`ft_ompl.robot.model`) builds this record once per robot (a cached property of the immutable
robot), so no caller packs tuples of its own and nothing is rebuilt per call; this module knows
no robot.

Units: radians, and the robot's length unit (metres for spatial arms).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

__all__ = ["KernelData", "ChainArgs", "PointArgs", "TASK_PLANAR", "TASK_POSITION", "TASK_POSE", "TASK_AXIS"]

# Task kinds as the kernels see them (numba takes ints, not enums).
TASK_PLANAR, TASK_POSITION, TASK_POSE, TASK_AXIS = 0, 1, 2, 3


class ChainArgs(NamedTuple):
    """The chain as the task-error, Jacobian and tracer kernels take it (`KernelData.chain`),
    splatted into their positional parameters of the same names (tests/test_kernel_args.py)."""

    rp: np.ndarray
    tp: np.ndarray
    axes: np.ndarray
    tip_r: np.ndarray
    tip_p: np.ndarray
    kind: int
    scale: float


class PointArgs(NamedTuple):
    """The chain as the robot-point kernels take it (`KernelData.points`): rp … tip_p are None for
    planar arms (the kernels then compile the closed form only), ex_frame and ex_p without
    capsules off the chain (see `KernelData`)."""

    links: np.ndarray
    rp: np.ndarray | None
    tp: np.ndarray | None
    axes: np.ndarray | None
    tip_p: np.ndarray | None
    ex_frame: np.ndarray | None
    ex_p: np.ndarray | None


@dataclass(frozen=True, kw_only=True, eq=False)
class KernelData:
    """A robot's chain, capsules and limits as read-only contiguous arrays.

    Joint k sits at placement (rot[k], trans[k]) in the frame of joint k-1 and turns about
    axes[k]; the tip frame is (tip_rot, tip_trans) in the last joint's frame.

    planar: a planar arm with link lengths (its kernels use the closed-form chain `links`).
    links: (n,) link lengths of a planar arm, [0.0] otherwise.
    rot (n, 3, 3), trans (n, 3), axes (n, 3), tip_rot (3, 3), tip_trans (3,): the chain.
    task: TASK_PLANAR, TASK_POSITION or TASK_POSE. scale: the reach (unitless errors).
    dim: workspace dimension (2 planar, 3 spatial).
    link_a, link_b (L,) int64: capsule k spans robot points link_a[k] and link_b[k]; link_f (L,)
    int64: the joint whose frame carries it (0: the base); link_r (L,). Robot points are the
    chain points (n + 2: base, joint origins, tip) and then the end points of the capsules that
    are not chain segments: point n + 2 + e is ex_p[e] (coordinates in the frame of joint
    ex_frame[e]). Without such capsules ex_frame and ex_p are None (the kernels then compile the
    chain points only).
    pair_i, pair_j (S,) int64: the robot's self-collision capsule pairs.
    lo, hi (n,): physical limits (±inf without); wraps (n,) bool: joints without limits.
    """

    planar: bool
    links: np.ndarray
    rot: np.ndarray
    trans: np.ndarray
    axes: np.ndarray
    tip_rot: np.ndarray
    tip_trans: np.ndarray
    task: int
    scale: float
    dim: int
    link_a: np.ndarray
    link_b: np.ndarray
    link_f: np.ndarray
    link_r: np.ndarray
    ex_frame: np.ndarray | None
    ex_p: np.ndarray | None
    pair_i: np.ndarray
    pair_j: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    wraps: np.ndarray

    def __post_init__(self) -> None:
        for value in vars(self).values():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)

    @property
    def chain(self) -> ChainArgs:
        """The arguments of the chain kernels (`ft_ompl.kernels.chain.error_and_jacobian` and the tracer)."""
        return ChainArgs(rp=self.rot, tp=self.trans, axes=self.axes, tip_r=self.tip_rot, tip_p=self.tip_trans,
                         kind=self.task, scale=self.scale)

    @property
    def points(self) -> PointArgs:
        """The arguments of `ft_ompl.kernels.fk.robot_points` (None but `links` for planar arms)."""
        if self.planar:
            return PointArgs(links=self.links, rp=None, tp=None, axes=None, tip_p=None, ex_frame=None, ex_p=None)
        return PointArgs(links=self.links, rp=self.rot, tp=self.trans, axes=self.axes, tip_p=self.tip_trans,
                         ex_frame=self.ex_frame, ex_p=self.ex_p)

    @property
    def point_count(self) -> int:
        """Robot points per configuration: chain points, then the extra capsule end points."""
        return len(self.lo) + 2 + (0 if self.ex_frame is None else len(self.ex_frame))

    def capsules(self, self_collision: bool = True) -> tuple:
        """(dim, link_a, link_r, pair_i, pair_j) for the collision kernels; without
        `self_collision` the pair arrays are empty."""
        if self_collision:
            return (self.dim, self.link_a, self.link_r, self.pair_i, self.pair_j)
        return (self.dim, self.link_a, self.link_r, _NO_PAIRS, _NO_PAIRS)


_NO_PAIRS = np.zeros(0, dtype=np.int64)
_NO_PAIRS.setflags(write=False)  # read-only like the record's arrays: one kernel specialisation
