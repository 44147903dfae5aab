"""The failure surface's run-time hook (docs/design.md §19): the nearest lock point on the
nominal path or a window sample's path, then the level-set recovery from it."""

from __future__ import annotations

import numpy as np

from ft_ompl.methods.surface.certificate import FailurePlan
from ft_ompl.methods.surface.level_walk import LevelWalker
from ft_ompl.plans.certified_path import CertifiedPath, HookContext, from_measured, lock_point

__all__ = ["hook", "surface_paths", "level_walker", "warm_up"]


def hook(ctx: HookContext, q: np.ndarray, joint: int, tolerance: float) -> CertifiedPath | None:
    """Failure surface: the nearest lock point on S(·, v) over the nominal v and the window
    samples (each path is monotone in every joint: one crossing per path), then the level-set
    recovery from it (`ft_ompl.methods.surface.failure_surface.recover` with that v as the path followed, through the
    plan's `ft_ompl.methods.surface.level_walk.LevelWalker`: the same path, faster)."""
    plan: FailurePlan = ctx.certificate
    best = None
    for v, path in surface_paths(ctx):
        hit = lock_point(path, joint, float(q[joint]), q, ctx.robot.wraps)
        if hit is not None and (best is None or hit[2] < best[2][2]):
            best = (v, path, hit)
            if v == plan.nominal_v and hit[2] <= tolerance:
                break  # the nominal path is the common case: done
    if best is None or best[2][2] > tolerance:
        return None
    v, _, (t, point, dist) = best
    rec = level_walker(ctx).recover(v, t, joint, validator=ctx.validator, kin=ctx.kinematics, goal=ctx.scenario.goal)
    source = "surface level set" + ("" if v == plan.nominal_v else f" (window path v={v:.3f})")
    return from_measured(ctx, q, joint, point, rec.configurations, rec.valid, rec.reason, source, dist)


def surface_paths(ctx: HookContext) -> list[tuple[float, np.ndarray]]:
    """(v, S(·, v) at the resolution): the nominal path first, then every window sample's (once per plan)."""
    if "surface_paths" not in ctx.memo:
        plan: FailurePlan = ctx.certificate
        vs = [plan.nominal_v] + [float(v) for v in plan.surface.v if float(v) != plan.nominal_v]
        ctx.memo["surface_paths"] = [(v, plan.nominal_path(v)) for v in vs]
    return ctx.memo["surface_paths"]


def level_walker(ctx: HookContext) -> LevelWalker:
    """The failure surface's run-time level-set recovery, with the sampled paths above (once per plan)."""
    if "level_walker" not in ctx.memo:
        res = ctx.validator.resolution
        plan: FailurePlan = ctx.certificate
        ctx.memo["level_walker"] = LevelWalker(plan.surface, res, surface_paths(ctx) if res == plan.resolution else None)
    return ctx.memo["level_walker"]


def warm_up(ctx: HookContext) -> None:
    """Compile or load the level walker's kernels before the first lock."""
    level_walker(ctx).warm_up()
