"""Benchmarks behind `ft-ompl bench NAME`: ratios measured in one run, medians over repeats.

Absolute times on shared machines are noisy; each benchmark reports the ratio of two ways of
doing the same work, measured back to back in the same process.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ft_ompl.collision import CollisionChecker, FclCollisionChecker, Sphere
from ft_ompl.kinematics import Kinematics, chain_points_batch
from ft_ompl.robot import planar_robot
from ft_ompl.robots import catalog_robot

__all__ = ["BENCHMARKS", "run_benchmark"]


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
    analytic = CollisionChecker(robot, disks)
    reference = FclCollisionChecker(robot, disks)
    t_numpy = _median_time(lambda: [analytic.is_free_batch(q[i : i + batch]) for i in range(0, count, batch)], repeats)
    t_fcl = _median_time(lambda: reference.is_free_batch(q[:512]), repeats) * count / 512
    agree = float((analytic.is_free_batch(q[:512]) == reference.is_free_batch(q[:512])).mean())
    return {
        "numpy_configs_per_s": count / t_numpy,
        "fcl_configs_per_s": count / t_fcl,
        "ratio_numpy_over_fcl": t_fcl / t_numpy,
        "batch": batch,
        "flags_agree": agree,
        "free_fraction": float(analytic.is_free_batch(q).mean()),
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


BENCHMARKS: dict[str, Callable[..., dict]] = {
    "collision": bench_collision,
    "kinematics": bench_kinematics,
    "workspace": bench_workspace,
    # Minutes: a whole optimisation, kept apart from the quick benchmarks.
    "workspace-optimize": bench_workspace_optimize,
}


def run_benchmark(name: str, **kw: object) -> dict:
    return BENCHMARKS[name](**kw)
