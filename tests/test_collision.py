import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ft_ompl.checking.collision import Box, CapsuleObstacle, CollisionChecker, FclCollisionChecker, Sphere
from ft_ompl.robot.geometry import segment_point_distance, segment_segment_distance

from conftest import random_configurations

coords = st.floats(-2, 2)
point3 = st.lists(coords, min_size=3, max_size=3).map(np.array)


def _dense(p, q, k=400):
    t = np.linspace(0, 1, k)[:, None]
    return p + t * (q - p)


@settings(max_examples=200, deadline=None)
@given(p1=point3, q1=point3, p2=point3, q2=point3)
def test_segment_distance_is_the_minimum_over_points(p1, q1, p2, q2):
    exact = segment_segment_distance(p1, q1, p2, q2)
    a, b = _dense(p1, q1), _dense(p2, q2)
    brute = np.linalg.norm(a[:, None] - b[None], axis=-1).min()
    step = (np.linalg.norm(q1 - p1) + np.linalg.norm(q2 - p2)) / 399
    # Nearly parallel pairs lose precision to cancellation in a·e - b² (~1e-8 of the length).
    assert exact <= brute + 1e-8
    assert exact >= brute - step - 1e-12
    # Degenerate and parallel cases reduce to point distances.
    assert segment_segment_distance(p1, p1, p2, q2) == pytest.approx(segment_point_distance(p2, q2, p1), abs=1e-8)


def test_parallel_and_collinear_segments():
    a0, a1 = np.array([0.0, 0, 0]), np.array([1.0, 0, 0])
    assert segment_segment_distance(a0, a1, np.array([0.5, 1, 0]), np.array([2, 1, 0])) == pytest.approx(1.0)
    assert segment_segment_distance(a0, a1, np.array([2.0, 0, 0]), np.array([3, 0, 0])) == pytest.approx(1.0)
    assert segment_segment_distance(a0, a1, np.array([0.5, 0, 0]), np.array([3, 0, 0])) == pytest.approx(0.0)


def _random_obstacles(robot, rng, count):
    d, s = robot.workspace_dim, robot.reach
    obs = []
    while len(obs) < count:
        center, radius = rng.uniform(-s, s, d), rng.uniform(0.03, 0.25) * s
        if np.linalg.norm(center) > radius + 0.3 * s:  # keep clear of the base, or nothing is free
            obs.append(Sphere(center=tuple(center), radius=float(radius)))
    obs.append(CapsuleObstacle(p0=tuple(rng.uniform(-s, s, d)), p1=tuple(rng.uniform(-s, s, d)), radius=0.04 * s))
    return obs


def test_analytic_and_fcl_agree_on_random_configurations(catalog, rng):
    """2,500 random configurations per catalog arm (25,000 in all), each against 10 obstacles."""
    for name, robot in catalog.items():
        obstacles = _random_obstacles(robot, rng, 10)
        analytic = CollisionChecker(robot, obstacles)
        reference = FclCollisionChecker(robot, obstacles)
        q = random_configurations(robot, rng, 2_500)
        ca = analytic.clearance_batch(q)
        cf = reference.clearance_batch(q)
        free = analytic.is_free_batch(q)
        assert 0.02 < free.mean() < 0.98, name  # both outcomes are exercised
        assert np.array_equal(free, reference.is_free_batch(q)), name
        assert np.array_equal(free, cf > 0), name
        apart = (ca > 0) & (cf > 0)
        assert np.abs(ca - cf)[apart].max() < 1e-9, name
        # fcl's penetration depth comes from EPA and is only approximate (the more so the deeper
        # two capsules overlap: the URDF arms' enclosing capsules are thick).
        assert np.abs(ca - cf)[~apart].max() < 5e-3 * robot.reach, name


def test_self_collision_is_detected(catalog):
    robot = catalog["pa10"]
    checker = CollisionChecker(robot, [])
    # Elbow folded right back (joint 4 at 180°): the forearm lies on the upper arm.
    assert not checker.is_free(np.array([0, 0.5, 0, np.pi, 0, 0, 0]))
    assert checker.is_free(np.array([0, 0.5, 0, 1.0, 0, 0, 0]))
    assert CollisionChecker(robot, [], self_collision=False).is_free(np.array([0, 0.5, 0, np.pi, 0, 0, 0]))


def test_planar_disk_clearance_by_hand(catalog):
    robot = catalog["planar3r"]  # unit links, zero radius
    checker = CollisionChecker(robot, [Sphere(center=(1.5, 0.5), radius=0.2)])
    # Straight along x: the disk centre is 0.5 above the arm.
    assert checker.clearance(np.zeros(3)) == pytest.approx(0.3)
    thick = CollisionChecker(robot.with_options(link_radius=0.1), [Sphere(center=(1.5, 0.5), radius=0.2)])
    assert thick.clearance(np.zeros(3)) == pytest.approx(0.2)


def test_boxes_go_through_fcl(catalog):
    robot = catalog["planar3r"]
    box = Box(center=(1.5, 0.6), size=(1.0, 0.4))  # lower edge at y = 0.4
    checker = CollisionChecker(robot, [box])
    assert checker.clearance(np.zeros(3)) == pytest.approx(0.4, abs=1e-9)
    assert not checker.is_free(np.array([0.3, 0.0, 0.0]))


@settings(max_examples=300, deadline=None)
@given(a=point3, b=point3, center=point3, half=st.lists(st.floats(0.05, 1.0), min_size=3, max_size=3),
       rpy=st.lists(st.floats(-3.2, 3.2), min_size=3, max_size=3), planar=st.booleans())
def test_segment_box_distance_is_exact(a, b, center, half, rpy, planar):
    import pinocchio as pin

    from ft_ompl.kernels.collision import _seg_box_d2

    d = 2 if planar else 3
    rot = pin.rpy.rpyToMatrix(0.0, 0.0, rpy[2]) if planar else pin.rpy.rpyToMatrix(*rpy)
    rot = np.ascontiguousarray(rot[:d, :d])
    a, b, c, h = a[:d], b[:d], center[:d], np.array(half[:d])
    exact = np.sqrt(_seg_box_d2(a, b, c, rot, h, d))
    t = np.linspace(0, 1, 4001)[:, None]
    local = (a + t * (b - a) - c) @ rot
    brute = np.sqrt((np.maximum(np.abs(local) - h, 0) ** 2).sum(axis=1)).min()
    assert exact <= brute + 1e-12
    assert exact >= brute - np.linalg.norm(b - a) / 4000 - 1e-12


def test_box_flags_agree_with_fcl(catalog, rng):
    import pinocchio as pin

    for name, robot in catalog.items():
        d, s = robot.workspace_dim, robot.reach
        boxes = []
        while len(boxes) < 8:
            c = rng.uniform(-s, s, d)
            if np.linalg.norm(c) < 0.4 * s:
                continue
            rot = pin.rpy.rpyToMatrix(0, 0, rng.uniform(-3, 3)) if d == 2 else pin.rpy.rpyToMatrix(*rng.uniform(-3, 3, 3))
            boxes.append(Box(center=tuple(c), size=tuple(rng.uniform(0.2, 0.6, d) * s), rotation=tuple(map(tuple, rot))))
        q = random_configurations(robot, rng, 3000)
        mine = CollisionChecker(robot, boxes).is_free_batch(q)
        assert 0.02 < mine.mean() < 0.98, name
        assert np.array_equal(mine, FclCollisionChecker(robot, boxes).is_free_batch(q)), name
