"""Benchmarks behind `ft-ompl bench NAME`: ratios measured in one run, medians over repeats.

Absolute times on shared machines are noisy; each benchmark reports the ratio of two ways of
doing the same work, measured back to back in the same process.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ft_ompl.checking.collision import CollisionChecker, FclCollisionChecker, Sphere
from ft_ompl.robot.kinematics import Kinematics, chain_points_batch
from ft_ompl.robot.model import planar_robot
from ft_ompl.robot.catalog import catalog_robot

__all__ = ["BENCHMARKS", "measure_ratios"]


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench_collision(*, seed: int = 0, repeats: int = 5, batch: int = 256, count: int = 4096) -> dict:
    """Planar 3R (links 100, zero radius) against 20 disks of diameter 40: configurations per
    second of the batched numpy checker and of python-fcl, on the same configurations."""
    rng = np.random.default_rng(seed)
    robot = planar_robot([100, 100, 100])
    # Disks uniform over the reachable disk, but not on the base (that would block everything).
    radius = np.sqrt(rng.uniform((40 / 300) ** 2, 1, 20)) * 300
    angle = rng.uniform(-np.pi, np.pi, 20)
    disks = [Sphere(center=(float(r * np.cos(a)), float(r * np.sin(a))), radius=20.0) for r, a in zip(radius, angle)]
    q = rng.uniform(-np.pi, np.pi, (count, 3))
    kernel = CollisionChecker(robot, disks)
    analytic = CollisionChecker(robot, disks, backend="numpy")
    reference = FclCollisionChecker(robot, disks)
    kernel.is_free_batch(q[:8])  # compile outside the timing
    t_kernel = _median_time(lambda: [kernel.is_free_batch(q[i : i + batch]) for i in range(0, count, batch)], repeats)
    t_numpy = _median_time(lambda: [analytic.is_free_batch(q[i : i + batch]) for i in range(0, count, batch)], repeats)
    t_fcl = _median_time(lambda: reference.is_free_batch(q[:512]), repeats) * count / 512
    agree = float(((kernel.is_free_batch(q[:512]) == reference.is_free_batch(q[:512]))
                   & (analytic.is_free_batch(q[:512]) == reference.is_free_batch(q[:512]))).mean())
    return {
        "kernel_configs_per_s": count / t_kernel,
        "numpy_configs_per_s": count / t_numpy,
        "fcl_configs_per_s": count / t_fcl,
        "ratio_kernel_over_fcl": t_fcl / t_kernel,
        "ratio_numpy_over_fcl": t_fcl / t_numpy,
        "batch": batch,
        "flags_agree": agree,
        "free_fraction": float(kernel.is_free_batch(q).mean()),
    }


def bench_kinematics(*, seed: int = 0, repeats: int = 5, count: int = 5000) -> dict:
    """PA-10: forward kinematics + Jacobian calls per second through pinocchio (one call per
    configuration), and batched numpy forward kinematics per configuration."""
    rng = np.random.default_rng(seed)
    robot = catalog_robot("pa10")
    kin = Kinematics(robot)
    q = rng.uniform(-np.pi, np.pi, (count, robot.n))

    def single() -> None:
        for x in q:
            kin.tip(x)
            kin.jacobian(x)

    t_single = _median_time(single, repeats)
    t_batch = _median_time(lambda: chain_points_batch(robot, q), repeats)
    return {
        "fk_plus_jacobian_calls_per_s": count / t_single,
        "batched_fk_configs_per_s": count / t_batch,
    }


def bench_manifolds(*, seed: int = 0, repeats: int = 20, pairs: int = 20) -> dict:
    """Medians over random task pairs: both self-motion manifold sets of a planar 3R (links
    100) start + goal, by continuation and by the closed form; and one PA-10 pose (all of its
    manifolds, and per manifold). Compiled kernels are warmed up first (that is a one-off)."""
    from ft_ompl.robot.kinematics import TaskPoint
    from ft_ompl.selfmotion.manifolds import trace_manifolds

    rng = np.random.default_rng(seed)
    robot = planar_robot([100, 100, 100])
    trace_manifolds(robot, TaskPoint(position=[150.0, 0.0]), method="continuation")
    generic, closed = [], []
    for _ in range(pairs):
        start = TaskPoint(position=[rng.uniform(100, 200), 0.0])
        r, a = rng.uniform(20, 290), rng.uniform(-np.pi, np.pi)
        goal = TaskPoint(position=[r * np.cos(a), r * np.sin(a)])
        for method, out in (("continuation", generic), ("closed_form", closed)):
            out.append(_median_time(lambda: [trace_manifolds(robot, t, method=method, rng=np.random.default_rng(0))
                                             for t in (start, goal)], max(1, repeats // 4)))
    pa10 = catalog_robot("pa10", tool_length=0.3)
    kin = Kinematics(pa10)
    per_pose, per_manifold = [], []
    trace_manifolds(pa10, kin.task_point(np.full(7, 0.3)))
    for _ in range(max(3, pairs // 4)):
        target = kin.task_point(rng.uniform(-2, 2, 7))
        count = len(trace_manifolds(pa10, target))
        t = _median_time(lambda: trace_manifolds(pa10, target, rng=np.random.default_rng(0)), 3)
        per_pose.append(t)
        per_manifold.append(t / max(count, 1))
    return {
        "planar3r_pair_continuation_ms": 1e3 * float(np.median(generic)),
        "planar3r_pair_closed_form_ms": 1e3 * float(np.median(closed)),
        "ratio_continuation_over_closed_form": float(np.median(generic) / np.median(closed)),
        "pa10_pose_all_manifolds_ms": 1e3 * float(np.median(per_pose)),
        "pa10_per_manifold_ms": 1e3 * float(np.median(per_manifold)),
    }


def bench_planner(*, seed: int = 0, scenarios: int = 100, obstacles: int = 20, time_limit: float = 2.0) -> dict:
    """Random planar 3R scenarios of the study (links 100, disks of diameter 40): medians and
    maxima of the necessary-condition time (when it fails / holds), the surface time, the total
    plan time, the share of surface time inside collision checks, and the failure-surface
    planner's time relative to a plain RRTConnect plan of the same problem (same OMPL setup,
    same run; planner time only, manifolds traced once for both)."""
    from ft_ompl.ompl_bridge.setup import scenario_setup
    from ft_ompl.methods.run import METHODS
    from ft_ompl.scenario.definition import random_planar_scenario

    rng = np.random.default_rng(seed)
    rows = []
    warm = random_planar_scenario(np.random.default_rng(99), obstacles)
    METHODS["surface"](warm, scenario_setup(warm), time_limit)  # compile kernels outside the timings
    for _ in range(scenarios):
        sc = random_planar_scenario(rng, obstacles, planner={"time_limit_s": time_limit})
        t0 = time.perf_counter()
        ctx = scenario_setup(sc)
        setup = time.perf_counter() - t0
        if not ctx.start_manifolds.manifolds or not ctx.goal_manifolds.manifolds:
            continue
        surface = METHODS["surface"](sc, ctx, time_limit)
        plain = METHODS["rrtconnect"](sc, scenario_setup(sc), time_limit)
        rrt_time = plain.timings_ms["total"]
        t = surface.timings_ms
        rows.append({
            "status": surface.status.value,
            "nc_ms": t.get("necessary_condition", np.nan),
            "surface_ms": t.get("surface", np.nan),
            "collision_ms": t.get("collision", 0.0),
            "total_ms": 1e3 * setup + t["total"],
            "planner_ms": t["total"],
            "rrt_ms": rrt_time if plain.status.value == "unprotected" else np.nan,
        })
    def pick(key, status=None, nc=None):
        vals = [r[key] for r in rows if (status is None or r["status"] in status)]
        vals = [v for v in vals if np.isfinite(v)]
        return (float(np.median(vals)) if vals else None, float(np.max(vals)) if vals else None)
    holds = ("certified", "no_surface")
    surf = [r for r in rows if r["status"] in holds]
    both = [r for r in rows if r["status"] == "certified" and np.isfinite(r["rrt_ms"])]
    return {
        "scenarios": len(rows),
        "status_counts": {s: sum(r["status"] == s for r in rows) for s in sorted({r["status"] for r in rows})},
        "nc_fails_ms_median_max": pick("nc_ms", ("no_feasible_start",)),
        "nc_holds_ms_median_max": pick("nc_ms", holds),
        "surface_ms_median_max_certified": pick("surface_ms", ("certified",)),
        "surface_ms_median_max_no_surface": pick("surface_ms", ("no_surface",)),
        "plan_total_ms_median_max": pick("total_ms"),
        "collision_share_of_surface_time": (float(sum(r["collision_ms"] for r in surf) / sum(r["surface_ms"] for r in surf))
                                            if surf else None),
        "surface_over_rrtconnect_median_ratio": (float(np.median([r["planner_ms"] / r["rrt_ms"] for r in both]))
                                                 if both else None),
    }


def bench_spatial(*, seed: int = 0, repeats: int = 3, directory: str = "scenarios") -> dict:
    """Median `plan` time of every spatial scenario in `directory` (7-DOF pose tasks), with
    the split between manifold tracing, the surface search and its collision checks; the
    compiled kernels are warmed up first (a one-off per machine and process)."""
    from pathlib import Path

    from ft_ompl.methods.run import plan
    from ft_ompl.scenario.definition import load_scenario

    out = {}
    scenarios = [load_scenario(p) for p in sorted(Path(directory).glob("*.toml"))]
    scenarios = [sc for sc in scenarios if not sc.robot.is_planar]
    if scenarios:
        plan(scenarios[0])
    for sc in scenarios:
        runs = [plan(sc) for _ in range(repeats)]
        t = {k: float(np.median([r.timings_ms.get(k, 0.0) for r in runs])) for k in ("plan_total", "trace", "surface", "collision")}
        out[sc.name] = {"status": runs[0].status.value, "plan_ms": t["plan_total"], "trace_ms": t["trace"],
                        "surface_ms": t["surface"], "collision_ms": t["collision"],
                        "trace_share": t["trace"] / t["plan_total"], "window_samples": runs[0].stats.get("window_samples")}
    return out


def bench_workspace(*, seed: int = 0, repeats: int = 3) -> dict:
    """A_WF of one design to 0.5 % accuracy (target ≤ 2 s), by the boundary method and by the polar
    grid, for the unit-link 3R near its optimum and for the PA-10 planar 3R (physical limits ±90,
    ±135, ±160°; joint 1 limited, so the grid tests the post-failure conditions cell by cell).
    Accuracy: each method's own error estimate and the relative difference of the two."""
    from ft_ompl.workspace import GridOptions, WorkspaceDesign, boundary_area, grid_workspace

    del seed  # deterministic
    deg = np.pi / 180
    designs = {
        "unit3r": WorkspaceDesign.symmetric([1, 1, 1], [18.2 * deg, 111.3 * deg, 111.3 * deg]),
        "pa10": WorkspaceDesign.symmetric([0.45, 0.50, 0.45], [10 * deg, 88 * deg, 93 * deg],
                                          [90 * deg, 135 * deg, 160 * deg]),
    }
    grid_opts = GridOptions(rings=300, angle_bins=1440, per_joint=False)
    out: dict[str, float] = {}
    for name, design in designs.items():
        area = {}
        t_b = _median_time(lambda: area.__setitem__("b", boundary_area(design)), repeats)
        t_g = _median_time(lambda: area.__setitem__("g", grid_workspace(design, grid_opts)), repeats)
        g = area["g"]
        out[f"{name}_boundary_s"] = t_b
        out[f"{name}_boundary_area"] = area["b"]
        out[f"{name}_grid_s"] = t_g
        out[f"{name}_grid_area"] = g.area
        out[f"{name}_grid_error_estimate_rel"] = g.area_error / g.area if g.area else 0.0
        out[f"{name}_relative_difference"] = abs(g.area - area["b"]) / max(g.area, area["b"])
    return out


