"""Kinematics of a `Robot`: task point, task error, Jacobian, null space, damped least-squares IK.

Two paths:
- single configurations go through pinocchio (`Kinematics`, which owns a `pinocchio.Data`);
- batches of configurations, shaped (N, n), go through the compiled forward-kinematics kernel
  (`ft_ompl.kernels.fk`) and numpy (`chain_points_batch`,
  `tip_batch`), which is what collision checking and path validation use.

Task errors are made unitless by dividing positions by the arm's reach (`Robot.scale`), so one
tolerance serves metres, millimetres and unit-link arms. The orientation error is the
cross-product error of Luh, Walker and Paul: δo = ½ Σ_k r_k × r_k^d over the three frame axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ft_ompl.kernels.entries import chain_frames_batch, robot_points_batch
from ft_ompl.robot.model import Robot, TaskKind

__all__ = [
    "TaskPoint",
    "Kinematics",
    "IKResult",
    "orientation_error",
    "orientation_error_norm",
    "facing",
    "chain_points_batch",
    "capsule_segments_batch",
    "tip_batch",
    "task_points_batch",
    "unit_null_vector",
    "null_basis",
    "jacobians_batch",
    "solve_ik_batch",
    "task_errors_batch",
    "axis_basis",
    "axis_error",
    "axis_facing",
]


class TargetArgs(NamedTuple):
    """A task point as the compiled kernels take it (`TaskPoint.kernel_target`)."""

    target_p: np.ndarray
    target_r: np.ndarray


@dataclass(frozen=True, kw_only=True)
class TaskPoint:
    """A task-space target: a position ((2,) for planar arms, (3,) in space) and, for pose
    tasks, a rotation matrix (3, 3) of the tip frame in the world frame; for axis tasks, the
    direction (3,) the tool axis must point along (world frame, unit)."""

    position: np.ndarray
    rotation: np.ndarray | None = None
    axis: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", np.array(self.position, dtype=float))
        if self.rotation is not None:
            object.__setattr__(self, "rotation", np.array(self.rotation, dtype=float))
        if self.axis is not None:
            axis = np.array(self.axis, dtype=float)
            object.__setattr__(self, "axis", axis / np.linalg.norm(axis))

    def kernel_target(self, tool_axis=None) -> TargetArgs:
        """(target_p (3,), target_r (3, 3)) as the compiled kernels take a target: planar
        positions padded with z = 0, the identity when there is no rotation; for an axis target
        the columns b1, b2 (`axis_basis`) and the robot's `tool_axis` in the tip frame."""
        position = np.zeros(3)
        position[: len(self.position)] = self.position
        if self.axis is not None:
            b1, b2 = axis_basis(self.axis)
            tool = np.array((0.0, 0.0, 1.0) if tool_axis is None else tool_axis, dtype=float)
            return TargetArgs(target_p=position, target_r=np.ascontiguousarray(np.column_stack([b1, b2, tool])))
        rotation = np.eye(3) if self.rotation is None else np.ascontiguousarray(self.rotation, dtype=float)
        return TargetArgs(target_p=position, target_r=rotation)

    def to_json(self) -> dict:
        out = {"position": self.position.tolist()}
        if self.rotation is not None:
            out["rotation"] = self.rotation.tolist()
        if self.axis is not None:
            out["axis"] = self.axis.tolist()
        return out

    @staticmethod
    def from_json(d: dict) -> TaskPoint:
        return TaskPoint(position=d["position"], rotation=d.get("rotation"), axis=d.get("axis"))


