"""The kernel warm-up of a planning run: load (or, on a cold cache, compile) the numba kernels a
method needs before any planner's clock starts.

numba compiles a kernel on its first call and caches it (`ft_ompl.kernels.cache`); on an empty
cache the first `plan` spends seconds compiling, which would otherwise land in the planner's own
timings and time limit. `warm_up` calls every kernel behind the scenario's
validator and its self-motion tracer once on throw-away inputs of the types the planning will
use, so the timings of the planning that follows (and its time limit) are the same on a first
and a later run. What is left to compile afterwards shows up as `timings_ms["compile"]` of the
plan (`ft_ompl.methods.run.plan`). Where the install compiled the entry kernels ahead of time
(`ft_ompl.kernels.ahead_of_time`), the validator's and the tracer's calls run that code and only
a method's own kernels are left to compile here.

Without that module, with a helper process (`ft_ompl.kernels.helper`, started by the command
line on a cold cache) the warm-up is split into steps (`STEPS`): the helper compiles `HELPER_STEPS` of the robot's
kind into the shared cache while this process compiles the others, then this process warms up
everything as without a helper, which then mostly loads. The split follows what the kernels
share: every batch collision kernel calls one per-state check (`_state_clearance`, a third of
their compile time), which the helper compiles first ("shared"); this process starts with what
does not call it (the continuum's link clearances; the spatial tracer) and waits for "shared"
before the steps that do.
"""

from __future__ import annotations

import math
import time
import sys
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ft_ompl.kernels.cache import CompileClock
from ft_ompl.kernels.helper import ALL, WarmUpHelper
from ft_ompl.checking.monotonic import Shapes
from ft_ompl.plans.validator import make_validator
from ft_ompl.scenario.definition import Scenario
from ft_ompl.selfmotion.manifolds import trace_manifolds
from ft_ompl.checking.validation import PathValidator

__all__ = ["KernelWarmUp", "warm_up", "STEPS", "HELPER_STEPS", "helper_steps", "run_step"]

# A coarse trace reaches every tracer kernel at a fraction of a real trace's cost.
_TRACE_STEP = math.radians(20.0)
_TRACE_SEEDS = 2


# The warm-up steps, each a set of kernels (see `run_step`), those that do not call the shared
# per-state check first, and those that do.
STEPS = ("shared", "continuum", "trace", "states", "paths")
_NEEDS_SHARED = ("states", "paths")
# What a helper process takes, by the robot's kind, balanced by measurement on the bundled
# scenarios (seconds of compiling, serial): planar, the per-state check and the state batches
# (1.2 + 0.7) against the continuum's link clearances and the monotone paths (1.4 + 0.8);
# spatial, the collision kernels (~6) against the continuation tracer (~10: a third is its start
# tangent, which the rest calls; splitting it as well measured slower, the wait for the tangent
# cost what the split saved).
HELPER_STEPS = {"planar": ("shared", "states"), "spatial": ("shared", "states", "paths", "continuum")}


def helper_steps(scenario: Scenario) -> tuple[str, ...]:
    """The steps a helper process compiles for planning `scenario` (by any method: the method's
    own kernels, pk's tracking or grid's maps, stay with this process's full warm-up)."""
    return HELPER_STEPS["planar" if scenario.robot.is_planar else "spatial"]


def run_step(step: str, scenario: Scenario, validator: PathValidator) -> None:
    """Call the kernels of one warm-up step once, on throw-away inputs of the planning's types
    (a validator made with warm_up=False; its statistics are not kept)."""
    n = scenario.robot.n
    q = np.zeros((1, n))
    if step == "shared":
        validator.checker.compile_state_check()
    elif step == "states":
        validator.states_valid(q)
        validator.clearance(q)
    elif step == "paths":
        validator.check_paths(q[0], q + validator.resolution * 3, Shapes.linear(1), certify=False)
    elif step == "continuum":
        validator.group_clearance(q)
    elif step == "trace":
        _coarse_trace(scenario)
    else:
        raise ValueError(f"unknown warm-up step {step!r}; choose from {', '.join(STEPS)}")


