"""The statistical study (DESIGN.md section 10): seeded random scenarios, parallel workers, a
resumable SQLite store, per-count aggregates.

Protocol: a planar 3R with links of 100 and disks of diameter 40 (`random_planar_scenario`);
for every obstacle count c and index k < per_count, scenario (c, k) is drawn from its own
generator `SeedSequence([seed, c, k])`, so a scenario never depends on which worker ran it, in
what order, or how many scenarios per count were asked for. Every scenario is planned with the
requested methods on one OMPL setup (`plan.scenario_setup` + `plan.run_method`):

- `surface`: manifolds, free fractions, the necessary condition, the failure surface;
- `pk`: the fixed-path baseline of Paredis and Khosla on the straight Cartesian segment;
- `rrtconnect`: a plain RRTConnect path, then `injections` fault injections along it
  (reduced-space RRTConnect recoveries of `injection_time_limit` each, `verify.verify_plan`).

OMPL's random numbers come from one process-wide seed generator that can only be seeded once;
`_seed_ompl` re-seeds it before every scenario (OMPL then restarts its seed sequence), so the
RRTConnect runs of a scenario are reproducible too — as long as each worker process runs one
scenario at a time (Dask workers: one thread each, `dask worker --nthreads 1`).

Storage (`StudyStore`): one SQLite file per study. Table `meta` holds the study's identity
(seed, methods, time limits, injections); a re-run must match it. Table `scenarios` has one row
per finished scenario — inputs (the scenario, as a scenario-file dict), the flat record of
results and timings (JSON) and a few key columns — and `steps` one row per step of it; both
are written in one transaction the moment the scenario finishes. A re-run skips the scenarios
present, so a killed run loses only the scenarios in flight. Failed scenarios (exceptions) go
to `errors` and are retried by the next run.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sqlite3
import sys
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np

__all__ = ["StudySpec", "StudyStore", "StudyMismatch", "parse_counts", "study_scenario", "run_scenario",
           "run_study", "summarize", "write_report", "report_rows", "REPORT_TABLES", "STUDY_METHODS"]

log = logging.getLogger(__name__)

STUDY_FORMAT = "ft_ompl.study/2"  # /2: CPU-time budgets
STUDY_METHODS = ("surface", "pk", "rrtconnect")
_OMPL_SEED = 20260  # the seed OMPL's generator restarts from before every scenario (> 0)


class StudyMismatch(ValueError):
    """The database was made by a study with other settings."""


@dataclass(frozen=True, kw_only=True)
class StudySpec:
    """What to run. Times in seconds.

    counts: obstacle counts; per_count: scenarios per count; seed: the study seed;
    methods: subset of `STUDY_METHODS`; time_limit: planning budget of the surface method and
    of RRTConnect, in CPU seconds of the worker (so a busy machine changes no outcome, only the
    wall time); pk_time_limit: the
    baseline's budget (its work is bounded, P · e · |F| tracking steps, so the default only
    guards against the pathological);
    injections / injection_time_limit: fault injection of the RRTConnect plan (CPU seconds per
    recovery).
    """

    counts: tuple[int, ...]
    per_count: int
    seed: int
    methods: tuple[str, ...] = STUDY_METHODS
    time_limit: float = 2.0
    pk_time_limit: float = 30.0
    injections: int = 20
    injection_time_limit: float = 0.05

    def __post_init__(self) -> None:
        bad = [m for m in self.methods if m not in STUDY_METHODS]
        if bad:
            raise ValueError(f"unknown method(s) {', '.join(bad)}; choose from {', '.join(STUDY_METHODS)}")
        if not self.methods:
            raise ValueError("no method to run")
        if self.per_count < 1 or not self.counts or min(self.counts) < 0:
            raise ValueError("need at least one scenario and obstacle counts >= 0")
        if min(self.time_limit, self.pk_time_limit, self.injection_time_limit) <= 0 or self.injections < 0:
            raise ValueError("time limits must be > 0 and injections >= 0")

    def identity(self) -> dict:
        """What a resumed run must share with the database (counts and per_count may change:
        scenario (c, k) is the same in every study of this identity)."""
        d = asdict(self)
        del d["counts"], d["per_count"]
        d["methods"] = list(self.methods)
        d["format"] = STUDY_FORMAT
        return d

    def tasks(self) -> list[tuple[int, int]]:
        return [(c, k) for c in self.counts for k in range(self.per_count)]


def parse_counts(text: str) -> tuple[int, ...]:
    """'0:20:2' (start:stop:step, stop included), '0:20' (step 1) or '0,4,8'."""
    try:
        if ":" in text:
            parts = [int(p) for p in text.split(":")]
            if len(parts) not in (2, 3):
                raise ValueError
            start, stop, step = parts[0], parts[1], parts[2] if len(parts) == 3 else 1
            if step <= 0 or stop < start:
                raise ValueError
            counts = tuple(range(start, stop + 1, step))
        else:
            counts = tuple(int(p) for p in text.split(","))
    except ValueError:
        raise ValueError(f"obstacle counts {text!r}: expected START:STOP:STEP (stop included) or a list like 0,4,8") from None
    if not counts or min(counts) < 0:
        raise ValueError(f"obstacle counts {text!r}: expected counts >= 0")
    return tuple(sorted(set(counts)))


# --- one scenario ------------------------------------------------------------------------------


def study_scenario(seed: int, count: int, index: int, *, time_limit: float = 120.0):
    """Scenario (count, index) of a study with this seed (DESIGN.md section 10). Its planner
    time limit is only a wall-clock safety net: the study budgets each method in CPU time."""
    from ft_ompl.scenario import random_planar_scenario

    seq = np.random.SeedSequence([int(seed), int(count), int(index)])
    planner_seed = int(seq.generate_state(1)[0] % (2**31 - 1))
    rng = np.random.default_rng(seq)
    return random_planar_scenario(rng, int(count), planner={"seed": planner_seed, "time_limit_s": float(time_limit)},
                                  name=f"study-s{seed}-c{count}-k{index}")


def _seed_ompl() -> bool:
    """Restart OMPL's seed sequence (see the module docstring). True if it restarts from our
    seed, i.e. this process seeded OMPL before any OMPL random number was drawn."""
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)  # OMPL logs an error when re-seeding; it still restarts
    ou.RNG.setSeed(_OMPL_SEED)
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    return int(ou.RNG.getSeed()) == _OMPL_SEED


def run_scenario(identity: dict, count: int, index: int) -> dict:
    """Plan scenario (count, index) with the study's methods; the flat record of results and
    timings (ms; angles in degrees), with the scenario itself under "scenario" and per-step
    results under "steps". Pure function of its inputs except for the timings."""
    import ft_ompl.ompl_bridge  # noqa: F401  (sets OMPL's log level)
    from ft_ompl.ompl_bridge.setup import scenario_setup
    from ft_ompl.plan import run_method
    from ft_ompl.verify import verify_plan

    t_start, cpu_start = time.perf_counter(), time.process_time()
    ompl_seeded = _seed_ompl()
    sc = study_scenario(identity["seed"], count, index)
    rec: dict = {"count": int(count), "index": int(index), "ompl_seeded": ompl_seeded,
                 "obstacles": len(sc.obstacles)}
    steps: dict = {}
    t0 = time.perf_counter()
    ctx = scenario_setup(sc)
    ms, mg = ctx.start_manifolds, ctx.goal_manifolds
    rec["setup_ms"] = 1e3 * (time.perf_counter() - t0)
    rec.update({
        "start_manifolds": len(ms.manifolds), "goal_manifolds": len(mg.manifolds),
        "start_length_deg": math.degrees(ms.length), "goal_length_deg": math.degrees(mg.length),
        "trace_ms": 1e3 * (ms.trace_time + mg.trace_time),
        "start_free_fraction": ms.free_fraction, "goal_free_fraction": mg.free_fraction,
        "free_ms": 1e3 * (ms.check_time + mg.check_time),
    })
    steps["manifolds"] = {k: rec[k] for k in ("start_manifolds", "goal_manifolds", "start_length_deg",
                                              "goal_length_deg", "trace_ms")}
    steps["free_arcs"] = {k: rec[k] for k in ("start_free_fraction", "goal_free_fraction", "free_ms")}
    tl = float(identity["time_limit"])
    for method in identity["methods"]:
        if method == "rrtconnect":
            _seed_ompl()
        before = (ctx.validator.stats.linear, ctx.validator.stats.shaped, ctx.validator.stats.between)
        cpu0 = time.process_time()
        res = run_method(sc, ctx, method, float(identity["pk_time_limit"]) if method == "pk" else tl, clock="cpu")
        rec[f"{method}_cpu_ms"] = 1e3 * (time.process_time() - cpu0)
        st, tm = res.stats, res.timings_ms
        if method == "surface":
            lin = ctx.validator.stats.linear - before[0]
            shaped = ctx.validator.stats.shaped - before[1]
            between = ctx.validator.stats.between - before[2]
            rec.update({
                "surface_status": res.status.value,
                "surface_found": res.status.value == "certified",
                "nc_satisfied": bool(st.get("nc_satisfied", False)),
                "nc_ms": tm.get("necessary_condition"),
                "nc_start_fraction": st.get("nc_start_fraction", 0.0),
                "window_length_deg": st.get("first_window_length_deg"),
                "surface_window_length_deg": st.get("window_length_deg") if res.status.value == "certified" else None,
                "surface_ms": tm.get("surface"),
                "surface_total_ms": tm.get("total"),
                "surface_timed_out": "time limit" in (res.reason or ""),
                "surface_linear_evaluations": lin,
                "surface_quadratic_evaluations": shaped,
                "surface_between_evaluations": between,
                "surface_needed_quadratic": bool(st.get("needed_shape", False)) if res.status.value == "certified" else None,
                "surfaces_needing_quadratic": st.get("surfaces_needing_shape", 0),
                "surface_windows_tried": st.get("windows_tried", 0),
            })
            steps["necessary_condition"] = {k: rec[k] for k in ("nc_satisfied", "nc_ms", "nc_start_fraction")}
            steps["surface"] = {k: rec[k] for k in rec if k.startswith("surface")} | {"window_length_deg": rec["window_length_deg"]}
        elif method == "pk":
            rec.update({
                "pk_status": res.status.value,
                "pk_found": res.status.value == "certified",
                "pk_failure": st.get("pk_failure"),
                "pk_blocked_at": st.get("pk_blocked_at"),
                "pk_ms": tm.get("total"),
                "pk_preimage_ms": tm.get("preimages"),
                "pk_backward_ms": tm.get("backward"),
                "pk_search_ms": tm.get("search"),
                "pk_path_points": st.get("pk_path_points"),
                "pk_points_computed": st.get("pk_points_computed"),
                "pk_preimage_samples": st.get("pk_preimage_samples"),
                "pk_alternate_steps": st.get("pk_alternate_steps"),
                "pk_validated_trajectories": st.get("pk_validated_trajectories"),
                "pk_acceptable_fraction": st.get("pk_acceptable_fraction"),
                "pk_regions": st.get("pk_regions"),
                "pk_repairs": st.get("pk_repairs"),
            })
            steps["pk"] = {k: rec[k] for k in rec if k.startswith("pk_")}
        else:
            rec.update({"rrt_status": res.status.value, "rrt_found": res.path is not None,
                        "rrt_ms": tm.get("total")})
            if res.path is not None and identity["injections"] > 0:
                t1 = time.perf_counter()
                report = verify_plan(res, injections=int(identity["injections"]), seed=int(index),
                                     time_limit=float(identity["injection_time_limit"]), check_certificate=False,
                                     clock="cpu")
                rec.update({"rrt_injections": len(report.injections), "rrt_recovered": report.recovered,
                            "rrt_survived": report.survived, "rrt_injection_ms": 1e3 * (time.perf_counter() - t1)})
            else:
                rec.update({"rrt_injections": 0, "rrt_recovered": 0, "rrt_survived": None, "rrt_injection_ms": 0.0})
            steps["rrtconnect"] = {k: rec[k] for k in rec if k.startswith("rrt_")}
    rec["total_ms"] = 1e3 * (time.perf_counter() - t_start)
    rec["cpu_ms"] = 1e3 * (time.process_time() - cpu_start)  # this process's CPU time: robust to a busy machine
    rec["scenario"] = sc.source
    rec["steps"] = steps
    rec["worker"] = f"{os.uname().nodename}:{os.getpid()}"
    return rec


_WARM = {"done": False}


def _warm_up(identity: dict) -> None:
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
        _warm_up(identity)
        return count, index, run_scenario(identity, count, index), ""
    except Exception:  # noqa: BLE001  (reported and stored; the next run retries it)
        return count, index, None, traceback.format_exc()


# --- storage ------------------------------------------------------------------------------------------

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS scenarios (
    obstacle_count INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    scenario TEXT NOT NULL,
    record TEXT NOT NULL,
    nc_satisfied INTEGER,
    surface_found INTEGER,
    pk_found INTEGER,
    rrt_survived INTEGER,
    total_ms REAL,
    worker TEXT,
    finished_at REAL NOT NULL,
    PRIMARY KEY (obstacle_count, idx)
);
CREATE TABLE IF NOT EXISTS steps (
    obstacle_count INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    step TEXT NOT NULL,
    result TEXT NOT NULL,
    PRIMARY KEY (obstacle_count, idx, step)
);
CREATE TABLE IF NOT EXISTS errors (
    obstacle_count INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    message TEXT NOT NULL,
    at REAL NOT NULL
);
"""