def axis_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(b1, b2): an orthonormal basis of the plane orthogonal to the unit `axis` (3,), with
    b1 × b2 = axis; a fixed function of the axis, so a target always has the same basis."""
    a = np.asarray(axis, dtype=float)
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    b1 = helper - (helper @ a) * a
    b1 /= np.linalg.norm(b1)
    return b1, np.cross(a, b1)


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis of 3-vectors, broadcast: the products and differences np.cross
    computes, in its order (so the same bits), without its per-call overhead, which the batched
    IK's inner loop paid thousands of times."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def axis_error(tool: np.ndarray, axis: np.ndarray, *,
               basis: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(..., 2) error of tool-axis directions (..., 3) against a target axis: -(b1·t, b2·t),
    zero where t is along the axis, and also where it points the opposite way (not a solution:
    see `axis_facing`). `basis`: the axis's `axis_basis`, when the caller already has it."""
    b1, b2 = axis_basis(axis) if basis is None else basis
    return -np.stack([tool @ b1, tool @ b2], axis=-1)


def axis_facing(tool: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """(...) bool: the tool axes (..., 3) point within a quarter turn of the target axis."""
    return tool @ np.asarray(axis, dtype=float) > 0.0


def axis_error_norm(tool: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """(...) |axis_error| (= sin θ) within a quarter turn of the axis, the angle θ beyond."""
    cos = np.clip(tool @ np.asarray(axis, dtype=float), -1.0, 1.0)
    return np.where(cos > 0.0, np.linalg.norm(axis_error(tool, axis), axis=-1), np.arccos(cos))


def orientation_error(actual: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """δo = ½ Σ_k actual[:, k] × desired[:, k] (radians for small errors). Broadcasts over (..., 3, 3)."""
    return 0.5 * np.cross(actual, desired, axisa=-2, axisb=-2).sum(axis=-2)


def facing(actual: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """(...) bool: the rotations (..., 3, 3) differ by less than a quarter turn (trace(Dᵀ A) > 1).
    δo (`orientation_error`) vanishes at a half-turn difference too, which is no solution: a
    pose counts as reached only where it is also facing."""
    return np.einsum("...ij,...ij->...", actual, desired) > 1.0


def orientation_error_norm(actual: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """(...) how far the rotations (..., 3, 3) are apart: |δo| (= sin θ, radians for small
    errors) below a quarter turn, the angle θ itself beyond (where |δo| falls back to 0)."""
    small = np.linalg.norm(orientation_error(actual, desired), axis=-1)
    cos = np.clip(0.5 * (np.einsum("...ij,...ij->...", actual, desired) - 1.0), -1.0, 1.0)
    return np.where(facing(actual, desired), small, np.arccos(cos))


def _orientation_error_rate(actual: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """L with d(δo)/dt = -L ω for a fixed desired frame (Luh, Walker, Paul; Siciliano)."""
    skew = lambda v: np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])  # noqa: E731
    return -0.5 * sum(skew(desired[:, k]) @ skew(actual[:, k]) for k in range(3))


def unit_null_vector(jac: np.ndarray) -> tuple[np.ndarray, float]:
    """Null vector of an (n-1, n) Jacobian from its signed maximal minors (generalised cross
    product), and its norm before normalisation.

    The cofactor vector is smooth in q and has a consistent orientation along a self-motion
    manifold; its norm is the product of the singular values of J, so it vanishes exactly at
    singular configurations (then the returned vector is meaningless and the norm ~ 0)."""
    m, n = jac.shape
    if m + 1 != n:
        raise ValueError(f"unit_null_vector needs redundancy 1, got a {m}x{n} Jacobian")
    if n == 3:
        v = np.cross(jac[0], jac[1])
    else:
        idx = np.array([[j for j in range(n) if j != i] for i in range(n)])
        minors = np.linalg.det(jac[:, idx].transpose(1, 0, 2))
        v = minors * (-1.0) ** np.arange(n)
    norm = float(np.linalg.norm(v))
    return (v / norm if norm > 0 else v), norm


def null_basis(jac: np.ndarray, rtol: float = 1e-10) -> np.ndarray:
    """(n, k) orthonormal basis of the null space of J (k >= n - m; larger at singularities)."""
    _, s, vt = np.linalg.svd(jac)
    rank = int((s > rtol * max(s[0], 1e-300)).sum()) if s.size else 0
    return vt[rank:].T.copy()


@dataclass(frozen=True, kw_only=True)
class IKResult:
    """Outcome of damped least-squares IK. `error` is the unitless task error norm."""

    q: np.ndarray
    converged: bool
    error: float
    iterations: int


class Kinematics:
    """Single-configuration kinematics with its own pinocchio data (not thread safe; make one
    per user). Task rows: planar (x, y); position (x, y, z); pose (x, y, z, ωx, ωy, ωz)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._model = robot.model
        self._data = robot.model.createData()
        self._fid = robot.tip_frame
        self._rows = {TaskKind.PLANAR: [0, 1], TaskKind.POSITION: [0, 1, 2], TaskKind.POSE: list(range(6)),
                      TaskKind.AXIS: list(range(6))}[robot.task]
        self._tool = np.asarray(robot.tool_axis, dtype=float)
        self._scale = robot.scale

    # --- task point and Jacobian -------------------------------------------------------------
    def tip(self, q: np.ndarray) -> pin.SE3:
        """Tip frame placement in the world frame."""
        pin.framesForwardKinematics(self._model, self._data, q)
        return self._data.oMf[self._fid]

    def task_point(self, q: np.ndarray) -> TaskPoint:
        tip = self.tip(q)
        if self.robot.task is TaskKind.PLANAR:
            return TaskPoint(position=tip.translation[:2].copy())
        if self.robot.task is TaskKind.POSITION:
            return TaskPoint(position=tip.translation.copy())
        if self.robot.task is TaskKind.AXIS:
            return TaskPoint(position=tip.translation.copy(), axis=tip.rotation @ self._tool)
        return TaskPoint(position=tip.translation.copy(), rotation=tip.rotation.copy())

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(m, n) task Jacobian: linear rows in world axes, then angular rows for pose tasks; for
        axis tasks the two rows (t × b_k)ᵀ J_ω of the tool axis t's tilt about (b1, b2), a basis
        orthogonal to t itself (the task's null space does not depend on the basis)."""
        jac = pin.computeFrameJacobian(self._model, self._data, q, self._fid, pin.LOCAL_WORLD_ALIGNED)
        if self.robot.task is TaskKind.AXIS:
            tool = self._data.oMf[self._fid].rotation @ self._tool
            rows = np.array([np.cross(tool, b) for b in axis_basis(tool)])
            return np.vstack([jac[:3], rows @ jac[3:]])
        return jac[self._rows]

    def _error_and_jacobian(self, q: np.ndarray, target: TaskPoint) -> tuple[np.ndarray, np.ndarray]:
        """Unitless error e = target - f(q) and the Jacobian of -e (so that J dq ≈ e)."""
        jac = pin.computeFrameJacobian(self._model, self._data, q, self._fid, pin.LOCAL_WORLD_ALIGNED)
        tip = self._data.oMf[self._fid]  # computeFrameJacobian updates the frame placement
        k = 2 if self.robot.task is TaskKind.PLANAR else 3
        err_p = (target.position - tip.translation[:k]) / self._scale
        jac_p = jac[:k] / self._scale
        if self.robot.task is TaskKind.AXIS:
            tool = tip.rotation @ self._tool
            rows = np.array([np.cross(tool, b) for b in axis_basis(target.axis)])
            return np.concatenate([err_p, axis_error(tool, target.axis)]), np.vstack([jac_p, rows @ jac[3:]])
        if self.robot.task is not TaskKind.POSE:
            return err_p, jac_p
        err_o = orientation_error(tip.rotation, target.rotation)
        lmat = _orientation_error_rate(tip.rotation, target.rotation)
        return np.concatenate([err_p, err_o]), np.vstack([jac_p, lmat @ jac[3:]])

    def _facing(self, target: TaskPoint) -> bool:
        """The tip of the last `_error_and_jacobian` call faces the target (see `facing`)."""
        if self.robot.task is TaskKind.AXIS:
            return bool(axis_facing(self._data.oMf[self._fid].rotation @ self._tool, target.axis))
        if self.robot.task is not TaskKind.POSE:
            return True
        return bool(facing(self._data.oMf[self._fid].rotation, target.rotation))

    def task_error(self, q: np.ndarray, target: TaskPoint) -> np.ndarray:
        """Unitless task error: (target position - tip position) / reach, then δo for poses."""
        return self._error_and_jacobian(np.asarray(q, dtype=float), target)[0]

    def null_vector(self, q: np.ndarray) -> tuple[np.ndarray, float]:
        """Unit null vector of the task Jacobian for r = 1, and the cofactor norm (~0 at singularities)."""
        return unit_null_vector(self.jacobian(q) / np.where(np.arange(self.robot.m) < 3, self._scale, 1.0)[:, None])

    # --- inverse kinematics ------------------------------------------------------------------
    def solve_ik(
        self,
        target: TaskPoint,
        seed: np.ndarray,
        *,
        tol: float = 1e-12,
        max_iterations: int = 100,
        max_step: float = 0.5,
        sigma_threshold: float = 0.05,
        max_damping: float = 0.1,
        null_direction: np.ndarray | None = None,
        locked_joint: int | None = None,
    ) -> IKResult:
        """Damped least squares from `seed` (radians) until the unitless error is below `tol`.

        The damping λ² = λ_max²(1 - (σ_min/ε)²) grows only when the smallest singular value
        σ_min falls under ε (Maciejewski and Klein), so away from singularities this is Newton's
        method; it is scaled down with the error so the last steps are Newton steps too. Steps are capped at `max_step` rad. If `null_direction` is given, steps are
        restricted to the complement of that direction (used by the manifold corrector to stay
        on the hyperplane orthogonal to the predictor). With `locked_joint`, that joint keeps
        its seed value (the arm after a locked-joint failure).
        Reports `converged=False` (never a wrong answer) when the error stays above `tol`.
        """
        q = np.array(seed, dtype=float)
        best_q, best_err = q.copy(), np.inf
        for it in range(1, max_iterations + 1):
            err, jac = self._error_and_jacobian(q, target)
            e = float(np.linalg.norm(err))
            if e < best_err:
                best_q, best_err = q.copy(), e
            if e < tol and self._facing(target):
                return IKResult(q=q, converged=True, error=e, iterations=it - 1)
            if null_direction is not None:
                # Solve J dq = e subject to d·dq = 0: append the constraint row.
                jac = np.vstack([jac, null_direction])
                err = np.append(err, 0.0)
            free = np.arange(len(q)) != locked_joint if locked_joint is not None else slice(None)
            u, s, vt = np.linalg.svd(jac[:, free], full_matrices=False)
            smin = s[-1]
            lam2 = max_damping**2 * (1.0 - (smin / sigma_threshold) ** 2) if smin < sigma_threshold else 0.0
            # Fade the damping out as the error vanishes, so a reachable target near a
            # singularity still converges quadratically at the end (Levenberg–Marquardt style).
            lam2 *= min(1.0, e / 1e-2)
            dq = np.zeros(len(q))
            dq[free] = vt.T @ ((s / (s * s + lam2)) * (u.T @ err)) if lam2 > 0 else vt.T @ ((u.T @ err) / s)
            norm = float(np.linalg.norm(dq))
            if norm > max_step:
                dq *= max_step / norm
            q = q + dq
        err = self.task_error(q, target)
        e = float(np.linalg.norm(err))
        if e < tol and self._facing(target):
            return IKResult(q=q, converged=True, error=e, iterations=max_iterations)
        if e < best_err:
            best_q, best_err = q, e
        # Below tol before now only if not facing (a half turn away): not converged.
        return IKResult(q=best_q, converged=False, error=best_err, iterations=max_iterations)


# --- batched forward kinematics (numpy) ----------------------------------------------------------


def _planar_points(robot: Robot, q: np.ndarray) -> np.ndarray:
    phi = np.cumsum(q, axis=-1)
    links = np.asarray(robot.link_lengths)
    steps = np.stack([np.cos(phi), np.sin(phi)], axis=-1) * links[:, None]
    pts = np.zeros(q.shape[:-1] + (robot.n + 2, 2))
    pts[..., 2:, :] = np.cumsum(steps, axis=-2)
    return pts


def _chain(robot: Robot, q: np.ndarray, *, with_axes: bool = False):
    """Joint origins (N, n, 3), tip position (N, 3), tip rotation (N, 3, 3) and, if asked,
    the joint axes in world coordinates (N, n, 3): the compiled forward-kinematics kernel
    (`ft_ompl.kernels.fk`) over the batch."""
    data = robot.kernel_data
    origins, tip_p, tip_r, axes = chain_frames_batch(np.ascontiguousarray(q, dtype=float), data.rot, data.trans,
                                                     data.axes, data.tip_rot, data.tip_trans)
    if with_axes:
        return origins, tip_p, tip_r, axes
    return origins, tip_p, tip_r


def chain_points_batch(robot: Robot, q: np.ndarray) -> np.ndarray:
    """(N, n + 2, d) chain points (base, joint origins 1..n, tip) for configurations (N, n).

    d = 2 for planar arms, 3 otherwise."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if robot.is_planar and robot.link_lengths is not None:
        return _planar_points(robot, q)
    origins, tip_p, _ = _chain(robot, q)
    out = np.zeros((q.shape[0], robot.n + 2, 3))
    out[:, 1:-1] = origins
    out[:, -1] = tip_p
    return out


def capsule_segments_batch(robot: Robot, q: np.ndarray) -> np.ndarray:
    """(N, L, 2, d) world end points of every capsule's segment for configurations (N, n): chain
    capsules from `chain_points_batch`, the others placed by their joint's frame (compiled
    `ft_ompl.kernels.fk.robot_points_batch`)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    data = robot.kernel_data
    if data.ex_frame is None:
        pts = chain_points_batch(robot, q)
    else:
        pts = robot_points_batch(np.ascontiguousarray(q), data.rot, data.trans, data.axes, data.tip_trans,
                                 data.ex_frame, data.ex_p)
    return np.stack([pts[:, data.link_a], pts[:, data.link_b]], axis=2)


def tip_batch(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip positions (N, 3) and rotations (N, 3, 3) for configurations (N, n)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    _, tip_p, tip_r = _chain(robot, q)
    return tip_p, tip_r


def task_points_batch(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Task positions (N, 2 or 3) and, for pose tasks, rotations (N, 3, 3)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if robot.is_planar and robot.link_lengths is not None:
        return _planar_points(robot, q)[:, -1], None
    tip_p, tip_r = tip_batch(robot, q)
    return tip_p, (tip_r if robot.task.oriented else None)


def task_errors_batch(robot: Robot, q: np.ndarray, target: TaskPoint) -> np.ndarray:
    """(N,) unitless task error norms of configurations (N, n) against one target."""
    pos, rot = task_points_batch(robot, q)
    err = np.linalg.norm(target.position - pos[:, : len(target.position)], axis=-1) / robot.scale
    if robot.task is TaskKind.POSE:
        err = np.hypot(err, orientation_error_norm(rot, target.rotation))
    elif robot.task is TaskKind.AXIS:
        err = np.hypot(err, axis_error_norm(rot @ np.asarray(robot.tool_axis), target.axis))
    return err


def jacobians_batch(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Task positions (N, k), tip rotations (N, 3, 3) for pose tasks (else None) and task
    Jacobians (N, m, n) for configurations (N, n); rows as in `Kinematics.jacobian`."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if robot.is_planar and robot.link_lengths is not None:
        pts = _planar_points(robot, q)
        lever = pts[:, -1:, :] - pts[:, 1:-1, :]  # tip minus each joint origin (N, n, 2)
        jac = np.stack([-lever[..., 1], lever[..., 0]], axis=1)
        return pts[:, -1], None, jac
    origins, tip_p, tip_r, axes = _chain(robot, q, with_axes=True)
    jv = cross3(axes, tip_p[:, None, :] - origins).transpose(0, 2, 1)
    if robot.task.oriented:  # axis tasks: the angular rows too (their two rows depend on the target)
        return tip_p, tip_r, np.concatenate([jv, axes.transpose(0, 2, 1)], axis=1)
    return tip_p, None, jv


def solve_ik_batch(
    robot: Robot,
    target: TaskPoint,
    seeds: np.ndarray,
    *,
    tol: float = 1e-12,
    max_iterations: int = 60,
    max_step: float = 0.5,
    damping: float = 1e-3,
    clamp_to_limits: bool = False,
    locked: np.ndarray | None = None,
    step_norm: str = "l2",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Damped least-squares IK from many seeds at once (numpy, no pinocchio calls).

    Returns configurations (N, n), a converged flag (N,) and the unitless error norms (N,).
    The damping λ² = damping · min(1, ‖e‖) vanishes with the error, so converging seeds end
    with Newton steps. With `clamp_to_limits`, every iterate is clipped into the physical limits
    (projected steps), so seeds converge to solutions inside them. Meant for discovering
    solutions from many seeds; `Kinematics.solve_ik` is the careful single-seed solver.
    `locked` (N,) names a joint per seed kept exactly at its seed value (its Jacobian column is
    removed, so its step is exactly 0: IK of the arm after that joint failed). `max_step` (rad)
    bounds the step's Euclidean norm, or with step_norm="max" its largest joint move."""
    q = np.array(np.atleast_2d(seeds), dtype=float)
    rows = None if locked is None else np.asarray(locked, dtype=np.int64)
    scale = robot.scale
    k = 2 if robot.is_planar else 3
    active = np.ones(len(q), dtype=bool)
    converged = np.zeros(len(q), dtype=bool)
    err_norm = np.full(len(q), np.inf)
    if robot.task is TaskKind.AXIS:
        tool_axis = np.asarray(robot.tool_axis)
        target_basis = axis_basis(target.axis)
        basis = np.stack(target_basis)  # (2, 3)
    for _ in range(max_iterations + 1):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        pos, rot, jac = jacobians_batch(robot, q[idx])
        err = (target.position - pos[:, :k]) / scale
        jac = jac.copy()
        jac[:, :k] /= scale
        if robot.task is TaskKind.POSE:
            err = np.concatenate([err, orientation_error(rot, target.rotation)], axis=1)
        elif robot.task is TaskKind.AXIS:
            tool = rot @ tool_axis
            tilt = cross3(tool[:, None, :], basis[None, :, :])  # (N, 2, 3): (t × b_k)
            err = np.concatenate([err, axis_error(tool, target.axis, basis=target_basis)], axis=1)
            jac = np.concatenate([jac[:, :3], tilt @ jac[:, 3:]], axis=1)
        if rows is not None:
            jac[np.arange(idx.size), :, rows[idx]] = 0.0
        norm = np.linalg.norm(err, axis=1)
        err_norm[idx] = norm
        done = norm < tol
        if robot.task is TaskKind.POSE:
            done &= facing(rot, target.rotation)  # (δo is 0 at a half turn too: iterate on)
        elif robot.task is TaskKind.AXIS:
            done &= axis_facing(tool, target.axis)
        active[idx[done]] = False
        converged[idx[done]] = True
        idx, jac, err, norm = idx[~done], jac[~done], err[~done], norm[~done]
        if idx.size == 0:
            break
        jjt = jac @ jac.transpose(0, 2, 1)
        lam2 = damping * np.minimum(1.0, norm)
        jjt += lam2[:, None, None] * np.eye(jjt.shape[1])
        dq = (jac.transpose(0, 2, 1) @ np.linalg.solve(jjt, err[..., None]))[..., 0]
        step = np.abs(dq).max(axis=1) if step_norm == "max" else np.linalg.norm(dq, axis=1)
        dq *= np.minimum(1.0, max_step / np.maximum(step, 1e-300))[:, None]
        if rows is not None:
            dq[np.arange(idx.size), rows[idx]] = 0.0  # exactly: the locked joint never moves
        q[idx] += dq
        if clamp_to_limits:
            q[idx] = np.clip(q[idx], robot.limits[:, 0], robot.limits[:, 1])
    return q, converged, err_norm
