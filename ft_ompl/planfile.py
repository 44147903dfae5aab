"""Plan files (DESIGN.md section 13): a `PlanResult` as JSON and back.

Every configuration is a joint vector in radians, unwrapped, and every path is sampled at the
collision resolution. The file carries its scenario, so `ft-ompl verify` needs nothing else.
Apart from `timings_ms`, a plan file depends only on the scenario (including its seed).

This module imports no OMPL (nor any viewer): reading a plan file to view it, check it or
recover from it works where OMPL is not installed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ft_ompl.baselines import PKPlan
from ft_ompl.kinematics import TaskPoint
from ft_ompl.pipeline import FailurePlan
from ft_ompl.result import PlanResult, PlanStatus
from ft_ompl.scenario import scenario_from_dict
from ft_ompl.surface import FailureSurface
from ft_ompl.trajectory import Trajectory

__all__ = ["PLAN_FORMAT", "plan_to_json", "plan_from_json", "save_plan", "load_plan"]

PLAN_FORMAT = "ft_ompl.plan/1"


def _shape_json(surface: FailureSurface) -> list[dict]:
    shapes = surface.shapes
    out = []
    for k, kind in enumerate(shapes.kind):
        j = int(shapes.joint[k])
        entry = {"kind": kind, "joint": None if j < 0 else j + 1, "slopes": [float(shapes.s0[k]), float(shapes.s1[k])]}
        if kind == "quadratic":
            c = float(shapes.s0[k] - 1.0)
            entry["c"] = c
            entry["alpha"] = c * float(surface.samples[k, j] - surface.theta_s[j])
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
    }
    if isinstance(result.certificate, PKPlan):
        out["pk"] = _pk_json(result.certificate)
    elif result.certificate is not None:
        p = result.certificate
        s = p.surface
        out["window"] = {"samples": s.samples.tolist(), "v": s.v.tolist(), "arc": p.arc_index,
                         "crossing": {str(j + 1): int(k) for j, k in sorted(s.crossing.items())}}
        out["box"] = s.box.tolist()
        out["surface"] = {"theta_s": s.theta_s.tolist(), "v": s.v.tolist(),
                          "shape_joint": None if s.shape_joint < 0 else s.shape_joint + 1,
                          "shapes": _shape_json(s),
                          "paths": [q.tolist() for q in s.sample_paths(p.resolution)],
                          "nominal_v": p.nominal_v, "resolution_deg": math.degrees(p.resolution),
                          "conservative": p.conservative}
    if result.trajectory is not None:  # only when asked for (plan --trajectory)
        out["trajectory"] = result.trajectory.to_json()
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
        result.certificate = PKPlan(scenario=sc, points=tuple(_point_from_json(x) for x in pk["cartesian_path"]), path=path,
                             next_point=np.array(pk["next_point"], dtype=int), nodes=np.array(pk["nodes"], dtype=int),
                             node_point=np.array(pk["node_point"], dtype=int),
                             resolution=math.radians(pk["resolution_deg"]),
                             max_joint_step=math.radians(pk["max_joint_step_deg"]))
    surf = data.get("surface")
    if surf is not None:
        shapes = surf["shapes"]
        joint = -1 if surf["shape_joint"] is None else surf["shape_joint"] - 1
        surface = FailureSurface(
            theta_s=np.array(surf["theta_s"], dtype=float),
            samples=np.array(data["window"]["samples"], dtype=float),
            v=np.array(surf["v"], dtype=float),
            crossing={int(k) - 1: int(v) for k, v in data["window"]["crossing"].items()},
            shape_joint=joint,
            s0=np.array([s["slopes"][0] for s in shapes], dtype=float),
            s1=np.array([s["slopes"][1] for s in shapes], dtype=float),
        )
        result.certificate = FailurePlan(scenario=sc, surface=surface, nominal_v=float(surf["nominal_v"]),
                                  resolution=math.radians(surf["resolution_deg"]), conservative=bool(surf["conservative"]),
                                  arc_index=int(data["window"].get("arc", 0)))
    if data.get("trajectory") is not None:
        result.trajectory = Trajectory.from_json(data["trajectory"])
    return result


def save_plan(result: PlanResult, path: str | Path) -> None:
    """Write the plan file of a result (one JSON object and a newline)."""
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