def _flag(x) -> int | None:
    return None if x is None else int(bool(x))


class StudyStore:
    """The SQLite database of one study (see the module docstring). Single writer."""

    def __init__(self, path: str | Path, identity: dict | None = None) -> None:
        self.path = Path(path)
        if identity is None and not self.path.exists():
            raise FileNotFoundError(f"{self.path}: no such study database")
        self.db = sqlite3.connect(str(self.path), timeout=30.0)
        try:
            self.db.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise StudyMismatch(f"{self.path}: not a study database ({exc})") from None
        row = self.db.execute("SELECT value FROM meta WHERE key = 'identity'").fetchone()
        if row is None:
            if identity is None:
                raise StudyMismatch(f"{self.path}: not a study database (no identity)")
            with self.db:
                self.db.execute("INSERT INTO meta VALUES ('identity', ?)", (json.dumps(identity, sort_keys=True),))
            self.identity = identity
        else:
            stored = json.loads(row[0])
            if identity is not None and stored != json.loads(json.dumps(identity)):
                diff = sorted(k for k in set(stored) | set(identity) if stored.get(k) != json.loads(json.dumps(identity)).get(k))
                raise StudyMismatch(f"{self.path} holds a study with other settings ({', '.join(diff)}: "
                                    f"{', '.join(f'{k}={stored.get(k)!r}' for k in diff)}); use another --db or the same settings")
            self.identity = stored

    def close(self) -> None:
        self.db.close()

    def done(self) -> set[tuple[int, int]]:
        return {(int(c), int(k)) for c, k in self.db.execute("SELECT obstacle_count, idx FROM scenarios")}

    def add(self, rec: dict) -> None:
        """Commit one finished scenario (row + steps) in one transaction."""
        count, index = rec["count"], rec["index"]
        scenario = rec.pop("scenario")
        steps = rec.pop("steps", {})
        with self.db:
            cur = self.db.execute(
                "INSERT OR IGNORE INTO scenarios VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (count, index, json.dumps(scenario), json.dumps(rec), _flag(rec.get("nc_satisfied")),
                 _flag(rec.get("surface_found")), _flag(rec.get("pk_found")), _flag(rec.get("rrt_survived")),
                 rec.get("total_ms"), rec.get("worker"), time.time()))
            if cur.rowcount:
                self.db.executemany("INSERT OR REPLACE INTO steps VALUES (?, ?, ?, ?)",
                                    [(count, index, name, json.dumps(val)) for name, val in steps.items()])
                self.db.execute("DELETE FROM errors WHERE obstacle_count = ? AND idx = ?", (count, index))

    def add_error(self, count: int, index: int, message: str) -> None:
        with self.db:
            self.db.execute("INSERT INTO errors VALUES (?, ?, ?, ?)", (count, index, message, time.time()))

    def records(self, counts: Iterable[int] | None = None, per_count: int | None = None) -> list[dict]:
        """Finished records (ordered by count, index), optionally restricted to a study's tasks."""
        rows = self.db.execute("SELECT obstacle_count, idx, record FROM scenarios ORDER BY obstacle_count, idx").fetchall()
        wanted = None if counts is None else set(counts)
        out = []
        for c, k, text in rows:
            if (wanted is not None and c not in wanted) or (per_count is not None and k >= per_count):
                continue
            out.append(json.loads(text))
        return out

    def errors(self) -> list[tuple[int, int, str]]:
        return list(self.db.execute("SELECT obstacle_count, idx, message FROM errors"))