def bench_workspace_optimize(*, seed: int = 0) -> dict:
    """The full optimisation of the symmetric artificial limits of the unit-link 3R (target ≤ 5 min):
    two differential-evolution restarts, each polished by Nelder–Mead on the boundary method."""
    from ft_ompl.workspace import OptimizeOptions, WorkspaceDesign, optimize_workspace

    t0 = time.perf_counter()
    best = optimize_workspace(WorkspaceDesign.symmetric([1, 1, 1], [None] * 3), OptimizeOptions(),
                              rng=np.random.default_rng(seed))
    elapsed = time.perf_counter() - t0
    a = np.degrees(best.x)
    return {
        "seconds": elapsed,
        "area": best.area,
        "grid_area": best.grid_area,
        "a1_deg": float(a[0]),
        "a2_deg": float(a[1]),
        "a3_deg": float(a[2]),
        "restart_spread": best.spread,
        "evaluations": best.evaluations,
    }


def bench_workspace_asymmetric(*, seed: int = 0) -> dict:
    """Symmetric against asymmetric artificial limits for the unit-link 3R (minutes): both
    optimisations with the default options, back to back; the area gain and the time ratio."""
    from ft_ompl.workspace import OptimizeOptions, WorkspaceDesign, optimize_workspace

    base = WorkspaceDesign.symmetric([1, 1, 1], [None] * 3)
    out: dict[str, object] = {}
    for name, asym in (("symmetric", False), ("asymmetric", True)):
        t0 = time.perf_counter()
        best = optimize_workspace(base, OptimizeOptions(asymmetric=asym), rng=np.random.default_rng(seed))
        out[f"{name}_seconds"] = time.perf_counter() - t0
        out[f"{name}_area"] = best.area
        out[f"{name}_grid_area"] = best.grid_area
        out[f"{name}_limits_deg"] = best.design.to_json()["artificial_limits_deg"]
        out[f"{name}_restart_spread"] = best.spread
    out["area_ratio"] = out["asymmetric_area"] / out["symmetric_area"]  # type: ignore[operator]
    out["time_ratio"] = out["asymmetric_seconds"] / out["symmetric_seconds"]  # type: ignore[operator]
    return out


