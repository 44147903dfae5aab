"""The fixed-path failure-tolerance method of Paredis and Khosla, for redundancy r = 1
(docs/design.md §8). C. J. J. Paredis and P. K. Khosla, "Fault tolerant task execution through
global trajectory planning", Reliability Engineering and System Safety 53 (1996) 225-235.

Their problem fixes the end-effector path, not just its ends. With the Cartesian path
discretised at P points x_0 … x_{P-1} (default: the straight segment start -> goal, through any
waypoints; `cartesian_path`):

1. **Preimages**: the self-motion samples at every path point (`PathPreimage`; the planar 3R
   closed form, continuation otherwise), collision checked.
2. **Backward tolerance**: at the last point every free posture is tolerant. Going backward, a
   free posture q at point k is tolerant to a lock of joint j if the arm with q_j frozen — a
   non-redundant arm for r = 1, whose alternate trajectory is the unique continuous IK solution
   from q — steps to x_{k+1} (damped least squares, `track_locked`) with every joint moving at
   most `max_joint_step` (continuity: a larger jump means the locked arm passes a singularity or
   leaves its workspace), the joint-space segment is free at the collision resolution, and it
   lands on a posture of x_{k+1}'s preimage that is tolerant to j. The landing point is looked
   up at the nearest preimage sample (within one manifold step). Acceptable = free and
   tolerant to every failure-prone joint. A path point without acceptable postures ends the
   search at once (every path must pass it).
3. **Regions and graph**: acceptable samples that are neighbours on a manifold form connected
   regions; a posture of point k links to a posture of point k+1 when it is one of the three
   nearest acceptable samples there (at most `max_joint_step` away per joint) and the segment
   between them is free; inside a region the arm may self-move (the end effector waits on the
   path). A shortest-path search (Dijkstra, joint-space length) over this sample graph — whose
   quotient by the regions is Paredis and Khosla's region graph — joins the start preimage to the
   goal's.
4. **Validation**: the nominal path (one or more postures per path point, joined linearly and
   sampled at the resolution) is checked by running the alternate trajectory of every sampled
   state for every failure-prone joint (batched). A posture whose state fails is removed and
   the search repeated (at most `repairs` times), so the certificate is checked, not assumed.

Cost: about P · e · |F| locked-arm tracking steps for the backward pass (e postures per
preimage), each a few Newton iterations and a segment check, plus M · |F| validated alternate
trajectories for a nominal path of M states; the result's `stats` counts both
(`pk_alternate_steps`, `pk_validated_trajectories`).

Speed (docs/design.md §8's cost): the backward pass tracks only locks whose value lies
within one manifold step of a posture tolerant to that lock at the next point (`lock_meets`, a
necessary condition of the landing test), tracks spatial arms with an allocation-free compiled
kernel (`pk_kernels`), and decides most segments from per-link clearances at their ends
(`pk_segments`) before the validator's batched check; none of it changes a verdict.

Modules: the stages on one point or one lock (`pk_stages`), segment checks (`pk_segments`), the
search graph (`pk_graph`), the certificate (`pk_certificate`); this module runs them.

The certificate (`PKPlan`) carries the Cartesian path and the nominal path; `recover(t, joint)`
is the alternate trajectory after `joint` locks at fraction t of the nominal path: the locked
arm tracks the rest of the Cartesian path from there, joint `joint` exactly constant, ending on
the goal task point. `ft-ompl verify` checks it like the surface certificate's recovery paths.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from ft_ompl.angles import nearest_representative
from ft_ompl.methods.pk.certificate import PKPlan
from ft_ompl.methods.pk.graph import Search, realise, sample_graph, shortest
from ft_ompl.methods.pk.segments import lower_groups, segments_valid
from ft_ompl.methods.pk.stages import PathPreimage, alternate_trajectories, cartesian_path, lock_meets, track_locked
from ft_ompl.robot.kinematics import TaskPoint
from ft_ompl.plans.validator import make_validator
from ft_ompl.selfmotion.scenario_manifolds import trace_target
from ft_ompl.plans.result import PlanResult, PlanStatus
from ft_ompl.robot.model import Robot
from ft_ompl.selfmotion.manifolds import TaskManifolds
from ft_ompl.checking.validation import PathValidator

if TYPE_CHECKING:
    from ft_ompl.scenario.definition import Scenario

# PKPlan (pk_certificate), PathPreimage, cartesian_path, track_locked and alternate_trajectories
# (pk_stages) are re-exported here, where the method's users have always imported them from.
__all__ = ["PKOptions", "PKPlan", "PathPreimage", "cartesian_path", "track_locked", "plan_pk",
           "alternate_trajectories"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class PKOptions:
    """Settings of the fixed-path method.

    cartesian_step: largest distance between consecutive path points, in the scenario's length
        unit (default: the reach times the manifold step, i.e. 10.5 for a planar 3R with links of
        100 at 2°: the tip moves about as far between path points as between manifold samples).
    angle_step: largest tip rotation between consecutive path points for pose tasks (rad).
    max_joint_step: largest change of any joint in one tracking step between path points (rad);
        beyond it the alternate trajectory is taken to be discontinuous.
    neighbours: candidate postures at point k+1 linked to each posture at point k.
    repairs: how many postures validation may remove before the search gives up.
    """

    cartesian_step: float | None = None
    angle_step: float = math.radians(1.0)
    max_joint_step: float = math.radians(20.0)
    neighbours: int = 3
    repairs: int = 8


# --- the planner ----------------------------------------------------------------------------------------


class _Stopped(Exception):
    """The budget ran out inside a preimage's clearance checks."""


