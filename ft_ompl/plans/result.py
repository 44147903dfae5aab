"""The outcome of a plan of any method: `PlanStatus` and `PlanResult`.

Its own module, importing no planner, so that every planner (the surface pipeline, the
Paredis–Khosla baseline, the OMPL adapters) and every reader of plans (plan files, viewers,
fault injection) can share it without importing each other.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ft_ompl.plans.certificate import Certificate

if TYPE_CHECKING:  # annotations only: a result does not need its producers at run time
    from ft_ompl.scenario.definition import Scenario
    from ft_ompl.selfmotion.manifolds import TaskManifolds
    from ft_ompl.plans.trajectory import Trajectory
    from ft_ompl.plans.tolerance import Tolerance

__all__ = ["PlanStatus", "PlanResult", "budget_note"]


class PlanStatus(str, enum.Enum):
    """Outcome of a plan (the `status` key of plan files).

    BUDGET_EXHAUSTED is not a negative answer: the method stopped because its time limit ran out
    before it reached one (its OMPL planner reports TIMEOUT). Per method:
    - surface: windows (or the surface being built) were left untried when the budget ended;
    - pk: the budget ended during the preimage tracking, the backward pass or the search and
      its repairs (`stats.pk_failure` "time limit");
    - grid: the budget ended while undecided, with finer or re-aligned maps left to build, or
      inside a map;
    - lazy: the budget ended before a candidate was certified, with candidates or recoveries left;
    - rrtconnect: RRTConnect found no path before its time limit (it has no other way to stop).
    A proof of infeasibility stays INFEASIBLE, and a search that ran to its end without an
    answer stays what it is (NO_SURFACE, NO_TOLERANT_PATH, UNDECIDED, NO_PATH).
    """

    CERTIFIED = "certified"  # a failure surface was found: the plan is failure tolerant
    NO_SURFACE = "no_surface"  # the necessary condition held but no surface was found
    NO_FEASIBLE_START = "no_feasible_start"  # no free start sample satisfies the necessary condition
    UNREACHABLE = "unreachable"  # no IK solution of the start or goal was found (a proof only in closed form)
    UNPROTECTED = "unprotected"  # a plain path (e.g. RRTConnect) without a failure-tolerance certificate
    NO_PATH = "no_path"  # a plain planner found no path
    NO_TOLERANT_PATH = "no_tolerant_path"  # the fixed-path baseline (pk) found no failure-tolerant joint path
    INFEASIBLE = "infeasible"  # grid: a proof that no failure-tolerant path joins the start and goal manifolds
    UNDECIDED = "undecided"  # grid: neither a certificate nor a proof at this box size (refine it)
    BUDGET_EXHAUSTED = "budget_exhausted"  # any method: the time limit ran out before an answer (not a negative one)
    # best effort (`ft_ompl.protection.best_effort`): certified for the tolerated joints only (the
    # scenario's failure-prone set); `PlanResult.tolerance` names the others, why, and their coverage
    PARTIAL = "partial"

    @property
    def has_certificate(self) -> bool:
        """Whether a plan of this status carries a certificate (certified, or partial: for the
        joints it tolerates)."""
        return self in (PlanStatus.CERTIFIED, PlanStatus.PARTIAL)


@dataclass
class PlanResult:
    """A plan of any method. `path` is the nominal (pre-failure) path, at the resolution;
    `certificate` is the `FailurePlan` (surface), `PKPlan` (pk), `GridPlan` (grid) or `LazyPlan`
    (lazy) of a certified plan: each implements the `Certificate` protocol."""

    status: PlanStatus
    method: str
    scenario: Scenario
    path: np.ndarray | None = None
    certificate: Certificate | None = None
    reason: str = ""
    stats: dict = field(default_factory=dict)
    timings_ms: dict = field(default_factory=dict)
    start_manifolds: TaskManifolds | None = None
    goal_manifolds: TaskManifolds | None = None
    trajectory: Trajectory | None = None  # the nominal path in time, only when asked for (plan --trajectory)
    tolerance: Tolerance | None = None  # a partial plan: the joints it does not tolerate (best effort)

    @property
    def start_config(self) -> np.ndarray | None:
        return None if self.path is None else self.path[0]


def budget_note(result: PlanResult) -> list[str]:
    """The line `ft-ompl plan` prints about a budget stop (every method's `describe` ends with it)."""
    if result.status is not PlanStatus.BUDGET_EXHAUSTED:
        return []
    return ["  stopped by the time limit before an answer: not a negative answer (a larger --time-limit may "
            "decide it)"]