def bench_workspace4(*, seed: int = 0, repeats: int = 3) -> dict:
    """The planar 4R grid (equal links, asymmetric limits): the ring-shared, vectorised grid
    against the pointwise test at every cell centre of the same grid (the work the rings save),
    W_F alone against every W_i, and cost and A_WF at the optimiser's three resolutions."""
    from ft_ompl.workspace import GridOptions, OptimizeOptions, WorkspaceDesign, grid_workspace
    from ft_ompl.workspace.planar4r import classify_points4

    del seed  # deterministic
    deg = np.pi / 180
    design = WorkspaceDesign.intervals([0.75] * 4, [(-30 * deg, 30 * deg), (-20 * deg, 110 * deg),
                                                    (-120 * deg, 40 * deg), (-60 * deg, 90 * deg)])
    opts = OptimizeOptions()
    small = opts.search_grid4
    out: dict[str, float] = {}
    res = {}
    t_grid = _median_time(lambda: res.__setitem__("g", grid_workspace(design, small)), repeats)
    g = res["g"]
    centres = g.cell_centres().reshape(-1, 2)
    t0 = time.perf_counter()
    cells = classify_points4(design, centres, samples=small.samples, slices=small.phi_samples, wf_only=True)
    t_cells = time.perf_counter() - t0
    out["cells"] = float(len(centres))
    out["grid_s"] = t_grid
    out["per_cell_s"] = t_cells
    out["per_cell_over_grid"] = t_cells / t_grid
    out["per_cell_disagreement"] = float((cells.wf != g.wf.ravel()).mean())
    full = GridOptions(rings=small.rings, angle_bins=small.angle_bins, samples=small.samples,
                       phi_samples=small.phi_samples, error_estimate=False, per_joint=True)
    out["every_wi_over_wf_only"] = _median_time(lambda: grid_workspace(design, full), repeats) / t_grid
    for name, o in (("search", opts.search_grid4), ("final", opts.final_grid4), ("check", opts.check_grid4)):
        t0 = time.perf_counter()
        r = grid_workspace(design, o)
        out[f"{name}_s"] = time.perf_counter() - t0
        out[f"{name}_area"] = r.area
    out["check_error_estimate"] = r.area_error
    return out


