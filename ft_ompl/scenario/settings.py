"""Planner settings shared by the scenario loader, the planners and the CLI.

Angles are radians here; scenario files give them in degrees (keys ending in `_deg`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

__all__ = ["PlannerSettings", "RETIRED_FILE_KEYS"]

_DEG = np.pi / 180.0


@dataclass(frozen=True, kw_only=True)
class PlannerSettings:
    """How finely and how long to plan.

    manifold_step: joint-space distance between consecutive self-motion samples (rad).
    collision_resolution: largest per-joint step between collision-checked states along a
        motion (rad); also the sampling of every path written to a plan file.
    ik_seeds: random IK seeds used to discover every self-motion manifold of a task point.
    alpha_levels: dyadic refinement levels of the quadratic-shape search (level 0: the two
        extremes and 0; each level halves the spacing).
    shapes: non-linear path families tried after the linear path, in order.
    conservative: certify the continuum (surface, nominal and recovery paths) with the per-link
        displacement bounds of `ft_ompl.checking.continuum` (the default); False: only the samples at
        the resolution.
    grid_step: side of the boxes of the recoverability grid (method "grid", rad).
    grid_refine: how many times the grid method may halve `grid_step` while undecided (memory
        grows 8x per halving).
    time_limit: wall-clock budget of one plan (s).
    seed: seed of every random choice (IK seeds, samplers), for reproducible plans.
    best_effort: when no plan tolerates every failure-prone joint, plan the largest set of them
        that can be tolerated (status `partial`; `ft_ompl.protection.best_effort`). Off by default.
    """

    manifold_step: float = 2.0 * _DEG
    collision_resolution: float = 1.0 * _DEG
    ik_seeds: int = 64
    alpha_levels: int = 4
    shapes: tuple[str, ...] = ("quadratic",)
    conservative: bool = True
    grid_step: float = 1.0 * _DEG
    grid_refine: int = 0
    time_limit: float = 30.0
    seed: int = 0
    best_effort: bool = False

    def to_json(self) -> dict:
        """Settings as stored in files: angles in degrees under `_deg` keys."""
        out = {}
        for key, value in asdict(self).items():
            if key in _ANGLE_KEYS:
                out[key + "_deg"] = value / _DEG
            elif key == "time_limit":
                out["time_limit_s"] = value
            else:
                out[key] = list(value) if isinstance(value, tuple) else value
        return out

    @staticmethod
    def file_keys() -> dict[str, str]:
        """File key -> field name."""
        keys = {}
        for f in fields(PlannerSettings):
            if f.name in _ANGLE_KEYS:
                keys[f.name + "_deg"] = f.name
            elif f.name == "time_limit":
                keys["time_limit_s"] = f.name
            else:
                keys[f.name] = f.name
        return keys


_ANGLE_KEYS = {"manifold_step", "collision_resolution", "grid_step"}

# [planner] keys that files may still carry but nothing reads any more: file key -> why. They
# are accepted (with a warning) so that older scenario and plan files keep loading.
RETIRED_FILE_KEYS = {
    "window_step_deg": "window samples are the goal-manifold samples themselves (manifold_step_deg)",
}
