"""The fixed-path baseline's speed-ups decide exactly what the plain checks decide:
the batched continuum check of segments, the per-link segment shortcut, the lock-value pre-test
and the compiled spatial tracking kernel."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ft_ompl.methods.pk.planner as pk_module
from ft_ompl.methods.pk import kernels as pk_kernels
from ft_ompl.methods.pk.planner import plan_pk
from ft_ompl.methods.pk.segments import _bound, data_rows, lower_groups, segments_valid
from ft_ompl.methods.pk.stages import lock_meets
from ft_ompl.robot.kinematics import TaskPoint, task_points_batch
from ft_ompl.plans.validator import make_validator
from ft_ompl.plans.result import PlanStatus
from ft_ompl.scenario.definition import scenario_from_dict
from ft_ompl.verification.verify import verify_plan

from conftest import random_configurations

SPHERES = [{"center": [0.45, 0.0, 0.35], "radius": 0.12}, {"center": [0.0, 0.5, 0.5], "radius": 0.15},
           {"center": [-0.3, -0.3, 0.2], "radius": 0.1}]


def pa10_scenario(conservative=True):
    # The thin chain model of the classic studies: the shortcut's savings below were sized on it.
    return scenario_from_dict({"robot": {"model": "pa10", "tool_length": 0.3, "link_radius": 0.05},
                               "task": {"start": {"position": [0.5, 0.2, 0.3], "orientation_rpy_deg": [180, 0, 0]},
                                        "goal": {"position": [0.5, -0.2, 0.3], "orientation_rpy_deg": [180, 0, 0]}},
                               "obstacles": SPHERES, "planner": {"conservative": conservative}}, origin="test")


@pytest.fixture(scope="module")
def segments():
    """PA-10 segments of the sizes the method checks (up to 20° per joint) among the spheres:
    200 random ones, and those of 4000 more with free ends that graze a sphere (their lowest
    clearance on a grid of 61 states within ±12 mm of contact), where bisection decides."""
    from ft_ompl.checking.collision import CollisionChecker

    rng = np.random.default_rng(7)
    sc = pa10_scenario()
    checker = CollisionChecker(sc.robot, sc.obstacles)
    a = random_configurations(sc.robot, rng, 4200)
    b = a + rng.uniform(-0.35, 0.35, a.shape)
    u = np.linspace(0.0, 1.0, 61)
    dense = checker.clearance_batch((a[:, None] + u[None, :, None] * (b - a)[:, None]).reshape(-1, sc.robot.n))
    low = dense.reshape(len(a), len(u)).min(axis=1)
    ends_free = (checker.clearance_batch(a) > 0) & (checker.clearance_batch(b) > 0)
    graze = 200 + np.nonzero((ends_free & (np.abs(low) < 1.2e-2))[200:])[0]
    assert len(graze) >= 60
    pick = np.concatenate([np.arange(200), graze])
    return a[pick], b[pick]


@pytest.mark.parametrize("conservative", [True, False])
def test_batched_segment_check_is_the_per_motion_check(segments, conservative):
    a, b = segments
    batched, single = make_validator(pa10_scenario(conservative)), make_validator(pa10_scenario(conservative))
    got = batched.segments_certified(a, b, chunk=257)  # chunks that split motions' runs of states
    want = np.array([single.polyline_certified(_dense(single, x, y)) for x, y in zip(a, b)])
    assert np.array_equal(got, want)
    assert 0 < got.sum() < len(got)  # both verdicts occur
    for key in ("states", "bisections", "near_contacts", "between_contacts"):
        assert getattr(batched.stats, key) == getattr(single.stats, key), key


def _dense(validator, x, y):
    from ft_ompl.checking.validation import densify

    return densify(np.vstack([x, y]), validator.resolution)


@pytest.mark.parametrize("conservative", [True, False])
def test_segment_shortcut_gives_the_validators_verdicts(segments, conservative):
    """With exact data rows at both ends, and with lower bounds at b from a nearby configuration
    (as at a landing point), the shortcut decides some segments itself and agrees with the
    validator on every one."""
    a, b = segments
    ours, ref = make_validator(pa10_scenario(conservative)), make_validator(pa10_scenario(conservative))
    want = ref.segments_valid(a, b)
    da, db = data_rows(ours, a), data_rows(ours, b)
    states = ours.stats.states
    got = segments_valid(ours, a, b, da, db)
    assert np.array_equal(got, want)
    # the shortcut did work the validator would have done: fewer states than its own check
    assert 0 < want.sum() and ours.stats.states - states < ref.stats.states
    near = b + np.random.default_rng(3).uniform(-0.01, 0.01, b.shape)
    got = segments_valid(ours, a, b, da, groups_b=lower_groups(ours, data_rows(ours, near), near, b))
    assert np.array_equal(got, want)


def test_compiled_box_bound_is_the_link_bound(segments):
    a, b = segments
    v = make_validator(pa10_scenario())
    da, db = data_rows(v, a), data_rows(v, b)
    assert np.allclose(_bound(v, a, b, da, db), v.links.bound(a, b, da, db), rtol=1e-12, atol=1e-12)


@given(values=st.lists(st.floats(-12.0, 12.0), min_size=0, max_size=30),
       x=st.lists(st.floats(-12.0, 12.0), min_size=1, max_size=10), step=st.floats(1e-3, 0.5), wraps=st.booleans())
@settings(max_examples=300, deadline=None)
def test_lock_meets_is_the_distance_to_the_nearest_value(values, x, step, wraps):
    v, xs = np.array(values, dtype=float), np.array(x)
    got = lock_meets(v, xs, step, wraps)
    for xi, g in zip(xs, got):
        d = np.abs(v - xi)
        if wraps:
            d = np.abs((v - xi + math.pi) % (2 * math.pi) - math.pi)
        brute = bool(v.size) and float(d.min()) <= step
        # Only distances within rounding of `step` may go either way; the test never rejects more.
        if not (v.size and abs(float(d.min()) - step) < 1e-8):
            assert g == brute
        assert g or not brute


def _planar(obstacles):
    return scenario_from_dict({"robot": {"model": "planar", "links": [100, 100, 100]},
                               "task": {"start": [200, 0], "goal": [100, 100]},
                               "obstacles": [{"center": list(c), "radius": r} for c, r in obstacles],
                               "planner": {"time_limit_s": 20}}, origin="test")


@pytest.mark.parametrize("obstacles", [[((-150.0, 120.0), 20.0), ((60.0, -200.0), 20.0)],
                                       [((120.0, 160.0), 30.0), ((230.0, 60.0), 15.0), ((-60.0, 150.0), 40.0)]])
def test_lock_pretest_only_skips_postures_the_landing_test_rejects(monkeypatch, obstacles):
    """The backward pass with the lock-value pre-test finds the same tolerant postures, plan and
    outcome as without it (every lock tracked), with fewer tracking steps."""
    sc = _planar(obstacles)
    fast = plan_pk(sc)
    monkeypatch.setattr(pk_module, "lock_meets", lambda values, x, step, wraps: np.ones(np.shape(x), dtype=bool))
    full = plan_pk(sc)
    assert fast.status == full.status and fast.reason == full.reason
    assert fast.stats.get("pk_acceptable_fraction") == full.stats.get("pk_acceptable_fraction")
    assert fast.stats.get("pk_blocked_at") == full.stats.get("pk_blocked_at")
    assert (fast.path is None) == (full.path is None)
    if fast.path is not None:
        assert np.array_equal(fast.path, full.path)
    assert fast.stats["pk_alternate_steps"] < full.stats["pk_alternate_steps"]


@pytest.mark.parametrize("name", ["pa10", "panda", "iiwa14"])
def test_spatial_tracking_kernel_matches_the_reference_kernel(catalog, name):
    """pk_kernels.track_locked_pose against pk_kernels.track_locked_batch from the same rows:
    the same converged flags, the same configurations to rounding, locked joints exact."""
    robot = catalog[name]
    rng = np.random.default_rng(5)
    base = random_configurations(robot, rng, 1)[0]
    pos, rot = task_points_batch(robot, base[None])
    target = TaskPoint(position=pos[0], rotation=rot[0])
    q = base + rng.normal(0.0, 0.08, (3000, robot.n))
    locked = rng.integers(-1, robot.n, len(q))
    d = robot.kernel_data
    args = (*d.chain, *target.kernel_target(), 1e-10, 12, 0.5, 1e-6)
    ref, ok_ref = pk_kernels.track_locked_batch(q, locked, *args)
    out, ok = pk_kernels.track_locked_pose(q, locked, *args)
    assert np.array_equal(ok, ok_ref) and 0.5 < ok.mean() < 1.0
    assert np.abs(out - ref)[ok].max() < 1e-9
    rows = np.nonzero(locked >= 0)[0]
    assert np.array_equal(out[rows, locked[rows]], q[rows, locked[rows]])


def test_pa10_down_is_still_certified_and_its_alternates_hold():
    """The bundled PA-10 scenario with the thin chain model of the classic studies (with the real
    links the baseline finds a path point without a tolerant posture): certified, and its
    alternate trajectories keep the locked joint, stay valid and end on the goal."""
    from pathlib import Path

    from ft_ompl.robot.kinematics import task_errors_batch
    from ft_ompl.scenario.definition import load_scenario

    sc = load_scenario(Path(__file__).parent.parent / "scenarios" / "pa10_down.toml")
    sc = replace(sc, robot=sc.robot.with_options(link_radius=0.05))
    result = plan_pk(replace(sc, planner=replace(sc.planner, time_limit=120.0)))
    assert result.status is PlanStatus.CERTIFIED, result.reason
    for joint in sc.robot.failure_prone:
        for t in (0.0, 0.5, 1.0):
            rec = result.certificate.recover(t, joint)
            assert rec.valid, rec.reason
            assert np.all(rec.configurations[:, joint] == rec.configurations[0, joint])
            assert task_errors_batch(sc.robot, rec.configurations[-1:], sc.goal)[0] < 1e-9
            assert sc.robot.within_limits(rec.configurations).all()
    # A certified spatial plan survives >= 50 reduced-space injections, and the
    # certificate's own recovery at each of those locks holds too.
    report = verify_plan(result, injections=50, seed=2, time_limit=1.0, clock="cpu")
    assert report.recovered == 50 and report.certificate_recovered == 50 and report.survived



@pytest.fixture(scope="module")
def grazing(segments):
    """(scenario, a, b) triples: segments whose densified states are all free but which touch a
    sphere between two of them (the sphere grown until the segment's lowest clearance, found on a
    fine grid away from the states, is −0.1 mm, or +0.02 mm: a near-contact)."""
    from ft_ompl.checking.collision import CollisionChecker, Sphere

    a, b = segments
    sc = pa10_scenario()
    sphere = sc.obstacles[0]
    one = replace(sc, obstacles=(sphere,))
    checker = CollisionChecker(one.robot, one.obstacles)
    u = np.linspace(0.0, 1.0, 2001)
    out = []
    for x, y in zip(a, b):
        c = checker.clearance_batch(x[None] + u[:, None] * (y - x)[None])
        k = int(np.argmin(c))
        states = max(1, math.ceil(np.abs(y - x).max() / sc.planner.collision_resolution - 1e-12))
        if not 0.0 < c[k] < 0.2 or abs(u[k] * states - round(u[k] * states)) < 0.3:
            continue  # far from the sphere, or closest at a checked state
        for grow in (c[k] + 1e-4, c[k] - 2e-5):
            grown = replace(one, obstacles=(Sphere(center=sphere.center, radius=sphere.radius + grow),))
            dense = _dense(make_validator(grown), x, y)
            if (CollisionChecker(grown.robot, grown.obstacles).clearance_batch(dense) > 0).all():
                out.append((grown, x, y))
        if len(out) >= 24:
            break
    return out


def test_batched_segment_check_finds_contacts_between_free_states(segments, grazing):
    """On grazing segments (fixture) the batched check fails what the per-motion check fails."""
    a, b = segments
    failed = 0
    for grown, x, y in grazing:
        batched, single = make_validator(grown), make_validator(grown)
        want = single.polyline_certified(_dense(single, x, y))
        assert batched.segments_certified(np.vstack([a[:50], x]), np.vstack([b[:50], y]))[-1] == want
        failed += not want
    assert failed >= 3  # segments failed with every state free


@pytest.mark.parametrize("conservative", [True, False])
def test_segment_shortcut_on_grazing_segments(grazing, conservative):
    """Where the margin is a fraction of a millimetre the shortcut decides nothing wrongly."""
    for grown, x, y in grazing:
        grown = replace(grown, planner=replace(grown.planner, conservative=conservative))
        ours, ref = make_validator(grown), make_validator(grown)
        ends = np.vstack([x, y])
        rows = data_rows(ours, ends)
        assert segments_valid(ours, x[None], y[None], rows[:1], rows[1:]) == ref.segments_valid(x[None], y[None])


def test_segments_the_shortcut_certifies_are_free_on_a_fine_grid():
    """Physical check of the shortcut's bound: short segments starting near a sphere (clearance
    below 5 cm), some of them moving into it; every one the shortcut certifies (data rows at
    both ends, no halving) is free at 400 states along it."""
    from ft_ompl.checking.collision import CollisionChecker

    rng = np.random.default_rng(11)
    sc = pa10_scenario()
    v = make_validator(sc)
    checker = CollisionChecker(sc.robot, sc.obstacles)
    a = random_configurations(sc.robot, rng, 20000)
    c = checker.clearance_batch(a)
    a = a[(c > 0) & (c < 0.05)][:1500]
    b = a + rng.uniform(-0.3, 0.3, a.shape)
    cb = checker.clearance_batch(b)
    a, b = a[cb > 0], b[cb > 0]
    got = segments_valid(v, a, b, data_rows(v, a), data_rows(v, b), levels=0)
    u = np.linspace(0.0, 1.0, 400)
    free = (checker.clearance_batch((a[:, None] + u[None, :, None] * (b - a)[:, None]).reshape(-1, sc.robot.n))
            .reshape(len(a), len(u)) > 0).all(axis=1)
    assert got.sum() > 50 and (~free).sum() >= 5  # both kinds occur
    assert not (got & ~free).any()


def test_bench_cases_are_seeded_and_bad_before_trees_are_input_errors(capsys):
    from pathlib import Path

    from ft_ompl.bench.pk import _scenario, spatial_cases
    from ft_ompl.cli import main

    scenarios = Path(__file__).parent.parent / "scenarios"
    cases = spatial_cases(str(scenarios), 0, 4)
    assert cases == spatial_cases(str(scenarios), 0, 4) and cases != spatial_cases(str(scenarios), 1, 4)
    spatial = [c for c in cases if c["shift"] is None]
    assert spatial and all("planar" not in c["name"] for c in cases)
    moved = _scenario(cases[-1])
    plain = _scenario({**cases[-1], "shift": None})
    offset = moved.goal.position - plain.goal.position
    assert np.allclose(offset, cases[-1]["shift"]) and 0 < np.abs(offset).max() <= 0.12
    assert np.array_equal(moved.goal.rotation, plain.goal.rotation) and moved.planner.time_limit == 300.0
    assert main(["bench", "pk-spatial", "--before", str(scenarios)]) == 2
    assert main(["bench", "collision", "--before", str(scenarios.parent)]) == 2
    err = capsys.readouterr().err
    assert "not a source tree" in err and "pk-spatial only" in err
