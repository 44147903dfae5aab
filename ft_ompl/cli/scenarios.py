"""Commands about a scenario or a task point: `info`, `manifold`, `measure`."""

from __future__ import annotations

import argparse
import math

import numpy as np

from ft_ompl.cli.common import InputError, add_scenario, deg, joint_triple
from ft_ompl.scenario.definition import load_scenario

__all__ = ["cmd_info", "cmd_manifold", "add_manifold", "cmd_measure", "add_measure"]



def cmd_info(args: argparse.Namespace) -> tuple[dict, str]:
    sc = load_scenario(args.scenario)
    robot = sc.robot
    joints = [
        {
            "number": k + 1,
            "name": robot.joint_names[k],
            "limits_deg": None if robot.wraps[k] else [deg(robot.limits[k, 0]), deg(robot.limits[k, 1])],
            "failure_prone": k in robot.failure_prone,
        }
        for k in range(robot.n)
    ]
    out = {
        "scenario": sc.name,
        "robot": robot.name,
        "task": robot.task.value,
        "n": robot.n,
        "m": robot.m,
        "r": robot.r,
        "joints": joints,
        "link_radius": [c.radius for c in robot.capsules],
        "geometry": robot.geometry,
        "padding": robot.padding,
        "capsules": _capsule_rows(robot),
        "self_collision_pairs": [list(p) for p in robot.self_collision_pairs],
        "start": sc.start.to_json(),
        "goal": sc.goal.to_json(),
        "obstacles": [o.to_json() for o in sc.obstacles],
        "planner": sc.planner.to_json(),
    }
    lines = [
        f"{sc.name}: {robot.name}, n={robot.n} joints, task {robot.task.value} (m={robot.m}), redundancy r={robot.r}",
        "joint  name                 limits (deg)          failure prone",
    ]
    for j in joints:
        lim = "none (wraps)" if j["limits_deg"] is None else f"[{j['limits_deg'][0]:g}, {j['limits_deg'][1]:g}]"
        lines.append(f"{j['number']:>5}  {j['name']:<20} {lim:<21} {'yes' if j['failure_prone'] else 'no'}")
    lines.append(f"start {np.round(sc.start.position, 6).tolist()}   goal {np.round(sc.goal.position, 6).tolist()}")
    kinds: dict[str, int] = {}
    for o in sc.obstacles:
        kinds[type(o).__name__.lower()] = kinds.get(type(o).__name__.lower(), 0) + 1
    lines.append("obstacles: " + (", ".join(f"{v} {k}" for k, v in kinds.items()) or "none"))
    lines.append(_GEOMETRY[robot.geometry].format(padding=1e3 * robot.padding)
                 + f"; {len(robot.self_collision_pairs)} self-collision pairs checked")
    lines.append("capsule  link                   frame  radius (mm)  length (mm)")
    for k, c in enumerate(out["capsules"]):
        lines.append(f"{k + 1:>7}  {c['link']:<22} {c['frame']:>5}  {c['radius_mm']:>11.1f}  {c['length_mm']:>11.1f}")
    return out, "\n".join(lines)


_GEOMETRY = {
    "urdf": "collision geometry: capsules enclosing the URDF's collision meshes (padding {padding:g} mm)",
    "capsules": "collision geometry: one capsule per chain segment, of the model's link radii (not fitted to any mesh)",
    "fitted": "collision geometry: capsules fitted to the arm's own link meshes (their source: the robot's catalog entry)",
}


def _capsule_rows(robot) -> list[dict]:
    """Per capsule: the link it models, the joint frame carrying it, radius and segment length (mm)."""
    seg = robot.capsule_local_segments()
    def point(k: int) -> str:
        return "base" if k == 0 else "tip" if k == robot.n + 1 else f"joint {k}"

    return [{"link": c.link or f"{point(c.a)} to {point(c.b)}", "frame": c.a,
             "radius_mm": 1e3 * c.radius, "length_mm": 1e3 * float(np.linalg.norm(s[1] - s[0]))}
            for c, s in zip(robot.capsules, seg)]


