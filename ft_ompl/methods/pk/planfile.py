"""The fixed-path baseline's plan-file key `pk` (docs/design.md §18): the Cartesian path, the
chosen postures and, in the full layout, every node's alternate trajectories.

Key names, units: radians for configurations; `*_deg` keys in degrees; joints 1-based."""

from __future__ import annotations

import math

import numpy as np

from ft_ompl.methods.pk.planner import PKPlan
from ft_ompl.robot.kinematics import TaskPoint
from ft_ompl.plans.reader import (TASK_TOL, CommonPart, Inconsistency, PlanMethod, ReadOut, Reader, compare_paths, stated_resolution)
from ft_ompl.plans.result import PlanResult


__all__ = ['CODEC']


def _point_json(p: TaskPoint) -> list | dict:
    return p.position.tolist() if p.rotation is None else {"position": p.position.tolist(), "rotation": p.rotation.tolist()}


def _write_pk(result: PlanResult, full: bool) -> dict:
    """The fixed-path certificate: Cartesian path (the scenario's length unit; for pose tasks
    also rotation matrices), the postures chosen at the path points, and (full layout) per
    failure-prone joint the alternate trajectory from each of them (radians, at the resolution).
    The alternates are derived: `PKPlan.node_trajectories` regenerates them, and `recover`
    re-tracks the Cartesian path itself, so the compact layout leaves them out."""
    out: dict = {"window": None, "surface": None}
    p = result.certificate
    if not isinstance(p, PKPlan):
        return out
    pk = {
        "cartesian_path": [_point_json(x) for x in p.points],
        "next_point": p.next_point.tolist(),
        "nodes": p.nodes.tolist(),
        "node_point": p.node_point.tolist(),
    }
    if full:
        pk["alternate_trajectories"] = {str(j + 1): [q.tolist() for q in qs] for j, qs in p.node_trajectories().items()}
    pk.update({"resolution_deg": math.degrees(p.resolution), "max_joint_step_deg": math.degrees(p.max_joint_step)})
    out["pk"] = pk
    return out


def _read_point(x, key: str, r: Reader, template: TaskPoint) -> TaskPoint:
    dim = len(template.position)
    if template.rotation is None:
        return TaskPoint(position=r.numbers(x, key, (dim,)))
    if not isinstance(x, dict):
        r.fail(key, "expected an object with position and rotation")
    rot = r.numbers(r.field(x, "rotation", f"{key}.rotation"), f"{key}.rotation", (3, 3))
    if np.abs(rot.T @ rot - np.eye(3)).max() > 1e-6 or np.linalg.det(rot) < 0:
        r.fail(f"{key}.rotation", "not a rotation matrix")
    return TaskPoint(position=r.numbers(r.field(x, "position", f"{key}.position"), f"{key}.position", (dim,)),
                     rotation=rot)


def _read_pk(data: dict, r: Reader, c: CommonPart) -> ReadOut:
    sc, path = c.scenario, c.path
    robot, n, count = sc.robot, sc.robot.n, len(c.path)
    pk = data["pk"]
    raw = r.array_of(r.field(pk, "cartesian_path", "pk.cartesian_path"), "pk.cartesian_path", min_len=2)
    points = tuple(_read_point(x, f"pk.cartesian_path[{k}]", r, sc.start) for k, x in enumerate(raw))
    P = len(points)
    for k, target in ((0, sc.start), (P - 1, sc.goal)):
        if np.abs(points[k].position - target.position).max() > TASK_TOL * robot.scale:
            r.fail(f"pk.cartesian_path[{k}]", f"is not the scenario's {'start' if k == 0 else 'goal'}")
    nodes = r.numbers(r.field(pk, "nodes", "pk.nodes"), "pk.nodes", (None,), integer=True)
    if len(nodes) < 2 or nodes[0] != 0 or nodes[-1] != count - 1 or not (np.diff(nodes) > 0).all():
        r.fail("pk.nodes", f"expected increasing indices into nominal_path from 0 to {count - 1}")
    node_point = r.numbers(r.field(pk, "node_point", "pk.node_point"), "pk.node_point", (len(nodes),), integer=True)
    if node_point[0] != 0 or node_point[-1] != P - 1 or not np.isin(np.diff(node_point), (0, 1)).all():
        r.fail("pk.node_point", f"expected path points from 0 to {P - 1}, each the same as or one after the previous")
    for m, (s, k) in enumerate(zip(nodes, node_point)):
        r.on_target(sc, path[s][None], f"pk.nodes[{m}]", points[k], f"Cartesian path point {k}")
    derived = np.full(count, P, dtype=np.int64)
    for m in range(len(nodes) - 1):
        derived[nodes[m]:nodes[m + 1]] = node_point[m] + 1
    nxt = r.numbers(r.field(pk, "next_point", "pk.next_point"), "pk.next_point", (count,), integer=True)
    if not np.array_equal(nxt, derived):
        r.fail(f"pk.next_point[{int(np.argmax(nxt != derived))}]", "is not the next path point after the state's node")
    resolution = stated_resolution(r.field(pk, "resolution_deg", "pk.resolution_deg"), "pk.resolution_deg", c, r)
    step = r.number(r.field(pk, "max_joint_step_deg", "pk.max_joint_step_deg"), "pk.max_joint_step_deg", lo=0.0,
                    hi=180.0, lo_open=True)
    # A continuum claim (the top-level guarantee) makes the alternate trajectories checked in the
    # continuum; the planfile checks that the claim is the certificate's.
    guarantee = data.get("guarantee")
    conservative = isinstance(guarantee, dict) and guarantee.get("kind") == "continuum"
    plan = PKPlan(scenario=sc, points=points, path=path, next_point=nxt, nodes=nodes, node_point=node_point,
                  resolution=resolution, max_joint_step=math.radians(step), conservative=conservative)
    stored = {"nominal_path": path}
    found: list[Inconsistency | None] = []
    if c.layout == "full" or pk.get("alternate_trajectories") is not None:
        alts = r.obj(pk, "alternate_trajectories", "pk.alternate_trajectories")
        want = {str(j + 1) for j in robot.failure_prone}
        if set(alts) != want:
            r.fail("pk.alternate_trajectories", f"expected one entry per failure-prone joint ({', '.join(sorted(want))})")
        again = plan.node_trajectories()
        for j in robot.failure_prone:
            key = f"pk.alternate_trajectories.{j + 1}"
            trajs = r.array_of(alts[str(j + 1)], key)
            if len(trajs) != len(nodes):
                r.fail(key, f"expected one trajectory per node ({len(nodes)}), got {len(trajs)}")
            for m, q in enumerate(trajs):
                stored[f"{key}[{m}]"] = r.path(q, f"{key}[{m}]", n, resolution, min_rows=1)
                found.append(compare_paths(stored[f"{key}[{m}]"], again[j][m], f"{key}[{m}]"))
    return plan, stored, [x for x in found if x is not None]


CODEC = PlanMethod(statuses=("certified", "partial", "no_tolerant_path", "unreachable", "budget_exhausted"),
                   needs_path=("certified", "partial"),
                   keys=("pk",), write=_write_pk, read=_read_pk)
