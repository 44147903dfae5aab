"""The failure-surface method's plan-file keys (docs/design.md §18): `window` (the goal window's
samples, v, arc and crossings), `surface` (θs, shape joint and per-sample shapes, nominal v,
resolution, continuum flag; the full layout adds v again, every sample path and `box`).
Read back, every stored dense path must equal what the parameters regenerate.

Key names, units: radians for configurations; `*_deg` keys in degrees; joints 1-based."""

from __future__ import annotations

import math

import numpy as np

from ft_ompl.checking.monotonic import Shapes, is_monotone_region
from ft_ompl.methods.surface.certificate import FailurePlan
from ft_ompl.plans.reader import (SAME_TOL, CommonPart, PlanMethod, ReadOut, Reader, compare_paths, stated_resolution)
from ft_ompl.plans.result import PlanResult
from ft_ompl.methods.surface.failure_surface import FailureSurface


__all__ = ['CODEC']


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


def _write_surface(result: PlanResult, full: bool) -> dict:
    out: dict = {"window": None, "surface": None}
    p = result.certificate
    if not isinstance(p, FailurePlan):
        return out
    s = p.surface
    out["window"] = {"samples": s.samples.tolist(), "v": s.v.tolist(), "arc": p.arc_index,
                     "crossing": {str(j + 1): int(k) for j, k in sorted(s.crossing.items())}}
    surf: dict = {"theta_s": s.theta_s.tolist()}
    if full:
        surf["v"] = s.v.tolist()
    surf.update({"shape_joint": None if s.shape_joint < 0 else s.shape_joint + 1, "shapes": _shape_json(s)})
    if full:
        surf["paths"] = [q.tolist() for q in s.sample_paths(p.resolution)]
    surf.update({"nominal_v": p.nominal_v, "resolution_deg": math.degrees(p.resolution), "conservative": p.conservative})
    out["surface"] = surf
    if full:
        out["box"] = s.box.tolist()
    return out


def _read_surface(data: dict, r: Reader, c: CommonPart) -> ReadOut:
    sc, n = c.scenario, c.scenario.robot.n
    win, surf = data["window"], data["surface"]
    samples = r.configurations(r.field(win, "samples", "window.samples"), "window.samples", n, min_rows=2)
    count = len(samples)
    v = r.numbers(r.field(win, "v", "window.v"), "window.v", (count,))
    if abs(v[0]) > SAME_TOL or abs(v[-1] - 1.0) > SAME_TOL:
        r.fail("window.v", f"must run from 0 to 1, runs from {v[0]:g} to {v[-1]:g}")
    if not (np.diff(v) > 0).all():
        r.fail(f"window.v[{int(np.argmin(np.diff(v) > 0)) + 1}]", "not increasing")
    r.on_target(sc, samples, "window.samples", sc.goal, "the goal manifold x_g")
    arc = r.integer(r.field(win, "arc", "window.arc"), "window.arc", lo=0)
    theta = r.numbers(r.field(surf, "theta_s", "surface.theta_s"), "surface.theta_s", (n,))
    r.on_target(sc, theta[None], "surface.theta_s", sc.start, "the start x_s")
    r.same(theta, c.path[0], "surface.theta_s", "nominal_path[0]")
    crossing_raw = r.obj(win, "crossing", "window.crossing")
    crossing: dict[int, int] = {}
    for name, k in crossing_raw.items():
        key = f"window.crossing.{name}"
        if not (isinstance(name, str) and name.isdigit() and 1 <= int(name) <= n):
            r.fail(key, f"expected a joint number between 1 and {n}")
        j = int(name) - 1
        crossing[j] = r.integer(k, key, lo=0, hi=count - 1)
        if abs(samples[crossing[j], j] - theta[j]) > SAME_TOL:
            r.fail(key, f"window sample {crossing[j]} does not cross the failure hyperplane q_{j + 1} = θs_{j + 1}")
    for j in sc.robot.failure_prone:
        if j not in crossing:
            r.fail(f"window.crossing.{j + 1}", "missing: the window must cross every failure-prone joint's hyperplane")
    full = c.layout == "full"
    if full or surf.get("v") is not None:  # the full layout repeats v here
        r.field(surf, "v", "surface.v")
        r.same(r.numbers(surf["v"], "surface.v", (count,)), v, "surface.v", "window.v")
    shape_joint_raw = r.field(surf, "shape_joint", "surface.shape_joint")
    joint = -1 if shape_joint_raw is None else r.integer(shape_joint_raw, "surface.shape_joint", lo=1, hi=n) - 1
    s0, s1 = _read_shapes(r.array_of(r.field(surf, "shapes", "surface.shapes"), "surface.shapes"), r, count, joint,
                          samples, theta)
    surface = FailureSurface(theta_s=theta, samples=samples, v=v, crossing=crossing, shape_joint=joint, s0=s0, s1=s1)
    if full or data.get("box") is not None:
        r.field(data, "box", "box")
        r.same(r.numbers(data["box"], "box", (n, 2)), surface.box, "box", "the bounding box of θs and the window")
    nominal_v = r.number(r.field(surf, "nominal_v", "surface.nominal_v"), "surface.nominal_v", lo=0.0, hi=1.0)
    resolution = stated_resolution(r.field(surf, "resolution_deg", "surface.resolution_deg"), "surface.resolution_deg", c, r)
    conservative = r.boolean(r.field(surf, "conservative", "surface.conservative"), "surface.conservative")
    plan = FailurePlan(scenario=sc, surface=surface, nominal_v=nominal_v, resolution=resolution,
                       conservative=conservative, arc_index=arc)
    stored = {"nominal_path": c.path}
    found = [compare_paths(c.path, plan.nominal_path(), "nominal_path")]
    if full or surf.get("paths") is not None:
        raw = r.array_of(r.field(surf, "paths", "surface.paths"), "surface.paths")
        if len(raw) != count:
            r.fail("surface.paths", f"expected one path per window sample ({count}), got {len(raw)}")
        for k, (q, again) in enumerate(zip(raw, surface.sample_paths(resolution))):
            key = f"surface.paths[{k}]"
            stored[key] = r.path(q, key, n, resolution)
            found.append(compare_paths(stored[key], again, key))
    return plan, stored, [x for x in found if x is not None]


