"""The statistical study's commands: `study` (run or resume) and `report`."""

from __future__ import annotations

import argparse

from ft_ompl.cli.common import InputError

__all__ = ["cmd_study", "add_study", "cmd_report", "add_report", "per_count_table"]


def cmd_study(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.study import StudyMismatch, StudySpec, parse_counts, run_study

    try:
        counts = parse_counts(args.obstacles)
        spec = StudySpec(counts=counts, per_count=args.per, seed=args.seed,
                         methods=tuple(m.strip() for m in args.methods.split(",") if m.strip()),
                         time_limit=args.time_limit, pk_time_limit=args.pk_time_limit, injections=args.injections,
                         injection_time_limit=args.injection_time_limit, grid_time_limit=args.grid_time_limit,
                         lazy_time_limit=args.lazy_time_limit, robot=args.robot, geometry=args.geometry,
                         task=args.task, best_effort=args.best_effort)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if args.workers is not None and args.workers < 0:
        raise InputError("--workers must be >= 0")
    try:
        summary = run_study(spec, args.db, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress)
    except (StudyMismatch, RuntimeError) as exc:
        raise InputError(str(exc)) from None
    lines = [f"study {args.db}: {summary['scenarios']} scenarios ({summary['ran']} run now in {summary['wall_s']:.1f} s"
             + (f", {summary['errors']} failed" if summary["errors"] else "") + ")",
             *per_count_table(summary["per_count"])]
    pct = lambda x: "   –  " if x is None else f"{100 * x:5.1f}%"  # noqa: E731
    if any(row.get("partial_rate") is not None for row in summary["per_count"].values()):
        lines.append("best effort: obstacles  partial  free scenes  all but at most one (of free)  possible (NC)")
        for c, row in summary["per_count"].items():
            lines.append(f"{c:>22}  {pct(row.get('partial_rate'))}  {row.get('free_scenes', 0):>11}  "
                         f"{pct(row.get('all_but_one_rate_of_free'))}                         "
                         f"{pct(row.get('all_but_one_possible_of_free'))}")
    return summary, "\n".join(lines)


# (method, its rate's key, column label, short label), in the order the table shows the methods that ran
_METHOD_COLUMNS = (("surface", "surface_rate", "surface", "surface"), ("pk", "pk_rate", "PK", "PK"),
                   ("grid", "grid_rate", "grid", "grid"), ("lazy", "lazy_rate", "lazy", "lazy"),
                   ("rrtconnect", "rrtconnect_ft_rate", "RRTC-FT", "RRTC"))


def per_count_table(per_count: dict) -> list[str]:
    """The study's rows per obstacle count, with a column group for each method that ran: its
    certified share (RRTConnect: the share of its plans that survived every injection), the grid's
    proofs of infeasibility, the budget stops (not negative answers: the rate is then a lower
    bound), and the CPU medians of the setup and of each method (ms)."""
    ran = [col for col in _METHOD_COLUMNS if any(r.get(col[1]) is not None for r in per_count.values())]
    pct = lambda x: "–" if x is None else f"{100 * x:.1f}%"  # noqa: E731
    ms = lambda x: "–" if x is None else f"{x:.0f}"  # noqa: E731
    head = ["obstacles", "n", "NC"]
    for m, _, label, short in ran:
        head += [label] + (["infeas."] if m == "grid" else []) + [f"{short} stops"]
    head += ["setup CPU ms"] + [f"{short} CPU ms" for *_, short in ran]
    table = [head]
    for count, r in per_count.items():
        cells = [str(count), str(r["n"]), pct(r.get("nc_rate"))]
        for m, rate, _, _ in ran:
            cells.append(pct(r.get(rate)))
            if m == "grid":
                cells.append(pct(r.get("grid_infeasible_rate")))
            stops = r.get(f"{m}_budget_stops")
            cells.append("–" if stops is None else str(stops))
        cells += [ms(r.get("setup_cpu_ms_median"))] + [ms(r.get(f"{m}_cpu_ms_median")) for m, *_ in ran]
        table.append(cells)
    widths = [max(len(row[i]) for row in table) for i in range(len(head))]
    return ["  ".join(cell.rjust(w) for cell, w in zip(row, widths)) for row in table]


def add_study(p: argparse.ArgumentParser) -> None:
    from ft_ompl.study import DEFAULT_STUDY_METHODS, STUDY_METHODS, STUDY_ROBOTS

    p.add_argument("--robot", default="planar3r", choices=STUDY_ROBOTS,
                   help="planar3r (the planar study, default) or a spatial arm at a table (docs/design.md §16; "
                        "use --obstacles 0:10:2)")
    p.add_argument("--geometry", choices=("urdf", "capsules"),
                   help="collision geometry of a URDF arm (panda): urdf (its default: capsules enclosing its meshes) "
                        "or capsules (one thin capsule per chain segment); the scenes are the same")
    p.add_argument("--task", choices=("pose", "axis", "position"), default="pose",
                   help="spatial robots: plan the scenes' tool-down poses as poses (default), as tool axes pointing "
                        "down with the yaw free (r = 2 on a 7-joint arm), or as positions; the same scenes")
    p.add_argument("--best-effort", action="store_true",
                   help="where surface, pk or lazy finds no plan tolerating every failure-prone joint, plan the largest "
                        "set it can tolerate (status partial), and measure its coverage of the others by injection "
                        "(--injections locks per joint)")
    p.add_argument("--obstacles", default="0:20:2", help="obstacle counts, START:STOP:STEP (stop included) or 0,4,8 "
                                                          "(default 0:20:2)")
    p.add_argument("--per", type=int, default=1000, help="scenarios per obstacle count (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    p.add_argument("--db", required=True, metavar="FILE", help="SQLite database; an existing one is resumed")
    p.add_argument("--workers", type=int, help="worker processes (default: CPU count; 0: in this process)")
    p.add_argument("--methods", default=",".join(DEFAULT_STUDY_METHODS),
                   help=f"comma list from {','.join(STUDY_METHODS)} (default {','.join(DEFAULT_STUDY_METHODS)})")
    p.add_argument("--scheduler", metavar="ADDR", help="run on a Dask distributed scheduler (e.g. tcp://host:8786); "
                                                        "start its workers with --nthreads 1")
    p.add_argument("--time-limit", type=float, default=2.0,
                   help="budget of the surface method and of RRTConnect, CPU s (default 2)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it goes to stderr, also with --json)")
    p.add_argument("--pk-time-limit", type=float, default=30.0,
                   help="budget of the Paredis-Khosla baseline, CPU s (default 30; its work is bounded)")
    p.add_argument("--grid-time-limit", type=float, default=10.0,
                   help="budget of the grid method for further maps while undecided, CPU s (default 10)")
    p.add_argument("--lazy-time-limit", type=float, default=2.5,
                   help="budget of lazy recoverability, CPU s (default 2.5)")
    p.add_argument("--injections", type=int, default=20, help="fault injections per RRTConnect plan (default 20)")
    p.add_argument("--injection-time-limit", type=float, default=0.05,
                   help="budget of each injected recovery, CPU s (default 0.05)")


def cmd_report(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.study import StudyMismatch, write_reports

    try:
        out = write_reports(args.db, args.out)
    except FileNotFoundError as exc:
        raise InputError(str(exc)) from None
    except StudyMismatch as exc:
        raise InputError(str(exc)) from None
    text = f"report of {out['summary']['scenarios']} scenarios: {out['markdown']}; plots: {', '.join(out['plots'])}"
    return out, text


def add_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("db", metavar="DB", nargs="+", help="study database written by ft-ompl study; several (one per "
                                                        "robot) get a report each in DIR/<robot>/ and one page beside it")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for report.md and the PNG plots")
