"""The one forward-kinematics kernel and the compiled task error / Jacobian, against pinocchio,
on every catalog robot at random configurations."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ft_ompl.kernels import chain as chain_kernels, fk as fk_kernels
from ft_ompl.robot.kernel_data import KernelData
from ft_ompl.robot.kinematics import Kinematics, TaskPoint, chain_points_batch
from ft_ompl.robot.catalog import CATALOG

from conftest import random_configurations

ROOT = Path(__file__).resolve().parent.parent


def _pinocchio_frames(robot, q):
    """Joint origins (n, 3), joint axes in the world (n, 3) and the tip frame, from pinocchio."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    origins = np.array([data.oMi[k].translation for k in range(1, robot.n + 1)])
    axes = np.array([data.oMi[k].rotation @ robot.axes[k - 1] for k in range(1, robot.n + 1)])
    return origins, axes, data.oMf[robot.tip_frame]


@pytest.mark.parametrize("name", sorted(CATALOG))
def test_fk_kernel_matches_pinocchio(catalog, rng, name):
    robot = catalog[name]
    data = robot.kernel_data
    q = random_configurations(robot, rng, 40)
    origins, tips, tip_rots, zs = fk_kernels.chain_frames_batch(q, data.rot, data.trans, data.axes, data.tip_rot,
                                                                data.tip_trans)
    scale = robot.reach
    for b in range(len(q)):
        ref_o, ref_z, ref_tip = _pinocchio_frames(robot, q[b])
        np.testing.assert_allclose(origins[b], ref_o, atol=1e-12 * scale)
        np.testing.assert_allclose(zs[b], ref_z, atol=1e-12)
        np.testing.assert_allclose(tips[b], ref_tip.translation, atol=1e-12 * scale)
        np.testing.assert_allclose(tip_rots[b], ref_tip.rotation, atol=1e-12)
        # The collision kernels' chain points: base, joint origins, tip (planar arms: the
        # closed-form chain in the plane, which pinocchio puts at z = 0).
        pts = np.empty((data.point_count, robot.workspace_dim))
        fk_kernels.robot_points(q[b], *data.points, pts)
        ref = np.vstack([np.zeros(3), ref_o, ref_tip.translation])[:, : robot.workspace_dim]
        np.testing.assert_allclose(pts[: robot.n + 2], ref, atol=1e-12 * scale)
        # the end points of capsules off the chain (URDF arms): placed as pinocchio places them
        seg = robot.capsule_segments_at(q[b])[..., : robot.workspace_dim]
        np.testing.assert_allclose(pts[data.link_a], seg[:, 0], atol=1e-12 * scale)
        np.testing.assert_allclose(pts[data.link_b], seg[:, 1], atol=1e-12 * scale)
    # The numpy batch path goes through the same kernel.
    np.testing.assert_allclose(chain_points_batch(robot, q)[:, -1, : robot.workspace_dim],
                               tips[:, : robot.workspace_dim], atol=1e-12 * scale)


def _target(kin, robot, q_target):
    if robot.m == 5:  # an axis task: the tool point and the direction of its axis
        return kin.task_point(q_target)
    tip = kin.tip(q_target)
    k = robot.workspace_dim if robot.is_planar else 3
    rot = tip.rotation.copy() if robot.m == 6 else None
    return TaskPoint(position=tip.translation[:k].copy(), rotation=rot)


@pytest.mark.parametrize("name", sorted(CATALOG))
def test_compiled_task_error_and_jacobian_match_pinocchio(catalog, rng, name):
    """chain_kernels.error_and_jacobian (the tracer's and the pk baseline's) against
    `Kinematics._error_and_jacobian` (pinocchio): the same unitless error e = x* - f(q) and the
    same matrix A with A dq ≈ e, at random configurations and targets."""
    robot = catalog[name]
    kin = Kinematics(robot)
    q = random_configurations(robot, rng, 20)
    targets = random_configurations(robot, rng, 20)
    for qb, qt in zip(q, targets):
        target = _target(kin, robot, qt)
        err, jac = chain_kernels.error_and_jacobian(qb, *robot.kernel_data.chain, *target.kernel_target(robot.tool_axis))
        ref_err, ref_jac = kin._error_and_jacobian(qb, target)
        assert err.shape == (robot.m,) and jac.shape == (robot.m, robot.n)
        np.testing.assert_allclose(err, ref_err, atol=1e-12)
        np.testing.assert_allclose(jac, ref_jac, atol=1e-12)
    # And the error vanishes at the target configuration itself.
    target = _target(kin, robot, targets[0])
    err, _ = chain_kernels.error_and_jacobian(targets[0], *robot.kernel_data.chain, *target.kernel_target(robot.tool_axis))
    assert np.linalg.norm(err) < 1e-13


def test_kernel_data_is_built_once_per_robot_and_read_only(catalog):
    robot = catalog["pa10"]
    data = robot.kernel_data
    assert isinstance(data, KernelData) and robot.kernel_data is data
    assert data.rot.shape == (7, 3, 3) and data.trans.shape == (7, 3) and data.axes.shape == (7, 3)
    assert data.link_a.dtype == np.int64 and len(data.link_a) == len(robot.capsules)
    assert len(data.pair_i) == len(robot.self_collision_pairs) > 0
    with pytest.raises(ValueError):
        data.rot[0, 0, 0] = 2.0
    # A changed robot gets its own record (capsule radius changes the link radii).
    other = robot.with_options(link_radius=0.2)
    assert other.kernel_data is not data and np.all(other.kernel_data.link_r == 0.2)
    # Without self collision the capsule arguments carry no pairs.
    assert len(data.capsules(False)[3]) == 0 and len(data.capsules(True)[3]) == len(data.pair_i)


