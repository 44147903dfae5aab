"""The report of a study database: Markdown tables per obstacle count and PNG plots.

The only part of the study that draws: its figures come from `ft_ompl.viz.figures`, imported
when a report is written (so the study runs without matplotlib loaded).
"""

from __future__ import annotations

from pathlib import Path

from ft_ompl.study.runners import method_budget
from ft_ompl.study.store import StudyStore
from ft_ompl.study.summary import best_protection_row, summarize
from ft_ompl.verification.verdicts import ESCALATION

__all__ = ["REPORT_TABLES", "SPATIAL_TABLES", "report_rows", "write_report", "write_reports"]

TASK_ORDER = ("pose", "axis", "position")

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
    ("Recoverability grid (exact failure tolerance) beside the sampled certificates (same scenarios)", [
        ("grid certified", "grid_rate", "pct"), ("grid infeasible (proof)", "grid_infeasible_rate", "pct"),
        ("grid undecided", "grid_undecided_rate", "pct"), ("surface rate", "surface_rate", "pct"),
        ("PK rate", "pk_rate", "pct"), ("grid only", "grid_only", "int"),
        ("surface/PK only", "grid_missed", "int"), ("infeasible but certified", "grid_contradicted", "int"),
        ("grid time mean (ms)", "grid_ms_mean", "ms"), ("grid time max (ms)", "grid_ms_max", "ms"),
        ("grid CPU mean (ms)", "grid_cpu_ms_mean", "ms"), ("grid CPU max (ms)", "grid_cpu_ms_max", "ms")]),
    ("Plain RRTConnect with fault injection", [
        ("plan rate", "rrtconnect_rate", "pct"), ("plans surviving injection", "rrtconnect_ft_rate", "pct"),
        ("injection failure rate", "rrtconnect_injection_failure_rate", "pct"), ("plan time (ms)", "rrt_ms_mean", "ms"),
        ("injection time (ms)", "rrt_injection_ms_mean", "ms"), ("CPU, plan + injection (ms)", "rrtconnect_cpu_ms_mean", "ms")]),
    ("Stopped by the budget (budget_exhausted: no answer, not a negative one)", [
        ("surface", "surface_budget_stops", "int"), ("PK", "pk_budget_stops", "int"),
        ("grid", "grid_budget_stops", "int"), ("lazy", "lazy_budget_stops", "int"),
        ("RRTConnect", "rrtconnect_budget_stops", "int")]),
    ("Cost per scenario", [
        ("wall (ms)", "scenario_ms_mean", "ms"), ("CPU (ms)", "scenario_cpu_ms_mean", "ms"),
        ("surface CPU (ms)", "surface_cpu_ms_mean", "ms"), ("PK CPU (ms)", "pk_cpu_ms_mean", "ms"),
        ("grid CPU (ms)", "grid_cpu_ms_mean", "ms"), ("RRTConnect CPU (ms)", "rrtconnect_cpu_ms_mean", "ms")]),
]

# Tables added to the report of a spatial study (docs/design.md §16): one robot per database.
SPATIAL_TABLES: list[tuple[str, list[tuple[str, str, str]]]] = [
    ("Certified per obstacle count (every method on the same scenes)", [
        ("surface", "surface_rate", "pct"), ("PK", "pk_rate", "pct"), ("lazy", "lazy_rate", "pct"),
        ("any method", "any_certified_rate", "pct"), ("RRTConnect plan", "rrtconnect_rate", "pct"),
        ("RRTConnect plans surviving injection", "rrtconnect_ft_rate", "pct")]),
    ("The only method that certifies", [
        ("surface only", "sole_surface", "int"), ("PK only", "sole_pk", "int"), ("lazy only", "sole_lazy", "int"),
        ("none", "none_certified", "int"), ("none, RRTConnect plan survived", "none_certified_rrt_survived", "int")]),
    ("CPU time per scenario (ms): median / 90th percentile", [
        ("scene + manifolds", "setup_cpu_ms_median", "ms"), ("p90", "setup_cpu_ms_p90", "ms"),
        ("surface", "surface_cpu_ms_median", "ms"), ("p90", "surface_cpu_ms_p90", "ms"),
        ("PK", "pk_cpu_ms_median", "ms"), ("p90", "pk_cpu_ms_p90", "ms"),
        ("lazy", "lazy_cpu_ms_median", "ms"), ("p90", "lazy_cpu_ms_p90", "ms"),
        ("RRTConnect + injection", "rrtconnect_cpu_ms_median", "ms"), ("p90", "rrtconnect_cpu_ms_p90", "ms"),
        ("whole scenario", "scenario_cpu_ms_median", "ms"), ("p90", "scenario_cpu_ms_p90", "ms"),
        ("scene generation (wall)", "generation_ms_mean", "ms")]),
    ("Best protection (with --best-effort: the best plan of the methods run, per scene)", [
        ("partial", "partial_rate", "pct"), ("tolerated joints, partial (mean)", "partial_tolerated_mean", "num"),
        ("free start and goal", "free_scenes", "int"), ("all but at most one, of those", "all_but_one_rate_of_free", "pct"),
        ("… possible by the necessary condition", "all_but_one_possible_of_free", "pct"),
        ("stated coverage of the rest", "stated_coverage_mean", "pct"),
        ("injected coverage of the rest", "injected_coverage_mean", "pct"),
        ("partial plans injected", "partial_injected", "int"), ("survived", "partial_survived", "int"),
        ("unconfirmed", "partial_unconfirmed", "int"), ("failed", "partial_failed", "int"),
        ("best-effort CPU median (ms)", "best_effort_cpu_ms_median", "ms")]),
]


