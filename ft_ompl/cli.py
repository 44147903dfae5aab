"""`ft-ompl`: the command line, a thin layer over the library (DESIGN.md section 13).

Every command has --help; --json prints one JSON object on stdout (logs go to stderr). Exit 0
when the command ran, whatever the planning outcome; exit 2 on bad input, with a one-line
message and no traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ft_ompl.robot import RobotError
from ft_ompl.scenario import Scenario, ScenarioError, load_scenario

__all__ = ["main", "InputError"]

log = logging.getLogger("ft_ompl")


class InputError(ValueError):
    """Bad command-line input that argparse cannot see (a value out of range, a bad file)."""


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors are one line (and still exit 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message} (see --help)\n")
        raise SystemExit(2)


def _deg(x: float) -> float | None:
    return None if not math.isfinite(x) else round(math.degrees(x), 9)


# --- commands ----------------------------------------------------------------------------------


def cmd_info(args: argparse.Namespace) -> tuple[dict, str]:
    sc = load_scenario(args.scenario)
    robot = sc.robot
    joints = [
        {
            "number": k + 1,
            "name": robot.joint_names[k],
            "limits_deg": None if robot.wraps[k] else [_deg(robot.limits[k, 0]), _deg(robot.limits[k, 1])],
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
    return out, "\n".join(lines)


def cmd_bench(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.bench import run_benchmark

    out = run_benchmark(args.name, seed=args.seed)
    width = max((len(k) for k in out), default=0)
    text = "\n".join(f"{k:<{width}}  {v:.4g}" if isinstance(v, float) else f"{k:<{width}}  {v}" for k, v in out.items())
    return out, text


def _add_bench(p: argparse.ArgumentParser) -> None:
    from ft_ompl.bench import BENCHMARKS

    p.add_argument("name", choices=sorted(BENCHMARKS), help="which benchmark")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")


def _validity(sc: Scenario):
    from ft_ompl.collision import CollisionChecker

    checker = CollisionChecker(sc.robot, sc.obstacles)
    return lambda q: checker.is_free_batch(q) & sc.robot.within_limits(q)


def cmd_manifold(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.selfmotion import task_manifolds

    sc = load_scenario(args.scenario)
    joints = _joint_triple(args.joints, sc.robot.n)
    target = sc.start if args.which == "start" else sc.goal
    tm = task_manifolds(sc.robot, target, _validity(sc), step=sc.planner.manifold_step,
                        seeds=sc.planner.ik_seeds, rng=np.random.default_rng(sc.planner.seed))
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


def _joint_triple(joints: list[int] | None, n: int) -> tuple[int, int, int]:
    if joints is None:
        return (0, 1, 2)
    if len(joints) != 3 or len(set(joints)) != 3 or not all(1 <= j <= n for j in joints):
        raise InputError(f"--joints needs three different joint numbers between 1 and {n}")
    return tuple(j - 1 for j in joints)  # type: ignore[return-value]


def _add_manifold(p: argparse.ArgumentParser) -> None:
    _add_scenario(p)
    p.add_argument("--which", choices=["start", "goal"], default="start", help="task point (default start)")
    p.add_argument("--plot", metavar="FILE.png", help="write a 3-joint projection of the manifolds")
    p.add_argument("--joints", type=int, nargs=3, metavar="J", help="joints of the projection (1-based, default 1 2 3)")


def cmd_measure(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.kinematics import TaskPoint
    from ft_ompl.measures import kappa_map, tolerance_measures
    from ft_ompl.robots import catalog_robot

    if (args.scenario is None) == (args.robot is None):
        raise InputError("give a SCENARIO or --robot NAME (with --at)")
    step = math.radians(args.step_deg)
    if not 0 < args.step_deg <= 30:
        raise InputError("--step-deg must be in (0, 30]")
    if args.scenario is not None:
        sc = load_scenario(args.scenario)
        robot, label = sc.robot, sc.name
        target = sc.goal if args.which == "goal" else sc.start
    else:
        robot, label = catalog_robot(args.robot), args.robot
        target = None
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
    text = [f"{label}: {m.manifolds} manifold(s); κ (deg): {names}",
            f"κ_min {math.degrees(m.kappa_min):.2f} deg, κ_ave {m.kappa_ave:.4f}, κ_ratio {m.kappa_ratio:.4f}, "
            f"κ_prod {m.kappa_prod:.4g}"]
    if out["globally_intolerant"]:
        text.append(f"globally intolerant to joint(s) {out['globally_intolerant']}: no self-motion")
    return out, "\n".join(text)


def _add_measure(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", help="scenario TOML file (or use --robot)")
    p.add_argument("--which", choices=["start", "goal"], default="goal", help="task point of the scenario (default goal)")
    p.add_argument("--robot", help="catalog robot name instead of a scenario")
    p.add_argument("--at", type=float, nargs="+", metavar="X", help="task position (with --robot)")
    p.add_argument("--rpy-deg", type=float, nargs=3, metavar="A", help="tip orientation for pose tasks")
    p.add_argument("--step-deg", type=float, default=2.0, help="manifold step (default 2)")
    p.add_argument("--map", metavar="FILE.png", help="planar arms: plot κ_min over a grid of task points")
    p.add_argument("--grid", type=int, default=41, help="grid points per axis for --map (default 41)")


def cmd_plan(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.plan import plan, plan_to_json, save_plan

    if args.time_limit is not None and args.time_limit <= 0:
        raise InputError("--time-limit must be > 0")
    sc = load_scenario(args.scenario)
    if args.continuum is not None:
        sc = dataclasses.replace(sc, planner=dataclasses.replace(sc.planner, conservative=args.continuum))
    result = plan(sc, args.method, time_limit=args.time_limit)
    out = plan_to_json(result)
    if args.out:
        save_plan(result, args.out)
    lines = [f"{sc.name}: {args.method}: {result.status.value}" + (f" ({result.reason})" if result.reason else "")]
    if result.path is not None:
        lines.append(f"  start configuration (deg): {np.round(np.degrees(result.path[0]), 2).tolist()}")
        lines.append(f"  nominal path: {len(result.path)} states, "
                     f"{math.degrees(float(np.linalg.norm(np.diff(result.path, axis=0), axis=1).sum())):.1f} deg long")
    st = result.stats
    if result.method == "pk":
        lines.append(f"  fixed Cartesian path: {st.get('pk_path_points')} points, {st.get('pk_points_computed')} preimages "
                     f"({st.get('pk_preimage_samples')} postures), {st.get('pk_alternate_steps')} alternate-trajectory "
                     f"steps, {st.get('pk_validated_trajectories')} trajectories validated")
    elif result.plan is not None:
        lines.append(f"  failure surface: {st.get('window_samples')} window samples over {st.get('window_length_deg', 0):.1f} deg, "
                     f"shape joint {st.get('shape_joint') or 'none (all linear)'}; {st.get('windows_tried')} window(s) tried")
        lines.append(f"  path evaluations: {st.get('linear_evaluations')} linear, {st.get('shaped_evaluations')} quadratic, "
                     f"{st.get('between_evaluations')} between samples")
    if out.get("guarantee"):
        g = out["guarantee"]
        lines.append("  guarantee: " + ("continuum (every configuration of every path is free)" if g["kind"] == "continuum"
                                        else f"samples (checked every {g['resolution_deg']:g} deg)"))
    elif sc.planner.conservative and st.get("continuum_last_failure"):
        lines.append(f"  continuum: last failure: {st['continuum_last_failure']}")
    t = result.timings_ms
    lines.append("  time (ms): " + ", ".join(f"{k} {v:.1f}" for k, v in t.items()))
    if args.out:
        lines.append(f"  plan written to {args.out}")
    if args.plot:
        from ft_ompl.viz.figures import plot_plan

        plot_plan(result, args.plot)
        lines.append(f"  plot: {args.plot}")
    return out, "\n".join(lines)


def _add_plan(p: argparse.ArgumentParser) -> None:
    from ft_ompl.plan import METHODS

    _add_scenario(p)
    p.add_argument("--method", choices=list(METHODS), default="surface", help="planner (default surface)")
    p.add_argument("--out", metavar="PLAN.json", help="write the plan file")
    p.add_argument("--time-limit", type=float, metavar="S", help="planning time limit in seconds (default: the scenario's)")
    p.add_argument("--plot", metavar="FILE.png", help="draw the plan: workspace, joint space and its 2-D projections")
    p.add_argument("--continuum", action=argparse.BooleanOptionalAction, default=None,
                   help="certify the continuum (default), or with --no-continuum only the samples at the resolution "
                        "(as [planner] conservative = true / false; default: the scenario's)")


def cmd_verify(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.plan import load_plan
    from ft_ompl.verify import verify_plan

    if args.injections < 1:
        raise InputError("--injections must be at least 1")
    if args.time_limit <= 0:
        raise InputError("--time-limit must be > 0")
    try:
        result = load_plan(args.plan)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    report = verify_plan(result, injections=args.injections, seed=args.seed, time_limit=args.time_limit,
                         progress=not args.json)
    out = report.to_json()
    lines = [f"{args.plan}: {result.method} plan, status {result.status.value}"]
    if result.path is None:
        lines.append("  no path to inject failures into")
    else:
        lines.append(f"  {out['injections']} injected locks: {out['recovered']} recovered by reduced-space replanning"
                     + (f", {out['certificate_recovered']} along the certificate's own recovery paths"
                        if out["certificate_recovered"] is not None else ""))
        if "continuum" in out:
            c = out["continuum"]
            lines.append(f"  continuum claim re-checked ({c['checked']['paths']} paths, {c['checked']['surface_intervals']} "
                         f"surface intervals): {'holds' if c['ok'] else 'FAILS: ' + c['reason']}")
        lines.append(f"  failure rate {100 * out['failure_rate']:.1f}%; survived: {'yes' if out['survived'] else 'no'}")
        for f in out["failures"][:5]:
            lines.append(f"    t={f['time']:.3f} joint {f['joint']}: {f['why']}")
    return out, "\n".join(lines)


def _add_verify(p: argparse.ArgumentParser) -> None:
    p.add_argument("plan", help="plan file written by ft-ompl plan --out")
    p.add_argument("--injections", type=int, default=200, help="number of injected failures (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of the injection times (default 0)")
    p.add_argument("--time-limit", type=float, default=0.5, help="time for each recovery replanning, s (default 0.5)")


def cmd_benchmark(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.ompl_bridge.benchmark import STOCK_PLANNERS, run_benchmark

    if args.runs < 1 or args.time_limit <= 0:
        raise InputError("--runs must be >= 1 and --time-limit > 0")
    unknown = [p for p in args.planners if p not in STOCK_PLANNERS]
    if unknown:
        raise InputError(f"unknown planner {unknown[0]!r}; choose from {', '.join(STOCK_PLANNERS)}")
    sc = load_scenario(args.scenario)
    out = run_benchmark(sc, runs=args.runs, time_limit=args.time_limit, planners=tuple(args.planners),
                        log=f"{args.out}.log", database=f"{args.out}.db")
    text = (f"{sc.name}: {args.runs} run(s) each of FailureSurface and {', '.join(args.planners)}; "
            f"{out['certified_runs']} certified; log {out['log']}, database {out['database']}")
    return out, text


def _add_benchmark(p: argparse.ArgumentParser) -> None:
    _add_scenario(p)
    p.add_argument("--planners", nargs="+", default=["RRTConnect"], help="stock OMPL planners to compare (default RRTConnect)")
    p.add_argument("--runs", type=int, default=5, help="runs per planner (default 5)")
    p.add_argument("--time-limit", type=float, default=5.0, help="time limit per run, s (default 5)")
    p.add_argument("--out", default="benchmark", help="prefix of the .log and .db files (default benchmark)")


def cmd_view(args: argparse.Namespace) -> tuple[dict | None, str]:
    from ft_ompl.viz.content import ViewError, load_view
    from ft_ompl.viz.meshcat_scene import ViewerUnavailable

    failure = None
    if args.failure is not None:
        try:
            t, joint = float(args.failure[0]), float(args.failure[1])
        except ValueError:
            raise InputError("--failure needs a time T in [0, 1] and a joint number J") from None
        if not (math.isfinite(t) and joint.is_integer()):
            raise InputError("--failure needs a time T in [0, 1] and a joint number J")
        failure = (t, int(joint) - 1)
    joints = None if args.joints is None else [j - 1 for j in args.joints]
    try:
        content = load_view(args.source, failure=failure, show_failure=not args.no_failure, joints=joints,
                            manifolds=args.manifolds)
    except ViewError as exc:
        raise InputError(str(exc)) from None
    out: dict = {"source": args.source, "title": content.title, "method": content.method, "status": content.status,
                 "failure": None, "notes": list(content.notes)}
    fv = content.failure
    if fv is not None:
        out["failure"] = {"time": fv.t, "joint": fv.joint + 1, "value": fv.value, "recovery": fv.source,
                          "recovery_states": 0 if fv.after is None else len(fv.after), "valid": fv.valid}
    lines = [content.title + (f" ({content.reason})" if content.reason else "")]
    if args.plot:
        from ft_ompl.viz.figures import plot_view

        try:
            plot_view(content, args.plot)
        except OSError as exc:
            raise InputError(f"{args.plot}: cannot write the figure ({exc.strerror or exc})") from None
        out["plot"] = args.plot
        lines.append(f"  figure: {args.plot}")
    try:
        if args.html:
            from ft_ompl.viz.meshcat_scene import write_html

            try:
                info = write_html(content, args.html, meshes=args.meshes)
            except OSError as exc:
                raise InputError(f"{args.html}: cannot write the page ({exc.strerror or exc})") from None
            size = Path(args.html).stat().st_size
            out.update({"html": args.html, "bytes": size, "frames": info.frames, "meshes": info.meshes})
            lines.append(f"  page: {args.html} ({size / 1e6:.1f} MB, self-contained: open it in a browser, works offline)")
            lines += [f"  {x}" for x in info.lines[1:]]
            return out, "\n".join(lines)
        from ft_ompl.viz.meshcat_scene import serve

        vis, url, info = serve(content, meshes=args.meshes)
    except ViewerUnavailable as exc:
        raise InputError(str(exc)) from None
    out.update({"url": url, "frames": info.frames, "meshes": info.meshes})
    lines.append(f"  meshcat server: {url}  (open it in a browser; Ctrl-C to stop)")
    lines += [f"  {x}" for x in info.lines[1:]]
    sys.stdout.write((json.dumps(out, default=_json_default) if args.json else "\n".join(lines)) + "\n")
    sys.stdout.flush()
    _wait_for_interrupt()
    return None, ""


def _wait_for_interrupt() -> None:
    """Keep the live meshcat server (a child process) running until Ctrl-C or SIGTERM; either
    way Python exits normally, so meshcat's exit handler stops the server."""
    import signal
    import time

    def stop(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, stop)  # also when started in the background (SIGINT ignored)
    signal.signal(signal.SIGTERM, stop)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass


