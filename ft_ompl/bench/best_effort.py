"""`ft-ompl bench best-effort`: what best effort buys on the spatial study's scenes.

For `per` scenes of each obstacle count 0, 2, …, 10 of the spatial study (seed 0, the robot's
default geometry), the surface method plans each scene with a 1 s budget per plan, first for
every failure-prone joint and then, where that finds no plan, by best effort
(`ft_ompl.protection.best_effort`). Reported: how many scenes have a free start and goal
configuration, how many are certified, how many partial, and among the scenes with a free start
and goal the share whose plan tolerates every failure-prone joint but at most one (the target is
at least half); the mean number of tolerated joints of the partial plans; the mean stated
coverage of the joints left out; CPU seconds per scene (median, 90th percentile).
"""

from __future__ import annotations

import time

import numpy as np

from ft_ompl.protection.best_effort import plan_best_effort
from ft_ompl.plans.result import PlanStatus
from ft_ompl.plans.validator import make_validator
from ft_ompl.selfmotion.scenario_manifolds import scenario_manifolds
from ft_ompl.study.spatial import spatial_scenario

__all__ = ["bench_best_effort"]


def bench_best_effort(*, seed: int = 0, robot: str = "panda", per: int = 5, time_limit: float = 1.0) -> dict:
    """Best effort on `per` spatial-study scenes per obstacle count (module docstring)."""
    from tqdm import tqdm

    rows = []
    tasks = [(c, k) for c in range(0, 11, 2) for k in range(per)]
    for c, k in tqdm(tasks, desc=f"best effort, {robot}", unit="scene", leave=False):
        sc = spatial_scenario(robot, seed, c, k).scenario.with_planner(time_limit=time_limit)
        found = scenario_manifolds(sc, make_validator(sc))
        free = len(found.starts) > 0 and len(found.goals) > 0
        c0 = time.process_time()
        result = plan_best_effort(sc, "surface")
        cpu = time.process_time() - c0
        asked = len(sc.robot.failure_prone)
        tolerated = asked if result.status is PlanStatus.CERTIFIED else (
            len(result.tolerance.tolerated()) if result.tolerance is not None else 0)
        rows.append({"free": free, "status": result.status.value, "tolerated": tolerated, "asked": asked, "cpu": cpu,
                     "coverage": [u.coverage for u in result.tolerance.untolerated] if result.tolerance else []})
    free = [r for r in rows if r["free"]]
    partial = [r for r in rows if r["status"] == "partial"]
    cpu = np.array([r["cpu"] for r in rows])
    coverage = [x for r in partial for x in r["coverage"]]
    return {
        "robot": robot,
        "scenes": len(rows),
        "free_start_and_goal": len(free),
        "certified": sum(r["status"] == "certified" for r in rows),
        "partial": len(partial),
        "budget_exhausted": sum(r["status"] == "budget_exhausted" for r in rows),
        "all_but_at_most_one_share_of_free": (sum(r["tolerated"] >= r["asked"] - 1 for r in free) / len(free)
                                              if free else 0.0),
        "partial_mean_tolerated": float(np.mean([r["tolerated"] for r in partial])) if partial else 0.0,
        "partial_mean_stated_coverage_left_out": float(np.mean(coverage)) if coverage else 0.0,
        "cpu_s_median": float(np.median(cpu)),
        "cpu_s_p90": float(np.percentile(cpu, 90)),
    }
