"""The grid method's run-time hook (docs/design.md §19)."""

from __future__ import annotations

import numpy as np

from ft_ompl.checking.validation import densify
from ft_ompl.methods.grid.planner import GridPlan, recovery_path
from ft_ompl.plans.certified_path import CertifiedPath, HookContext

__all__ = ["hook"]


def hook(ctx: HookContext, q: np.ndarray, joint: int, tolerance: float) -> CertifiedPath | None:
    """Recoverability grid: the certificate covers every configuration of its conservative FT
    boxes, not only the nominal path, so a measured q in such a box is on the certificate
    whatever its distance to the path (the tolerance is not needed); its recovery is the search
    in the slice of the locked joint (`ft_ompl.methods.grid.planner.recovery_path`)."""
    plan: GridPlan = ctx.certificate
    if not bool(plan.rmap.in_ft_box(q[None])[0]):
        return None
    configs, why = recovery_path(plan.rmap, q, joint)
    source = "grid: locked-joint slice search from a conservative FT box"
    if configs is None:
        return CertifiedPath(path=q[None].copy(), source=source, distance=0.0, valid=False, reason=why)
    configs = densify(configs, plan.resolution)
    configs[:, joint] = q[joint]
    valid = bool(ctx.validator.check_polyline(configs))
    return CertifiedPath(path=configs, source=source, distance=0.0, valid=valid,
                         reason="" if valid else "the recovery path collides or leaves the limits")
