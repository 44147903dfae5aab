"""Self-motion sets of r >= 2 (sampled), against the planar 4R's closed forms."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from planar4r_closed_form import goal_set, post_failure_set

from ft_ompl.plans.validator import make_validator
from ft_ompl.robot.kinematics import TaskPoint, task_errors_batch
from ft_ompl.robot.model import planar_robot
import tomllib

from ft_ompl.scenario.definition import scenario_from_dict
from ft_ompl.selfmotion.sets import LINK, SampleGrid, circular_range, close_pairs_of, sample_self_motion_set

LINKS = [1.0, 0.8, 0.6, 0.4]
H = math.radians(5.0)
ROBOT = planar_robot(LINKS)

SCENARIO = """
name = "planar4r-disks"
[robot]
model = "planar"
links = [1.0, 0.8, 0.6, 0.4]
[task]
start = [1.9, 0.4]
goal = [0.4, 1.8]
[[obstacles]]
center = [1.1, 1.2]
radius = 0.25
[[obstacles]]
center = [-0.6, 1.0]
radius = 0.3
[[obstacles]]
center = [0.2, -0.9]
radius = 0.3
"""


def _point(radius: float, angle: float) -> TaskPoint:
    return TaskPoint(position=np.array([radius * math.cos(angle), radius * math.sin(angle)]))


def _nearest(samples: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Max-norm distance on the torus from each q to the nearest sample (scipy's periodic
    KD-tree, independent of the sampler's own neighbour kernels)."""
    from scipy.spatial import cKDTree

    box = np.where(ROBOT.wraps, 2 * math.pi, 1e4)
    shift = np.where(ROBOT.wraps, 0.0, 5e3)

    def embed(x):
        return np.minimum(np.mod(x + shift, box), np.nextafter(box, 0))

    return cKDTree(embed(samples), boxsize=box).query(embed(q), k=1, p=np.inf)[0]


@settings(max_examples=4, deadline=None)
@given(radius=st.floats(0.35, 2.65), angle=st.floats(-math.pi, math.pi))
def test_samples_are_on_the_task_and_cover_the_closed_form_set(radius, angle):
    target = _point(radius, angle)
    s = sample_self_motion_set(ROBOT, target, step=H, rng=np.random.default_rng(1))
    assert len(s.samples) > 100 and not s.truncated
    assert float(task_errors_batch(ROBOT, s.samples, target).max()) < 1e-9
    exact = goal_set(LINKS, target.position, grid=180)
    assert float(_nearest(s.samples, exact).max()) <= H  # every point of the set within h of a sample


@settings(max_examples=4, deadline=None)
@given(radius=st.floats(0.35, 2.65), angle=st.floats(-math.pi, math.pi))
def test_per_joint_ranges_and_kappa_match_the_closed_form(radius, angle):
    target = _point(radius, angle)
    s = sample_self_motion_set(ROBOT, target, step=H, rng=np.random.default_rng(2))
    exact = goal_set(LINKS, target.position, grid=360)
    kappa = s.kappa()
    for i in range(4):
        lo, hi = circular_range(exact[:, i], LINK * H)
        assert abs(kappa[i] - (hi - lo)) <= 2 * H, (i, math.degrees(kappa[i]), math.degrees(hi - lo))
    # a range's values are reached: each value of a grid of the range has a sample within h
    for r in s.ranges():
        for i in range(4):
            values = np.linspace(r[i, 0], r[i, 1], 50)
            gap = np.abs(np.mod(values[:, None] - s.samples[None, s.component == 0, i] + math.pi, 2 * math.pi) - math.pi)
            assert gap.min(axis=1).max() <= LINK * H


def test_post_failure_configurations_match_the_closed_form():
    target = _point(1.7, 0.9)
    s = sample_self_motion_set(ROBOT, target, step=H, rng=np.random.default_rng(3))
    rng = np.random.default_rng(0)
    for joint in range(4):
        value = float(s.samples[rng.integers(len(s.samples)), joint])
        q = s.post_failure_configurations(joint, value)
        assert len(q) > 5
        assert np.all(q[:, joint] == value)
        assert float(task_errors_batch(ROBOT, q, target).max()) < 1e-9
        exact = post_failure_set(LINKS, target.position, joint, value)
        # the post-failure set (a curve here) is covered: every exact point near a returned one
        assert float(_nearest(q, exact).max()) <= 2 * LINK * H, joint


def test_necessary_condition_against_brute_force():
    """At start-set samples θ and each joint i: a free goal configuration with q_i = θ_i exists
    (the closed form, checked by the validator) iff the set says so, wherever the brute force
    gives the same answer 2h either side (the sampled ranges are exact to the resolution)."""
    sc = scenario_from_dict(tomllib.loads(SCENARIO))
    valid = make_validator(sc, conservative=False).states_valid
    goal = sample_self_motion_set(sc.robot, sc.goal, step=H, rng=np.random.default_rng(4), valid=valid)
    start = sample_self_motion_set(sc.robot, sc.start, step=H, rng=np.random.default_rng(5), valid=valid)
    assert 0.05 < goal.free.mean() < 0.95
    rng = np.random.default_rng(1)
    theta = start.samples[start.free][rng.choice(int(start.free.sum()), 60, replace=False)]

    def brute(i: int, c: float) -> bool:
        q = post_failure_set(LINKS, sc.goal.position, i, c, grid=720)
        return bool(len(q) and valid(q).any())

    compared, outcomes = 0, set()
    for th in theta:
        for i in range(4):
            c = float(th[i])
            answers = {brute(i, c + d) for d in (-2 * H, 0.0, 2 * H)}
            if len(answers) == 1:
                (expected,) = answers
                assert bool(goal.reaches(th[None], [i])[0]) == expected, (th, i)
                compared += 1
                outcomes.add(expected)
    assert compared > 150 and outcomes == {True, False}
    # all joints at once: the condition is the conjunction
    both = goal.reaches(theta, range(4))
    assert np.array_equal(both, np.all([goal.reaches(theta, [i]) for i in range(4)], axis=0))