def bench_grid(*, seed: int = 0, per_count: int = 10) -> dict:
    """The grid method on the study protocol (targets: build + plan median ≤ 1.5 s,
    max ≤ 10 s, ≤ 1 GB; certifies ≥ 97 % of what surface or pk certify, none of its
    `infeasible` certified by them, undecided ≤ 5 %): per_count scenarios per obstacle count."""
    from ft_ompl.bench.grid import bench_grid as run

    res = run(per_count, seed, compare=True, compare_time_limit=10.0)
    overall = res["overall"]
    out = {"scenarios": overall["n"], "h_deg": res["h_deg"]}
    for key in ("certified", "infeasible", "undecided", "unreachable"):
        out[key] = overall[key]
    out["undecided_share"] = overall["undecided"] / max(1, overall["n"])
    for key in ("cpu_ms", "total_ms", "peak_mb"):
        out[f"{key}_median"], out[f"{key}_max"] = overall[key]["median"], overall[key]["max"]
    out["max_rss_mb"] = res["max_rss_mb"]
    out["surface_or_pk_certified"] = overall["other_certified"]
    out["grid_also_certified"] = overall["grid_also_certified"]
    out["grid_only"] = sum(r["status"] == "certified" and r["surface"] != "certified" and r["pk"] != "certified"
                           for r in res["scenarios"])
    out["missed_by_grid"] = " ".join(f"{c}:{k}" for c, k, *_ in overall["missed_by_grid"]) or "none"
    out["infeasible_but_certified_elsewhere"] = len(overall["infeasible_but_certified_elsewhere"])
    for c, row in res["per_count"].items():
        out[f"count {c}"] = (f"{row['certified']} certified, {row['infeasible']} infeasible, {row['undecided']} undecided; "
                             f"CPU median {row['cpu_ms']['median']:.0f} ms, max {row['cpu_ms']['max']:.0f} ms")
    return out


