"""Best protection when full tolerance is impossible (docs/design.md §20): `plan_best_effort`.

When no plan of a method tolerates every failure-prone joint F, the plan that tolerates the
largest subset T of F is still worth having, if it says exactly what it covers:

1. Plan for F. A certificate or an unreachable task is returned as it is; after a negative
   answer or a budget stop (no plan found in the budget: smaller sets may still be found) the
   search goes on.
2. The necessary condition per joint, on the traced start and goal sets: joint j can be
   tolerated from some start only if a free start sample's value of q_j lies on a free goal arc
   (its hyperplane q_j = θ_j meets the arc). A joint for which no start sample passes cannot be
   tolerated from this start set at all, whatever the rest: its reason names the values of q_j
   on the free start set and on the free goal arcs.
3. The other joints R are tried as subsets, the largest first, and within a size in decreasing
   order of their joints' shares of passing start samples; at most `max_attempts` plans. The
   first certified one wins (among the sets of its size it is the first in that order, not the
   one with the best coverage of the joints left out). A joint left out that the necessary
   condition does not exclude says how the larger sets with it ended: no plan found, or how many
   of them stopped at the budget (then it is not shown impossible).
4. Each joint of F outside T gets its coverage: the share of `coverage_states` states of the
   nominal path (the midpoints of equal parts of its length, `plans.tolerance.coverage_fractions`)
   where a lock of it is still recovered by a reduced-space RRTConnect replan
   (`ft_ompl.verification.verify.lock_recovered`): a sampled estimate, no guarantee.

The result has status `partial`, the scenario with failure-prone set T (so its certificate,
`verify` and run-time recovery are about T exactly as for a certified plan) and
`PlanResult.tolerance` for the rest (`ft_ompl.plans.tolerance`). A plan that tolerates F is
`certified` as without best effort. Units: radians inside, degrees in the reasons.
"""

from __future__ import annotations

import itertools
import time
from typing import Callable

import numpy as np

from ft_ompl.checking.validation import point_at_fraction
from ft_ompl.methods.run import plan
from ft_ompl.plans.result import PlanResult, PlanStatus
from ft_ompl.plans.tolerance import BEST_EFFORT_METHODS, Tolerance, Untolerated, coverage_fractions
from ft_ompl.plans.validator import make_validator
from ft_ompl.scenario.definition import Scenario
from ft_ompl.selfmotion.necessary import arc_ranges, joint_nc
from ft_ompl.selfmotion.scenario_manifolds import ScenarioManifolds, scenario_manifolds
from ft_ompl.verification.verify import lock_recovered, plan_goal_manifolds

__all__ = ["plan_best_effort", "best_effort", "joint_shares", "BEST_EFFORT_METHODS", "RETRY_STATUSES"]

# Answers after which best effort looks for a smaller set: those that say "no plan tolerates
# every failure-prone joint", and a budget stop (none found in the budget; a smaller set is less
# work). Not a certificate, nor an unreachable task.
RETRY_STATUSES = (PlanStatus.NO_FEASIBLE_START, PlanStatus.NO_SURFACE, PlanStatus.NO_TOLERANT_PATH,
                  PlanStatus.BUDGET_EXHAUSTED)


def joint_shares(scenario: Scenario, found: ScenarioManifolds | None = None) -> tuple[dict[int, float], dict[int, str]]:
    """Per failure-prone joint j: the share of free start samples whose hyperplane q_j = θ_j
    meets a free goal arc, and for the joints with share 0 the reason in one line. `found`: the
    scenario's traced manifolds, if a plan already has them (else traced here)."""
    robot = scenario.robot
    found = found or scenario_manifolds(scenario, make_validator(scenario))
    starts, arcs = found.starts, found.goal.arcs
    if len(starts) == 0 or not arcs:
        why = "the start or the goal set has no free configuration"
        return {j: 0.0 for j in robot.failure_prone}, {j: why for j in robot.failure_prone}
    shares: dict[int, float] = {}
    reasons: dict[int, str] = {}
    meets = joint_nc(starts, arcs, robot.failure_prone, robot.wraps)
    for col, j in enumerate(robot.failure_prone):
        shares[j] = float(meets[:, col].mean())
        if shares[j] == 0.0:
            reasons[j] = (f"joint {j + 1}: its lock values on the free start set, {_ranges(found.start.arcs, j)} deg, "
                          f"never meet the free goal arcs', {_ranges(arcs, j)} deg")
    return shares, reasons


def _ranges(arcs, joint: int, most: int = 4) -> str:
    """The ranges of `joint` over free arcs, in degrees, each once: "[a, b], [c, d] and 3 more"."""
    seen: list[str] = []
    for arc in arcs:
        lo, hi = np.degrees(arc_ranges(arc)[joint])
        text = f"[{lo:.0f}, {hi:.0f}]"
        if text not in seen:
            seen.append(text)
    more = f" and {len(seen) - most} more" if len(seen) > most else ""
    return ", ".join(seen[:most]) + more


def _candidates(joints: list[int], shares: dict[int, float]) -> list[tuple[int, ...]]:
    """Subsets of `joints`, the largest first, then by their joints' summed shares."""
    out = []
    for size in range(len(joints), 0, -1):
        sets = list(itertools.combinations(sorted(joints), size))
        sets.sort(key=lambda s: -sum(shares[j] for j in s))
        out += sets
    return out


