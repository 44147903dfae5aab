"""Aggregates of a study's records per obstacle count (the `study --json` output)."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from ft_ompl.plans.tolerance import BEST_EFFORT_METHODS  # their record prefix is their name

__all__ = ["summarize", "CERTIFYING", "CPU_KEYS", "STATUS_KEYS", "best_protection", "best_protection_row"]


def _mean(xs) -> float | None:
    xs = [float(x) for x in xs if x is not None and np.isfinite(x)]
    return float(np.mean(xs)) if xs else None


def _max(xs) -> float | None:
    xs = [float(x) for x in xs if x is not None and np.isfinite(x)]
    return float(np.max(xs)) if xs else None


def _quantile(xs, q: float) -> float | None:
    xs = [float(x) for x in xs if x is not None and np.isfinite(x)]
    return float(np.quantile(xs, q)) if xs else None


# Methods whose status "certified" is a failure-tolerance certificate, and their CPU keys: the
# spatial report compares them per scenario.
CERTIFYING = ("surface", "pk", "grid", "lazy")
CPU_KEYS = {"setup": "setup_cpu_ms", "surface": "surface_cpu_ms", "pk": "pk_cpu_ms", "grid": "grid_cpu_ms",
            "lazy": "lazy_cpu_ms", "rrtconnect": "rrtconnect_cpu_ms", "injection": "rrt_injection_cpu_ms",
            "scenario": "cpu_ms"}


# Every method's status key in a study record: `{method}_budget_stops` counts its
# `budget_exhausted` answers (stopped by the budget, not a negative answer) apart from the rest.
STATUS_KEYS = {"surface": "surface_status", "pk": "pk_status", "grid": "grid_status", "lazy": "lazy_status",
               "rrtconnect": "rrt_status"}


def _budget_stops(rs: list[dict]) -> dict:
    """Per method run: how many of the scenarios its budget stopped (`{m}_budget_stops`) and
    their share (`{m}_budget_stop_rate`); None for a method the study did not run."""
    row: dict = {}
    n = len(rs)
    for m, key in STATUS_KEYS.items():
        ran = any(key in r for r in rs)
        stops = sum(r.get(key) == "budget_exhausted" for r in rs)
        row[f"{m}_budget_stops"] = stops if ran else None
        row[f"{m}_budget_stop_rate"] = stops / n if ran and n else None
    return row


def _per_method(rs: list[dict]) -> dict:
    """Per-method columns of the spatial report: certified rates of every certifying method run,
    how often exactly one of them certifies (or none does), and CPU medians and 90th
    percentiles (ms) of every step."""
    ran = [m for m in CERTIFYING if any(f"{m}_found" in r for r in rs)]
    found = {m: [bool(r.get(f"{m}_found")) for r in rs] for m in ran}
    n = len(rs)
    row: dict = {"lazy_rate": _rate([r.get("lazy_found") for r in rs], n) if "lazy" in ran else None,
                 "any_certified_rate": (sum(any(found[m][i] for m in ran) for i in range(n)) / n) if ran and n else None}
    for m in CERTIFYING:
        row[f"sole_{m}"] = (sum(found[m][i] and not any(found[o][i] for o in ran if o != m) for i in range(n))
                            if m in ran else None)
    row["none_certified"] = sum(not any(found[m][i] for m in ran) for i in range(n)) if ran else None
    row["none_certified_rrt_survived"] = (sum(not any(found[m][i] for m in ran) and bool(rs[i].get("rrt_survived"))
                                              for i in range(n)) if ran else None)
    for name, key in CPU_KEYS.items():
        xs = [r.get(key) for r in rs]
        if name == "rrtconnect":  # the plan and its fault injections
            xs = [None if x is None else x + (r.get("rrt_injection_cpu_ms") or 0.0) for x, r in zip(xs, rs)]
        row[f"{name}_cpu_ms_median"] = _quantile(xs, 0.5)
        row[f"{name}_cpu_ms_p90"] = _quantile(xs, 0.9)
    return row


def best_protection(r: dict) -> tuple[int, list[int]] | None:
    """A scene's best plan over the methods that ran best effort: how many failure-prone joints
    it tolerates and which (1-based; all of them when certified, none without a plan), or None
    for a record without best effort."""
    got = [(int(r[f"{m}_tolerated"]), list(r.get(f"{m}_tolerated_joints") or [])) for m in BEST_EFFORT_METHODS
           if f"{m}_tolerated" in r]
    return max(got, key=lambda x: x[0]) if got else None


def best_protection_row(rs: Sequence[dict]) -> dict:
    """Best-protection columns over records (empty without best effort): the share of scenes
    whose best plan is partial and its mean number of tolerated joints; among the scenes with a
    free start and goal configuration, the share whose best plan tolerates every failure-prone
    joint but at most one, the share where the necessary condition leaves that possible at all
    (`all_but_one_possible_of_free`, from `nc_ceiling`: the rate's ceiling for any method), and
    each joint's tolerance rate (`joint_rates`, 1-based joint -> share); the partial plans'
    stated and injected coverage of the joints they leave out (means over (plan, joint) pairs
    with both) and the verdicts of the partial plans' injections on the
    tolerated joints (survived, unconfirmed: a replan ran out of budget where the certificate's
    own recovery held, failed); the median CPU (ms) of the best-effort searches of a scene."""
    rows = [(r, best_protection(r)) for r in rs]
    rows = [(r, b) for r, b in rows if b is not None]
    if not rows:
        return {}
    n = len(rows)
    asked = lambda r: len(r.get("failure_prone") or [])  # noqa: E731
    partial = [b[0] for r, b in rows if 0 < b[0] < asked(r)]
    free = [(r, b) for r, b in rows if r.get("free_start_and_goal")]
    joints = sorted({j for r, _ in rows for j in (r.get("failure_prone") or [])})
    stated, injected, injected_plans = [], [], 0
    verdicts = {"survived": 0, "unconfirmed": 0, "failed": 0}
    for r, _ in rows:
        for m in BEST_EFFORT_METHODS:
            inj = r.get(f"{m}_injected_coverage")
            if inj is None:
                continue
            verdict = r.get(f"{m}_partial_verdict")
            if verdict is not None:
                injected_plans += 1
                verdicts[verdict] = verdicts.get(verdict, 0) + 1
            for j, share in (r.get(f"{m}_stated_coverage") or {}).items():
                if j in inj:
                    stated.append(share)
                    injected.append(inj[j])
    cpu = [sum(r.get(f"{m}_best_effort_cpu_ms") or 0.0 for m in BEST_EFFORT_METHODS) for r, _ in rows]
    ceilings = [(r["nc_ceiling"], asked(r)) for r, _ in free if r.get("nc_ceiling") is not None]
    return {
        "partial_rate": len(partial) / n,
        "partial_tolerated_mean": float(np.mean(partial)) if partial else None,
        "free_scenes": len(free),
        "all_but_one_rate_of_free": (sum(b[0] >= asked(r) - 1 for r, b in free) / len(free)) if free else None,
        "all_but_one_possible_of_free": (sum(c >= a - 1 for c, a in ceilings) / len(ceilings)) if ceilings else None,
        "joint_rates": {j: (sum(j in b[1] for _, b in free) / len(free)) if free else None for j in joints},
        "stated_coverage_mean": _mean(stated),
        "injected_coverage_mean": _mean(injected),
        "coverage_pairs": len(stated),
        "partial_injected": injected_plans,
        "partial_survived": verdicts["survived"],
        "partial_unconfirmed": verdicts["unconfirmed"],
        "partial_failed": verdicts["failed"],
        "best_effort_cpu_ms_median": _quantile(cpu, 0.5),
    }


def _rate(xs, n) -> float | None:
    return float(sum(bool(x) for x in xs if x is not None) / n) if n else None


def summarize(records: Sequence[dict], counts: Iterable[int] | None = None) -> dict:
    """Aggregates per obstacle count: rates as fractions of all scenarios of that count (except
    `rrtconnect_ft_rate`: the share of RRTConnect plans that survive fault injection), times
    in ms (means and maxima; medians and 90th percentiles of CPU times), lengths in degrees.
    A method's budget stops (`{method}_budget_stops`) are counted apart from its negative answers:
    its certified rate is a lower bound where they are not 0."""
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
            "grid_rate": _rate(g("grid_found"), n) if has("grid_found") else None,
            "grid_infeasible_rate": _rate(g("grid_infeasible"), n) if has("grid_found") else None,
            "grid_undecided_rate": _rate(g("grid_undecided"), n) if has("grid_found") else None,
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
            # the grid beside the sampled-certificate methods: what only it certifies, what it
            # misses of theirs, and infeasibility proofs they contradict (must be 0)
            "grid_only": (sum(bool(r.get("grid_found")) and not r.get("surface_found") and not r.get("pk_found")
                              for r in rs) if has("grid_found") else None),
            "grid_missed": (sum(not r.get("grid_found") and bool(r.get("surface_found") or r.get("pk_found"))
                                for r in rs) if has("grid_found") else None),
            "grid_contradicted": (sum(bool(r.get("grid_infeasible")) and bool(r.get("surface_found") or r.get("pk_found"))
                                      for r in rs) if has("grid_found") else None),
            "grid_ms_mean": _mean(g("grid_ms")),
            "grid_ms_max": _max(g("grid_ms")),
            "grid_cpu_ms_mean": _mean(g("grid_cpu_ms")),
            "grid_cpu_ms_max": _max(g("grid_cpu_ms")),
            "rrt_ms_mean": _mean(g("rrt_ms")),
            "rrt_injection_ms_mean": _mean(g("rrt_injection_ms")),
            "scenario_ms_mean": _mean(g("total_ms")),
            "scenario_cpu_ms_mean": _mean(g("cpu_ms")),
            "surface_cpu_ms_mean": _mean(g("surface_cpu_ms")),
            "surface_cpu_ms_max": _max(g("surface_cpu_ms")),
            "pk_cpu_ms_mean": _mean(g("pk_cpu_ms")),
            "pk_cpu_ms_max": _max(g("pk_cpu_ms")),
            "rrtconnect_cpu_ms_mean": _mean(g("rrtconnect_cpu_ms")),
            "generation_ms_mean": _mean(g("generation_ms")),
        } | _per_method(rs) | _budget_stops(rs) | best_protection_row(rs)
        out[str(c)] = row
    return {"per_count": out, "scenarios": len(records),
            "ompl_unseeded": sum(not r.get("ompl_seeded", True) for r in records)}
