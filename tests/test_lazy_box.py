"""Lazy recoverability's candidate box: the intervals of the necessary condition that a candidate
path must stay in (ft_ompl.methods.lazy.planner._admissible_box), against a brute force, and
the two answers it gives on the Panda's axis task: no candidate at all, or a search in the box."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ft_ompl.angles import TWO_PI
from ft_ompl.methods.lazy.planner import _NO_BOX, _NO_BOX_REASON, _admissible_box, _CandidateChecker


class _Arcs(SimpleNamespace):
    """The goal arcs' ranges of a `_CandidateChecker` (attributes as it holds them) with its own
    test of which ranges hold a value, without an OMPL space around it."""

    _offsets = _CandidateChecker._offsets
    arcs_holding = _CandidateChecker.arcs_holding


def _joined_on_line(a: float, b: float, intervals: np.ndarray, gap: float) -> bool:
    """Brute force: a path from a to b whose steps are at most `gap` can keep its value inside
    the union of the intervals (each value of a and b in one of them)."""
    a, b = min(a, b), max(a, b)
    reach = a
    grown = True
    while grown and reach < b - _ROUNDING:
        grown = False
        for lo, hi in intervals:
            if lo <= reach + gap + _ROUNDING and hi > reach:
                reach, grown = hi, True
    return reach >= b - _ROUNDING


_ROUNDING = 1e-9  # the brute force's values are shifted by whole turns, which rounds


def _joined(a: float, b: float, intervals: np.ndarray, gap: float, wrap: bool) -> bool:
    """As `_joined_on_line`; on the circle, the line through copies of the intervals shifted by
    whole turns, to some representative of b."""
    if not wrap:
        return _joined_on_line(a, b, intervals, gap)
    copies = np.vstack([intervals + k * TWO_PI for k in range(-6, 7)])
    return any(_joined_on_line(a, b + k * TWO_PI, copies, gap) for k in range(-4, 5))


@st.composite
def _problem(draw):
    """Ranges and values on a grid of 1/64 rad (exact in binary, so the brute force's rounding
    tolerance never joins values the method keeps apart), gaps likewise."""
    joints = draw(st.integers(1, 3))
    arcs = draw(st.integers(1, 4))
    grid = lambda lo, hi: st.integers(lo, hi).map(lambda k: k / 64)  # noqa: E731
    wrap = np.array(draw(st.lists(st.booleans(), min_size=joints, max_size=joints)))
    lo = np.array(draw(st.lists(st.lists(grid(-192, 160), min_size=joints, max_size=joints),
                                min_size=arcs, max_size=arcs)))
    span = np.array(draw(st.lists(st.lists(grid(0, 160), min_size=joints, max_size=joints),
                                  min_size=arcs, max_size=arcs)))
    gap = draw(st.sampled_from([0.0, 1 / 32, 5 / 16]))

    def points(count):  # each joint's value inside one of the arcs' ranges (the condition holds)
        out = np.empty((count, joints))
        for i in range(count):
            for f in range(joints):
                a = draw(st.integers(0, arcs - 1))
                out[i, f] = lo[a, f] + draw(grid(0, 64)) * span[a, f]
                if wrap[f]:  # any representative of it
                    out[i, f] += TWO_PI * draw(st.integers(-1, 1))
        return out

    return wrap, lo, span, gap, points(draw(st.integers(1, 5))), points(draw(st.integers(1, 5)))


@settings(max_examples=400, deadline=None)
@given(_problem())
def test_box_against_brute_force(problem):
    wrap, lo, span, gap, starts, goals = problem
    joints = lo.shape[1]
    checker = _Arcs(_joints=list(range(joints)), _wrap=wrap, _lo=lo, _span=span,
                              _full=wrap & (span >= TWO_PI))
    bounds = np.tile([-10.0, 10.0], (joints, 1))
    intervals = [np.stack([lo[:, f], lo[:, f] + span[:, f]], axis=1) for f in range(joints)]

    def joined(a, b):
        return all(_joined(a[f], b[f], intervals[f], gap, wrap[f]) for f in range(joints))

    def passes(q):  # the necessary condition with `tolerant`'s arithmetic, which lazy filters by
        t = q[:, None, :] - lo
        rel = np.where(wrap, np.mod(t, TWO_PI), t)
        return (checker._full | ((rel >= 0) & (rel <= span))).any(axis=1).all(axis=1)

    starts, goals = starts[passes(starts)], goals[passes(goals)]
    assume(len(starts) and len(goals))
    pair = np.array([[joined(s, g) for g in goals] for s in starts])
    out = _admissible_box(checker, bounds, starts, goals, gap)
    if out is None:  # nothing tells the points apart: only wrapping joints, each one interval
        assert wrap.all() and pair.all()
        return
    if not pair.any():
        assert out is _NO_BOX
        return
    box, in_s, in_g = out
    # Brute force: the class of start i is the starts and goals joined to it; the box is a class
    # with the most (start, goal) pairs.
    same = np.array([[joined(a, b) for b in starts] for a in starts])
    best = max(int(same[i].sum()) * int(pair[i].sum()) for i in range(len(starts)))
    assert int(in_s.sum()) * int(in_g.sum()) == best > 0
    first = int(np.argmax(in_s))
    assert (in_s == same[first]).all() and (in_g == pair[first]).all()
    limited = ~wrap
    inside = lambda q: ((q >= box[:, 0]) & (q <= box[:, 1]))[:, limited].all(axis=-1)  # noqa: E731
    assert inside(starts[in_s]).all() and inside(goals[in_g]).all()
    assert (box[wrap] == bounds[wrap]).all()  # a wrapping joint's bounds stay
    if limited.all():  # the box alone then tells the class apart
        assert (inside(starts) == in_s).all() and (inside(goals) == in_g).all()
    if gap == 0.0:  # every configuration of the box passes the condition on the limited joints
        rng = np.random.default_rng(0)
        q = rng.uniform(box[:, 0], box[:, 1], (200, joints))
        per_joint = ((q[:, None, :] >= lo) & (q[:, None, :] <= lo + span)).any(axis=1)
        assert per_joint[:, limited].all()


def test_wrapping_joints_keep_the_whole_space():
    checker = _Arcs(_joints=[0], _wrap=np.array([True]), _lo=np.array([[0.0]]), _span=np.array([[0.5]]),
                              _full=np.array([[False]]))
    assert _admissible_box(checker, np.array([[-4.0, 4.0]]), np.array([[0.1]]), np.array([[0.4]]), 0.01) is None


@pytest.fixture(scope="module")
def panda_axis_scenes():
    from ft_ompl.study.runners import _scene
    from ft_ompl.study.scenarios import StudySpec

    identity = StudySpec(counts=(0,), per_count=1, seed=0, methods=("lazy",), robot="panda", task="axis",
                         injections=0).identity()
    return lambda index: _scene(identity, 0, index)[0]


def test_no_candidate_is_a_definite_answer(panda_axis_scenes):
    """Study scene (0, 22): the start and goal samples share no box, so lazy answers at once
    instead of searching until its budget ends (it did, with the whole space sampled)."""
    from ft_ompl.methods.run import plan

    res = plan(panda_axis_scenes(22), "lazy", time_limit=30.0)
    assert res.status.value == "no_tolerant_path", (res.status, res.reason)
    assert res.reason == _NO_BOX_REASON


def test_a_gap_below_the_resolution_is_stepped_over(panda_axis_scenes):
    """Study scene (0, 33): joint 3's intervals are less than a resolution apart and the certified
    candidate steps across them, so its two ends must share a box (else the early answer would
    wrongly say no candidate exists); with the intervals merged without that tolerance they do not."""
    from ft_ompl.methods.lazy.planner import ForbiddenBalls, _candidate_space
    from ft_ompl.methods.run import plan
    from ft_ompl.plans.validator import make_validator

    scenario = panda_axis_scenes(33)
    res = plan(scenario, "lazy", time_limit=30.0)
    assert res.status.value == "certified", (res.status, res.reason)
    path, resolution = res.path, scenario.planner.collision_resolution
    bounds = np.tile([-4.0, 4.0], (scenario.robot.n, 1))
    _, checker = _candidate_space(bounds, make_validator(scenario, conservative=False), res.goal_manifolds.arcs,
                                  scenario.robot.failure_prone, ForbiddenBalls())
    assert checker.tolerant(path).all()
    ends = path[:1], path[-1:]
    assert _admissible_box(checker, bounds, *ends, resolution) is not _NO_BOX
    assert _admissible_box(checker, bounds, *ends, 0.0) is _NO_BOX


def test_the_box_holds_a_value_one_rounding_step_past_its_interval():
    """v - lo <= span holds for this v although v > lo + span in floating point: the condition
    admits it, so the box must hold it (OMPL would skip it as out of bounds)."""
    lo, span, v = -2.135042323682198, 1.8972988942744877, -0.23774342940771007
    assert v - lo <= span and v > lo + span
    checker = _Arcs(_joints=[0], _wrap=np.array([False]), _lo=np.array([[lo]]), _span=np.array([[span]]),
                              _full=np.array([[False]]))
    box, in_s, in_g = _admissible_box(checker, np.array([[-4.0, 4.0]]), np.array([[v]]), np.array([[lo]]), 0.01)
    assert in_s.all() and in_g.all() and box[0, 0] <= lo and box[0, 1] >= v