def _coarse_trace(scenario: Scenario) -> None:
    if scenario.robot.r != 1:  # a set of r >= 2 is sampled with numpy: nothing to compile
        return
    trace_manifolds(scenario.robot, scenario.start, step=_TRACE_STEP, seeds=_TRACE_SEEDS, rng=np.random.default_rng(0))


@dataclass(frozen=True)
class KernelWarmUp:
    """The outcome of `warm_up`: the scenario's validator (its kernels warmed up, its statistics
    untouched) for the planning to reuse; the step's wall-clock seconds, the part of them numba
    spent compiling in this process (0 on a warm cache: the kernels were only loaded), and the
    part spent waiting for a helper process compiling the rest (0 without one)."""

    validator: PathValidator
    seconds: float
    compile_seconds: float
    helper_wait_seconds: float = 0.0


def warm_up(scenario: Scenario, method_warm_up: Callable[[Scenario], None] | None = None, *,
            helper: WarmUpHelper | None = None) -> KernelWarmUp:
    """Load or compile the kernels a plan of `scenario` by `method` runs: the collision/limit
    checks of its validator (`PathValidator.warm_up`) and the self-motion tracer (the planar 3R
    closed form or the continuation tracer and its IK seeds), on a coarse trace of the start task
    point with a generator of its own (the planning's random stream is not touched); then the
    method's own kernels (`method_warm_up`, its record's `warm_up`: pk's locked-arm tracking,
    grid's recoverability map on a coarse grid of the same scenario). With a `helper` (started by `ft_ompl.kernels.helper.start_helper` for this
    scenario and method), its steps are compiled there meanwhile (see the module docstring)."""
    t0 = time.perf_counter()
    waited = 0.0
    with CompileClock() as clock:
        if helper is not None:
            waited = _beside_helper(scenario, helper, clock)
        validator = make_validator(scenario)
        _coarse_trace(scenario)
        if method_warm_up is not None:
            method_warm_up(scenario)
    if helper is not None:
        helper.mark_warm()
        helper.finish(wait=False)
    return KernelWarmUp(validator=validator, seconds=time.perf_counter() - t0,
                        compile_seconds=clock.seconds, helper_wait_seconds=waited)


def _beside_helper(scenario: Scenario, helper: WarmUpHelper, clock: CompileClock) -> float:
    """This process's steps while the helper compiles its own; then the helper's last step.
    If this process's steps only loaded (the cache was warm after all: no marker, but the
    kernels were there), the helper is stopped at the first wait instead, and nothing is waited
    for. Returns the seconds spent waiting for it."""
    theirs = helper_steps(scenario)
    scratch = make_validator(scenario, warm_up=False)
    waited = 0.0
    for step in (s for s in STEPS if s not in theirs):
        if step in _NEEDS_SHARED and "shared" in theirs:
            if clock.seconds == 0.0:  # this process's steps so far only loaded: the cache is warm
                break
            t = time.perf_counter()
            helper.wait_for("shared")
            waited += time.perf_counter() - t
        run_step(step, scenario, scratch)
    if clock.seconds == 0.0:
        helper.finish(wait=False)  # nothing to wait for (the full warm-up loads what is left)
        return waited
    t = time.perf_counter()
    helper.wait_for(ALL)  # its kernels are in the cache (it may still be exiting)
    return waited + time.perf_counter() - t


def main(argv: list[str] | None = None) -> int:
    """The helper process (`ft_ompl.kernels.helper.start_helper` starts it): warm up the `HELPER_STEPS` of the scenario, printing "done <step>"
    after each one and "done all" at the end."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m ft_ompl.methods.warmup")
    parser.add_argument("scenario")
    parser.add_argument("--continuum", action=argparse.BooleanOptionalAction, default=None)
    args = parser.parse_args(argv)

    from ft_ompl.scenario.definition import load_scenario

    sc = load_scenario(args.scenario)
    if args.continuum is not None:
        sc = sc.with_planner(conservative=args.continuum)
    validator = make_validator(sc, warm_up=False)
    for step in helper_steps(sc):
        run_step(step, sc, validator)
        print("done", step, flush=True)
    print("done", ALL, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