def _add_view(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", metavar="SCENARIO|PLAN.json", help="scenario TOML file or plan file (any method)")
    p.add_argument("--html", metavar="OUT.html", help="write a self-contained page (no server) instead of serving")
    p.add_argument("--failure", nargs=2, metavar=("T", "J"),
                   help="show joint J (1-based) locking at fraction T in [0, 1] of the nominal path "
                        "(default for plans with recovery paths: T 0.5, the failure-prone joint moving most)")
    p.add_argument("--no-failure", action="store_true", help="show no failure")
    p.add_argument("--joints", type=int, nargs=3, metavar="J", help="joints of the joint-space projection (1-based, default 1 2 3)")
    p.add_argument("--manifolds", action=argparse.BooleanOptionalAction, default=None,
                   help="trace the start and goal manifolds (default: for planar 3R arms, whose closed form is fast)")
    p.add_argument("--meshes", choices=["auto", "visual", "collision", "none"], default="auto",
                   help="URDF robots: which meshes to draw besides the capsules (default auto: visual unless > 4 MB)")
    p.add_argument("--plot", metavar="FILE.png", help="also write a matplotlib figure of the same content")


def cmd_study(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.study import StudyMismatch, StudySpec, parse_counts, run_study

    try:
        counts = parse_counts(args.obstacles)
        spec = StudySpec(counts=counts, per_count=args.per, seed=args.seed,
                         methods=tuple(m.strip() for m in args.methods.split(",") if m.strip()),
                         time_limit=args.time_limit, pk_time_limit=args.pk_time_limit, injections=args.injections,
                         injection_time_limit=args.injection_time_limit)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if args.workers is not None and args.workers < 0:
        raise InputError("--workers must be >= 0")
    try:
        summary = run_study(spec, args.db, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress)
    except (StudyMismatch, RuntimeError) as exc:
        raise InputError(str(exc)) from None
    lines = [f"study {args.db}: {summary['scenarios']} scenarios ({summary['ran']} run now in {summary['wall_s']:.1f} s"
             + (f", {summary['errors']} failed" if summary["errors"] else "") + ")",
             "obstacles     n    NC  surface     PK  RRTC-FT  surface ms   PK ms"]
    pct = lambda x: "   –  " if x is None else f"{100 * x:5.1f}%"  # noqa: E731
    num = lambda x: "      –" if x is None else f"{x:7.1f}"  # noqa: E731
    for c, row in summary["per_count"].items():
        lines.append(f"{c:>9} {row['n']:>5} {pct(row['nc_rate'])} {pct(row['surface_rate'])} {pct(row['pk_rate'])} "
                     f"{pct(row['rrtconnect_ft_rate'])}     {num(row['surface_ms_mean'])} {num(row['pk_ms_mean'])}")
    return summary, "\n".join(lines)


def _add_study(p: argparse.ArgumentParser) -> None:
    from ft_ompl.study import STUDY_METHODS

    p.add_argument("--obstacles", default="0:20:2", help="obstacle counts, START:STOP:STEP (stop included) or 0,4,8 "
                                                          "(default 0:20:2)")
    p.add_argument("--per", type=int, default=1000, help="scenarios per obstacle count (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    p.add_argument("--db", required=True, metavar="FILE", help="SQLite database; an existing one is resumed")
    p.add_argument("--workers", type=int, help="worker processes (default: CPU count; 0: in this process)")
    p.add_argument("--methods", default=",".join(STUDY_METHODS), help=f"comma list from {','.join(STUDY_METHODS)} "
                                                                       "(default all)")
    p.add_argument("--scheduler", metavar="ADDR", help="run on a Dask distributed scheduler (e.g. tcp://host:8786); "
                                                        "start its workers with --nthreads 1")
    p.add_argument("--time-limit", type=float, default=2.0,
                   help="budget of the surface method and of RRTConnect, CPU s (default 2)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it goes to stderr, also with --json)")
    p.add_argument("--pk-time-limit", type=float, default=30.0,
                   help="budget of the Paredis-Khosla baseline, CPU s (default 30; its work is bounded)")
    p.add_argument("--injections", type=int, default=20, help="fault injections per RRTConnect plan (default 20)")
    p.add_argument("--injection-time-limit", type=float, default=0.05,
                   help="budget of each injected recovery, CPU s (default 0.05)")


def cmd_report(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.study import StudyMismatch, write_report

    try:
        out = write_report(args.db, args.out)
    except FileNotFoundError as exc:
        raise InputError(str(exc)) from None
    except StudyMismatch as exc:
        raise InputError(str(exc)) from None
    text = f"report of {out['summary']['scenarios']} scenarios: {out['markdown']}; plots: {', '.join(out['plots'])}"
    return out, text


def _add_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("db", metavar="DB", help="study database written by ft-ompl study")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for report.md and the PNG plots")


# --- failure-tolerant workspace (DESIGN.md section 9) -------------------------------------------


def _half_ranges(values: Sequence[str] | None, flag: str, *, allow_none: bool) -> list[float | None] | None:
    """Symmetric half-ranges in degrees from the command line (3 values; 'none' = no limit) to radians."""
    if values is None:
        return None
    if len(values) != 3:
        raise InputError(f"{flag}: give 3 half-ranges in degrees (one per joint), got {len(values)}")
    out: list[float | None] = []
    for k, v in enumerate(values):
        if v.lower() in ("none", "inf", "-"):
            if not allow_none:
                raise InputError(f"{flag}: joint {k + 1}: a number of degrees is needed, got {v!r}")
            out.append(None)
            continue
        try:
            x = float(v)
        except ValueError:
            raise InputError(f"{flag}: joint {k + 1}: not a number: {v!r}") from None
        if not math.isfinite(x) or x < 0 or x > 180 or (allow_none and x == 0):
            bound = "(0, 180]" if allow_none else "[0, 180]"
            raise InputError(f"{flag}: joint {k + 1}: half-range must be in {bound} deg, got {v}")
        out.append(math.radians(x))
    return out


def _workspace_base(args: argparse.Namespace, artificial: list[float | None] | None):
    from ft_ompl.workspace import WorkspaceDesign, WorkspaceError

    if (args.links is None) == (args.robot is None):
        raise InputError("give the arm as --links L1 L2 L3 or as --robot NAME (a planar 3R of the catalog)")
    physical = _half_ranges(args.physical_deg, "--physical-deg", allow_none=True)
    prone = None
    if args.robot is not None:
        links, robot_physical, prone = _catalog_arm(args.robot)
        physical = robot_physical if physical is None else physical
    else:
        links = args.links
    if len(links) != 3:
        raise InputError(f"--links: the workspace commands handle planar 3R arms: give 3 link lengths, got {len(links)}")
    for k, length in enumerate(links):
        if not (math.isfinite(length) and length > 0):
            raise InputError(f"--links: link {k + 1} must be a positive length, got {length:g}")
    if args.failure_prone is not None:
        bad = [j for j in args.failure_prone if not 1 <= j <= 3]
        if bad:
            raise InputError(f"--failure-prone: joint {bad[0]} does not exist (joints are numbered 1 to 3)")
        prone = [j - 1 for j in args.failure_prone]
    if artificial is None:  # as wide as the physical limits allow
        artificial = [None] * 3
    if physical is not None:
        for k in range(3):
            a, b = artificial[k], physical[k]
            if a is not None and b is not None and a > b + 1e-12:
                raise InputError(f"--artificial-deg: joint {k + 1}: artificial half-range {math.degrees(a):g} deg "
                                 f"exceeds the physical {math.degrees(b):g} deg")
    try:
        return WorkspaceDesign.symmetric(links, artificial, physical, prone)
    except WorkspaceError as exc:
        raise InputError(str(exc)) from None


def _catalog_arm(name: str) -> tuple[list[float], list[float | None] | None, list[int]]:
    """Links, symmetric physical half-ranges (radians, None: wraps) and failure-prone joints of
    a planar 3R of the catalog."""
    from ft_ompl.robots import catalog_robot

    robot = catalog_robot(name)  # an unknown name is a RobotError: exit 2
    if not robot.is_planar or robot.link_lengths is None or robot.n != 3:
        raise InputError(f"--robot: {name} is not a planar 3R arm (the workspace commands need one)")
    half: list[float | None] = []
    for k, (lo, hi) in enumerate(robot.limits):
        if not np.isfinite(lo):
            half.append(None)
        elif abs(lo + hi) > 1e-12:
            raise InputError(f"--robot: {name}: joint {k + 1} has asymmetric limits; give --physical-deg")
        else:
            half.append(float(hi))
    physical = None if all(h is None for h in half) else half
    return list(robot.link_lengths), physical, list(robot.failure_prone)


def _area_block(res) -> dict:
    out = {
        "area": res.area,
        "area_error": res.area_error,
        "w0_area": res.w0_area,
        "per_joint_area": [None if not math.isfinite(v) else float(v) for v in res.per_joint_area],
        "elapsed_s": res.elapsed_s,
    }
    if res.method == "grid":
        out.update(rings=len(res.rho_edges) - 1, angle_bins=res.options.angle_bins, cell_size=res.cell_size)
    else:
        out.update(candidates=res.candidates, faces=res.faces, boundary_length=res.boundary_length)
    return out


def cmd_workspace(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.workspace import (BoundaryOptions, GridOptions, WorkspaceError, boundary_workspace,
                                   cross_check, grid_workspace)

    design = _workspace_base(args, _half_ranges(args.artificial_deg, "--artificial-deg", allow_none=False))
    try:
        grid_opts = GridOptions(rings=args.rings, angle_bins=args.angle_bins)
        bnd_opts = BoundaryOptions()
    except WorkspaceError as exc:
        raise InputError(str(exc)) from None
    grid = bnd = check = None
    if args.method == "both":
        check = cross_check(design, grid_opts, bnd_opts)
        grid, bnd = check.grid, check.boundary
    elif args.method == "grid":
        grid = grid_workspace(design, grid_opts)
    else:
        bnd = boundary_workspace(design, bnd_opts)
    main_res = bnd if bnd is not None else grid
    out = {"method": args.method, "design": design.to_json(), **{k: v for k, v in _area_block(main_res).items()
                                                               if k in ("area", "area_error", "w0_area", "per_joint_area")}}
    if grid is not None:
        out["grid"] = _area_block(grid)
    if bnd is not None:
        out["boundary"] = _area_block(bnd)
    if check is not None:
        out["cross_check"] = {
            "area_difference": check.area_difference,
            "relative_difference": check.relative_difference,
            "disagreeing_cells": check.disagreeing_cells,
            "max_disagreement_distance": check.max_disagreement_distance,
            "cell_size": check.cell_size,
            "agrees": check.agrees,
        }
    out["plot"] = None
    if args.plot:
        from ft_ompl.viz.workspace_plot import plot_workspace

        plot_workspace(main_res, args.plot)
        out["plot"] = args.plot
    lines = [f"failure-tolerant workspace ({args.method}): links {', '.join(f'{v:g}' for v in design.links)}; "
             f"F = joints {', '.join(str(j + 1) for j in design.failure_prone) or 'none'}",
             f"  A_WF   {out['area']:.6g}  (± {out['area_error']:.2g})",
             f"  W_0    {out['w0_area']:.6g}"]
    for k, v in enumerate(out["per_joint_area"]):
        if v is not None:
            lines.append(f"  W_{k + 1}    {v:.6g}")
    if grid is not None and bnd is not None:
        lines.append(f"  grid {grid.area:.6g} ± {grid.area_error:.2g}, boundary {bnd.area:.6g}: relative difference "
                     f"{check.relative_difference:.2%}, {'agree' if check.agrees else 'DISAGREE'}")
    if args.plot:
        lines.append(f"  figure: {args.plot}")
    return out, "\n".join(lines)


def _add_workspace_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--links", type=float, nargs="+", metavar="L", help="link lengths (3 values)")
    p.add_argument("--robot", metavar="NAME",
                   help="a planar 3R of the catalog instead of --links (e.g. pa10_planar): its links, physical "
                        "limits and failure-prone joints (--physical-deg and --failure-prone override them)")
    p.add_argument("--physical-deg", nargs="+", metavar="B",
                   help="physical limits as symmetric half-ranges in degrees, one per joint ('none' or 180: no "
                        "limit); omit for no physical limits")
    p.add_argument("--failure-prone", type=int, nargs="*", metavar="I",
                   help="joints that may fail, 1-based (default: all; give none for F empty)")


def _add_workspace(p: argparse.ArgumentParser) -> None:
    _add_workspace_common(p)
    p.add_argument("--artificial-deg", nargs="+", required=True, metavar="A",
                   help="artificial limits as symmetric half-ranges in degrees (A_i = [-a_i, a_i]), one per joint")
    p.add_argument("--method", choices=("grid", "boundary", "both"), default="boundary",
                   help="pointwise test on a polar grid, the boundary method, or both cross-checked (default boundary)")
    p.add_argument("--rings", type=int, default=600, help="grid: rings over the reach (default 600)")
    p.add_argument("--angle-bins", type=int, default=2880, help="grid: angle bins (default 2880)")
    p.add_argument("--plot", metavar="FILE", help="write the figure of W_0, W_i and W_F (PNG, PDF, SVG)")


def cmd_optimize_workspace(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.workspace import OptimizeOptions, WorkspaceError, optimize_workspace

    if args.total_length is not None and not args.design_links:
        raise InputError("--total-length only applies with --design-links")
    if args.total_length is not None and not (math.isfinite(args.total_length) and args.total_length > 0):
        raise InputError(f"--total-length must be positive, got {args.total_length:g}")
    base = _workspace_base(args, None)
    try:
        opts = OptimizeOptions(design_links=args.design_links, total_length=args.total_length,
                               restarts=args.restarts, popsize=args.popsize, maxiter=args.maxiter,
                               polish=args.polish_evals > 0, polish_maxfev=max(1, args.polish_evals),
                               slice_points=args.slice_points)
    except WorkspaceError as exc:
        raise InputError(str(exc)) from None
    best = optimize_workspace(base, opts, rng=np.random.default_rng(args.seed), progress=not args.json)
    art = [float(v) for v in np.degrees(best.design.artificial_half_ranges())]  # 180: no limit
    runs = []
    for r in best.runs:
        d = r.design
        runs.append({"seed": r.seed, "area": r.area, "search_area": r.search_area, "evaluations": r.evaluations,
                     "artificial_deg": [float(v) for v in np.degrees(d.artificial_half_ranges())],
                     "links": list(d.links)})
    out = {
        "area": best.area,
        "artificial_deg": art,
        "links": list(best.design.links),
        "physical_limits_deg": best.design.to_json()["physical_limits_deg"],
        "failure_prone": [j + 1 for j in best.design.failure_prone],
        "grid_area": best.grid_area,
        "grid_error": best.grid_error,
        "runs": runs,
        "spread": best.spread,
        "slices": [{"name": s.name, "unit": "deg" if s.name.startswith("a") else "coordinate",
                    "values": (np.degrees(s.values) if s.name.startswith("a") else s.values).tolist(),
                    "areas": s.areas.tolist()} for s in best.slices],
        "evaluations": best.evaluations,
        "elapsed_s": best.elapsed_s,
        "plot": None,
        "slices_plot": None,
    }
    if args.plot:
        from ft_ompl.viz.workspace_plot import plot_workspace
        from ft_ompl.workspace import boundary_workspace

        plot_workspace(boundary_workspace(best.design), args.plot)
        out["plot"] = args.plot
    if args.slices_plot:
        from ft_ompl.viz.workspace_plot import plot_slices

        plot_slices(best, args.slices_plot)
        out["slices_plot"] = args.slices_plot
    lines = [
        f"best A_WF {best.area:.6g} (grid {best.grid_area:.6g} ± {best.grid_error:.2g}) in {best.elapsed_s:.1f} s, "
        f"{best.evaluations} evaluations",
        "  artificial half-ranges (deg): " + ", ".join(f"{a:.3f}" for a in art),
        "  links: " + ", ".join(f"{v:.5g}" for v in best.design.links),
        "  restarts: " + "; ".join(f"{r['area']:.6g}" for r in runs) + f" (spread {best.spread:.2g})",
    ]
    for key in ("plot", "slices_plot"):
        if out[key]:
            lines.append(f"  figure: {out[key]}")
    return out, "\n".join(lines)


def _add_optimize_workspace(p: argparse.ArgumentParser) -> None:
    _add_workspace_common(p)
    p.add_argument("--design-links", action="store_true", help="also choose the link lengths (at a fixed total length)")
    p.add_argument("--total-length", type=float, help="total link length with --design-links (default: sum of --links)")
    p.add_argument("--restarts", type=int, default=2, help="independent global searches (default 2)")
    p.add_argument("--popsize", type=int, default=10, help="differential evolution population factor (default 10)")
    p.add_argument("--maxiter", type=int, default=50, help="differential evolution generations (default 50)")
    p.add_argument("--polish-evals", type=int, default=400,
                   help="Nelder-Mead evaluations to polish each run's best point (default 400; 0: no polish)")
    p.add_argument("--slice-points", type=int, default=37, help="samples per slice through the optimum (default 37)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--plot", metavar="FILE", help="write the figure of the optimal workspace")
    p.add_argument("--slices-plot", metavar="FILE", help="write the slices of A_WF through the optimum")


# Command table: name -> (help, function, argument adder). Adding a command is one row.
def _add_scenario(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario TOML file (see scenarios/)")


COMMANDS: dict[str, tuple[str, Callable[[argparse.Namespace], tuple[dict, str]], Callable[[argparse.ArgumentParser], None]]] = {
    "info": ("robot, task and obstacles of a scenario", cmd_info, _add_scenario),
    "manifold": ("self-motion manifolds of the start or goal, with free fractions", cmd_manifold, _add_manifold),
    "measure": ("global failure-tolerance measures (κ) of a task point", cmd_measure, _add_measure),
    "plan": ("plan a failure-tolerant motion (or a plain one) for a scenario", cmd_plan, _add_plan),
    "verify": ("fault injection on a saved plan", cmd_verify, _add_verify),
    "benchmark": ("OMPL benchmark of the failure-surface planner against stock planners (log + SQLite)",
                  cmd_benchmark, _add_benchmark),
    "view": ("meshcat scene of a scenario or plan: robot, obstacles, manifolds, surface, failure and recovery",
             cmd_view, _add_view),
    "study": ("the statistical study: seeded random scenarios, resumable SQLite store", cmd_study, _add_study),
    "report": ("Markdown tables and PNG plots from a study database", cmd_report, _add_report),
    "bench": ("benchmarks: ratios measured in one run", cmd_bench, _add_bench),
    "workspace": ("failure-tolerant workspace of a planar 3R with artificial joint limits", cmd_workspace,
                  _add_workspace),
    "optimize-workspace": ("artificial limits (and links) that maximise the failure-tolerant workspace",
                           cmd_optimize_workspace, _add_optimize_workspace),
}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ft-ompl", description="Failure-tolerant motion planning for redundant arms (OMPL plugin).")
    parser.add_argument("--version", action="version", version=f"ft-ompl {__import__('ft_ompl').__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, (help_text, _, add_args) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_args(p)
        p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
        p.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s")
    _, func, _ = COMMANDS[args.command]
    try:
        out, text = func(args)
    except (ScenarioError, RobotError, InputError) as exc:
        sys.stderr.write(f"ft-ompl {args.command}: error: {exc}\n")
        return 2
    if out is None:  # the command wrote its own output (a live viewer)
        return 0
    if args.json:
        sys.stdout.write(json.dumps(out, default=_json_default) + "\n")
    elif text:
        sys.stdout.write(text + "\n")
    return 0


def _json_default(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"cannot serialise {type(x).__name__}")


if __name__ == "__main__":
    raise SystemExit(main())