@pytest.mark.parametrize("name", ["pa10", "iiwa14"])
def test_locked_arm_tracking_kernel_on_a_spatial_arm(catalog, rng, name):
    """The pk baseline's compiled locked-arm tracking (pk_kernels.track_locked_batch) on a
    7-DOF pose task: the locked joint keeps its value exactly, the tracked task error is below
    the tolerance (checked with pinocchio), and the result is the configuration pinocchio's
    damped least squares with the same joint locked reaches from the same seed."""
    from ft_ompl.methods.pk.planner import track_locked

    robot = catalog[name]
    kin = Kinematics(robot)
    q = random_configurations(robot, rng, 60)
    locked = np.arange(len(q)) % robot.n

    def sigma_min(qb, target, j):
        return np.linalg.svd(np.delete(kin._error_and_jacobian(qb, target)[1], j, axis=1), compute_uv=False)[-1]

    tested = 0
    for b in range(len(q)):
        # Away from the locked arm's singularities (below 0.05 both solvers damp their steps
        # and the continuation of the IK solution is not unique).
        if sigma_min(q[b], _target(kin, robot, q[b]), locked[b]) < 0.05:
            continue
        tested += 1
        # A target a small step away, reachable with joint locked[b] held (moved by the others).
        step = rng.normal(0.0, 0.02, robot.n)
        step[locked[b]] = 0.0
        target = _target(kin, robot, q[b] + step)
        out, ok = track_locked(robot, q[b : b + 1], locked[b], target, tol=1e-10)
        assert ok[0]
        assert out[0, locked[b]] == q[b, locked[b]]  # exactly, not approximately
        assert np.linalg.norm(kin.task_error(out[0], target)) < 1e-10
        ref = kin.solve_ik(target, q[b], locked_joint=int(locked[b]), tol=1e-13)
        assert ref.converged
        # Both solve the same square system near one solution: they differ by at most the
        # residual errors over the smallest singular value of the locked arm's Jacobian.
        assert np.linalg.norm(out[0] - ref.q) <= 2.0 * (1e-10 + 1e-13) / sigma_min(ref.q, target, locked[b])
    assert tested >= 12



def test_chain_frames_has_one_specialisation_for_all_its_callers(tmp_path):
    """Every caller passes with_axes typed as a plain bool: compiled on an empty cache
    (a fresh interpreter), the collision kernels' chain points (no axes) and the task error and
    Jacobian (axes) of a spatial arm leave chain_frames with one signature; a literal True or
    False in a caller adds a Literal[bool] one, a second compile of chain_frames."""
    code = ("import numpy as np; from numba import types; from ft_ompl.kernels import chain as chain_kernels, fk as fk_kernels; "
            "from ft_ompl.robot.catalog import CATALOG; robot = CATALOG['pa10'](); data = robot.kernel_data; "
            "q = np.zeros(robot.n); pts = np.empty((data.point_count, 3)); "
            "fk_kernels.robot_points(q, *data.points, pts); "
            "chain_kernels.error_and_jacobian(q, *data.chain[:5], data.task, data.scale, np.zeros(3), np.eye(3)); "
            "s = fk_kernels.chain_frames.signatures; print(len(s), s[0][-1] == types.boolean if s else None)")
    assert _on_empty_cache(code, tmp_path).split() == ["1", "True"]


def test_tracer_kernels_compile_one_specialisation(tmp_path):
    """On an empty cache (a fresh interpreter), the kernel warm-up of a spatial scenario compiles
    every kernel of the tracer, the kinematics and small_linalg exactly once (a second
    specialisation, e.g. from a literal flag or another array layout, is seconds of compiling)."""
    code = ("from ft_ompl.kernels.cache import CompileClock; from ft_ompl.methods.warmup import warm_up; "
            "from ft_ompl.scenario.definition import load_scenario; "
            f"sc = load_scenario({str(ROOT / 'scenarios' / 'pa10_down.toml')!r}); "
            "clock = CompileClock().__enter__(); warm_up(sc); clock.__exit__(); "
            "mods = ('ft_ompl.kernels.chain.', 'ft_ompl.kernels.fk.', 'ft_ompl.kernels.small_linalg.'); "
            "ours = {k: v[0] for k, v in clock.kernels.items() if k.startswith(mods)}; "
            "print(len(ours), sorted(k for k, c in ours.items() if c != 1))")
    out = _on_empty_cache(code, tmp_path)
    count, repeated = out.strip().split(" ", 1)
    assert int(count) >= 10 and repeated == "[]", out


def _on_empty_cache(code: str, tmp_path) -> str:
    """The standard output of `code` run in a fresh interpreter on an empty kernel cache, every
    kernel compiled on first use (no ahead-of-time module: what these tests are about)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "FT_OMPL_CACHE_DIR")}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    env["FT_OMPL_AOT"] = "0"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout
