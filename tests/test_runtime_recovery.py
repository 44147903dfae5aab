"""Run-time recovery (ft_ompl.runtime.recovery) and `ft-ompl recover`: certified recoveries on
the certificate, valid replanned ones (or a clear "not found") off it, trajectories within the
limits that never move the locked joint, and one-line errors on bad input."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ft_ompl.cli import main
from ft_ompl.robot.kinematics import task_errors_batch
from ft_ompl.methods.run import plan
from ft_ompl.planfile.format import load_plan, plan_to_json, save_plan
from ft_ompl.plans.result import PlanStatus
from ft_ompl.runtime.recovery import RecoveryInputError, context_for, recover_from
from ft_ompl.scenario.definition import load_scenario, scenario_from_dict
from ft_ompl.checking.validation import densify, point_at_fraction
from test_trajectory import check_limits, distance_to_polyline

SCENARIOS = Path(__file__).parent.parent / "scenarios"


@pytest.fixture(scope="module")
def corridor():
    result = plan(load_scenario(SCENARIOS / "planar3r_corridor.toml"))
    assert result.status is PlanStatus.CERTIFIED
    return result


@pytest.fixture(scope="module")
def panda():
    result = plan(load_scenario(SCENARIOS / "panda_pick_place.toml"))
    assert result.status is PlanStatus.CERTIFIED
    return result


@pytest.fixture(scope="module")
def pk():
    # Two disks well away from the straight segment (200, 0) -> (100, 100) (as in test_paredis_khosla).
    sc = scenario_from_dict({"robot": {"model": "planar", "links": [100, 100, 100]},
                             "task": {"start": [200, 0], "goal": [100, 100]},
                             "obstacles": [{"center": [-150, 120], "radius": 20}, {"center": [60, -200], "radius": 20}],
                             "planner": {"time_limit_s": 10}}, origin="test")
    result = plan(sc, "pk")
    assert result.status is PlanStatus.CERTIFIED
    return result


def check_recovery(result, rec, q, velocity=None):
    """A found recovery: starts at the measured state, never moves the locked joint, stays on
    its checked path within the limits, ends at rest on the goal."""
    sc = result.scenario
    j = rec.joint
    tr = rec.trajectory
    assert tr is not None and rec.path is not None
    assert np.array_equal(tr.q[0], q) and np.array_equal(rec.path[0], q)
    if velocity is not None:
        expected = np.array(velocity, dtype=float)
        expected[j] = 0.0
        assert np.allclose(tr.qd[0], expected)
    assert (tr.q[:, j] == q[j]).all() and (tr.qd[:, j] == 0.0).all() and (rec.path[:, j] == q[j]).all()
    check_limits(tr)
    res = sc.planner.collision_resolution
    assert distance_to_polyline(tr.q, rec.path).max() <= res
    assert not tr.qd[-1].any()
    assert float(task_errors_batch(sc.robot, tr.q[-1:], sc.goal)[0]) < 1e-6
    assert context_for(result).validator.check_polyline(rec.path)


def test_nominal_trajectory_in_the_plan_file(corridor, tmp_path):
    ctx = context_for(corridor)
    tr = ctx.nominal_trajectory
    check_limits(tr)
    res = corridor.scenario.planner.collision_resolution
    assert distance_to_polyline(tr.q, corridor.path).max() <= res
    assert np.array_equal(tr.q[0], corridor.path[0]) and np.array_equal(tr.q[-1], corridor.path[-1])
    assert "trajectory" not in plan_to_json(corridor)  # only when asked for
    corridor.trajectory = tr
    try:
        save_plan(corridor, tmp_path / "p.json")
    finally:
        corridor.trajectory = None
    back = load_plan(tmp_path / "p.json")
    assert np.array_equal(back.trajectory.q, tr.q) and back.trajectory.limits.source == "default"


@pytest.mark.parametrize("which", ["corridor", "panda"])
def test_200_locks_on_the_certificate_are_certified(which, request):
    corridor = request.getfixturevalue(which)  # a planar and a spatial certified plan
    rng = np.random.default_rng(0)
    cert = corridor.certificate
    prone = corridor.scenario.robot.failure_prone
    duration = context_for(corridor).nominal_trajectory.duration
    for k in range(200):
        joint = int(prone[k % len(prone)])
        if k % 2 == 0:  # moving, at a time along the nominal trajectory: brakes first
            rec = recover_from(corridor, joint, time=float(rng.uniform(0, duration)))
            assert rec.certified, rec.reason
            if k % 20 == 0:
                check_recovery(corridor, rec, rec.measured, rec.velocity)
        else:  # at rest on the path: exactly the certificate's own recovery
            t = float(rng.uniform())
            q, _ = point_at_fraction(corridor.path, t)
            rec = recover_from(corridor, joint, q=q)
            assert rec.certified and rec.source == "surface level set", rec.reason
            own = cert.recover(t, joint).configurations
            assert np.allclose(rec.path[-1], own[-1], atol=1e-9)
            if k % 20 == 1:
                check_recovery(corridor, rec, q)


def test_pk_certificate_hook(pk):
    rng = np.random.default_rng(1)
    for k in range(10):
        joint = int(pk.scenario.robot.failure_prone[k % 3])
        t = float(rng.uniform())
        q, _ = point_at_fraction(pk.path, t)
        rec = recover_from(pk, joint, q=q)
        assert rec.certified and rec.source == "pk alternate trajectory", rec.reason
        check_recovery(pk, rec, q)


@pytest.mark.parametrize("which", ["corridor", "panda"])
def test_perturbed_off_the_path(which, request):
    result = request.getfixturevalue(which)
    rng = np.random.default_rng(2)
    ctx = context_for(result)
    n = result.scenario.robot.n
    tried = outcomes = 0
    while tried < 12:
        q0, _ = point_at_fraction(result.path, float(rng.uniform()))
        q = q0 + np.radians(rng.uniform(0.5, 3.0, n)) * rng.choice([-1, 1], n)
        if not ctx.validator.states_valid(q[None])[0]:
            continue
        tried += 1
        joint = int(result.scenario.robot.failure_prone[tried % len(result.scenario.robot.failure_prone)])
        velocity = np.radians(rng.uniform(-20, 20, n)) if tried % 3 == 0 else None
        rec = recover_from(result, joint, q=q, velocity=velocity, budget=0.3)
        if rec.found:
            outcomes += 1
            check_recovery(result, rec, q, velocity)
            assert rec.certified or rec.reason.startswith("not certified")
        else:
            assert rec.status == "not_found" and "no recovery found within the budget" in rec.reason
    assert outcomes >= 6


def test_bad_input_raises(corridor):
    with pytest.raises(RecoveryInputError, match="does not exist"):
        recover_from(corridor, 3, q=corridor.path[0])
    with pytest.raises(RecoveryInputError, match="joint values"):
        recover_from(corridor, 0, q=corridor.path[0][:2])
    with pytest.raises(RecoveryInputError, match="not both"):
        recover_from(corridor, 0)
    with pytest.raises(RecoveryInputError, match="outside the nominal trajectory"):
        recover_from(corridor, 0, time=-1.0)


def _colliding(result) -> np.ndarray:
    ctx = context_for(result)
    rng = np.random.default_rng(3)
    for _ in range(100):
        q = rng.uniform(-np.pi, np.pi, (200, result.scenario.robot.n))
        bad = ~ctx.validator.states_valid(q)
        if bad.any():
            return q[np.argmax(bad)]
    raise AssertionError("no colliding configuration found")


def test_cli_recover(corridor, tmp_path, capsys):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan_to_json(corridor)))
    q, _ = point_at_fraction(corridor.path, 0.3)
    at = [f"{x:.12f}" for x in np.degrees(q)]
    assert main(["recover", str(path), "--joint", "2", "--at", *at, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "certified" and out["joint"] == 2 and out["trajectory"]["duration_s"] > 0
    assert main(["recover", str(path), "--joint", "1", "--time", "0.2", "--velocity-deg", "5", "5", "5"]) == 0
    assert "locked at" in capsys.readouterr().out
    bad = [
        ["--joint", "4", "--time", "0.1"],
        ["--joint", "0", "--time", "0.1"],
        ["--joint", "1", "--at", "1", "2"],
        ["--joint", "1", "--at", *[f"{x:.9f}" for x in np.degrees(_colliding(corridor))]],
        ["--joint", "1", "--time", "1e6"],
        ["--joint", "1", "--time", "0.1", "--velocity-deg", "1"],
    ]
    for args in bad:
        assert main(["recover", str(path), *args]) == 2, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err and "error" in err, err
    with pytest.raises(SystemExit) as exc:  # neither --time nor --at: argparse, still one line
        main(["recover", str(path), "--joint", "1"])
    assert exc.value.code == 2 and capsys.readouterr().err.count("\n") == 1


def test_cli_plan_trajectory(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", str(SCENARIOS / "planar3r_corridor.toml"), "--trajectory", "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads(out.read_text())
    assert printed["trajectory"]["duration_s"] == saved["trajectory"]["duration_s"] > 0
    traj = saved["trajectory"]
    assert len(traj["t"]) == len(traj["q"]) == len(traj["qd"]) and traj["limits"]["source"] == "default"
    assert math.isclose(traj["limits"]["velocity_deg_s"][0], 90.0)


def test_bench_recovery_reports_latency(tmp_path):
    from ft_ompl.bench.suite import measure_ratios

    (tmp_path / "corridor.toml").write_text((SCENARIOS / "planar3r_corridor.toml").read_text())
    out = measure_ratios("recovery", directory=str(tmp_path), locks=5, off_locks=2)
    assert out["corridor_on_certified"] == 1.0 and 0 < out["corridor_on_median_ms"] <= out["corridor_on_max_ms"]
    assert out["corridor_on_cpu_median_ms"] > 0 and 0 < out["corridor_off_median_ms"] <= out["corridor_off_max_ms"]
    assert out["corridor_speed_max_deg_s"] > 1.0  # the locks are at speed, along the brake-safe trajectory
    # two off-path locks: each found or not, and only a found recovery can be certified
    assert out["corridor_off_found"] in (0.0, 0.5, 1.0) and 0.0 <= out["corridor_off_certified"] <= out["corridor_off_found"]


@pytest.mark.parametrize("which", ["corridor", "panda"])  # a shaped surface (bisection) and a linear one
def test_level_walker_is_surface_recover_bit_for_bit(which, request):
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from ft_ompl.methods.surface.failure_surface import recover
    from ft_ompl.methods.surface.runtime import level_walker, surface_paths

    result = request.getfixturevalue(which)
    ctx = context_for(result)
    walker, surface = level_walker(ctx), result.certificate.surface
    vs = [v for v, _ in surface_paths(ctx)]
    prone = result.scenario.robot.failure_prone

    @settings(max_examples=25, deadline=None)
    @given(t=st.one_of(st.floats(0.0, 1.0), st.floats(0.0, 1e-6)), k=st.integers(0, len(prone) - 1), i=st.integers(0, min(len(vs), 6) - 1),
           value=st.floats(-4.0, 4.0), v=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=9))
    def check(t, k, i, value, v):
        joint = int(prone[k])
        kw = dict(validator=ctx.validator, kin=ctx.kinematics, goal=result.scenario.goal)
        fast, slow = walker.recover(vs[i], t, joint, **kw), recover(surface, vs[i], t, joint, **kw)
        assert np.array_equal(fast.configurations, slow.configurations)
        assert (fast.valid, fast.reason, fast.value) == (slow.valid, slow.reason, slow.value)
        shaped = max(surface.shape_joint, 0)
        assert np.array_equal(walker.solve_u(shaped, value, np.array(v)), surface.solve_u(shaped, value, np.array(v)))
        assert np.array_equal(walker.level_crossings(joint, value), surface.level_crossings(joint, value))

    check()
    kw = dict(validator=ctx.validator, kin=ctx.kinematics, goal=result.scenario.goal)
    for t in (1e-12, 1e-9, 1.84e-8, 1e-6):  # locks a hair past θs: the steep-level refinement runs
        for joint in prone:
            fast, slow = walker.recover(vs[0], t, int(joint), **kw), recover(surface, vs[0], t, int(joint), **kw)
            assert np.array_equal(fast.configurations, slow.configurations), (t, joint)


@pytest.mark.parametrize("which", ["corridor", "panda"])
def test_moving_lock_comes_back_straight_when_that_is_free(which, request):
    """After braking, the arm returns to the measured configuration on the (checked) straight
    segment from the stop, timed in closed form, then takes the certified recovery."""
    from ft_ompl.runtime.trajectory import braking

    result = request.getfixturevalue(which)
    ctx = context_for(result)
    rng = np.random.default_rng(4)
    prone = result.scenario.robot.failure_prone
    straight = 0
    for k in range(12):
        rec = recover_from(result, int(prone[k % len(prone)]),
                           time=float(rng.uniform(0.1, 0.9) * ctx.nominal_trajectory.duration))
        assert rec.certified, rec.reason
        check_recovery(result, rec, rec.measured, rec.velocity)
        brake = densify(braking(rec.measured, rec.velocity, ctx.limits).q, ctx.resolution)
        m = len(brake)
        if m < 2 or not ctx.validator.check_polyline(np.stack([brake[-1], rec.measured])):
            continue
        assert np.array_equal(rec.path[:m], brake)  # out along the braking motion...
        back = np.nonzero(np.abs(rec.path[m:] - rec.measured).max(axis=1) < 1e-12)[0]
        assert back.size  # ...and straight back to the measured configuration
        seg = rec.path[m - 1 : m + back[0] + 1]
        assert distance_to_polyline(seg, np.stack([brake[-1], rec.measured])).max() < 1e-9
        straight += 1
    assert straight >= 6


@pytest.mark.parametrize("which", ["corridor", "panda"])
def test_warm_up_loads_every_kernel_signature_a_recovery_uses(which, request):
    """The first lock costs what the others cost: the context's warm-up has loaded every
    compiled kernel of the run-time path with the argument types the recoveries use (a new
    signature would be compiled or loaded from the cache during the call)."""
    from ft_ompl.methods.surface import level_walk
    from ft_ompl.runtime import polyline_simplify

    result = request.getfixturevalue(which)
    ctx = context_for(result)
    kernels = [level_walk._interp, level_walk._evaluate, polyline_simplify._keep]
    if result.certificate.surface.shape_joint >= 0:
        kernels.append(level_walk._bisect)
    before = [len(k.signatures) for k in kernels]
    assert all(before)
    rng = np.random.default_rng(5)
    prone = result.scenario.robot.failure_prone
    for k in range(6):
        recover_from(result, int(prone[k % len(prone)]), time=float(rng.uniform(0, ctx.nominal_trajectory.duration)))
        q, _ = point_at_fraction(result.path, float(rng.uniform()))
        recover_from(result, int(prone[k % len(prone)]), q=q)
    assert [len(k.signatures) for k in kernels] == before