def _read_shapes(raw: list, r: Reader, count: int, joint: int, samples: np.ndarray,
                 theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample end slopes (s0, s1), each checked against the monotone bounds."""
    if len(raw) != count:
        r.fail("surface.shapes", f"expected one shape per window sample ({count}), got {len(raw)}")
    s0, s1 = np.ones(count), np.ones(count)
    for k, e in enumerate(raw):
        key = f"surface.shapes[{k}]"
        if not isinstance(e, dict):
            r.fail(key, "expected an object")
        a, b = r.numbers(r.field(e, "slopes", f"{key}.slopes"), f"{key}.slopes", (2,))
        if joint < 0 and (a, b) != (1.0, 1.0):
            r.fail(f"{key}.slopes", "a surface without a shape joint has linear paths only (slopes 1, 1)")
        if not is_monotone_region(np.array([a]), np.array([b]))[0]:
            r.fail(f"{key}.slopes", f"({a:g}, {b:g}) is outside the monotone region (s0, s1 >= 0, s0² + s1² <= 9)")
        kind = Shapes(joint=np.array([joint]), s0=np.array([a]), s1=np.array([b])).kind[0]
        stored_kind = r.string(r.field(e, "kind", f"{key}.kind"), f"{key}.kind", choices=("linear", "quadratic", "cubic"))
        if stored_kind != kind:
            r.fail(f"{key}.kind", f"{stored_kind!r}, but slopes ({a:g}, {b:g}) make it {kind!r}")
        want_joint = None if kind == "linear" else joint + 1
        if r.field(e, "joint", f"{key}.joint") != want_joint:
            r.fail(f"{key}.joint", f"expected {want_joint} (the surface's shape joint for a {kind} path)")
        if kind == "quadratic":
            delta = float(samples[k, joint] - theta[joint])
            if abs(r.number(r.field(e, "c", f"{key}.c"), f"{key}.c") - (a - 1.0)) > SAME_TOL:
                r.fail(f"{key}.c", "is not slopes[0] - 1")
            alpha = r.number(r.field(e, "alpha", f"{key}.alpha"), f"{key}.alpha")
            if abs(alpha) > abs(delta) + SAME_TOL:
                r.fail(f"{key}.alpha", f"|α| = {abs(alpha):.3g} > |g_j - θs_j| = {abs(delta):.3g}: not monotone")
            if abs(alpha - (a - 1.0) * delta) > SAME_TOL * max(1.0, abs(delta)):
                r.fail(f"{key}.alpha", "is not c·(g_j - θs_j)")
        s0[k], s1[k] = a, b
    return s0, s1


CODEC = PlanMethod(statuses=("certified", "partial", "no_surface", "no_feasible_start", "unreachable", "budget_exhausted"),
                   needs_path=("certified", "partial"), keys=("window", "surface", "box"), write=_write_surface,
                   read=_read_surface, required=("surface", "window"))