# Samples per batch of a preimage's clearance checks, between two looks at the budget: a whole
# preimage of a spatial arm at once took 0.09-0.12 CPU-s, more than a small budget's slack.
CLEARANCE_BATCH = 256


def _clearances(validator: PathValidator, q: np.ndarray, stop: Callable[[], bool]) -> np.ndarray:
    """validator.clearance(q) in batches, raising _Stopped when `stop()` says the budget is out."""
    parts = []
    for a in range(0, len(q), CLEARANCE_BATCH):
        if stop():
            raise _Stopped
        parts.append(validator.clearance(q[a:a + CLEARANCE_BATCH]))
    return np.concatenate(parts) if parts else np.zeros(0)


def _preimage(scenario: Scenario, target: TaskPoint, validator: PathValidator, rng: np.random.Generator,
              stop: Callable[[], bool] = lambda: False) -> PathPreimage:
    """The preimage of a path point, with the clearances of its samples (computed once, as the
    free test of the manifold samples; raises _Stopped when `stop()` fires meanwhile)."""
    stash: list[np.ndarray] = []

    def valid(q: np.ndarray) -> np.ndarray:
        c = _clearances(validator, q, stop)
        stash.append(c)
        return c > 0

    tm = trace_target(scenario, target, valid, rng)
    pre = PathPreimage.from_manifolds(tm, scenario.robot.n)
    return pre.with_clearance(np.concatenate(stash) if stash else np.zeros(0))


def _backward_step(robot: Robot, points: Sequence[TaskPoint], k: int, search: Search, validator: PathValidator,
                   options: PKOptions, step: float) -> None:
    """tolerant[j][k] for every failure-prone j from tolerant[j][k+1] (docs/design.md §8 step 3)."""
    pre, nxt = search.pre[k], search.pre[k + 1]
    joints = list(robot.failure_prone)
    free = np.nonzero(pre.free)[0]
    for j in joints:
        search.tolerant[j][k] = np.zeros(len(pre), dtype=bool)
    if free.size == 0 or not joints:
        return
    q0 = np.tile(pre.q[free], (len(joints), 1))
    locked = np.repeat(np.array(joints), free.size)
    # Only locks whose value can meet a tolerant posture of the next point are tracked.
    meets = np.concatenate([lock_meets(nxt.q[search.tolerant[j][k + 1], j], pre.q[free, j], step, bool(robot.wraps[j]))
                            for j in joints])
    new, conv = q0.copy(), np.zeros(len(q0), dtype=bool)
    tried = np.nonzero(meets)[0]
    if tried.size:
        new[tried], conv[tried] = track_locked(robot, q0[tried], locked[tried], points[k + 1])
    search.counters.steps += tried.size
    ok = conv & (np.abs(new - q0).max(axis=1) <= options.max_joint_step)
    idx = np.nonzero(ok)[0]
    if idx.size:
        near, dist = search.lookup(k + 1, robot).query(new[idx])
        near_rep = nearest_representative(nxt.q[near[:, 0]], new[idx], robot.wraps)
        tol_next = np.stack([search.tolerant[j][k + 1] for j in joints])  # (J, N')
        row_joint = np.searchsorted(np.array(joints), locked[idx])
        lands = (dist[:, 0] <= step) & tol_next[row_joint, near[:, 0]]
        idx = idx[lands]
    ca = np.tile(pre.clearance[free], len(joints))
    ok[:] = False
    if idx.size:
        # The landing point's clearances, bounded from below by its nearest sample's.
        cb = validator.clearance_lower_bound(nxt.clearance[near[:, 0]][lands], near_rep[lands], new[idx])
        groups_b = lower_groups(validator, search.rows(k + 1, validator)[near[:, 0]][lands], near_rep[lands], new[idx])
        data_a = np.tile(search.rows(k, validator)[free], (len(joints), 1))[idx]
        ok[idx] = segments_valid(validator, q0[idx], new[idx], data_a, groups_b=groups_b, clear_a=ca[idx], clear_b=cb)
    ok = ok.reshape(len(joints), free.size)
    for r, j in enumerate(joints):
        search.tolerant[j][k][free] = ok[r]