def bench_recovery(**kw: object) -> dict:
    """Run-time recovery latency, on and off the certificate (`ft_ompl.bench.recovery.bench_recovery`)."""
    from ft_ompl.bench.recovery import bench_recovery as run

    return run(**kw)


def bench_pk_spatial(**kw: object) -> dict:
    """The fixed-path baseline on the spatial scenarios, against an earlier version (`before`):
    see `ft_ompl.bench.pk`."""
    from ft_ompl.bench.pk import bench_pk_spatial as run

    return run(**kw)


def bench_continuum(**kw: object) -> dict:
    """Continuum (conservative) mode against the sampled mode: see `ft_ompl.bench.continuum`."""
    from ft_ompl.bench.continuum import bench_continuum as run

    return run(**kw)


def bench_coldstart(**kw: object) -> dict:
    """First run against a later one on an empty kernel cache: see `ft_ompl.bench.coldstart`."""
    from ft_ompl.bench.coldstart import bench_coldstart as run

    return run(**kw)


def bench_best_effort(**kw: object) -> dict:
    """Best effort on the spatial study's Panda scenes: see `ft_ompl.bench.best_effort`."""
    from ft_ompl.bench.best_effort import bench_best_effort as run

    return run(**kw)


def bench_geometry(**kw: object) -> dict:
    """Do the URDF arms' collision models enclose their meshes? See `ft_ompl.bench.geometry`."""
    from ft_ompl.bench.geometry import bench_geometry as run

    return run(**kw)


BENCHMARKS: dict[str, Callable[..., dict]] = {
    "recovery": bench_recovery,
    # A few minutes: 3,000 probes per URDF arm and model.
    "geometry": bench_geometry,
    "spatial": bench_spatial,
    "continuum": bench_continuum,
    # Minutes: every spatial scenario and 10 moved-goal cases, 3 workers per version.
    "pk-spatial": bench_pk_spatial,
    "planner": bench_planner,
    "manifolds": bench_manifolds,
    "collision": bench_collision,
    "kinematics": bench_kinematics,
    "workspace": bench_workspace,
    # A minute: fresh interpreters on an empty kernel cache (--install: and a pip install).
    "coldstart": bench_coldstart,
    # Minutes: 30 Panda scenes, each planned for every joint and then by best effort.
    "best-effort": bench_best_effort,
    "workspace4": bench_workspace4,
    # Minutes: 110 scenarios, each planned by grid, surface and pk.
    "grid": bench_grid,
    # Minutes: a whole optimisation, kept apart from the quick benchmarks.
    "workspace-optimize": bench_workspace_optimize,
    "workspace-asymmetric": bench_workspace_asymmetric,
}


def measure_ratios(name: str, **kw: object) -> dict:
    return BENCHMARKS[name](**kw)
