"""Certified recoverability grid for planar 3R arms (DESIGN.md section 14): exact failure
tolerance up to resolution, with continuum certificates and infeasibility proofs.

Stages: `boxes` (grid and closed-form locked-joint IK), `kernels` (compiled loops), `map`
(free and FT bits of every box, conservative and optimistic), `planner` (chain search,
`GridPlan` certificate, `plan_grid`), `bench` (the study protocol). The OMPL validity checker
and motion validator live in `ft_ompl.ompl_bridge.recoverability`.
"""