BUDGET_TABLE = REPORT_TABLES[-2][0]
_LABELS = {"surface": "surface", "pk": "Paredis-Khosla", "grid": "grid (for further maps while undecided)",
           "lazy": "lazy recoverability", "rrtconnect": "RRTConnect"}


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
    methods = identity.get("methods", [])
    budgets = ", ".join(f"{_LABELS.get(m, m)} {method_budget(identity, m):g} s" for m in methods)
    lines = [f"# Statistical study: {Path(db).name}", "",
             f"{len(records)} scenarios; seed {identity.get('seed')}; methods {', '.join(methods)}.", "",
             f"**Budgets** (CPU seconds of a worker, per method and scenario): {budgets}; "
             f"{identity.get('injections')} injections per RRTConnect plan, each replan "
             f"{identity.get('injection_time_limit')} s (drawn again with {ESCALATION:g}x when it runs out). A method "
             "stopped by its budget answers budget_exhausted, counted apart from its negative answers (table 'Stopped "
             "by the budget'): where that count is not 0, the method's certified rate is a lower bound limited by the "
             "budget.", "",
             "Rates are fractions of all scenarios of a count, except 'plans surviving injection' (of the RRTConnect "
             "plans found). Times are wall-clock means over the scenarios of a count unless marked max or CPU (wall "
             "times grow on a busy machine; CPU times do not).", ""]
    robot = identity.get("robot")
    if robot:
        task = identity.get("task", "pose")
        lines[0] = f"# Spatial study, {robot}, {task} tasks: {Path(db).name}"
        lines += [f"Robot {robot} at a table with 0-10 random spheres and boxes (docs/design.md §16); the obstacle "
                  "count leaves out the table. A method 'certifies' when its status is certified; RRTConnect plans "
                  "are unprotected and only fault-injected.", "",
                  f"Task kind: {TASK_NOTES[task]}", ""]
    spatial = {title for title, _ in SPATIAL_TABLES}
    for title, cols in REPORT_TABLES + (SPATIAL_TABLES if robot else []):
        if title == BUDGET_TABLE and all(row.get(k) is None for _, k, _ in cols for row in rows.values()):
            continue  # records without statuses
        if title != BUDGET_TABLE and all(row.get(cols[0][1]) is None for row in rows.values()):
            continue  # the table of a method the study did not run (its first column is its own)
        if title in spatial:  # columns of methods not run, and their p90 neighbours, are left out
            keep = [i for i, (_, k, _) in enumerate(cols) if any(row.get(k) is not None for row in rows.values())]
            cols = [cols[i] for i in keep]
        lines += [f"## {title}", "", "| obstacles | n | " + " | ".join(h for h, _, _ in cols) + " |",
                  "|---:|---:|" + "---:|" * len(cols)]
        for c, row in rows.items():
            lines.append(f"| {c} | {row['n']} | " + " | ".join(_cell(row.get(k), f) for _, k, f in cols) + " |")
        lines.append("")
    best = best_protection_row(records)
    if best.get("free_scenes"):
        lines += ["## Tolerance per joint (best effort; scenes with a free start and goal)", "",
                  "| joint | " + " | ".join(str(j) for j in best["joint_rates"]) + " |",
                  "|---|" + "---:|" * len(best["joint_rates"]),
                  "| tolerated | " + " | ".join(_cell(x, "pct") for x in best["joint_rates"].values()) + " |", ""]
    plots = {
        "rates.png": ({"necessary condition": "nc_rate", "failure surface": "surface_rate", "Paredis-Khosla": "pk_rate",
                       "lazy recoverability": "lazy_rate", "grid certified": "grid_rate", "grid infeasible (proof)": "grid_infeasible_rate",
                       "RRTConnect plans surviving injection": "rrtconnect_ft_rate"}, "fraction of scenarios", False),
        "times.png": ({"surface method": "surface_ms_mean", "Paredis-Khosla": "pk_ms_mean",
                       "necessary condition (holds)": "nc_ms_satisfied", "manifold tracing": "trace_ms",
                       "RRTConnect + injection": "rrt_injection_ms_mean"}, "mean time (ms)", True),
        "times_max.png": ({"surface method": "surface_ms_max", "Paredis-Khosla": "pk_ms_max"}, "max time (ms)", True),
        "cpu_times.png": ({"surface method": "surface_cpu_ms_mean", "Paredis-Khosla": "pk_cpu_ms_mean",
                           "grid": "grid_cpu_ms_mean",
                           "RRTConnect + injection": "rrtconnect_cpu_ms_mean", "whole scenario": "scenario_cpu_ms_mean"},
                          "mean CPU time (ms)", True),
    }
    if robot:
        plots["cpu_medians.png"] = ({"scene + manifolds": "setup_cpu_ms_median", "surface method": "surface_cpu_ms_median",
                                     "Paredis-Khosla": "pk_cpu_ms_median", "lazy recoverability": "lazy_cpu_ms_median",
                                     "RRTConnect + injection": "rrtconnect_cpu_ms_median",
                                     "whole scenario": "scenario_cpu_ms_median"}, "median CPU time (ms)", True)
        plots["sole.png"] = ({"only the surface method": "sole_surface", "only Paredis-Khosla": "sole_pk",
                              "only lazy recoverability": "sole_lazy", "no method": "none_certified"},
                             "scenarios", False)
    files = []
    for name, (series, ylabel, log) in plots.items():
        data = {label: [rows[str(c)].get(key) for c in counts] for label, key in series.items()}
        data = {k: v for k, v in data.items() if any(x is not None for x in v)}
        if robot and not data:
            continue  # nothing the study recorded (spatial reports leave the empty figure out)
        if log:
            data = {k: [x if x is None or x > 0 else None for x in v] for k, v in data.items()}
        files.append(str(plot_study_curves(counts, data, out / name, ylabel=ylabel, log=log,
                                           title=f"{robot + ': ' if robot else ''}{len(records)} scenarios",
                                           **({"xlabel": "obstacles above the table (spheres and boxes)"} if robot else {}))))
        lines.append(f"![{name}]({name})")
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return {"markdown": str(md), "plots": files, "summary": summary,
            "tables": [t for t, _ in REPORT_TABLES + (SPATIAL_TABLES if robot else [])], "robot": robot or "planar3r"}


