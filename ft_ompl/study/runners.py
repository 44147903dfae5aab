"""Running a study: one scenario with every method (`run_scenario`), and many of them on a
process pool or a Dask cluster (`run_study`), each result committed to the store at once.

Every scenario (planar, or a spatial table-top scene: `StudySpec.robot`) is planned with the
requested methods on one OMPL setup (`ompl_bridge.setup.scenario_setup` + `methods.run_method`),
each within its CPU budget (`method_budget`):

- `surface`: manifolds, free fractions, the necessary condition, the failure surface;
- `pk`: the fixed-path baseline of Paredis and Khosla on the straight Cartesian segment;
- `rrtconnect`: a plain RRTConnect path, then `injections` fault injections along it
  (reduced-space RRTConnect recoveries of `injection_time_limit` each, `verify.verify_plan`);
- `grid` (planar only) and any other certifying method of `methods.METHODS` (lazy
  recoverability): status, found, time and scalar stats under the method's name.

OMPL's random numbers come from one process-wide seed generator that can only be seeded once;
`_seed_ompl` re-seeds it before every scenario (OMPL then restarts its seed sequence), so the
RRTConnect runs of a scenario are reproducible too — as long as each worker process runs one
scenario at a time (Dask workers: one thread each, `dask worker --nthreads 1`).

This module is an OMPL adapter: it imports OMPL (and the planners) inside the functions that
run them, so that workers import it cheaply and the store and summary never need OMPL.
"""

from __future__ import annotations

import logging
import math
import os
import sys
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Iterator, Sequence

import numpy as np

from ft_ompl.study.scenarios import METHOD_BUDGETS, PLANAR_ROBOT, StudySpec, study_scenario
from ft_ompl.study.store import StudyStore
from ft_ompl.study.summary import summarize

if TYPE_CHECKING:
    from ft_ompl.plans.result import PlanResult
    from ft_ompl.scenario.definition import Scenario

__all__ = ["run_scenario", "run_study", "warm_up", "method_budget"]

log = logging.getLogger(__name__)

_OMPL_SEED = 20260  # the seed OMPL's generator restarts from before every scenario (> 0)


def _seed_ompl() -> bool:
    """Restart OMPL's seed sequence (see the module docstring). True if it restarts from our
    seed, i.e. this process seeded OMPL before any OMPL random number was drawn."""
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)  # OMPL logs an error when re-seeding; it still restarts
    ou.RNG.setSeed(_OMPL_SEED)
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    return int(ou.RNG.getSeed()) == _OMPL_SEED


def _scene(identity: dict, count: int, index: int) -> tuple[Scenario, dict]:
    """The scenario of (count, index) and what the record says about it beyond the results."""
    robot = identity.get("robot", PLANAR_ROBOT)
    if robot == PLANAR_ROBOT:
        sc = study_scenario(identity["seed"], count, index)
        return sc, {"obstacles": len(sc.obstacles)}
    from ft_ompl.study.spatial import spatial_scenario

    task = identity.get("task", "pose")
    scene = spatial_scenario(robot, identity["seed"], count, index, planner={"time_limit_s": 120.0},
                             geometry=identity.get("geometry"), task=task)
    # obstacle 0 is the table; the witnesses let a reader check the scene's start and goal
    return scene.scenario, {"robot": robot, "task": task, "obstacles": len(scene.scenario.obstacles) - 1,
                            "generation_ms": scene.ms, "start_witness_deg": np.degrees(scene.start_q).tolist(),
                            "goal_witness_deg": np.degrees(scene.goal_q).tolist()}


def _pieces(tm) -> int:
    """Manifolds traced (r = 1) or components sampled (r >= 2)."""
    return len(tm.manifolds) if hasattr(tm, "manifolds") else tm.components


def _length_deg(tm) -> float | None:
    return math.degrees(tm.length) if hasattr(tm, "length") else None


def _record_generic(method: str):
    """The record of a method whose registration has no recorder of its own (lazy recoverability):
    `{method}_status`, `_found` (certified), `_ms` (its total time), `_timed_out`, and its
    scalar plan stats as `{method}_{stat}` (as they are when the method already names them so:
    lazy's `lazy_candidates`, not `lazy_lazy_candidates`)."""
    prefix = f"{method}_"

    def record(rec: dict, steps: dict, res: PlanResult, ctx, before, identity: dict, index: int) -> None:
        out = {f"{method}_status": res.status.value, f"{method}_found": res.status.value == "certified",
               f"{method}_ms": res.timings_ms.get("total"), f"{method}_timed_out": "time limit" in (res.reason or "")}
        for key, value in (res.stats or {}).items():
            if isinstance(value, (bool, int, float, str)) or value is None:
                out.setdefault(key if key.startswith(prefix) else prefix + key, value)
        rec.update(out)
        steps[method] = out
    return record


