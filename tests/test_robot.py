import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ft_ompl.robot.kinematics import Kinematics, chain_points_batch
from ft_ompl.robot.model import RobotError, TaskKind, dh_robot, planar_robot
from ft_ompl.robot.catalog import CATALOG

from conftest import random_configurations


@settings(max_examples=60, deadline=None)
@given(
    links=st.lists(st.floats(0.1, 200.0), min_size=2, max_size=6),
    data=st.data(),
)
def test_planar_forward_kinematics_is_the_hand_formula(links, data):
    robot = planar_robot(links)
    q = np.array(data.draw(st.lists(st.floats(-7, 7), min_size=len(links), max_size=len(links))))
    phi = np.cumsum(q)
    x = sum(l * np.cos(p) for l, p in zip(links, phi))
    y = sum(l * np.sin(p) for l, p in zip(links, phi))
    scale = sum(links)
    assert Kinematics(robot).task_point(q).position == pytest.approx([x, y], abs=1e-12 * scale)
    assert chain_points_batch(robot, q[None])[0, -1] == pytest.approx([x, y], abs=1e-12 * scale)


def test_catalog_sizes(catalog):
    expected = {"planar3r": (3, 2), "pa10_planar": (3, 2), "pa10": (7, 6), "iiwa14": (7, 6),
                "panda": (7, 6), "xarm7": (7, 6), "ur5": (6, 5), "ur10": (6, 5)}
    assert set(expected) == set(CATALOG)
    for name, (n, m) in expected.items():
        robot = catalog[name]
        assert (robot.n, robot.m, robot.r) == (n, m, n - m), name


def test_pa10_dh_zero_pose_and_planar_version(catalog):
    pa10 = catalog["pa10"]
    # Straight up at q = 0: 0.315 + 0.45 + 0.50 + d7 (0.08 at the flange).
    assert Kinematics(pa10).task_point(np.zeros(7)).position == pytest.approx([0, 0, 1.345], abs=1e-12)
    assert pa10.failure_prone == (0, 1, 2, 4, 5, 6)  # joint 4 has no self-motion
    planar = catalog["pa10_planar"]
    assert planar.link_lengths == (0.45, 0.50, 0.45)
    assert np.degrees(planar.limits[:, 1]) == pytest.approx([90, 135, 160])


def test_iiwa_dh_matches_a_numpy_dh_product(catalog, rng):
    robot = catalog["iiwa14"]
    d = [0.36, 0, 0.42, 0, 0.40, 0, 0.126]
    alpha = np.radians([-90, 90, 90, -90, -90, 90, 0])
    kin = Kinematics(robot)
    for q in random_configurations(robot, rng, 20):
        t = np.eye(4)
        for k in range(7):
            c, s, ca, sa = np.cos(q[k]), np.sin(q[k]), np.cos(alpha[k]), np.sin(alpha[k])
            t = t @ np.array([[c, -s * ca, s * sa, 0], [s, c * ca, -c * sa, 0], [0, sa, ca, d[k]], [0, 0, 0, 1]])
        tip = kin.tip(q)
        assert tip.translation == pytest.approx(t[:3, 3], abs=1e-12)
        assert tip.rotation == pytest.approx(t[:3, :3], abs=1e-12)
    assert np.degrees(robot.limits[:, 1]) == pytest.approx([170, 120, 170, 120, 170, 120, 175])


def test_urdf_arms_keep_their_urdf_limits(catalog):
    panda = catalog["panda"]
    assert panda.joint_names[0] == "panda_joint1" and panda.n == 7  # fingers locked away
    assert panda.limits[3, 1] < 0  # the Panda's elbow never straightens
    assert not panda.wraps.any()


def test_batched_chain_points_equal_pinocchio(catalog, rng):
    for name, robot in catalog.items():
        q = random_configurations(robot, rng, 30)
        pts = chain_points_batch(robot, q)
        for k in range(len(q)):
            ref = robot.chain_points_at(q[k])[:, : pts.shape[2]]
            assert pts[k] == pytest.approx(ref, abs=1e-12), name


def test_capsules_skip_zero_length_links(catalog):
    from ft_ompl.robot.catalog import catalog_robot

    pa10 = catalog_robot("pa10", link_radius=0.05)  # the chain-capsule model
    # Spherical shoulder and wrist: column, upper arm, forearm, tool.
    assert [c.a for c in pa10.capsules] == [1, 3, 5, 7]
    assert pa10.self_collision_pairs == ((0, 2), (0, 3), (1, 3))
    assert catalog["planar3r"].self_collision_pairs == ()


def test_zero_radius_and_options(catalog):
    robot = catalog["planar3r"].with_options(link_radius=0.0, failure_prone=[0, 2])
    assert all(c.radius == 0 for c in robot.capsules)
    assert robot.failure_prone == (0, 2)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(links=[1.0, 0.0, 1.0]), "link 2"),
        (dict(links=[1.0, -1.0]), "link 2"),
        (dict(links=[1.0]), "at least 2"),
        (dict(links=[1, 1], limits=[[1.0, -1.0], [0, 1]]), "lower limit"),
        (dict(links=[1, 1], failure_prone=[2]), "does not exist"),
        (dict(links=[1, 1], link_radius=-0.1), "radius"),
    ],
)
def test_bad_robot_descriptions_raise(kwargs, message):
    with pytest.raises(RobotError, match=message):
        planar_robot(**kwargs)


def test_dh_needs_enough_joints_for_the_task():
    with pytest.raises(RobotError, match="cannot do a task"):
        dh_robot(a=[0, 0, 0], d=[0, 0, 0], alpha=[0, 0, 0], task=TaskKind.POSE)


def test_pa10_capsules_ride_on_the_links_they_model(catalog, rng):
    """The PA-10's fitted capsules sit on its own chain: in random configurations the arm's axis
    (the chain from the base to the tool tip) lies inside the union of the capsules, each capsule
    moves with the joint it names, and the tool rod ends at the tip."""
    from ft_ompl.robot.catalog import PA10_LINK_CAPSULES, pa10
    from ft_ompl.robot.geometry import segment_point_distance

    robot = pa10(tool_length=0.3)
    assert robot.geometry == "fitted"
    assert [(c.link, c.a) for c in robot.capsules][:-1] == [(row[0], row[1]) for row in PA10_LINK_CAPSULES]
    assert robot.capsules[-1].link == "tool"
    for q in rng.uniform(-np.pi, np.pi, size=(20, 7)):
        seg = robot.capsule_segments_at(q)
        chain = robot.chain_points_at(q)
        assert np.allclose(seg[-1, 1], chain[-1])  # the tool rod ends at the tip
        axis = np.concatenate([np.linspace(a, b, 25) for a, b in zip(chain[:-1], chain[1:])])
        inside = np.zeros(len(axis), dtype=bool)
        for (p0, p1), c in zip(seg, robot.capsules):
            inside |= segment_point_distance(p0, p1, axis) <= c.radius
        assert inside.all()
    # Thicker than the thin chain model everywhere it matters, and the thin model stays available.
    assert min(c.radius for c in robot.capsules) > 0.035
    thin = pa10(link_radius=0.05)
    assert thin.geometry == "capsules" and {c.radius for c in thin.capsules} == {0.05}
    # Same-frame and adjacent-frame capsules are never a self-collision pair.
    for i, j in robot.self_collision_pairs:
        assert abs(robot.capsules[i].a - robot.capsules[j].a) > 1