TASK_NOTES = {
    "pose": "pose (the tool-down start and goal poses, yaw included: m = 6, r = 1 on a 7-joint arm).",
    "axis": "axis (the same poses' positions with the tool axis pointing down and the yaw free: m = 5, r = 2 on a "
            "7-joint arm; the failure surface and the fixed-path baseline need r = 1 and are not run).",
    "position": "position (the same poses' positions alone: m = 3, r = 4 on a 7-joint arm; only lazy "
                "recoverability and RRTConnect run).",
}


def _overall(records: list[dict]) -> dict:
    """One row over every scene of a study: certified shares of each certifying method run and
    of any of them, median CPU (ms) of the scene setup, of lazy and of the whole scene, and with
    best effort its columns (`best_protection_row`)."""
    from ft_ompl.study.summary import CERTIFYING

    n = len(records)
    ran = [m for m in CERTIFYING if any(f"{m}_found" in r for r in records)]
    row: dict = {"n": n, "any": sum(any(r.get(f"{m}_found") for m in ran) for r in records) / n if n and ran else None}
    for m in CERTIFYING:
        row[m] = sum(bool(r.get(f"{m}_found")) for r in records) / n if n and m in ran else None
    row["nc"] = (sum(bool(r.get("nc_satisfied")) for r in records) / n) if n and any("nc_satisfied" in r for r in records) else None
    for key, source in (("setup_cpu", "setup_cpu_ms"), ("lazy_cpu", "lazy_cpu_ms"), ("cpu", "cpu_ms")):
        xs = sorted(float(r[source]) for r in records if r.get(source) is not None)
        row[key] = xs[len(xs) // 2] if xs else None
    return row | best_protection_row(records)


def write_reports(dbs: list[str | Path], out_dir: str | Path) -> dict:
    """The report of one database (`write_report`), or of several (one robot each: the spatial
    study writes a database per robot) in `out_dir/<robot>/`, with `out_dir/report.md` putting
    their certified rates per obstacle count side by side. Returns the files written."""
    if len(dbs) == 1:
        return write_report(dbs[0], out_dir)
    out = Path(out_dir)
    parts, names = [], []
    kinds, overall = [], []
    for db in dbs:
        store = StudyStore(db)
        robot = store.identity.get("robot", "planar3r")
        task = store.identity.get("task", "pose")
        overall.append(_overall(store.records()))
        store.close()
        base = robot if task == "pose" else f"{robot}-{task}"
        name = base if base not in names else f"{base}-{Path(db).stem}"
        names.append(name)
        kinds.append((robot, task))
        parts.append(write_report(db, out / name))
    lines = ["# Study reports", "", "Certified rates per obstacle count (fractions of the scenarios of a count) and the "
             "share of RRTConnect plans surviving fault injection; each robot's full report is linked.", ""]
    for name, part in zip(names, parts):
        rows = report_rows(part["summary"])
        cols = [(h, k, f) for h, k, f in SPATIAL_TABLES[0][1] if any(r.get(k) is not None for r in rows.values())]
        lines += [f"## [{name}]({name}/report.md)", "", "| obstacles | n | " + " | ".join(h for h, _, _ in cols) + " |",
                  "|---:|---:|" + "---:|" * len(cols)]
        lines += [f"| {c} | {row['n']} | " + " | ".join(_cell(row.get(k), f) for _, k, f in cols) + " |"
                  for c, row in rows.items()]
        lines += ["", f"![{name}: rates]({name}/rates.png)", ""]
    pct = lambda x: "–" if x is None else f"{100 * x:.1f} %"  # noqa: E731
    if len({t for _, t in kinds}) > 1:  # task kinds side by side, per robot
        ms = lambda x: "–" if x is None else f"{x:.0f}"  # noqa: E731
        lines += ["## Task kinds side by side (every scene of each study)", "",
                  "| robot | task | scenes | NC holds | surface | PK | lazy | any method | setup CPU median (ms) | "
                  "lazy CPU median (ms) | scene CPU median (ms) |", "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for (robot, task), row in sorted(zip(kinds, overall), key=lambda x: (x[0][0], TASK_ORDER.index(x[0][1]))):
            lines.append(f"| {robot} | {task} | {row['n']} | {pct(row['nc'])} | {pct(row['surface'])} | {pct(row['pk'])} | "
                         f"{pct(row['lazy'])} | {pct(row['any'])} | {ms(row['setup_cpu'])} | {ms(row['lazy_cpu'])} | "
                         f"{ms(row['cpu'])} |")
        lines.append("")
    best = [(kind, row) for kind, row in zip(kinds, overall) if row.get("free_scenes")]
    if best:
        lines += ["## Best protection (every scene of each study run with --best-effort)", "",
                  "Shares of the scenes with a free start and goal configuration unless marked; possible: the share where "
                  "the necessary condition per joint leaves all but at most one tolerable from some start, the ceiling "
                  "for any method; coverage: the partial plans' "
                  "stated (sampled) and injected shares of recovered locks of the joints they leave out.", "",
                  "| robot | task | free scenes | certified / partial (of all scenes) | all but at most one (possible) | partial: tolerated "
                  "(mean) | per joint | stated / injected coverage | partial: survived / unconfirmed / failed of "
                  "injected | best-effort CPU median (ms) |",
                  "|---|---|---:|---:|---:|---:|---|---:|---:|---:|"]
        num = lambda x, fmt: "–" if x is None else format(x, fmt)  # noqa: E731
        for (robot, task), row in best:
            joints = ", ".join(f"{j}: {100 * x:.0f}" for j, x in row["joint_rates"].items() if x is not None)
            lines.append(f"| {robot} | {task} | {row['free_scenes']} | {pct(row['any'])} / {pct(row['partial_rate'])} | "
                         f"{pct(row['all_but_one_rate_of_free'])} ({pct(row.get('all_but_one_possible_of_free'))}) | "
                         f"{num(row['partial_tolerated_mean'], '.1f')} | "
                         f"{joints} % | {pct(row['stated_coverage_mean'])} / {pct(row['injected_coverage_mean'])} | "
                         f"{row['partial_survived']} / {row['partial_unconfirmed']} / {row['partial_failed']} of "
                         f"{row['partial_injected']} | "
                         f"{num(row['best_effort_cpu_ms_median'], '.0f')} |")
        lines.append("")
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return {"markdown": str(md), "plots": [p for part in parts for p in part["plots"]],
            "task_kinds": {name: dict(row, robot=r, task=t) for name, (r, t), row in zip(names, kinds, overall)},
            "reports": {name: part["markdown"] for name, part in zip(names, parts)},
            "summary": {"scenarios": sum(part["summary"]["scenarios"] for part in parts),
                        "per_robot": {name: part["summary"] for name, part in zip(names, parts)}}}
