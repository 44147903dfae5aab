"""The fixed-path baseline's run-time hook (docs/design.md §19)."""

from __future__ import annotations

import numpy as np

from ft_ompl.methods.pk.certificate import PKPlan
from ft_ompl.plans.certified_path import CertifiedPath, HookContext, from_measured, lock_point

__all__ = ["hook"]


def hook(ctx: HookContext, q: np.ndarray, joint: int, tolerance: float) -> CertifiedPath | None:
    """Fixed-path baseline: the nearest lock point on its nominal path, then its alternate
    trajectory (the locked arm tracking the rest of the Cartesian path)."""
    plan: PKPlan = ctx.certificate
    hit = lock_point(plan.path, joint, float(q[joint]), q, ctx.robot.wraps)
    if hit is None or hit[2] > tolerance:
        return None
    t, point, dist = hit
    rec = plan.recover(t, joint, validator=ctx.validator)
    return from_measured(ctx, q, joint, point, rec.configurations, rec.valid, rec.reason,
                          "pk alternate trajectory", dist)
