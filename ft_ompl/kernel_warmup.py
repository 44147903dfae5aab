"""The kernel warm-up of a planning run: load (or, on a cold cache, compile) the numba kernels a
method needs before any planner's clock starts (issue 16).

numba compiles a kernel on its first call and caches it (`ft_ompl.kernel_cache`); on an empty
cache the first `plan` spends seconds compiling, and before this step that time landed in the
planner's own timings and time limit. `warm_up` calls every kernel behind the scenario's
validator and its self-motion tracer once on throw-away inputs of the types the planning will
use, so the timings of the planning that follows (and its time limit) are the same on a first
and a later run. What is left to compile afterwards shows up as `timings_ms["compile"]` of the
plan (`ft_ompl.methods.plan`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ft_ompl.kernel_cache import CompileClock
from ft_ompl.pipeline import make_validator
from ft_ompl.scenario import Scenario
from ft_ompl.selfmotion import trace_manifolds
from ft_ompl.validation import PathValidator

__all__ = ["KernelWarmUp", "warm_up"]

# A coarse trace reaches every tracer kernel at a fraction of a real trace's cost.
_TRACE_STEP = math.radians(20.0)
_TRACE_SEEDS = 2
_GRID_STEP = math.radians(10.0)  # the coarse grid `ft_ompl.recoverability.bench` warms up on


@dataclass(frozen=True)
class KernelWarmUp:
    """The outcome of `warm_up`: the scenario's validator (its kernels warmed up, its statistics
    untouched) for the planning to reuse; the step's wall-clock seconds, and the part of them numba
    spent compiling (0 on a warm cache: the kernels were only loaded)."""

    validator: PathValidator
    seconds: float
    compile_seconds: float


def warm_up(scenario: Scenario, method: str = "surface") -> KernelWarmUp:
    """Load or compile the kernels a plan of `scenario` by `method` runs: the collision/limit
    checks of its validator (`PathValidator.warm_up`) and the self-motion tracer (the planar 3R
    closed form or the continuation tracer and its IK seeds), on a coarse trace of the start task
    point with a generator of its own (the planning's random stream is not touched); for "pk" also
    the locked-arm tracking, for "grid" the recoverability-map kernels, on a coarse grid of the
    same scenario."""
    t0 = time.perf_counter()
    with CompileClock() as clock:
        validator = make_validator(scenario)
        trace_manifolds(scenario.robot, scenario.start, step=_TRACE_STEP, seeds=_TRACE_SEEDS,
                        rng=np.random.default_rng(0))
        if method == "pk":
            from ft_ompl.baselines.pk_stages import track_locked

            track_locked(scenario.robot, np.zeros((1, scenario.robot.n)), 0, scenario.start)
        if method == "grid":
            from ft_ompl.recoverability.map import MapOptions
            from ft_ompl.recoverability.planner import search_grid

            search_grid(scenario, MapOptions(h=_GRID_STEP))
    return KernelWarmUp(validator=validator, seconds=time.perf_counter() - t0, compile_seconds=clock.seconds)