# --- runners ---------------------------------------------------------------------------------------------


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


# --- aggregation ------------------------------------------------------------------------------------------


def _mean(xs) -> float | None:
    xs = [float(x) for x in xs if x is not None and np.isfinite(x)]
    return float(np.mean(xs)) if xs else None


def _max(xs) -> float | None:
    xs = [float(x) for x in xs if x is not None and np.isfinite(x)]
    return float(np.max(xs)) if xs else None


def _rate(xs, n) -> float | None:
    return float(sum(bool(x) for x in xs if x is not None) / n) if n else None


def summarize(records: Sequence[dict], counts: Iterable[int] | None = None) -> dict:
    """Aggregates per obstacle count: rates as fractions of all scenarios of that count (except
    `rrtconnect_ft_rate`: the share of RRTConnect plans that survive fault injection), times
    in ms (means and maxima), lengths in degrees."""
    by: dict[int, list[dict]] = {}
    for r in records:
        by.setdefault(int(r["count"]), []).append(r)
    out: dict = {}
    for c in sorted(set(by) | set(counts or [])):
        rs = by.get(c, [])
        n = len(rs)
        g = lambda key: [r.get(key) for r in rs]  # noqa: E731
        nc = [r for r in rs if r.get("nc_satisfied")]
        found = [r for r in rs if r.get("surface_found")]
        plans = [r for r in rs if r.get("rrt_found")]
        inj = sum(r.get("rrt_injections") or 0 for r in rs)
        rec_ = sum(r.get("rrt_recovered") or 0 for r in rs)
        has = lambda key: any(key in r for r in rs)  # noqa: E731
        row = {
            "n": n,
            "nc_rate": _rate(g("nc_satisfied"), n) if has("nc_satisfied") else None,
            "surface_rate": _rate(g("surface_found"), n) if has("surface_found") else None,
            "pk_rate": _rate(g("pk_found"), n) if has("pk_found") else None,
            "rrtconnect_rate": _rate(g("rrt_found"), n) if has("rrt_found") else None,
            "rrtconnect_ft_rate": (float(sum(bool(r.get("rrt_survived")) for r in plans) / len(plans))
                                   if plans else None),
            "rrtconnect_injection_failure_rate": (1.0 - rec_ / inj) if inj else None,
            "start_length_deg": _mean(g("start_length_deg")),
            "goal_length_deg": _mean(g("goal_length_deg")),
            "trace_ms": _mean(g("trace_ms")),
            "start_free_fraction": _mean(g("start_free_fraction")),
            "goal_free_fraction": _mean(g("goal_free_fraction")),
            "free_ms": _mean(g("free_ms")),
            "nc_ms_satisfied": _mean([r.get("nc_ms") for r in nc]),
            "nc_ms_not": _mean([r.get("nc_ms") for r in rs if r.get("nc_satisfied") is False]),
            "nc_start_fraction": _mean(g("nc_start_fraction")),
            "window_length_deg_nc": _mean([r.get("window_length_deg") for r in nc]),
            "window_length_deg_surface": _mean([r.get("surface_window_length_deg") for r in found]),
            "surface_ms_mean": _mean([r.get("surface_total_ms") for r in rs]),
            "surface_ms_max": _max([r.get("surface_total_ms") for r in rs]),
            "surface_found_ms_mean": _mean([r.get("surface_total_ms") for r in found]),
            "surface_timeouts": sum(bool(r.get("surface_timed_out")) for r in rs),
            "surface_linear_evaluations": _mean([r.get("surface_linear_evaluations") for r in nc]),
            "surface_linear_quadratic_evaluations": _mean([(r.get("surface_linear_evaluations") or 0)
                                                           + (r.get("surface_quadratic_evaluations") or 0) for r in nc]),
            "surfaces_needing_quadratic": sum(bool(r.get("surface_needed_quadratic")) for r in found),
            "pk_ms_mean": _mean(g("pk_ms")),
            "pk_ms_max": _max(g("pk_ms")),
            "pk_alternate_steps": _mean(g("pk_alternate_steps")),
            "pk_path_points": _mean(g("pk_path_points")),
            "pk_failures": {kind: sum(r.get("pk_failure") == kind for r in rs)
                            for kind in ("blocked", "intolerant", "disconnected", "validation", "time limit", "unreachable")
                            if any(r.get("pk_failure") == kind for r in rs)},
            "both_found": sum(bool(r.get("surface_found")) and bool(r.get("pk_found")) for r in rs),
            "surface_only": sum(bool(r.get("surface_found")) and not r.get("pk_found") for r in rs),
            "pk_only": sum(bool(r.get("pk_found")) and not r.get("surface_found") for r in rs),
            "rrt_ms_mean": _mean(g("rrt_ms")),
            "rrt_injection_ms_mean": _mean(g("rrt_injection_ms")),
            "scenario_ms_mean": _mean(g("total_ms")),
            "scenario_cpu_ms_mean": _mean(g("cpu_ms")),
            "surface_cpu_ms_mean": _mean(g("surface_cpu_ms")),
            "surface_cpu_ms_max": _max(g("surface_cpu_ms")),
            "pk_cpu_ms_mean": _mean(g("pk_cpu_ms")),
            "pk_cpu_ms_max": _max(g("pk_cpu_ms")),
            "rrtconnect_cpu_ms_mean": _mean(g("rrtconnect_cpu_ms")),
        }
        out[str(c)] = row
    return {"per_count": out, "scenarios": len(records),
            "ompl_unseeded": sum(not r.get("ompl_seeded", True) for r in records)}


