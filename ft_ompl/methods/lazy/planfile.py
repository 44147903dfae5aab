"""The lazy-recoverability method's plan-file key `lazy` (docs/design.md §18).

Key `lazy` (radians, float64 as JSON numbers — they read back bit for bit; joints 1-based):
- `joints`: the failure-prone joints, the order of each state's recoveries;
- `recoveries[k][i]`: the waypoints (W, n) of the recovery after joints[i] locks at
  nominal_path[k] — every state of the nominal path is a checked state. Read back they must
  start exactly at nominal_path[k], keep the locked joint exactly at nominal_path[k][J] and end
  on the goal (task error below `TASK_TOL`), or the file is malformed;
- `resolution_deg`: the scenario's collision resolution (the checked states' spacing and the
  recoveries' interpolation);
- full layout only: `recovery_paths[k][i]`, each recovery densified at the resolution (what
  `LazyPlan.recovery` regenerates; a stored one that differs is an inconsistency).

Imports no OMPL.
"""

from __future__ import annotations

import math

import numpy as np

from ft_ompl.methods.lazy.certificate import LazyPlan
from ft_ompl.plans.reader import PlanMethod, CommonPart, ReadOut, Reader, compare_paths, stated_resolution
from ft_ompl.plans.result import PlanResult

__all__ = ["CODEC", "write_lazy", "read_lazy"]


def write_lazy(result: PlanResult, full: bool) -> dict:
    out: dict = {"window": None, "surface": None}
    p = result.certificate
    if not isinstance(p, LazyPlan):
        return out
    lazy: dict = {"joints": [j + 1 for j in p.joints],
                  "recoveries": [[w.tolist() for w in per] for per in p.waypoints]}
    if full:
        lazy["recovery_paths"] = [[p.recovery(k, j).tolist() for j in p.joints] for k in range(len(p.path))]
    lazy["resolution_deg"] = math.degrees(p.resolution)
    out["lazy"] = lazy
    return out


def read_lazy(data: dict, r: Reader, c: CommonPart) -> ReadOut:
    sc, path = c.scenario, c.path
    robot, n = sc.robot, sc.robot.n
    lazy = data["lazy"]
    joints = r.numbers(r.field(lazy, "joints", "lazy.joints"), "lazy.joints", (None,), integer=True)
    if sorted(joints.tolist()) != [j + 1 for j in robot.failure_prone] or len(set(joints.tolist())) != len(joints):
        r.fail("lazy.joints", "must list the scenario's failure-prone joints once each")
    joints0 = tuple(int(j) - 1 for j in joints)
    resolution = stated_resolution(r.field(lazy, "resolution_deg", "lazy.resolution_deg"), "lazy.resolution_deg", c, r)
    raw = r.array_of(r.field(lazy, "recoveries", "lazy.recoveries"), "lazy.recoveries")
    if len(raw) != len(path):
        r.fail("lazy.recoveries", f"expected one entry per nominal-path state ({len(path)}), got {len(raw)}")
    waypoints = []
    for k, per in enumerate(raw):
        per = r.array_of(per, f"lazy.recoveries[{k}]")
        if len(per) != len(joints0):
            r.fail(f"lazy.recoveries[{k}]", f"expected one recovery per failure-prone joint ({len(joints0)})")
        row = []
        for i, (j, w) in enumerate(zip(joints0, per)):
            key = f"lazy.recoveries[{k}][{i}]"
            w = r.configurations(w, key, n)
            if not np.array_equal(w[0], path[k]):
                r.fail(f"{key}[0]", f"is not nominal_path[{k}] (a recovery starts at its checked state)")
            if not (w[:, j] == path[k, j]).all():
                r.fail(key, f"joint {j + 1} is not exactly nominal_path[{k}][{j}] throughout (it is locked)")
            row.append(w)
        waypoints.append(tuple(row))
    ends = np.array([w[-1] for per in waypoints for w in per])
    if len(ends):
        r.on_target(sc, ends, "lazy.recoveries (last waypoints)", sc.goal, "the goal x_g")
    plan = LazyPlan(scenario=sc, path=path, joints=joints0, waypoints=tuple(waypoints), resolution=resolution)
    stored = {"nominal_path": path}
    found = []
    if c.layout == "full" or lazy.get("recovery_paths") is not None:
        dense = r.array_of(r.field(lazy, "recovery_paths", "lazy.recovery_paths"), "lazy.recovery_paths")
        if len(dense) != len(path):
            r.fail("lazy.recovery_paths", f"expected one entry per nominal-path state ({len(path)}), got {len(dense)}")
        for k, per in enumerate(dense):
            per = r.array_of(per, f"lazy.recovery_paths[{k}]")
            if len(per) != len(joints0):
                r.fail(f"lazy.recovery_paths[{k}]", f"expected one path per failure-prone joint ({len(joints0)})")
            for i, (j, q) in enumerate(zip(joints0, per)):
                key = f"lazy.recovery_paths[{k}][{i}]"
                stored[key] = r.path(q, key, n, resolution, min_rows=1)
                found.append(compare_paths(stored[key], plan.recovery(k, j), key))
    return plan, stored, [x for x in found if x is not None]


CODEC = PlanMethod(statuses=("certified", "partial", "no_tolerant_path", "no_feasible_start", "unreachable", "budget_exhausted"),
                   needs_path=("certified", "partial"), keys=("lazy",), write=write_lazy, read=read_lazy)