def _record_fields(name: str, spec, rec: dict, steps: dict, res: PlanResult) -> None:
    """A method's study record as its `StudyFields` says (steps[name]: every key of its prefix)."""
    p = spec.prefix
    out = {f"{p}_status": res.status.value,
           f"{p}_found": res.path is not None if spec.found_is_path else res.status.value == "certified"}
    out.update({f"{p}_{status}": res.status.value == status for status in spec.flags})
    for key, source in spec.fields.items():
        where, _, entry = source.partition(".")
        out[key] = (res.stats if where == "stats" else res.timings_ms).get(entry)
    rec.update(out)
    steps[name] = {k: rec[k] for k in rec if k.startswith(p + "_")}


def _record_injections(prefix: str, method: str, rec: dict, steps: dict, res: PlanResult, identity: dict,
                       index: int) -> None:
    """Fault injection into a method's plain plans (the study's protocol for the unprotected
    reference): locks at random times, each replanned in the reduced space (CPU budget)."""
    from ft_ompl.verification.verify import verify_plan

    if res.path is not None and identity["injections"] > 0:
        t1, cpu1 = time.perf_counter(), time.process_time()
        report = verify_plan(res, injections=int(identity["injections"]), seed=int(index),
                             time_limit=float(identity["injection_time_limit"]), check_certificate=False,
                             clock="cpu")
        out = {f"{prefix}_injections": len(report.injections), f"{prefix}_recovered": report.recovered,
               f"{prefix}_survived": report.survived, f"{prefix}_injection_ms": 1e3 * (time.perf_counter() - t1),
               f"{prefix}_injection_cpu_ms": 1e3 * (time.process_time() - cpu1)}
    else:
        out = {f"{prefix}_injections": 0, f"{prefix}_recovered": 0, f"{prefix}_survived": None,
               f"{prefix}_injection_ms": 0.0, f"{prefix}_injection_cpu_ms": 0.0}
    rec.update(out)
    steps.setdefault(method, {}).update(out)


def _record_best_effort(method: str, ctx, res: PlanResult, identity: dict, index: int, rec: dict, steps: dict) -> None:
    """Best protection (`ft_ompl.protection.best_effort`) after a method found no plan tolerating
    every failure-prone joint: smaller sets planned on the same setup, each within the method's
    CPU budget. Recorded: `{method}_tolerated` (how many failure-prone joints its plan
    tolerates: all when certified, 0 without a plan), `_tolerated_joints` (1-based), `_partial`,
    `_best_effort_cpu_ms`, `_stated_coverage` (joint -> the plan's sampled coverage of each joint
    left out) and, with injections, `_partial_verdict` and `_partial_survived` (`verify` of
    `injections` locks on the tolerated joints) and `_injected_coverage` (joint -> the share of as many random locks
    of it that a replan recovers)."""
    from ft_ompl.protection.best_effort import best_effort
    from ft_ompl.methods.run import run_method
    from ft_ompl.verification.verify import verify_plan

    budget = method_budget(identity, method)
    cpu0 = time.process_time()
    # The coverage of the joints left out is sampled with the injections' replanning budget, so
    # that the stated and the injected coverage measure the same thing.
    out_res = best_effort(res, lambda sub: run_method(sub, ctx, method, budget, clock="cpu"),
                          coverage_time_limit=float(identity["injection_time_limit"]))
    asked = [j + 1 for j in res.scenario.robot.failure_prone]
    if out_res.status.value == "certified":
        tolerated = asked
    elif out_res.tolerance is not None:
        tolerated = [j + 1 for j in out_res.tolerance.tolerated()]
    else:
        tolerated = []
    out = {f"{method}_tolerated": len(tolerated), f"{method}_tolerated_joints": tolerated,
           f"{method}_partial": out_res.tolerance is not None,
           f"{method}_best_effort_cpu_ms": 1e3 * (time.process_time() - cpu0),
           f"{method}_stated_coverage": ({str(u.joint + 1): u.coverage for u in out_res.tolerance.untolerated}
                                         if out_res.tolerance is not None else {})}
    if out_res.tolerance is not None and identity["injections"] > 0:
        report = verify_plan(out_res, injections=int(identity["injections"]), seed=int(index),
                             time_limit=float(identity["injection_time_limit"]), clock="cpu")
        out[f"{method}_partial_survived"] = report.survived
        out[f"{method}_partial_verdict"] = report.verdict
        out[f"{method}_injected_coverage"] = {str(j + 1): share for j, share in report.coverage().items()}
    rec.update(out)
    steps.setdefault(method, {}).update(out)