def plan_pk(scenario: Scenario, *, validator: PathValidator | None = None, should_stop: Callable[[], bool] | None = None,
            rng: np.random.Generator | None = None, start_manifolds: TaskManifolds | None = None,
            goal_manifolds: TaskManifolds | None = None, options: PKOptions | None = None,
            waypoints: Sequence[TaskPoint] | None = None) -> PlanResult:
    """Plan with the fixed-path method (module docstring). Returns a `PlanResult` of method
    "pk": `certified` with a `PKPlan` certificate, `no_tolerant_path` (stats `pk_failure`:
    "blocked" — some path point has no free posture; "intolerant" — free postures but none
    acceptable; "disconnected" — acceptable postures everywhere but no continuous acceptable
    motion joins them; "validation" — repairs exhausted), `budget_exhausted` (`pk_failure` "time limit":
    the time limit ran out first), or `unreachable` (no inverse-kinematics solution was found
    for some path point). The backward pass stops at the first path
    point without acceptable postures (`pk_blocked_at`: its fraction along the path)."""
    t_start = time.perf_counter()
    options = options or PKOptions()
    settings = scenario.planner
    robot = scenario.robot
    validator = validator or make_validator(scenario)
    rng = np.random.default_rng(settings.seed) if rng is None else rng
    deadline = t_start + settings.time_limit
    check0 = validator.stats.check_time
    stop = lambda: time.perf_counter() > deadline or (should_stop is not None and bool(should_stop()))  # noqa: E731

    step = options.cartesian_step or robot.scale * settings.manifold_step
    via = list(waypoints if waypoints is not None else getattr(scenario, "waypoints", ()))
    points = cartesian_path([scenario.start, *via, scenario.goal], step, angle_step=options.angle_step)
    P = len(points)
    joints = list(robot.failure_prone)
    search = Search(pre=[None] * P, tolerant={j: [None] * P for j in joints}, acceptable=[None] * P)
    result = PlanResult(status=PlanStatus.NO_TOLERANT_PATH, method="pk", scenario=scenario,
                        start_manifolds=start_manifolds, goal_manifolds=goal_manifolds)
    stats: dict = {"pk_path_points": P, "pk_cartesian_step": step}
    timings: dict = {"preimages": 0.0, "backward": 0.0}

    def finish(status, reason: str, failure: str | None = None) -> PlanResult:
        result.status, result.reason = status, reason
        stats["pk_failure"] = failure
        stats["pk_alternate_steps"] = search.counters.steps
        stats["pk_validated_trajectories"] = search.counters.trajectories
        stats["pk_preimage_samples"] = int(sum(len(p) for p in search.pre if p is not None))
        stats["pk_points_computed"] = int(sum(p is not None for p in search.pre))
        timings["total"] = 1e3 * (time.perf_counter() - t_start)
        validator.report_into(stats, timings, check0)
        result.stats, result.timings_ms = stats, timings
        return result

    manifold_step = settings.manifold_step
    # 1-2. Backward over the path points: preimage, free flags, tolerance, acceptable.
    for k in range(P - 1, -1, -1):
        if stop():
            return finish(PlanStatus.BUDGET_EXHAUSTED, "time limit reached", "time limit")
        t0 = time.perf_counter()
        given = start_manifolds if k == 0 else goal_manifolds if k == P - 1 else None
        try:
            pre = (PathPreimage.from_manifolds(given, robot.n) if given is not None
                   else _preimage(scenario, points[k], validator, rng, stop))
            if pre.clearance is None:
                pre = pre.with_clearance(_clearances(validator, pre.q, stop))
        except _Stopped:
            return finish(PlanStatus.BUDGET_EXHAUSTED, "time limit reached", "time limit")
        search.pre[k] = pre
        t1 = time.perf_counter()
        timings["preimages"] += 1e3 * (t1 - t0)
        if len(pre) == 0:
            return finish(PlanStatus.UNREACHABLE, f"no inverse-kinematics solution of path point {k} of {P} was found",
                          "unreachable")
        if stop():  # the preimage took the rest of the budget
            return finish(PlanStatus.BUDGET_EXHAUSTED, "time limit reached", "time limit")
        if k == P - 1:
            for j in joints:
                search.tolerant[j][k] = pre.free.copy()
        else:
            _backward_step(robot, points, k, search, validator, options, manifold_step)
        acc = pre.free.copy()
        for j in joints:
            acc &= search.tolerant[j][k]
        search.acceptable[k] = acc
        timings["backward"] += 1e3 * (time.perf_counter() - t1)
        if not acc.any():
            stats["pk_blocked_at"] = k / max(P - 1, 1)
            if not pre.free.any():
                return finish(PlanStatus.NO_TOLERANT_PATH, f"path point {k} of {P} has no free posture: the fixed "
                              "Cartesian path is blocked", "blocked")
            return finish(PlanStatus.NO_TOLERANT_PATH, f"path point {k} of {P} has no posture tolerant to every "
                          "failure-prone joint", "intolerant")
    stats["pk_acceptable_fraction"] = float(sum(a.sum() for a in search.acceptable) / sum(len(p) for p in search.pre))
    # 3. Regions, graph, search; 4. validation with repairs.
    t0 = time.perf_counter()
    offsets, src, dst, cost, regions, region_edges = sample_graph(robot, search, validator, neighbours=options.neighbours,
                                                                max_joint_step=options.max_joint_step)
    stats.update({"pk_regions": regions, "pk_region_edges": region_edges})
    alive = np.ones(int(offsets[-1]) + 1, dtype=bool)
    res = settings.collision_resolution
    for attempt in range(options.repairs + 1):
        if stop():
            timings["search"] = 1e3 * (time.perf_counter() - t0)
            return finish(PlanStatus.BUDGET_EXHAUSTED, "time limit reached", "time limit")
        chain = shortest(offsets, src, dst, cost, search, alive)
        if chain is None:
            timings["search"] = 1e3 * (time.perf_counter() - t0)
            why = "no continuous acceptable motion joins the start and goal postures along the path"
            return finish(PlanStatus.NO_TOLERANT_PATH, why, "disconnected" if attempt == 0 else "validation")
        path, nxt, nodes, ks = realise(robot, search, chain, res)
        bad = np.zeros(len(path), dtype=bool)
        starts = np.minimum(nxt, P - 1)
        for j in joints:
            if stop():
                timings["search"] = 1e3 * (time.perf_counter() - t0)
                return finish(PlanStatus.BUDGET_EXHAUSTED, "time limit reached", "time limit")
            ok, _, _ = alternate_trajectories(robot, points, path, starts, j, validator,
                                              max_joint_step=options.max_joint_step, counters=search.counters)
            bad |= ~ok
        stats["pk_repairs"] = attempt
        if not bad.any():
            timings["search"] = 1e3 * (time.perf_counter() - t0)
            result.certificate = PKPlan(scenario=scenario, points=tuple(points), path=path, next_point=nxt, nodes=nodes,
                                        node_point=ks, resolution=res, max_joint_step=options.max_joint_step,
                                        conservative=validator.conservative)
            result.path = path
            stats["pk_nominal_states"] = len(path)
            stats["pk_self_motion_steps"] = int((np.diff(ks) == 0).sum())
            return finish(PlanStatus.CERTIFIED, "")
        # Remove the node nearest to each failing state (the posture it leaves or reaches).
        for s in np.nonzero(bad)[0]:
            m = int(np.searchsorted(nodes, s, side="right") - 1)
            if m + 1 < len(nodes) and nodes[m + 1] - s < s - nodes[m]:
                m += 1
            k, i = chain[m]
            alive[offsets[k] + i] = False
    timings["search"] = 1e3 * (time.perf_counter() - t0)
    return finish(PlanStatus.NO_TOLERANT_PATH, "alternate trajectories between the path points failed validation "
                  f"after {options.repairs} repairs", "validation")
