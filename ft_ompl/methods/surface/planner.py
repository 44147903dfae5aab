"""The failure-surface method's planner (docs/design.md §3, §6), as a pure computation:

1. trace the start and goal self-motion manifolds;
2. split them into free arcs (collision free, within limits);
3. run the necessary-condition start sampler over the free start samples;
4. try a failure surface for each feasible (θs, window) pair, best first, until one is found,
   the budget runs out or the pairs are exhausted.

The result is a `PlanResult`; when certified it carries a `FailurePlan`, the certificate. The
OMPL planner (`ft_ompl.ompl_bridge.planners.FailureSurfacePlanner`) runs this same function with
OMPL's termination condition and motion validator.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Callable

import numpy as np

from ft_ompl.robot.kinematics import Kinematics
from ft_ompl.selfmotion.necessary import StartSampler
from ft_ompl.plans.result import PlanResult, PlanStatus
from ft_ompl.scenario.definition import Scenario
from ft_ompl.selfmotion.manifolds import TaskManifolds
from ft_ompl.methods.surface.certificate import FailurePlan
from ft_ompl.methods.surface.continuity import TIME_LIMIT
from ft_ompl.methods.surface.construction import SurfaceCache, build_surface
from ft_ompl.methods.surface.failure_surface import FailureSurface
from ft_ompl.plans.validator import make_validator
from ft_ompl.selfmotion.scenario_manifolds import ScenarioManifolds, free_samples, trace_target
from ft_ompl.checking.validation import PathValidator

__all__ = ["plan_surface"]

log = logging.getLogger(__name__)


def _nominal_v(surface: FailureSurface, resolution: float) -> float:
    """The v of the shortest sampled path (joint-space length)."""
    lengths = [np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in surface.sample_paths(resolution)]
    return float(surface.v[int(np.argmin(lengths))])


def plan_surface(scenario: Scenario, *, validator: PathValidator | None = None,
                 should_stop: Callable[[], bool] | None = None, rng: np.random.Generator | None = None,
                 start_manifolds: TaskManifolds | None = None, goal_manifolds: TaskManifolds | None = None,
                 starts: np.ndarray | None = None) -> PlanResult:
    """Run the four steps on a scenario. `should_stop` is polled between surface attempts.

    Already traced manifolds can be passed in; `starts` (S, n) replaces the free start-manifold
    samples as the candidate starts (the OMPL planner passes its problem's start states)."""
    t_start = time.perf_counter()
    settings = scenario.planner
    robot = scenario.robot
    validator = validator or make_validator(scenario)
    rng = np.random.default_rng(settings.seed) if rng is None else rng
    deadline = t_start + settings.time_limit

    def stop() -> bool:
        return time.perf_counter() > deadline or (should_stop is not None and should_stop())

    result = PlanResult(status=PlanStatus.UNREACHABLE, method="surface", scenario=scenario)
    stats: dict = {}
    timings: dict = {}
    check0 = validator.stats.check_time

    # 1-2. manifolds and free arcs.
    ms = start_manifolds or trace_target(scenario, scenario.start, validator.states_valid, rng)
    mg = goal_manifolds or trace_target(scenario, scenario.goal, validator.states_valid, rng)
    result.start_manifolds, result.goal_manifolds = ms, mg
    stats.update({
        "start_manifolds": len(ms.manifolds), "goal_manifolds": len(mg.manifolds),
        "start_length_deg": math.degrees(ms.length), "goal_length_deg": math.degrees(mg.length),
        "start_free_fraction": ms.free_fraction, "goal_free_fraction": mg.free_fraction,
        "goal_free_arcs": len(mg.arcs),
    })
    timings.update({"trace": 1e3 * (ms.trace_time + mg.trace_time), "free_arcs": 1e3 * (ms.check_time + mg.check_time)})

    def finish(status: PlanStatus, reason: str = "") -> PlanResult:
        result.status, result.reason = status, reason
        timings["total"] = 1e3 * (time.perf_counter() - t_start)
        validator.report_into(stats, timings, check0)
        result.stats, result.timings_ms = stats, timings
        return result

    unreachable = ScenarioManifolds(start=ms, goal=mg, n=robot.n).unreachable_reason
    if unreachable:
        return finish(PlanStatus.UNREACHABLE, unreachable)
    frozen = _frozen_joints(robot, mg)
    if frozen:
        log.warning("%s: joint(s) %s are failure prone but have no self-motion at the goal (kappa = 0): "
                    "no plan can tolerate their failure", scenario.name, frozen)

    # 3. necessary condition over all free start samples.
    t0 = time.perf_counter()
    if starts is None:
        starts = free_samples(ms, robot.n)
    sampler = StartSampler(starts, mg.arcs, robot.failure_prone, robot.wraps, kin=Kinematics(robot), goal=scenario.goal)
    timings["necessary_condition"] = 1e3 * (time.perf_counter() - t0)
    total_start = sum(len(m.samples) for m in ms.manifolds)
    stats["nc_satisfied"] = bool(sampler.feasible.any())
    stats["nc_start_fraction"] = float(sampler.feasible.sum() / total_start) if total_start else 0.0
    if not len(starts):
        return finish(PlanStatus.NO_FEASIBLE_START, "every start configuration collides or violates a limit")
    if not mg.arcs:
        return finish(PlanStatus.NO_FEASIBLE_START, "every goal configuration collides or violates a limit")
    if not sampler.feasible.any():
        return finish(PlanStatus.NO_FEASIBLE_START, _nc_explanation(scenario, mg))

    # 4. surfaces, best pair first.
    t0 = time.perf_counter()
    tried = 0
    needed_shape = 0
    last_reason = ""
    cache, cache_start = SurfaceCache(), -1
    for s_index, window in sampler:
        if stop():
            last_reason = TIME_LIMIT
            break
        if s_index != cache_start:  # results are shared between the windows of one start
            cache, cache_start = SurfaceCache(), s_index
        tried += 1
        if tried == 1:
            stats["first_window_length_deg"] = math.degrees(float(np.linalg.norm(np.diff(window.samples, axis=0), axis=1).sum()))
        outcome = build_surface(window, validator, alpha_levels=settings.alpha_levels, shapes=settings.shapes,
                                should_stop=stop, cache=cache)
        needed_shape += outcome.needed_shape
        if outcome.surface is not None:
            surface = outcome.surface
            timings["surface"] = 1e3 * (time.perf_counter() - t0)
            stats.update({"windows_tried": tried, "surfaces_needing_shape": needed_shape,
                          "needed_shape": outcome.needed_shape,
                          "shape_joint": None if surface.shape_joint < 0 else surface.shape_joint + 1,
                          "window_length_deg": math.degrees(float(np.linalg.norm(np.diff(surface.samples, axis=0), axis=1).sum())),
                          "window_samples": len(surface.v)})
            plan = FailurePlan(scenario=scenario, surface=surface, nominal_v=_nominal_v(surface, settings.collision_resolution),
                               resolution=settings.collision_resolution, conservative=validator.conservative,
                               arc_index=window.arc_index)
            if validator.conservative:
                why = _continuum_paths(plan, validator, stats, should_stop=stop)
                if why == TIME_LIMIT:
                    last_reason = why
                    break
                if why:
                    last_reason = why
                    continue
            result.certificate = plan
            result.path = plan.nominal_path()
            return finish(PlanStatus.CERTIFIED)
        last_reason = outcome.reason
    timings["surface"] = 1e3 * (time.perf_counter() - t0)
    stats.update({"windows_tried": tried, "surfaces_needing_shape": needed_shape})
    if last_reason == TIME_LIMIT:
        return finish(PlanStatus.BUDGET_EXHAUSTED, f"time limit reached after {tried} window(s), before a failure "
                                                   "surface was found or every window was tried")
    return finish(PlanStatus.NO_SURFACE, "the necessary condition holds but no failure surface was found (every "
                                         f"feasible start and window was tried; last: {last_reason})")


def _continuum_paths(plan: FailurePlan, validator: PathValidator, stats: dict, times: int = 1,
                     should_stop: Callable[[], bool] = lambda: False) -> str:
    """Continuum mode: the nominal path as executed (its samples followed linearly) certified
    with the per-link bounds, and the recovery paths of `times` failure times per failure-prone
    joint (equally spaced inside the nominal path; `recover()` certifies any other on demand).
    Returns why the plan cannot claim the continuum ("" if it can; "time limit reached" when
    `should_stop` said so between two of these checks); counts in `stats`."""
    if should_stop():
        return TIME_LIMIT
    if not validator.polyline_certified(plan.nominal_path(), where="nominal path"):
        return "the nominal path is not certified in the continuum: " + validator.stats.continuum_failure
    checked = failed = 0
    for joint in plan.scenario.robot.failure_prone:
        for t in np.linspace(0.0, 1.0, times + 2)[1:-1]:
            if should_stop():
                return TIME_LIMIT
            rec = plan.recover(float(t), joint, validator=validator)
            checked += 1
            failed += not rec.valid
    stats["continuum_recoveries_checked"] = checked
    stats["continuum_recoveries_failed"] = failed
    if failed:
        return (f"{failed} of {checked} sampled recovery paths are not certified in the continuum: "
                + validator.stats.continuum_failure)
    return ""


def _frozen_joints(robot, goal: TaskManifolds) -> list[int]:
    """1-based failure-prone joints that never move on the goal manifolds (kappa_i = 0)."""
    return [j + 1 for j in robot.failure_prone
            if max((float(np.ptp(m.samples[:, j])) for m in goal.manifolds), default=0.0) < 1e-8]


def _nc_explanation(scenario: Scenario, goal: TaskManifolds) -> str:
    """Why no start is feasible; names failure-prone joints the goal manifolds never move."""
    frozen = _frozen_joints(scenario.robot, goal)
    if frozen:
        return (f"joint(s) {frozen} have no self-motion on the goal manifolds (kappa = 0), so a failure there "
                "can never be tolerated; remove them from robot.failure_prone")
    return "no free start configuration has every failure-prone hyperplane meeting a free goal arc"