def method_budget(identity: dict, method: str) -> float:
    """A method's CPU budget (s) in a study of this identity."""
    key = METHOD_BUDGETS.get(method)
    return float(identity.get(key) or identity["time_limit"]) if key else float(identity["time_limit"])


def run_scenario(identity: dict, count: int, index: int) -> dict:
    """Plan scenario (count, index) with the study's methods; the flat record of results and
    timings (ms; angles in degrees), with the scenario itself under "scenario" and per-step
    results under "steps". Pure function of its inputs except for the timings."""
    import ft_ompl.ompl_bridge  # noqa: F401  (sets OMPL's log level)
    from ft_ompl.ompl_bridge.setup import scenario_setup
    from ft_ompl.plans.tolerance import BEST_EFFORT_METHODS
    from ft_ompl.methods.registry import METHODS
    from ft_ompl.methods.run import run_method
    from ft_ompl.selfmotion.necessary import tolerance_ceiling
    from ft_ompl.selfmotion.scenario_manifolds import free_samples

    robot = identity.get("robot", PLANAR_ROBOT)
    if "grid" in identity["methods"] and robot != PLANAR_ROBOT:
        raise ValueError(f"the grid method is planar only; the study's robot is {robot}")
    missing = [m for m in identity["methods"] if m not in METHODS]
    if missing:
        raise ValueError(f"method(s) {', '.join(missing)} not available in this installation")
    t_start, cpu_start = time.perf_counter(), time.process_time()
    ompl_seeded = _seed_ompl()
    sc, about = _scene(identity, count, index)
    rec: dict = {"count": int(count), "index": int(index), "ompl_seeded": ompl_seeded} | about
    steps: dict = {}
    t0 = time.perf_counter()
    ctx = scenario_setup(sc)
    ms, mg = ctx.start_manifolds, ctx.goal_manifolds
    rec["setup_ms"] = 1e3 * (time.perf_counter() - t0)
    rec.update({  # for r >= 2 the sets' components (and no length)
        "start_manifolds": _pieces(ms), "goal_manifolds": _pieces(mg),
        "start_length_deg": _length_deg(ms), "goal_length_deg": _length_deg(mg),
        "trace_ms": 1e3 * (ms.trace_time + mg.trace_time),
        "start_free_fraction": ms.free_fraction, "goal_free_fraction": mg.free_fraction,
        "free_ms": 1e3 * (ms.check_time + mg.check_time),
    })
    if not hasattr(mg, "manifolds") and len(ctx.starts):  # r >= 2: the necessary condition on the sampled sets
        meets = mg.reaches(ctx.starts, sc.robot.failure_prone)
        rec["nc_satisfied"], rec["nc_start_fraction"] = bool(meets.any()), float(meets.mean())
    rec["setup_cpu_ms"] = 1e3 * (time.process_time() - cpu_start)  # scene, manifolds, free arcs
    rec["failure_prone"] = [j + 1 for j in sc.robot.failure_prone]
    rec["free_start_and_goal"] = bool(ms.free_fraction > 0 and mg.free_fraction > 0)
    # The most failure-prone joints any plan can tolerate here (the per-joint necessary condition
    # over every free start sample): the ceiling of the best-protection rates.
    rec["nc_ceiling"] = tolerance_ceiling(free_samples(ms, sc.robot.n), mg.arcs, sc.robot.failure_prone,
                                          sc.robot.wraps)
    steps["manifolds"] = {k: rec[k] for k in ("start_manifolds", "goal_manifolds", "start_length_deg",
                                              "goal_length_deg", "trace_ms")}
    steps["free_arcs"] = {k: rec[k] for k in ("start_free_fraction", "goal_free_fraction", "free_ms")}
    for method in identity["methods"]:
        record = METHODS[method]
        why = record.check_task(sc)
        if why:  # e.g. the surface on a task that leaves r = 2: not run, not a failure
            rec[f"{method}_refused"] = why
            steps[method] = {"refused": why}
            continue
        if record.draws_ompl_random:
            _seed_ompl()
        before = (ctx.validator.stats.linear, ctx.validator.stats.shaped, ctx.validator.stats.between)
        cpu0 = time.process_time()
        res = run_method(sc, ctx, method, method_budget(identity, method), clock="cpu")
        rec[f"{method}_cpu_ms"] = 1e3 * (time.process_time() - cpu0)
        if record.study_fields is not None:
            _record_fields(method, record.study_fields, rec, steps, res)
        else:
            (record.study_recorder or _record_generic(method))(rec, steps, res, ctx, before, identity, index)
        if record.study_injection_prefix is not None:
            _record_injections(record.study_injection_prefix, method, rec, steps, res, identity, index)
        if identity.get("best_effort") and method in BEST_EFFORT_METHODS:
            _record_best_effort(method, ctx, res, identity, index, rec, steps)
    rec["total_ms"] = 1e3 * (time.perf_counter() - t_start)
    rec["cpu_ms"] = 1e3 * (time.process_time() - cpu_start)  # this process's CPU time: robust to a busy machine
    rec["scenario"] = sc.source
    rec["steps"] = steps
    rec["worker"] = f"{os.uname().nodename}:{os.getpid()}"
    return rec