def _coverage(result: PlanResult, joint: int, states: int, time_limit: float) -> tuple[float, int, tuple[float, ...]]:
    """The share of `states` states of the nominal path (`coverage_fractions`) where a lock of `joint` is
    recovered (reduced-space RRTConnect, `time_limit` CPU-s per state and escalation), the
    number checked, and the path fractions of those recovered."""
    sc = result.scenario
    validator = make_validator(sc, conservative=False)
    goals = plan_goal_manifolds(result)
    recovered = []
    for t in coverage_fractions(states):
        q, _ = point_at_fraction(result.path, float(t))
        if lock_recovered(result, validator, q, joint, time_limit, goal_manifolds=goals):
            recovered.append(float(t))
    return len(recovered) / max(states, 1), states, tuple(recovered)


def _not_found_reason(joint: int, method: str, stopped: list[bool]) -> str:
    """Why a joint the necessary condition does not exclude was left out: how the plans of the
    larger sets with it ended (`stopped`: per set, whether its budget stopped it)."""
    if not any(stopped):
        return (f"joint {joint + 1}: no plan of the {method} method tolerates it together with the tolerated "
                f"joints (a larger set was tried first)")
    return (f"joint {joint + 1}: no plan of the {method} method was found with it and the tolerated joints; "
            f"{sum(stopped)} of the {len(stopped)} larger sets with it tried stopped at the budget, so it is not "
            f"shown impossible")


def plan_best_effort(scenario: Scenario, method: str = "surface", *, time_limit: float | None = None,
                     helper=None, max_attempts: int = 16, coverage_states: int = 20,
                     coverage_time_limit: float = 0.2) -> PlanResult:
    """The plan of `method` that tolerates every failure-prone joint, or else the one that
    tolerates the largest set found (status `partial`; module docstring). `time_limit` (s) is
    each plan's (default the scenario's) and `helper` the kernel helper of the first
    (`ft_ompl.methods.run.plan`). The result's `timings_ms["best_effort"]` is the whole search
    (ms) and `stats["best_effort_attempts"]` the number of smaller sets planned."""
    if method not in BEST_EFFORT_METHODS:
        raise ValueError(f"best effort works with {', '.join(BEST_EFFORT_METHODS)}, not {method!r}")
    t0 = time.perf_counter()
    full = plan(scenario, method, time_limit=time_limit, helper=helper)
    return best_effort(full, lambda sc: plan(sc, method, time_limit=time_limit), max_attempts=max_attempts,
                       coverage_states=coverage_states, coverage_time_limit=coverage_time_limit, started=t0)


def best_effort(full: PlanResult, plan_subset: Callable[[Scenario], PlanResult], *, max_attempts: int = 16,
                coverage_states: int = 20, coverage_time_limit: float = 0.2,
                started: float | None = None) -> PlanResult:
    """Steps 2-4 of the module docstring after `full`, the plan for every failure-prone joint of
    `full.scenario`: returned as it is unless it says no plan tolerates them all; else the
    first certified plan of `plan_subset` (the same method on the scenario with a smaller
    failure-prone set), made `partial`. `started`: the `time.perf_counter()` the search began
    at (default now), for `timings_ms["best_effort"]`."""
    t0 = time.perf_counter() if started is None else started
    scenario = full.scenario
    method = full.method
    if full.status not in RETRY_STATUSES or len(scenario.robot.failure_prone) < 2:
        return full
    requested = scenario.robot.failure_prone
    traced = None if full.start_manifolds is None or full.goal_manifolds is None else \
        ScenarioManifolds(start=full.start_manifolds, goal=full.goal_manifolds, n=scenario.robot.n)
    shares, reasons = joint_shares(scenario, traced)
    hopeless = [j for j in requested if shares[j] == 0.0]
    hopeful = [j for j in requested if shares[j] > 0.0]
    attempts = 0
    tried = [(tuple(requested), full.status is PlanStatus.BUDGET_EXHAUSTED)]  # (set, stopped by the budget)
    for subset in _candidates(hopeful, shares):
        if attempts >= max_attempts:
            break
        if len(subset) == len(requested):
            continue  # the full set was planned first
        attempts += 1
        result = plan_subset(scenario.with_failure_prone(subset))
        if result.status is not PlanStatus.CERTIFIED:
            tried.append((subset, result.status is PlanStatus.BUDGET_EXHAUSTED))
            continue
        left = [j for j in requested if j not in subset]
        rows = []
        for j in left:
            coverage, checked, at = _coverage(result, j, coverage_states, coverage_time_limit)
            why = reasons.get(j) or _not_found_reason(j, method, [stopped for s, stopped in tried if j in s])
            rows.append(Untolerated(joint=j, reason=why, coverage=coverage, checked=checked, recovered_at=at))
        result.status = PlanStatus.PARTIAL
        result.reason = (f"tolerates joints {', '.join(str(j + 1) for j in subset)} of "
                         f"{', '.join(str(j + 1) for j in requested)}")
        result.tolerance = Tolerance(requested=requested, untolerated=tuple(rows))
        result.stats = dict(result.stats, best_effort_attempts=attempts, best_effort_hopeless=len(hopeless))
        result.timings_ms = dict(result.timings_ms, best_effort=1e3 * (time.perf_counter() - t0))
        return result
    full.stats = dict(full.stats, best_effort_attempts=attempts, best_effort_hopeless=len(hopeless))
    full.timings_ms = dict(full.timings_ms, best_effort=1e3 * (time.perf_counter() - t0))
    if hopeless:
        said = list(dict.fromkeys(reasons[j] for j in hopeless))  # a reason shared by every joint, once
        full.reason = f"{full.reason}; best effort found no smaller tolerated set ({'; '.join(said)})"
    return full