# --- report -------------------------------------------------------------------------------------------------

# Tables of the report: (title, [(column header, summary key, format)]). Formats: "pct" (a rate
# as a percentage), "ms", "deg", "frac", "int", "num".
REPORT_TABLES: list[tuple[str, list[tuple[str, str, str]]]] = [
    ("Self-motion manifolds and free arcs", [
        ("M_s length (deg)", "start_length_deg", "deg"), ("M_g length (deg)", "goal_length_deg", "deg"),
        ("trace (ms)", "trace_ms", "ms"), ("M_s free", "start_free_fraction", "frac"),
        ("M_g free", "goal_free_fraction", "frac"), ("free check (ms)", "free_ms", "ms")]),
    ("Necessary condition", [
        ("NC rate", "nc_rate", "pct"), ("NC time, holds (ms)", "nc_ms_satisfied", "ms"),
        ("NC time, fails (ms)", "nc_ms_not", "ms"), ("M_s satisfying NC", "nc_start_fraction", "frac"),
        ("window (deg), NC holds", "window_length_deg_nc", "deg"),
        ("window (deg), surface found", "window_length_deg_surface", "deg")]),
    ("Failure surface", [
        ("surface rate", "surface_rate", "pct"), ("time mean (ms)", "surface_ms_mean", "ms"),
        ("time max (ms)", "surface_ms_max", "ms"), ("time mean, found (ms)", "surface_found_ms_mean", "ms"),
        ("CPU mean (ms)", "surface_cpu_ms_mean", "ms"), ("CPU max (ms)", "surface_cpu_ms_max", "ms"),
        ("linear evals", "surface_linear_evaluations", "num"),
        ("linear+quadratic evals", "surface_linear_quadratic_evaluations", "num"),
        ("surfaces needing quadratic", "surfaces_needing_quadratic", "int"), ("timeouts", "surface_timeouts", "int")]),
    ("Paredis-Khosla fixed-path baseline vs the surface method (same scenarios)", [
        ("surface rate", "surface_rate", "pct"), ("PK rate", "pk_rate", "pct"),
        ("PK time mean (ms)", "pk_ms_mean", "ms"), ("PK time max (ms)", "pk_ms_max", "ms"),
        ("PK CPU mean (ms)", "pk_cpu_ms_mean", "ms"),
        ("PK path points", "pk_path_points", "num"), ("PK alternate steps", "pk_alternate_steps", "num"),
        ("both", "both_found", "int"), ("surface only", "surface_only", "int"), ("PK only", "pk_only", "int"),
        ("PK blocked", "pk_blocked", "int"), ("PK intolerant", "pk_intolerant", "int"),
        ("PK disconnected", "pk_disconnected", "int")]),
    ("Plain RRTConnect with fault injection", [
        ("plan rate", "rrtconnect_rate", "pct"), ("plans surviving injection", "rrtconnect_ft_rate", "pct"),
        ("injection failure rate", "rrtconnect_injection_failure_rate", "pct"), ("plan time (ms)", "rrt_ms_mean", "ms"),
        ("injection time (ms)", "rrt_injection_ms_mean", "ms"), ("CPU, plan + injection (ms)", "rrtconnect_cpu_ms_mean", "ms")]),
    ("Cost per scenario", [
        ("wall (ms)", "scenario_ms_mean", "ms"), ("CPU (ms)", "scenario_cpu_ms_mean", "ms"),
        ("surface CPU (ms)", "surface_cpu_ms_mean", "ms"), ("PK CPU (ms)", "pk_cpu_ms_mean", "ms"),
        ("RRTConnect CPU (ms)", "rrtconnect_cpu_ms_mean", "ms")]),
]