_WARM = {"done": False}


def warm_up(identity: dict) -> None:
    """Compile or load the kernels once per worker process (numba's cache) by running the
    study's own code — every method and the fault injection — on two throw-away scenarios,
    without and with obstacles. Budgets are CPU time: a kernel compiled inside a recorded
    scenario would eat its budget, and its outcome would then depend on which worker ran it
    first (measured on a cold cache with a warm-up of the planners alone: the first recorded
    scenario spent 3.4 s of surface CPU instead of 0.06 s)."""
    if _WARM["done"]:
        return
    _WARM["done"] = True
    for count in (0, 4):
        run_scenario(identity, count, 0)


def _run_safely(identity: dict, count: int, index: int) -> tuple[int, int, dict | None, str]:
    """run_scenario, with an exception turned into its traceback (so one bad scenario does not
    stop the study)."""
    try:
        warm_up(identity)
        return count, index, run_scenario(identity, count, index), ""
    except Exception:  # noqa: BLE001  (reported and stored; the next run retries it)
        return count, index, None, traceback.format_exc()


def _pool_results(identity: dict, tasks: Sequence[tuple[int, int]], workers: int) -> Iterator[tuple]:
    """Results as they finish, from a pool of fresh ("spawn") worker processes."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    if workers <= 0:  # in this process (debugging)
        for c, k in tasks:
            yield _run_safely(identity, c, k)
        return
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(_run_safely, identity, c, k) for c, k in tasks]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            for fut in futures:
                fut.cancel()


def _dask_results(identity: dict, tasks: Sequence[tuple[int, int]], address: str) -> Iterator[tuple]:
    """Results as they finish, from a Dask distributed scheduler at `address`."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise RuntimeError("--scheduler needs Dask distributed: pip install 'ft-ompl[study]'") from None
    try:
        client = Client(address, timeout=30)
    except (OSError, TimeoutError) as exc:
        raise RuntimeError(f"cannot reach the Dask scheduler at {address} ({exc.__class__.__name__})") from None
    try:
        futures = client.map(_run_safely, [identity] * len(tasks), [c for c, _ in tasks], [k for _, k in tasks],
                             pure=False)
        for fut in as_completed(futures):
            yield fut.result()
            fut.release()
    finally:
        client.close()


def run_study(spec: StudySpec, db: str | Path, *, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True) -> dict:
    """Run (or resume) a study into the database `db`; returns `summarize` of its scenarios.

    workers: process-pool size (default: the machine's CPU count; 0 runs in this process);
    scheduler: a Dask distributed scheduler address instead of the pool."""
    from ft_ompl.methods.registry import METHODS

    missing = [m for m in spec.methods if m not in METHODS]
    if missing:  # lazy recoverability registers itself in METHODS when installed
        raise RuntimeError(f"method(s) {', '.join(missing)} not available in this installation "
                           f"(it has {', '.join(METHODS)})")
    store = StudyStore(db, spec.identity())
    try:
        done = store.done()
        todo = [t for t in spec.tasks() if t not in done]
        log.info("study %s: %d scenarios, %d done, %d to run", db, len(spec.tasks()), len(spec.tasks()) - len(todo), len(todo))
        t0 = time.perf_counter()
        if todo:
            from tqdm import tqdm

            workers = (os.cpu_count() or 1) if workers is None else workers
            results = (_dask_results(spec.identity(), todo, scheduler) if scheduler
                       else _pool_results(spec.identity(), todo, workers))
            with tqdm(total=len(todo), desc="study", unit="scenario", file=sys.stderr, disable=not progress,
                      smoothing=0.05) as bar:
                for count, index, rec, err in results:
                    if rec is None:
                        log.error("scenario (%d obstacles, #%d) failed:\n%s", count, index, err)
                        store.add_error(count, index, err)
                    else:
                        store.add(rec)
                    bar.update(1)
        summary = summarize(store.records(spec.counts, spec.per_count), spec.counts)
        summary["wall_s"] = time.perf_counter() - t0
        summary["ran"] = len(todo)
        summary["errors"] = len(store.errors())
        summary["db"] = str(db)
        return summary
    finally:
        store.close()
