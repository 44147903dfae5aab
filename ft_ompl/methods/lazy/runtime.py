"""Lazy recoverability's run-time hook (docs/design.md §19)."""

from __future__ import annotations

import numpy as np

from ft_ompl.angles import torus_difference
from ft_ompl.methods.lazy.certificate import LazyPlan
from ft_ompl.plans.certified_path import CertifiedPath, HookContext, from_measured

__all__ = ["hook"]


def hook(ctx: HookContext, q: np.ndarray, joint: int, tolerance: float) -> CertifiedPath | None:
    """Lazy recoverability: certified at its checked states only, so a measured q is on the
    certificate only when q[joint] is exactly the locked value of a checked state (modulo 2π
    for a wrapping joint) within `tolerance` of it; its stored recovery then applies (the
    connection q -> state keeps the joint there). Anywhere else None: a stored recovery of
    another lock value is no recovery, and the run-time layer replans (uncertified)."""
    plan: LazyPlan = ctx.certificate
    if joint not in plan.joints:
        return None
    wraps = ctx.robot.wraps
    same = np.nonzero(torus_difference(plan.path[:, joint], q[joint], wraps[joint]) == 0.0)[0]
    if same.size == 0:
        return None
    dist = np.abs(torus_difference(q, plan.path[same], wraps)).max(axis=1)
    best = int(np.argmin(dist))
    if dist[best] > tolerance:
        return None
    k = int(same[best])
    rec = plan.recovery(k, joint)
    valid = bool(ctx.validator.check_polyline(rec))
    return from_measured(ctx, q, joint, plan.path[k], rec, valid,
                          "" if valid else "the stored recovery collides or leaves the limits",
                          f"lazy: stored recovery of checked state {k}", float(dist[best]))