def test_r1_arms_are_traced_not_sampled():
    with pytest.raises(ValueError, match="r = 1"):
        sample_self_motion_set(planar_robot([1.0, 1.0, 1.0]), _point(1.5, 0.0))


def test_cli_manifold_and_measure_sample_the_set(tmp_path, capsys):
    import json

    from ft_ompl.cli import main

    path = tmp_path / "p4r.toml"
    path.write_text(SCENARIO)
    figure = tmp_path / "set.png"
    assert main(["manifold", str(path), "--which", "goal", "--step-deg", "6", "--plot", str(figure)]) == 0
    text = capsys.readouterr().out
    assert "self-motion set of dimension r = 2" in text and "component 1:" in text and "κ (deg)" in text
    assert figure.stat().st_size > 10_000
    assert main(["manifold", str(path), "--which", "goal", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["redundancy"] == 2 and out["components"] >= 1 and len(out["kappa_deg"]) == 4
    assert 0 < out["free_fraction"] < 1 and len(out["ranges_deg"]) == out["components"]
    assert main(["measure", str(path), "--json"]) == 0
    kappa = json.loads(capsys.readouterr().out)["kappa_deg"]
    assert np.allclose(kappa, out["kappa_deg"], atol=2 * math.degrees(H))  # goal set of both (same point, 5 deg)
    assert main(["manifold", str(path), "--step-deg", "0"]) == 2
    assert main(["plan", str(path), "--method", "surface"]) == 2
    assert "r = 2: use --method lazy" in capsys.readouterr().err


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 40), data=st.data())
def test_greedy_keep_is_the_greedy_thinning_in_index_order(n, data):
    """The compiled thinning against its definition: in index order, a point still kept drops
    every later point it is close to; the pairs may come in any order."""
    from ft_ompl.kernels.entries import greedy_keep

    pairs = sorted({tuple(sorted(p)) for p in data.draw(st.lists(
        st.tuples(st.integers(0, max(n - 1, 0)), st.integers(0, max(n - 1, 0))), max_size=120)) if p[0] != p[1]})
    shuffled = data.draw(st.permutations(pairs)) if pairs else []
    first = np.array([i for i, _ in shuffled], dtype=np.int64)
    second = np.array([j for _, j in shuffled], dtype=np.int64)
    expected = np.ones(n, dtype=bool)
    for i, j in pairs:  # sorted by the first index
        if expected[i]:
            expected[j] = False
    assert np.array_equal(greedy_keep(first, second, n), expected)


def _torus_distances(robot, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(A, B) max-norm distances, on the circle for the wrapping joints (brute force)."""
    d = np.abs(a[:, None, :] - b[None, :, :])
    d = np.where(robot.wraps, np.minimum(np.mod(d, 2 * math.pi), 2 * math.pi - np.mod(d, 2 * math.pi)), d)
    return d.max(axis=2)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 7), count=st.integers(0, 300), distance_deg=st.floats(0.5, 200.0),
       spread=st.floats(0.05, 3.0), data=st.data())
def test_neighbour_kernels_are_the_brute_force_on_the_torus(seed, n, count, distance_deg, spread, data):
    """Close pairs and points near samples, from the compiled grid, are exactly the brute-force
    ones under the max-norm on the torus: any mix of wrapping and limited joints, samples given
    as any representative (±2πk), clustered or spread, distances from below a cell to beyond the
    circle, and queries on both sides of the distance."""
    from ft_ompl.robot.model import planar_robot as arm

    rng = np.random.default_rng(seed)
    wraps = np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)))
    limits = np.array([(-np.inf, np.inf) if w else (-3.0, 3.0) for w in wraps])
    robot = arm([1.0] * n, limits=limits)
    assert robot.wraps.tolist() == wraps.tolist()
    centre = rng.uniform(-3, 3, n)
    q = centre + spread * rng.normal(size=(count, n))
    q = np.where(wraps, q + 2 * math.pi * rng.integers(-2, 3, (count, n)), np.clip(q, -3, 3))
    distance = math.radians(distance_deg)
    want = np.argwhere(np.triu(_torus_distances(robot, q, q) <= distance, 1)) if count else np.zeros((0, 2))
    got = close_pairs_of(robot, q, distance)
    assert got.shape[1] == 2 and (got[:, 0] < got[:, 1]).all()
    assert np.array_equal(got[np.lexsort((got[:, 1], got[:, 0]))], want.reshape(-1, 2))
    x = (q[rng.integers(0, count, 200)] if count else np.zeros((200, n))) + rng.uniform(-2, 2, (200, n)) * distance
    for within in (distance, 0.5 * distance):
        expected = (_torus_distances(robot, x, q) <= within).any(axis=1) if count else np.zeros(200, dtype=bool)
        assert np.array_equal(SampleGrid(robot, q, distance).near(x, within), expected)
    with pytest.raises(ValueError):
        SampleGrid(robot, q, distance).near(x, 2 * distance)
