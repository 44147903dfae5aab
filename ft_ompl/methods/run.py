"""Running a planning method: `plan(scenario, method)` (also `ft_ompl.plan` at the package root)
and `run_method` on an existing OMPL setup. The methods themselves are in
`ft_ompl.methods.registry` (docs/design.md §17 for each one's guarantee):

- "surface": the failure-surface planner (certificate + nominal path);
- "pk": the fixed-path baseline of Paredis and Khosla: failure-tolerant postures along the
  straight Cartesian segment start -> goal; `certified` or `no_tolerant_path`;
- "grid": the resolution-complete recoverability grid (planar 3R arms): `certified` (a
  continuum certificate), `infeasible` (a proof that no failure-tolerant path exists) or
  `undecided` at the box size;
- "lazy": lazy recoverability (any arm): candidate paths under the necessary-condition
  checker, every state's recovery after each failure-prone lock planned in the reduced space;
  `certified` (at the checked states), `no_tolerant_path` or `no_feasible_start`;
- "rrtconnect": OMPL's RRTConnect from the free start manifold to the goal manifold (a plain,
  unprotected path: the comparison that fault injection is run on).

Every method runs as an OMPL planner on the same `ScenarioSetup` (`ft_ompl.ompl_bridge.setup`);
`run_method` clears the previous solution paths first, so one setup serves several methods.
Plan files are written and read by `ft_ompl.planfile.format`.
"""

from __future__ import annotations

import logging
import time

from ft_ompl.kernels.cache import CompileClock
from ft_ompl.kernels.helper import WarmUpHelper
from ft_ompl.methods.warmup import warm_up
from ft_ompl.methods.registry import METHODS, method_record
from ft_ompl.ompl_bridge.planners import seed_ompl
from ft_ompl.ompl_bridge.setup import ScenarioSetup, scenario_setup
from ft_ompl.plans.result import PlanResult, PlanStatus
from ft_ompl.scenario.definition import Scenario
from ft_ompl.selfmotion.scenario_manifolds import ScenarioManifolds

__all__ = ["METHODS", "default_method", "plan", "run_method"]

log = logging.getLogger(__name__)


def _unreachable(scenario: Scenario, method: str, ctx: ScenarioSetup) -> PlanResult | None:
    found = ScenarioManifolds(start=ctx.start_manifolds, goal=ctx.goal_manifolds, n=scenario.robot.n)
    if found.unreachable_reason:
        return PlanResult(status=PlanStatus.UNREACHABLE, method=method, scenario=scenario,
                          reason=found.unreachable_reason, start_manifolds=ctx.start_manifolds,
                          goal_manifolds=ctx.goal_manifolds)
    return None


def run_method(scenario: Scenario, ctx: ScenarioSetup, method: str, time_limit: float | None = None, *,
               clock: str = "wall") -> PlanResult:
    """Run one of `METHODS` on an existing setup (previous solution paths cleared first).
    `time_limit` (s, default the scenario's) is wall-clock or, with clock="cpu", this process's
    CPU time (the planners' own wall-clock limit is the scenario's `time_limit`)."""
    record = method_record(method)
    ctx.setup.getProblemDefinition().clearSolutionPaths()
    result = _unreachable(scenario, method, ctx) or record.plan(scenario, ctx, time_limit or scenario.planner.time_limit,
                                                                clock)
    result.timings_ms = dict(result.timings_ms)
    return result


def default_method(scenario: Scenario) -> str:
    """The method a scenario is planned with when none is named: the failure surface, or lazy
    recoverability for a task that leaves r >= 2 (the surface needs r = 1)."""
    return "surface" if scenario.robot.r == 1 else "lazy"


def plan(scenario: Scenario, method: str | None = None, *, time_limit: float | None = None,
         helper: WarmUpHelper | None = None) -> PlanResult:
    """Plan a scenario with one of `METHODS` (default: `default_method`); `time_limit` (s)
    defaults to the scenario's.

    The kernels are warmed up first (`ft_ompl.methods.warmup`: loaded, or compiled on a cold
    cache, with a `helper` process compiling part of them meanwhile if one was started for this
    scenario: `ft_ompl.kernels.helper.start_helper`), before the setup and the planner's clock:
    timings_ms["warm_up"] is that step ("warm_up_compile" the part of it numba spent compiling
    in this process, "warm_up_helper_wait" the part spent waiting for the helper), "compile" what
    numba still compiled after it, and "plan_total" the setup and the planning without the
    warm-up, comparable between a first and a later run (all ms). Methods that draw OMPL's random
    numbers (RRTConnect, lazy) start from OMPL's generator seeded with the scenario's seed."""
    method = method or default_method(scenario)
    record = method_record(method)
    why = record.check_task(scenario)
    if why:
        raise ValueError(why)
    warm = warm_up(scenario, record.warm_up, helper=helper)
    if record.draws_ompl_random:  # the same scenario gives the same plan in every process
        seed_ompl(scenario.planner.seed)
    t0 = time.perf_counter()
    with CompileClock() as late:
        ctx = scenario_setup(scenario, validator=warm.validator)
        t_setup = time.perf_counter() - t0
        result = _unreachable(scenario, method, ctx) or record.plan(scenario, ctx,
                                                                    time_limit or scenario.planner.time_limit)
    result.timings_ms = dict(result.timings_ms)
    result.timings_ms["setup"] = 1e3 * t_setup
    result.timings_ms["trace"] = 1e3 * (ctx.start_manifolds.trace_time + ctx.goal_manifolds.trace_time)
    result.timings_ms["plan_total"] = 1e3 * (time.perf_counter() - t0)
    result.timings_ms["warm_up"] = 1e3 * warm.seconds
    result.timings_ms["warm_up_compile"] = 1e3 * warm.compile_seconds
    if helper is not None:
        result.timings_ms["warm_up_helper_wait"] = 1e3 * warm.helper_wait_seconds
    result.timings_ms["compile"] = 1e3 * late.seconds
    if late.kernels:  # a kernel the warm-up does not reach: name it, so it can be added there
        log.info("compiled inside the planning (not by the warm-up): %s", ", ".join(sorted(late.kernels)))
    return result
