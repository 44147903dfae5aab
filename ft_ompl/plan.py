"""The planning entry point (`plan`), OMPL setups for a scenario, and plan files.

`plan(scenario, method)` picks the method from `METHODS`:
- "surface": the failure-surface planner (certificate + nominal path),
- "pk": the fixed-path baseline of Paredis and Khosla (`ft_ompl.baselines`): failure-tolerant
  postures along the straight Cartesian segment start -> goal (through the scenario's
  waypoints, if any); status `certified` or `no_tolerant_path`,
- "rrtconnect": OMPL's RRTConnect from the free start manifold to the goal manifold (a plain,
  unprotected path: the comparison that fault injection is run on).

Every method runs as an OMPL `Planner` on the same `ScenarioSetup`; `run_method` clears the
previous solution paths first, so one setup serves several methods.

Plan files (`plan --json`, `--out`) are JSON (DESIGN.md section 13): every configuration is a
joint vector in radians, unwrapped, and every path is sampled at the collision resolution.
The file carries its scenario, so `ft-ompl verify` needs nothing else. Apart from
`timings_ms`, a plan file depends only on the scenario (including its seed).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from ft_ompl.baselines import PKPlan
from ft_ompl.kinematics import TaskPoint
from ft_ompl.ompl_bridge import (CollisionValidityChecker, FailureSurfacePlanner, MonotonicMotionValidator,
                                 ParedisKhoslaPlanner, SelfMotionGoal, joint_space)
from ft_ompl.ompl_bridge.planners import termination_condition
from ft_ompl.pipeline import FailurePlan, PlanResult, PlanStatus, make_validator
from ft_ompl.scenario import Scenario, scenario_from_dict
from ft_ompl.selfmotion import TaskManifolds, task_manifolds
from ft_ompl.surface import FailureSurface
from ft_ompl.validation import PathValidator, densify

__all__ = ["METHODS", "plan", "run_method", "ScenarioSetup", "scenario_setup", "plan_to_json", "plan_from_json",
           "save_plan", "load_plan", "PLAN_FORMAT"]

PLAN_FORMAT = "ft_ompl.plan/1"


@dataclass
class ScenarioSetup:
    """An OMPL SimpleSetup for a scenario: joint space, collision checker, monotonic motion
    validator, the free start samples as start states and the self-motion goal."""

    scenario: Scenario
    setup: og.SimpleSetup
    si: ob.SpaceInformation
    validator: PathValidator
    start_manifolds: TaskManifolds
    goal_manifolds: TaskManifolds
    starts: np.ndarray
    goal: SelfMotionGoal
    # OMPL keeps raw pointers to Python subclasses: they must live as long as the setup.
    keep: list


def _bounds(scenario: Scenario, pts: np.ndarray) -> np.ndarray:
    robot = scenario.robot
    lo = np.where(robot.wraps, (pts.min(axis=0) if len(pts) else 0.0) - math.pi, robot.limits[:, 0])
    hi = np.where(robot.wraps, (pts.max(axis=0) if len(pts) else 0.0) + math.pi, robot.limits[:, 1])
    return np.column_stack([lo, hi])


def scenario_setup(scenario: Scenario, *, validator: PathValidator | None = None,
                   rng: np.random.Generator | None = None) -> ScenarioSetup:
    """Trace the start and goal manifolds and build the OMPL problem around them."""
    settings = scenario.planner
    robot = scenario.robot
    validator = validator or make_validator(scenario)
    rng = np.random.default_rng(settings.seed) if rng is None else rng
    ms = task_manifolds(robot, scenario.start, validator.states_valid, step=settings.manifold_step,
                        seeds=settings.ik_seeds, rng=rng)
    mg = task_manifolds(robot, scenario.goal, validator.states_valid, step=settings.manifold_step,
                        seeds=settings.ik_seeds, rng=rng)
    starts = np.vstack([m.samples[f] for m, f in zip(ms.manifolds, ms.free)] or [np.zeros((0, robot.n))])
    goals = np.vstack([m.samples[f] for m, f in zip(mg.manifolds, mg.free)] or [np.zeros((0, robot.n))])
    space = joint_space(_bounds(scenario, np.vstack([starts, goals])))
    si = ob.SpaceInformation(space)
    checker = CollisionValidityChecker(si, validator)
    motion = MonotonicMotionValidator(si, validator)
    si.setStateValidityChecker(checker)
    si.setMotionValidator(motion)
    si.setup()
    ss = og.SimpleSetup(si)
    for q in starts:
        st = si.allocState()
        st[0 : robot.n] = [float(x) for x in q]
        ss.addStartState(st)
    goal = SelfMotionGoal(si, robot, scenario.goal, goals, seed=settings.seed)
    goal.task_manifolds = mg
    ss.setGoal(goal)
    return ScenarioSetup(scenario=scenario, setup=ss, si=si, validator=validator, start_manifolds=ms,
                         goal_manifolds=mg, starts=starts, goal=goal, keep=[space, checker, motion])


def _unreachable(scenario: Scenario, method: str, ctx: ScenarioSetup) -> PlanResult | None:
    if not ctx.start_manifolds.manifolds or not ctx.goal_manifolds.manifolds:
        which = "start" if not ctx.start_manifolds.manifolds else "goal"
        return PlanResult(status=PlanStatus.UNREACHABLE, method=method, scenario=scenario,
                          reason=f"the {which} has no inverse-kinematics solution within the limits",
                          start_manifolds=ctx.start_manifolds, goal_manifolds=ctx.goal_manifolds)
    return None


def _solve_certifying(planner, ctx: ScenarioSetup, time_limit: float, clock: str) -> PlanResult:
    ctx.keep.append(planner)  # OMPL holds a raw pointer to the Python planner
    ctx.setup.setPlanner(planner)
    ctx.setup.solve(termination_condition(time_limit, clock))
    result = planner.result
    result.start_manifolds, result.goal_manifolds = ctx.start_manifolds, ctx.goal_manifolds
    return result


def _plan_surface(scenario: Scenario, ctx: ScenarioSetup, time_limit: float, clock: str = "wall") -> PlanResult:
    planner = FailureSurfacePlanner(ctx.si, scenario, starts=ctx.starts, start_manifolds=ctx.start_manifolds)
    return _solve_certifying(planner, ctx, time_limit, clock)


def _plan_pk(scenario: Scenario, ctx: ScenarioSetup, time_limit: float, clock: str = "wall") -> PlanResult:
    planner = ParedisKhoslaPlanner(ctx.si, scenario, start_manifolds=ctx.start_manifolds)
    return _solve_certifying(planner, ctx, time_limit, clock)


def _plan_rrtconnect(scenario: Scenario, ctx: ScenarioSetup, time_limit: float, clock: str = "wall") -> PlanResult:
    t0 = time.perf_counter()
    result = PlanResult(status=PlanStatus.NO_PATH, method="rrtconnect", scenario=scenario,
                        start_manifolds=ctx.start_manifolds, goal_manifolds=ctx.goal_manifolds)
    if len(ctx.starts) == 0 or len(ctx.goal.samples) == 0:
        result.reason = "no free start or goal configuration"
    else:
        ctx.setup.setPlanner(og.RRTConnect(ctx.si))
        solved = ctx.setup.solve(termination_condition(time_limit, clock))
        if solved and ctx.setup.haveExactSolutionPath():
            path = ctx.setup.getSolutionPath()
            dim = scenario.robot.n
            q = np.array([s[0:dim] for s in path.getStates()], dtype=float)
            del path
            result.path = densify(q, scenario.planner.collision_resolution)
            result.status = PlanStatus.UNPROTECTED
            result.reason = "a plain path: no failure-tolerance certificate"
        else:
            result.reason = "RRTConnect found no path in the time limit"
    result.timings_ms = {"total": 1e3 * (time.perf_counter() - t0)}
    result.stats = ctx.validator.stats.to_json()
    result.stats.pop("collision_time_ms", None)
    return result


METHODS: dict[str, Callable[..., PlanResult]] = {  # (scenario, setup, time_limit, clock)
    "surface": _plan_surface,
    "pk": _plan_pk,
    "rrtconnect": _plan_rrtconnect,
}


def run_method(scenario: Scenario, ctx: ScenarioSetup, method: str, time_limit: float | None = None, *,
               clock: str = "wall") -> PlanResult:
    """Run one of `METHODS` on an existing setup (previous solution paths cleared first).
    `time_limit` (s, default the scenario's) is wall-clock or, with clock="cpu", this process's
    CPU time (the planners' own wall-clock limit is the scenario's `time_limit`)."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    ctx.setup.getProblemDefinition().clearSolutionPaths()
    result = _unreachable(scenario, method, ctx) or METHODS[method](scenario, ctx, time_limit or scenario.planner.time_limit,
                                                                    clock)
    result.timings_ms = dict(result.timings_ms)
    return result


def plan(scenario: Scenario, method: str = "surface", *, time_limit: float | None = None) -> PlanResult:
    """Plan a scenario with one of `METHODS`; `time_limit` (s) defaults to the scenario's."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    t0 = time.perf_counter()
    ctx = scenario_setup(scenario)
    t_setup = time.perf_counter() - t0
    result = _unreachable(scenario, method, ctx) or METHODS[method](scenario, ctx, time_limit or scenario.planner.time_limit)
    result.timings_ms = dict(result.timings_ms)
    result.timings_ms["setup"] = 1e3 * t_setup
    result.timings_ms["trace"] = 1e3 * (ctx.start_manifolds.trace_time + ctx.goal_manifolds.trace_time)
    result.timings_ms["plan_total"] = 1e3 * (time.perf_counter() - t0)
    return result


# --- plan files ----------------------------------------------------------------------------------


def _shape_json(surface: FailureSurface) -> list[dict]:
    shapes = surface.shapes
    out = []
    for k, kind in enumerate(shapes.kind):
        j = int(shapes.joint[k])
        entry = {"kind": kind, "joint": None if j < 0 else j + 1, "slopes": [float(shapes.s0[k]), float(shapes.s1[k])]}
        if kind == "quadratic":
            c = float(shapes.s0[k] - 1.0)
            entry["c"] = c
            entry["alpha"] = c * float(surface.goals[k, j] - surface.theta_s[j])
        out.append(entry)
    return out


def plan_to_json(result: PlanResult) -> dict:
    """The plan file of a result (see the module docstring)."""
    sc = result.scenario
    out: dict = {
        "format": PLAN_FORMAT,
        "method": result.method,
        "status": result.status.value,
        "reason": result.reason,
        "scenario": sc.source,
        "robot": sc.robot.name,
        "failure_prone": [j + 1 for j in sc.robot.failure_prone],
        "start_config": None if result.start_config is None else result.start_config.tolist(),
        "nominal_path": None if result.path is None else result.path.tolist(),
        "window": None,
        "surface": None,
        "stats": result.stats,
        "timings_ms": result.timings_ms,
        "guarantee": getattr(result.plan, "guarantee", None),
    }
    if isinstance(result.plan, PKPlan):
        out["pk"] = _pk_json(result.plan)
    elif result.plan is not None:
        p = result.plan
        s = p.surface
        out["window"] = {"samples": s.goals.tolist(), "v": s.v.tolist(), "arc": p.arc_index,
                         "crossing": {str(j + 1): int(k) for j, k in sorted(s.crossing.items())}}
        out["box"] = s.box.tolist()
        out["surface"] = {"theta_s": s.theta_s.tolist(), "v": s.v.tolist(),
                          "shape_joint": None if s.shape_joint < 0 else s.shape_joint + 1,
                          "shapes": _shape_json(s),
                          "paths": [q.tolist() for q in s.sample_paths(p.resolution)],
                          "nominal_v": p.nominal_v, "resolution_deg": math.degrees(p.resolution),
                          "conservative": p.conservative}
    return out


def _point_json(p: TaskPoint) -> list | dict:
    return p.position.tolist() if p.rotation is None else {"position": p.position.tolist(), "rotation": p.rotation.tolist()}


def _point_from_json(d) -> TaskPoint:
    return TaskPoint(position=d) if isinstance(d, list) else TaskPoint(position=d["position"], rotation=d["rotation"])


def _pk_json(p: PKPlan) -> dict:
    """The fixed-path certificate: Cartesian path (the scenario's length unit; for pose tasks
    also rotation matrices), the postures chosen at the path points, and per failure-prone joint
    the alternate trajectory from each of them (radians, sampled at the resolution)."""
    trajectories = p.node_trajectories()
    return {
        "cartesian_path": [_point_json(x) for x in p.points],
        "next_point": p.next_point.tolist(),
        "nodes": p.nodes.tolist(),
        "node_point": p.node_point.tolist(),
        "alternate_trajectories": {str(j + 1): [q.tolist() for q in qs] for j, qs in trajectories.items()},
        "resolution_deg": math.degrees(p.resolution),
        "max_joint_step_deg": math.degrees(p.max_joint_step),
    }


def plan_from_json(data: dict, *, origin: str = "<plan>") -> PlanResult:
    """Rebuild a result (and its certificate) from a plan file's data."""
    sc = scenario_from_dict(data["scenario"], origin=f"{origin}: scenario")
    status = PlanStatus(data["status"])
    path = None if data.get("nominal_path") is None else np.array(data["nominal_path"], dtype=float)
    result = PlanResult(status=status, method=data["method"], scenario=sc, path=path, reason=data.get("reason", ""),
                        stats=data.get("stats", {}), timings_ms=data.get("timings_ms", {}))
    pk = data.get("pk")
    if pk is not None and status is PlanStatus.CERTIFIED and path is not None:
        result.plan = PKPlan(scenario=sc, points=tuple(_point_from_json(x) for x in pk["cartesian_path"]), path=path,
                             next_point=np.array(pk["next_point"], dtype=int), nodes=np.array(pk["nodes"], dtype=int),
                             node_point=np.array(pk["node_point"], dtype=int),
                             resolution=math.radians(pk["resolution_deg"]),
                             max_joint_step=math.radians(pk["max_joint_step_deg"]),
                             conservative=(data.get("guarantee") or {}).get("kind") == "continuum")
    surf = data.get("surface")
    if surf is not None:
        shapes = surf["shapes"]
        joint = -1 if surf["shape_joint"] is None else surf["shape_joint"] - 1
        surface = FailureSurface(
            theta_s=np.array(surf["theta_s"], dtype=float),
            goals=np.array(data["window"]["samples"], dtype=float),
            v=np.array(surf["v"], dtype=float),
            crossing={int(k) - 1: int(v) for k, v in data["window"]["crossing"].items()},
            shape_joint=joint,
            s0=np.array([s["slopes"][0] for s in shapes], dtype=float),
            s1=np.array([s["slopes"][1] for s in shapes], dtype=float),
        )
        result.plan = FailurePlan(scenario=sc, surface=surface, nominal_v=float(surf["nominal_v"]),
                                  resolution=math.radians(surf["resolution_deg"]), conservative=bool(surf["conservative"]),
                                  arc_index=int(data["window"].get("arc", 0)))
    return result


def save_plan(result: PlanResult, path: str | Path) -> None:
    Path(path).write_text(json.dumps(plan_to_json(result)) + "\n", encoding="utf-8")


def load_plan(path: str | Path) -> PlanResult:
    """Read a plan file; raises ValueError with the file name on bad content."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: file not found") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable JSON plan ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
        raise ValueError(f"{path}: not an ft_ompl plan file (format should be {PLAN_FORMAT!r})")
    try:
        return plan_from_json(data, origin=str(path))
    except (KeyError, TypeError, IndexError) as exc:
        raise ValueError(f"{path}: malformed plan file (missing or bad key {exc})") from None
