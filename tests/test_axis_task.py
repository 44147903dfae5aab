"""Axis tasks (m = 5): the tool point and the tool axis' direction, its roll free."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ft_ompl.kernels import chain as chain_kernels
from ft_ompl.methods.run import plan
from ft_ompl.plans.result import PlanStatus
from ft_ompl.robot.catalog import catalog_robot
from ft_ompl.robot.kinematics import Kinematics, TaskPoint, axis_basis, solve_ik_batch, task_errors_batch, tip_batch
from ft_ompl.scenario.definition import load_scenario
from ft_ompl.selfmotion.manifolds import trace_manifolds
from ft_ompl.verification.verify import verify_plan

SCENARIOS = Path(__file__).parent.parent / "scenarios"
TOOL = (0.0, 0.6, 0.8)


@pytest.fixture(scope="module")
def ur5():
    return catalog_robot("ur5", tool_axis=TOOL)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6), st.lists(st.floats(-0.3, 0.3), min_size=6, max_size=6))
def test_error_is_zero_on_the_target_and_the_jacobian_is_its_derivative(ur5, q, dq):
    q, dq = np.array(q), np.array(dq)
    kin = Kinematics(ur5)
    on = kin.task_point(q)
    assert np.abs(kin.task_error(q, on)).max() < 1e-14
    assert task_errors_batch(ur5, q[None], on)[0] < 1e-14
    target = kin.task_point(q + dq)
    err, jac = kin._error_and_jacobian(q, target)
    h = 1e-6
    fd = np.column_stack([-(kin.task_error(q + h * e, target) - kin.task_error(q - h * e, target)) / (2 * h)
                          for e in np.eye(6)])
    assert np.abs(jac - fd).max() < 1e-7
    # The compiled kernel computes the same error and Jacobian.
    data = ur5.kernel_data
    k_err, k_jac = chain_kernels.error_and_jacobian(q, *data.chain[:5], data.task, data.scale,
                                                    *target.kernel_target(ur5.tool_axis))
    assert np.abs(k_err - err).max() < 1e-12 and np.abs(k_jac - jac).max() < 1e-12


def test_the_tool_axis_and_its_basis(ur5):
    rng = np.random.default_rng(1)
    for a in rng.normal(size=(20, 3)):
        a /= np.linalg.norm(a)
        b1, b2 = axis_basis(a)
        assert np.allclose(np.cross(b1, b2), a) and abs(b1 @ a) < 1e-12
    q = rng.uniform(-2, 2, 6)
    _, rot = tip_batch(ur5, q[None])
    assert np.allclose(Kinematics(ur5).task_point(q).axis, rot[0] @ np.array(TOOL))


def test_the_half_turn_is_no_solution(ur5):
    """The axis rows vanish where the tool points the opposite way; that is rejected."""
    kin = Kinematics(ur5)
    q = np.array([0.3, -1.2, 1.4, -1.7, -1.1, 0.4])
    at = kin.task_point(q)
    flipped = TaskPoint(position=at.position, axis=-at.axis)
    assert np.abs(kin.task_error(q, flipped)[3:]).max() < 1e-12  # the rows alone cannot tell
    assert task_errors_batch(ur5, q[None], flipped)[0] > 3.0  # the error norm does (the angle)
    assert not kin.solve_ik(flipped, q, max_iterations=3).converged
    sols, ok, _ = solve_ik_batch(ur5, flipped, np.random.default_rng(0).uniform(-3, 3, (64, 6)))
    tools = tip_batch(ur5, sols[ok])[1] @ np.array(TOOL)
    assert ok.any() and (tools @ flipped.axis > 0.999999).all()  # every solution points along the axis


def test_manifold_samples_are_on_the_task_and_every_joint_moves(ur5):
    kin = Kinematics(ur5)
    target = TaskPoint(position=[0.45, 0.05, 0.2], axis=[0, 0, -1])
    manifolds = trace_manifolds(ur5, target, rng=np.random.default_rng(0))
    assert manifolds
    for m in manifolds:
        assert task_errors_batch(ur5, m.samples, target).max() < 1e-9
        assert (np.ptp(m.samples, axis=0) > np.radians(5)).all()  # an angled tool: all six move
    flange = catalog_robot("ur5")  # the tool along the last joint's axis: only that joint moves
    for m in trace_manifolds(flange, target, rng=np.random.default_rng(0)):
        spread = np.ptp(m.samples, axis=0)
        assert (spread[:5] < 1e-6).all() and spread[5] > np.pi
    assert kin.robot.r == 1


def test_the_bundled_ur5_scenario_is_certified_and_survives_injections():
    result = plan(load_scenario(SCENARIOS / "ur5_angled_tool.toml"))
    assert result.status is PlanStatus.CERTIFIED, result.reason
    assert result.scenario.robot.failure_prone == tuple(range(6))
    report = verify_plan(result, injections=60, seed=1, time_limit=0.5)
    assert report.survived and report.recovered == report.certificate_recovered == 60
    assert report.mesh_contacts == []  # the real arm's meshes, not only the capsules


BAD = [
    ('model = "ur5"', 'position = [0.45, 0.05, 0.2]\naxis = [0, 0, 0]', "task.start.axis"),
    ('model = "panda"', 'position = [0.45, 0.05, 0.2]\naxis = [0, 0, -1]', "task.start.axis"),
    ('model = "iiwa14"\ntool_axis = [0, 0, 1]', 'position = [0.45, 0.05, 0.2]\norientation_rpy_deg = [180, 0, 0]',
     "robot.tool_axis"),
    ('model = "ur5"\ntool_axis = [0, 0, 0]', 'position = [0.45, 0.05, 0.2]\naxis = [0, 0, -1]', "robot.tool_axis"),
    ('model = "ur5"', 'position = [0.45, 0.05, 0.2]', "task.start"),
    ('model = "ur5"', 'position = [0.45, 0.05, 0.2]\naxis = [0, 0, -1]\norientation_rpy_deg = [180, 0, 0]',
     "task.start.axis"),
]


@pytest.mark.parametrize("robot,start,key", BAD)
def test_bad_axis_input_exits_2_naming_the_key(tmp_path, robot, start, key):
    path = tmp_path / "bad.toml"
    path.write_text(f"[robot]\n{robot}\n[task.start]\n{start}\n[task.goal]\nposition = [0.45, -0.05, 0.2]\n"
                    "axis = [0, 0, -1]\n")
    out = subprocess.run([sys.executable, "-m", "ft_ompl.cli", "info", str(path)], capture_output=True, text=True)
    assert out.returncode == 2 and key in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_an_axis_task_that_leaves_r_2_loads_and_the_surface_refuses_it_naming_lazy(tmp_path):
    """A 7-joint arm with an axis task (r = 2) loads; the failure surface refuses it in one line
    naming the redundancy and lazy recoverability (exit 2, no traceback)."""
    path = tmp_path / "panda_axis.toml"
    path.write_text('[robot]\nmodel = "panda"\ntask = "axis"\n[task.start]\nposition = [0.45, 0.05, 0.2]\n'
                    'axis = [0, 0, -1]\n[task.goal]\nposition = [0.45, -0.05, 0.2]\naxis = [0, 0, -1]\n')
    info = subprocess.run([sys.executable, "-m", "ft_ompl.cli", "info", str(path)], capture_output=True, text=True)
    assert info.returncode == 0 and "r=2" in info.stdout, info.stderr
    out = subprocess.run([sys.executable, "-m", "ft_ompl.cli", "plan", str(path), "--method", "surface"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "r = 2: use --method lazy" in out.stderr and "Traceback" not in out.stderr, \
        out.stderr


def test_the_fixed_path_baseline_refuses_an_axis_task():
    out = subprocess.run([sys.executable, "-m", "ft_ompl.cli", "plan", str(SCENARIOS / "ur5_angled_tool.toml"),
                          "--method", "pk"], capture_output=True, text=True)
    assert out.returncode == 2 and "not axis tasks" in out.stderr and "Traceback" not in out.stderr
