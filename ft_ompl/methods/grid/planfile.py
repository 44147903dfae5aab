"""The grid method's plan-file key `grid` (docs/design.md §18): h, the map options and the box
chain; the map itself is recomputed on load."""

from __future__ import annotations

import json
import math

import numpy as np

from ft_ompl.plans.reader import (SAME_TOL, CommonPart, Inconsistency, PlanMethod, ReadOut, Reader, compare_paths, stated_resolution)
from ft_ompl.plans.result import PlanResult


__all__ = ['CODEC']


def _write_grid(result: PlanResult, full: bool) -> dict:
    """The grid certificate (`GridPlan.to_json`: h, map options, the box chain; the map itself is
    recomputed on load). Compact files leave out its copy of the nominal path."""
    out: dict = {"window": None, "surface": None}
    cert = result.certificate
    if cert is None or not hasattr(cert, "rmap"):
        return out
    grid = cert.to_json()
    if not full:
        grid.pop("nominal_path", None)
    out["grid"] = grid
    return out


def _read_grid(data: dict, r: Reader, c: CommonPart) -> ReadOut:
    from ft_ompl.methods.grid.planner import GUARANTEE, GridPlan  # the map builder loads only for grid plans

    grid = data["grid"]
    r.number(r.field(grid, "h_deg", "grid.h_deg"), "grid.h_deg", lo=0.0, lo_open=True)
    options = r.obj(grid, "map_options", "grid.map_options")
    for name in ("h", "manifold_step"):
        r.number(r.field(options, name, f"grid.map_options.{name}"), f"grid.map_options.{name}", lo=0.0, lo_open=True)
    chain = r.numbers(r.field(grid, "chain", "grid.chain"), "grid.chain", (None, 3), integer=True)
    if not len(chain):
        r.fail("grid.chain", "expected at least one box")
    stated_resolution(r.field(grid, "resolution_deg", "grid.resolution_deg"), "grid.resolution_deg", c, r)
    stored = {"nominal_path": c.path}
    found: list[Inconsistency | None] = []
    if c.layout == "full" or grid.get("nominal_path") is not None:
        copy = r.path(r.field(grid, "nominal_path", "grid.nominal_path"), "grid.nominal_path", c.scenario.robot.n,
                      c.scenario.planner.collision_resolution)
        found.append(compare_paths(copy, c.path, "grid.nominal_path"))
    try:
        plan = GridPlan.from_json({**grid, "nominal_path": c.path.tolist()}, c.scenario)
    except (TypeError, ValueError, KeyError) as exc:
        r.fail("grid.map_options", f"cannot rebuild the recoverability map ({exc.__class__.__name__}: {exc})")
    if (chain < 0).any() or (chain >= np.asarray(plan.rmap.spec.count)).any():
        r.fail("grid.chain", "a box index lies outside the grid")
    if abs(math.radians(float(grid["h_deg"])) - float(options["h"])) > SAME_TOL:
        r.fail("grid.h_deg", "is not grid.map_options.h in degrees")
    # What the file states besides the parameters must be what they rebuild.
    if grid.get("grid") is not None and json.loads(json.dumps(plan.rmap.spec.to_json())) != grid["grid"]:
        found.append(Inconsistency("grid.grid", "differs from the grid the map options rebuild"))
    if grid.get("guarantee") is not None and grid["guarantee"] != GUARANTEE:
        found.append(Inconsistency("grid.guarantee", f"{grid['guarantee']!r} is not the grid method's {GUARANTEE!r}"))
    return plan, stored, [x for x in found if x is not None]


CODEC = PlanMethod(statuses=("certified", "infeasible", "undecided", "unreachable", "budget_exhausted"),
                   needs_path=("certified",),
                   keys=("grid",), write=_write_grid, read=_read_grid)