def cmd_manifold(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.plans.validator import make_validator
    from ft_ompl.selfmotion.scenario_manifolds import trace_target

    sc = load_scenario(args.scenario)
    target = sc.start if args.which == "start" else sc.goal
    valid = make_validator(sc, conservative=False).states_valid  # collision free and within the limits
    if sc.robot.r >= 2:
        return _manifold_set(args, sc, target, valid)
    if args.step_deg is not None:
        raise InputError("--step-deg is for self-motion sets (r >= 2); a traced manifold uses the scenario's step")
    joints = joint_triple(args.joints, sc.robot.n)
    tm = trace_target(sc, target, valid, np.random.default_rng(sc.planner.seed))
    out = {
        "which": args.which,
        "manifolds": [m.samples.tolist() for m in tm.manifolds],
        "closed": [m.closed for m in tm.manifolds],
        "length_deg": [math.degrees(m.length) for m in tm.manifolds],
        "total_length_deg": math.degrees(tm.length),
        "free_fraction": tm.free_fraction,
        "free_fraction_per_manifold": [float(f.mean()) if len(f) else 0.0 for f in tm.free],
        "free_arcs": len(tm.arcs),
        "timings_ms": {"trace": 1e3 * tm.trace_time, "check": 1e3 * tm.check_time},
    }
    lines = [f"{sc.name}: {args.which} {np.round(target.position, 6).tolist()}: {len(tm.manifolds)} manifold(s), "
             f"{out['total_length_deg']:.1f} deg in all, {100 * tm.free_fraction:.1f}% free, {len(tm.arcs)} free arc(s)"]
    for k, m in enumerate(tm.manifolds):
        lines.append(f"  manifold {k + 1}: {len(m.samples)} samples, {out['length_deg'][k]:.1f} deg, "
                     f"{'closed' if m.closed else 'open (' + '/'.join(m.ends) + ')'}, "
                     f"{100 * out['free_fraction_per_manifold'][k]:.1f}% free")
    lines.append(f"  traced in {out['timings_ms']['trace']:.1f} ms, checked in {out['timings_ms']['check']:.1f} ms")
    if args.plot:
        from ft_ompl.viz.figures import plot_manifolds

        plot_manifolds(tm.manifolds, tm.free, args.plot, joints=joints, title=f"{sc.name}: {args.which} manifolds")
        lines.append(f"  plot: {args.plot}")
        out["plot"] = args.plot
    return out, "\n".join(lines)


def _manifold_set(args: argparse.Namespace, sc, target, valid) -> tuple[dict, str]:
    """`manifold` for r >= 2: the sampled self-motion set, its components and their ranges."""
    from ft_ompl.selfmotion.sets import sample_self_motion_set

    step_deg = 5.0 if args.step_deg is None else args.step_deg
    if not 0 < step_deg <= 30:
        raise InputError("--step-deg must be in (0, 30]")
    found = sample_self_motion_set(sc.robot, target, step=math.radians(step_deg), seeds=sc.planner.ik_seeds,
                                   rng=np.random.default_rng(sc.planner.seed), valid=valid)
    ranges = found.ranges()
    out = {"which": args.which, "redundancy": sc.robot.r, "step_deg": step_deg, "samples": len(found.samples),
           "truncated": found.truncated, "components": found.components, "free_fraction": float(found.free.mean())
           if len(found.free) else 0.0, "ranges_deg": [np.degrees(r).tolist() for r in ranges],
           "kappa_deg": np.degrees(found.kappa()).tolist(),
           "timings_ms": {k: 1e3 * v for k, v in found.timings.items()}}
    lines = [f"{sc.name}: {args.which} {np.round(target.position, 6).tolist()}: a self-motion set of dimension "
             f"r = {sc.robot.r}, {len(found.samples)} samples at {step_deg:g} deg"
             + (" (TRUNCATED at the sample limit)" if found.truncated else "")
             + f", {found.components} component(s), {100 * out['free_fraction']:.1f}% free"]
    for c, r in enumerate(ranges):
        count = int((found.component == c).sum())
        shown = ", ".join(f"q{i + 1} [{(a + 180) % 360 - 180:.0f}, {(a + 180) % 360 - 180 + b - a:.0f}]"
                          if b - a < 359.999 else f"q{i + 1} all" for i, (a, b) in enumerate(np.degrees(r)))
        lines.append(f"  component {c + 1}: {count} samples; lock values (deg): {shown}")
    lines.append("  κ (deg): " + ", ".join(f"q{i + 1} {k:.1f}" for i, k in enumerate(out["kappa_deg"])))
    lines.append(f"  sampled in {out['timings_ms']['sample']:.0f} ms, checked in {out['timings_ms']['check']:.0f} ms")
    if args.plot:
        from ft_ompl.viz.figures import plot_self_motion_set

        plot_self_motion_set(found.samples, found.free, args.plot, title=f"{sc.name}: {args.which} self-motion set")
        lines.append(f"  plot: {args.plot} (the samples on joint pairs)")
        out["plot"] = args.plot
    return out, "\n".join(lines)


def add_manifold(p: argparse.ArgumentParser) -> None:
    add_scenario(p)
    p.add_argument("--which", choices=["start", "goal"], default="start", help="task point (default start)")
    p.add_argument("--step-deg", type=float, metavar="D",
                   help="r >= 2: resolution of the sampled self-motion set, degrees (default 5)")
    p.add_argument("--plot", metavar="FILE.png", help="write a 3-joint projection of the manifolds (r >= 2: the "
                                                      "samples on joint pairs)")
    p.add_argument("--joints", type=int, nargs=3, metavar="J", help="joints of the projection (1-based, default 1 2 3)")


def cmd_measure(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.robot.kinematics import TaskPoint
    from ft_ompl.selfmotion.measures import kappa_map, tolerance_measures
    from ft_ompl.robot.catalog import catalog_robot

    if (args.scenario is None) == (args.robot is None):
        raise InputError("give a SCENARIO or --robot NAME (with --at)")
    if args.scenario is not None:
        sc = load_scenario(args.scenario)
        robot, label = sc.robot, sc.name
        target = sc.goal if args.which == "goal" else sc.start
    else:
        robot, label = catalog_robot(args.robot), args.robot
        target = None
    step_deg = args.step_deg if args.step_deg is not None else (5.0 if robot.r >= 2 else 2.0)
    if not 0 < step_deg <= 30:
        raise InputError("--step-deg must be in (0, 30]")
    step = math.radians(step_deg)
    if args.map:
        if not robot.is_planar:
            raise InputError("--map is for planar arms")
        if args.grid < 2:
            raise InputError("--grid must be at least 2")
        from ft_ompl.viz.figures import plot_kappa_map

        reach = robot.reach
        xs = ys = np.linspace(-reach, reach, args.grid)
        grid = kappa_map(robot, xs, ys, step=step, progress=not args.json)
        plot_kappa_map(xs, ys, grid, args.map, title=f"{label}: κ_min")
        out = {"map": args.map, "x": xs.tolist(), "y": ys.tolist(),
               "kappa_min": [[None if np.isnan(v) else float(v) for v in row] for row in grid]}
        return out, f"κ_min map of {label} on a {args.grid}x{args.grid} grid: {args.map}"
    if target is None:
        if args.at is None:
            raise InputError("--robot needs --at X Y [Z] (and --rpy-deg R P Y for pose tasks)")
        dim = 2 if robot.is_planar else 3
        if len(args.at) != dim:
            raise InputError(f"--at needs {dim} numbers for {robot.name}")
        rotation = None
        if robot.task.value == "pose":
            if args.rpy_deg is None:
                raise InputError(f"{robot.name} has a pose task: give --rpy-deg R P Y")
            import pinocchio as pin

            rotation = pin.rpy.rpyToMatrix(*np.radians(args.rpy_deg))
        target = TaskPoint(position=args.at, rotation=rotation)
    m = tolerance_measures(robot, target, step=step, rng=np.random.default_rng(0))
    out = m.to_json()
    names = ", ".join(f"q{i + 1} {math.degrees(k):.1f}" for i, k in enumerate(m.kappa))
    what = "manifold(s)" if robot.r < 2 else f"component(s) of its self-motion set (r = {robot.r}, sampled at {step_deg:g} deg)"
    text = [f"{label}: {m.manifolds} {what}; κ (deg): {names}",
            f"κ_min {math.degrees(m.kappa_min):.2f} deg, κ_ave {m.kappa_ave:.4f}, κ_ratio {m.kappa_ratio:.4f}, "
            f"κ_prod {m.kappa_prod:.4g}"]
    if out["globally_intolerant"]:
        text.append(f"globally intolerant to joint(s) {out['globally_intolerant']}: no self-motion")
    return out, "\n".join(text)


def add_measure(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", help="scenario TOML file (or use --robot)")
    p.add_argument("--which", choices=["start", "goal"], default="goal", help="task point of the scenario (default goal)")
    p.add_argument("--robot", help="catalog robot name instead of a scenario")
    p.add_argument("--at", type=float, nargs="+", metavar="X", help="task position (with --robot)")
    p.add_argument("--rpy-deg", type=float, nargs=3, metavar="A", help="tip orientation for pose tasks")
    p.add_argument("--step-deg", type=float, help="manifold step, degrees (default 2; r >= 2: the resolution of "
                                                  "the sampled self-motion set, default 5)")
    p.add_argument("--map", metavar="FILE.png", help="planar arms: plot κ_min over a grid of task points")
    p.add_argument("--grid", type=int, default=41, help="grid points per axis for --map (default 41)")
