"""Certified recoverability grid for planar 3R arms (DESIGN.md section 14): exact failure
tolerance up to resolution, with continuum certificates and infeasibility proofs.

Stages: `boxes` (grid and closed-form locked-joint IK), compiled loops in `free_kernels` (free-box
tests), `slab_kernels` (per-slab recoverability) and `search_kernels` (chains, segments), `map`
(free and FT bits of every box, conservative and optimistic, recoverability computed per
(joint, slab) on first use), `planner` (chain search, `GridPlan` certificate, `plan_grid`),
`bench` (the study protocol). The OMPL validity checker and motion validator live in
`ft_ompl.ompl_bridge.recoverability`; nothing here imports OMPL or a viewer.
"""

from ft_ompl.recoverability.map import MapOptions, RecoverabilityMap
from ft_ompl.recoverability.planner import GridPlan, decide, plan_grid, search_grid

__all__ = ["MapOptions", "RecoverabilityMap", "GridPlan", "decide", "plan_grid", "search_grid"]