def _cell(value, fmt: str) -> str:
    if value is None:
        return "–"
    if fmt == "pct":
        return f"{100 * value:.1f}%"
    if fmt == "frac":
        return f"{value:.3f}"
    if fmt == "int":
        return str(int(value))
    if fmt == "ms":
        return f"{value:.2f}" if value < 10 else f"{value:.1f}" if value < 1000 else f"{value:.0f}"
    return f"{value:.1f}"


def report_rows(summary: dict) -> dict[str, dict]:
    """The per-count rows of a summary, with the PK failure kinds as columns."""
    rows = {}
    for c, row in summary["per_count"].items():
        row = dict(row)
        for kind in ("blocked", "intolerant", "disconnected"):
            row[f"pk_{kind}"] = row.get("pk_failures", {}).get(kind, 0) if row.get("pk_rate") is not None else None
        rows[c] = row
    return rows


def write_report(db: str | Path, out_dir: str | Path) -> dict:
    """Markdown tables per obstacle count (`REPORT_TABLES`) and PNG plots of the rates and
    times against the obstacle count, from a study database. Returns the files written."""
    from ft_ompl.viz.figures import plot_study_curves

    store = StudyStore(db)
    try:
        records = store.records()
        identity = store.identity
    finally:
        store.close()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(records)
    rows = report_rows(summary)
    counts = [int(c) for c in rows]
    lines = [f"# Statistical study: {Path(db).name}", "",
             f"{len(records)} scenarios; seed {identity.get('seed')}; methods {', '.join(identity.get('methods', []))}; "
             f"budgets (CPU seconds of a worker): surface and RRTConnect {identity.get('time_limit')} s, "
             f"Paredis-Khosla {identity.get('pk_time_limit')} s, {identity.get('injections')} injections of "
             f"{identity.get('injection_time_limit')} s per RRTConnect plan. Rates are fractions of all scenarios of a "
             "count, except 'plans surviving injection' (of the RRTConnect plans found). Times are wall-clock means "
             "over the scenarios of a count unless marked max or CPU (wall times grow on a busy machine; CPU times "
             "do not).", ""]
    for title, cols in REPORT_TABLES:
        lines += [f"## {title}", "", "| obstacles | n | " + " | ".join(h for h, _, _ in cols) + " |",
                  "|---:|---:|" + "---:|" * len(cols)]
        for c, row in rows.items():
            lines.append(f"| {c} | {row['n']} | " + " | ".join(_cell(row.get(k), f) for _, k, f in cols) + " |")
        lines.append("")
    plots = {
        "rates.png": ({"necessary condition": "nc_rate", "failure surface": "surface_rate", "Paredis-Khosla": "pk_rate",
                       "RRTConnect plans surviving injection": "rrtconnect_ft_rate"}, "fraction of scenarios", False),
        "times.png": ({"surface method": "surface_ms_mean", "Paredis-Khosla": "pk_ms_mean",
                       "necessary condition (holds)": "nc_ms_satisfied", "manifold tracing": "trace_ms",
                       "RRTConnect + injection": "rrt_injection_ms_mean"}, "mean time (ms)", True),
        "times_max.png": ({"surface method": "surface_ms_max", "Paredis-Khosla": "pk_ms_max"}, "max time (ms)", True),
        "cpu_times.png": ({"surface method": "surface_cpu_ms_mean", "Paredis-Khosla": "pk_cpu_ms_mean",
                           "RRTConnect + injection": "rrtconnect_cpu_ms_mean", "whole scenario": "scenario_cpu_ms_mean"},
                          "mean CPU time (ms)", True),
    }
    files = []
    for name, (series, ylabel, log) in plots.items():
        data = {label: [rows[str(c)].get(key) for c in counts] for label, key in series.items()}
        data = {k: v for k, v in data.items() if any(x is not None for x in v)}
        if log:
            data = {k: [x if x is None or x > 0 else None for x in v] for k, v in data.items()}
        files.append(str(plot_study_curves(counts, data, out / name, ylabel=ylabel, log=log,
                                           title=f"{len(records)} scenarios")))
        lines.append(f"![{name}]({name})")
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return {"markdown": str(md), "plots": files, "summary": summary, "tables": [t for t, _ in REPORT_TABLES]}
