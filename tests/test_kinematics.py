import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ft_ompl.robot.kinematics import (Kinematics, TaskPoint, axis_basis, axis_facing, facing, orientation_error, solve_ik_batch,
                                      task_errors_batch, task_points_batch)
from ft_ompl.robot.model import TaskKind

from conftest import random_configurations


def _finite_difference_jacobian(kin, q, h=1e-6):
    """Central differences of the tip: position rows, then the world angular velocity rows."""
    robot = kin.robot
    cols = []
    for j in range(robot.n):
        dq = np.zeros(robot.n)
        dq[j] = h
        tp, tm = kin.tip(q + dq).copy(), kin.tip(q - dq).copy()
        col = (tp.translation - tm.translation) / (2 * h)
        if robot.task is TaskKind.PLANAR:
            col = col[:2]
        elif robot.task is TaskKind.POSE:
            omega = pin.log3(tp.rotation @ tm.rotation.T) / (2 * h)
            col = np.concatenate([col, omega])
        elif robot.task is TaskKind.AXIS:  # the tool axis' tilt about a basis orthogonal to it
            omega = pin.log3(tp.rotation @ tm.rotation.T) / (2 * h)
            tool = kin.tip(q).rotation @ np.asarray(robot.tool_axis)
            col = np.concatenate([col, [np.cross(tool, b) @ omega for b in axis_basis(tool)]])
        cols.append(col)
    return np.column_stack(cols)


def test_jacobians_equal_central_differences(catalog, rng):
    for name, robot in catalog.items():
        kin = Kinematics(robot)
        for q in random_configurations(robot, rng, 100):
            jac = kin.jacobian(q)
            fd = _finite_difference_jacobian(kin, q)
            assert np.linalg.norm(jac - fd) <= 1e-6 * np.linalg.norm(jac), name


def test_null_vector_is_unit_and_orthogonal(catalog, rng):
    for name, robot in catalog.items():
        kin = Kinematics(robot)
        for q in random_configurations(robot, rng, 100):
            v, norm = kin.null_vector(q)
            assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-12), name
            jac = kin.jacobian(q)
            # Relative to each row's size: the rows have different units.
            assert (np.abs(jac @ v) <= 1e-10 * np.linalg.norm(jac, axis=1) + 1e-15).all(), name


def test_null_vector_orientation_is_continuous(catalog):
    """The cofactor null vector does not flip sign between nearby configurations."""
    robot = catalog["pa10"]
    kin = Kinematics(robot)
    q0 = np.array([0.3, 0.5, -0.4, 1.2, 0.3, -0.8, 0.2])
    prev, _ = kin.null_vector(q0)
    for t in np.linspace(0, 1, 200):
        v, _ = kin.null_vector(q0 + t * np.array([0.5, -0.3, 0.2, 0.4, -0.6, 0.3, 0.1]))
        assert v @ prev > 0.9
        prev = v


@settings(max_examples=100, deadline=None)
@given(axis=st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda a: np.linalg.norm(a) > 0.1),
       angle=st.floats(-3.0, 3.0))
def test_orientation_error_is_sin_angle_times_axis(axis, angle):
    """For R_d = R exp(θ k), the cross-product error is sin(θ) times the world axis."""
    axis = np.array(axis) / np.linalg.norm(axis)
    base = pin.exp3(np.array([0.3, -0.2, 0.5]))
    desired = pin.exp3(axis * angle) @ base
    assert orientation_error(base, desired) == pytest.approx(np.sin(angle) * axis, abs=1e-12)


def _well_conditioned(kin, q, threshold=0.02):
    jac = kin.jacobian(q)
    jac = jac / np.where(np.arange(kin.robot.m) < 3, kin.robot.scale, 1.0)[:, None]
    return np.linalg.svd(jac, compute_uv=False)[-1] > threshold


def test_ik_converges_from_nearby_seeds(catalog, rng):
    for name, robot in catalog.items():
        kin = Kinematics(robot)
        tried = 0
        for q in random_configurations(robot, rng, 400):
            if not _well_conditioned(kin, q):
                continue
            target = kin.task_point(q)
            result = kin.solve_ik(target, q + rng.normal(0, 0.1, robot.n))
            assert result.converged, (name, result)
            assert np.linalg.norm(kin.task_error(result.q, target)) < 1e-10
            tried += 1
            if tried == 40:
                break
        assert tried == 40, name


def test_ik_reports_failure_for_unreachable_targets(catalog, rng):
    planar = catalog["planar3r"]
    kin = Kinematics(planar)
    for _ in range(20):
        angle = rng.uniform(-np.pi, np.pi)
        target = TaskPoint(position=3.2 * np.array([np.cos(angle), np.sin(angle)]))
        result = kin.solve_ik(target, rng.uniform(-np.pi, np.pi, 3))
        assert not result.converged
        assert result.error > 0.05  # the best it did is honestly reported
    pa10 = catalog["pa10"]
    kin = Kinematics(pa10)
    far = TaskPoint(position=[2.0, 0.0, 0.5], rotation=np.eye(3))
    assert not kin.solve_ik(far, np.zeros(7) + 0.1).converged


def test_batched_task_errors_match_single(catalog, rng):
    """The batched error norm is |e| of the single-configuration error wherever the tip faces the
    target (rotations less than a quarter turn apart); beyond, where δo shrinks back towards 0
    at a half turn, it is the rotation angle, so no half-turned tip passes for a solution."""
    for name, robot in catalog.items():
        kin = Kinematics(robot)
        q = random_configurations(robot, rng, 20)
        target = kin.task_point(q[0] + 0.05)
        single = np.array([np.linalg.norm(kin.task_error(x, target)) for x in q])
        batch = task_errors_batch(robot, q, target)
        if robot.task is TaskKind.AXIS:
            _, rot = task_points_batch(robot, q)
            near = axis_facing(rot @ np.asarray(robot.tool_axis), target.axis)
            assert near[0], name
        elif robot.task is TaskKind.POSE:
            _, rot = task_points_batch(robot, q)
            near = facing(rot, target.rotation)
            assert near[0] and (~near).any(), name  # both cases drawn
            assert np.all(batch[~near] >= np.pi / 2 - 1e-12) and np.all(batch[~near] >= single[~near] - 1e-12), name
        else:
            near = np.ones(len(q), dtype=bool)
        assert batch[near] == pytest.approx(single[near], rel=1e-9, abs=1e-14), name


def test_a_half_turned_tip_is_no_ik_solution(catalog, rng):
    """δo = ½ Σ aₖ × dₖ vanishes when the tip is turned by π about any axis (two columns flip),
    so an IK stopping on |e| alone took such a tip for a solution."""
    for name in ("pa10", "panda", "iiwa14"):
        robot = catalog[name]
        kin = Kinematics(robot)
        for q0 in random_configurations(robot, rng, 3):
            reached = kin.task_point(q0)
            for flip in (np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0])):
                target = TaskPoint(position=reached.position, rotation=reached.rotation @ flip)
                assert np.linalg.norm(kin.task_error(q0, target)) < 1e-12  # the blind spot itself
                assert task_errors_batch(robot, q0[None], target)[0] > 3.0  # the angle, π
                q, ok, _ = solve_ik_batch(robot, target, q0[None], max_iterations=5)
                _, rot = task_points_batch(robot, q[ok])
                assert np.all(facing(rot, target.rotation)), name  # converged only where it faces
                single = kin.solve_ik(target, q0, max_iterations=5)
                assert not single.converged or task_errors_batch(robot, single.q[None], target)[0] < 1e-10, name
