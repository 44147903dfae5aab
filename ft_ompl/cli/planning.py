"""Planning commands: `plan` (any method) and `verify` (fault injection on a plan file)."""

from __future__ import annotations

import argparse
import math
import textwrap

import numpy as np

from ft_ompl.cli.common import InputError, add_scenario
from ft_ompl.kernels.helper import WarmUpHelper, start_helper
from ft_ompl.scenario.definition import load_scenario

__all__ = ["cmd_plan", "add_plan", "cmd_verify", "add_verify"]



def cmd_plan(args: argparse.Namespace) -> tuple[dict, str]:
    # First, before the heavy imports: on a cold kernel cache a second process starts compiling
    # part of the kernels while this one imports OMPL and compiles the rest.
    helper = start_helper(args.scenario, method=args.method or "surface", conservative=args.continuum)
    try:
        return _plan(args, helper)
    finally:
        if helper is not None:
            helper.finish(wait=False)  # (already ended, unless planning failed before the warm-up)


def _plan(args: argparse.Namespace, helper: WarmUpHelper | None) -> tuple[dict, str]:
    from ft_ompl.methods.registry import METHODS, method_record
    from ft_ompl.methods.run import default_method, plan
    from ft_ompl.plans.method import resolve
    from ft_ompl.planfile.format import plan_to_json, save_plan

    if args.time_limit is not None and args.time_limit <= 0:
        raise InputError("--time-limit must be > 0")
    sc = load_scenario(args.scenario)
    args.method = args.method or default_method(sc)
    record = method_record(args.method)
    why = record.check_task(sc)
    if why:
        raise InputError(why)
    if args.time_optimal and not args.trajectory:
        raise InputError("--time-optimal goes with --trajectory")
    given = [name for name in ("grid_step_deg", "grid_refine") if getattr(args, name) is not None]
    if any(name not in record.cli_options for name in given):
        flags = " and ".join("--" + n.replace("_", "-") for n in given)
        owners = " or ".join(m.name for m in METHODS.values() if set(given) <= set(m.cli_options))
        raise InputError(f"{flags} {'goes' if len(given) == 1 else 'go'} with --method {owners}")
    if given:
        if args.grid_step_deg is not None and not 0.05 <= args.grid_step_deg <= 30:
            raise InputError("--grid-step-deg must be within [0.05, 30] degrees")
        if args.grid_refine is not None and not 0 <= args.grid_refine <= 3:
            raise InputError("--grid-refine must be 0, 1, 2 or 3 (memory grows 8x per halving)")
        sc = sc.with_planner(grid_step=math.radians(args.grid_step_deg) if args.grid_step_deg is not None
                             else sc.planner.grid_step,
                             grid_refine=sc.planner.grid_refine if args.grid_refine is None else args.grid_refine)
    if args.continuum is not None:
        sc = sc.with_planner(conservative=args.continuum)
    if args.best_effort:
        sc = sc.with_planner(best_effort=True)
    if sc.planner.best_effort:
        from ft_ompl.protection.best_effort import BEST_EFFORT_METHODS, plan_best_effort

        if args.method not in BEST_EFFORT_METHODS:
            raise InputError(f"best effort (--best-effort, [planner] best_effort) goes with --method "
                             f"{' or '.join(BEST_EFFORT_METHODS)}, not {args.method}")
        result = plan_best_effort(sc, args.method, time_limit=args.time_limit, helper=helper)
    else:
        result = plan(sc, args.method, time_limit=args.time_limit, helper=helper)
    optimal_s = None  # the time-optimal duration beside a brake-safe trajectory
    if args.trajectory and result.path is not None:
        from ft_ompl.runtime.brake_safety import brake_safe_trajectory, time_optimal_trajectory
        from ft_ompl.runtime.trajectory import plan_trajectory

        if args.time_optimal:
            result.trajectory, _ = time_optimal_trajectory(result)
        else:
            result.trajectory = brake_safe_trajectory(result)[0]
            optimal_s = plan_trajectory(result).duration
    out = plan_to_json(result, full=True)  # the --json contract (docs/design.md §13): dense paths included
    if args.out:
        try:
            save_plan(result, args.out, full=args.full)
        except OSError as exc:
            raise InputError(f"{args.out}: cannot write the plan file ({exc.strerror or exc})") from None
    lines = [f"{sc.name}: {args.method}: {result.status.value}" + (f" ({result.reason})" if result.reason else "")]
    if result.path is not None:
        lines.append(f"  start configuration (deg): {np.round(np.degrees(result.path[0]), 2).tolist()}")
        lines.append(f"  nominal path: {len(result.path)} states, "
                     f"{math.degrees(float(np.linalg.norm(np.diff(result.path, axis=0), axis=1).sum())):.1f} deg long")
    st = result.stats
    record = method_record(result.method)
    lines += record.describe(result)
    if result.tolerance is not None:
        lines.append(f"  tolerated joints: {', '.join(str(j + 1) for j in result.tolerance.tolerated())} "
                     f"(the certificate's); not tolerated:")
        lines += [f"    {u.reason}; recovered anyway at {100 * u.coverage:.0f}% of {u.checked} states along the path "
                  f"(sampled replans, no guarantee)" for u in result.tolerance.untolerated]
    if result.trajectory is not None:
        from ft_ompl.runtime.brake_safety import BrakeCheck

        traj, lim = result.trajectory, result.trajectory.limits
        compared = "" if optimal_s is None else f"; time-optimal {optimal_s:.3f} s"
        lines.append(f"  trajectory: {traj.duration:.3f} s, {len(traj.t)} samples, {traj.timing.replace('_', '-')} timing "
                     f"(limits from {lim.source}{compared})")
        lines.append("  braking after a lock: " + BrakeCheck.describe_json(traj.brake))
    if result.certificate is not None:
        lines.append("  guarantee: " + result.certificate.guarantee.describe())
    elif sc.planner.conservative and st.get("continuum_last_failure"):
        lines.append(f"  continuum: last failure: {st['continuum_last_failure']}")
    t = dict(result.timings_ms)
    warm, compiling, waited, late = (t.pop(k, None) for k in ("warm_up", "warm_up_compile", "warm_up_helper_wait",
                                                              "compile"))
    lines.append("  time (ms): " + ", ".join(f"{k} {v:.1f}" for k, v in t.items()))
    if warm is not None:  # kept apart: on a cold kernel cache it is mostly numba compiling
        lines.append(f"  kernel warm-up (ms, before the planner's clock): {warm:.1f}, of which compiling "
                     f"{compiling or 0.0:.1f}" + (f" and waiting {waited:.1f} for the helper process compiling the rest"
                                                  if waited else "")
                     + (f"; compiled inside the planning: {late:.1f}" if late else ""))
    if args.out:
        lines.append(f"  plan written to {args.out} ({'full' if args.full else 'compact'} layout)")
    if args.plot:
        if record.figure is not None and result.certificate is not None:
            plot_plan = resolve(record.figure)  # the method's own figure (the grid's: with its FT boxes)
        else:
            from ft_ompl.viz.figures import plot_plan

        plot_plan(result, args.plot)
        lines.append(f"  plot: {args.plot}")
    return out, "\n".join(lines)


def add_plan(p: argparse.ArgumentParser) -> None:
    from ft_ompl.methods.registry import METHODS

    add_scenario(p)
    p.add_argument("--method", choices=list(METHODS), help="planning method (default surface; lazy for a task that "
                   "leaves r >= 2): " + "; ".join(f"{m.name}, {m.summary}" for m in METHODS.values()))
    p.add_argument("--out", metavar="PLAN.json", help="write the plan file (compact: the certificate by its parameters)")
    p.add_argument("--full", action="store_true",
                   help="write the full layout: also the dense surface paths / pk alternate trajectories")
    p.add_argument("--time-limit", type=float, metavar="S", help="planning time limit in seconds (default: the scenario's)")
    p.add_argument("--plot", metavar="FILE.png", help="draw the plan: workspace, joint space and its 2-D projections "
                                                      "(grid: and the map's failure-tolerant boxes)")
    p.add_argument("--best-effort", action="store_true",
                   help="when no plan tolerates every failure-prone joint, plan the largest set of them that can "
                        "be tolerated (status partial, with the others named and their coverage sampled); "
                        "also [planner] best_effort = true")
    p.add_argument("--continuum", action=argparse.BooleanOptionalAction, default=None,
                   help="certify the continuum (default), or with --no-continuum only the samples at the resolution "
                        "(as [planner] conservative = true / false; default: the scenario's)")
    p.add_argument("--grid-step-deg", type=float, metavar="D", help="grid: box side in degrees (default: the "
                                                                     "scenario's grid_step_deg, 1)")
    p.add_argument("--grid-refine", type=int, metavar="N", help="grid: halve the box side up to N times while "
                                                                 "undecided (default: the scenario's grid_refine, 0)")
    p.add_argument("--trajectory", action="store_true",
                   help="add the nominal trajectory (t, q, qd, qdd under the joint velocity/acceleration limits), "
                        "timed so that after any failure-prone lock every joint can brake inside a box the continuum "
                        "bounds show free (brake-safe)")
    p.add_argument("--time-optimal", action="store_true",
                   help="with --trajectory: the time-optimal timing instead (its braking check is reported, "
                        "usually not brake-safe)")


def cmd_verify(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.planfile.format import read_plan_file
    from ft_ompl.verification.verdicts import ESCALATION
    from ft_ompl.verification.verify import verify_plan

    if args.dynamic < 0:
        raise InputError("--dynamic must be at least 0")
    if args.injections < (0 if args.dynamic else 1):
        raise InputError("--injections must be at least 1 (0 is allowed with --dynamic N)")
    if args.time_limit <= 0:
        raise InputError("--time-limit must be > 0")
    try:
        plan_file = read_plan_file(args.plan)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    result = plan_file.result
    report = verify_plan(plan_file, injections=args.injections, seed=args.seed, time_limit=args.time_limit,
                         progress=not args.json, dynamic=args.dynamic)
    out = report.to_json()
    out["layout"] = plan_file.layout
    lines = [f"{args.plan}: {result.method} plan ({plan_file.layout} layout), status {result.status.value}"]
    for x in report.inconsistencies[:5]:
        lines.append(f"  inconsistent: {x.key}: {x.why}")
    lines.append(f"  {report.paths_checked} stored path(s) checked: "
                 + ("all free and within the limits" if not report.path_failures else
                    f"{len(report.path_failures)} collide or leave the limits (first: {report.path_failures[0].key})"))
    if report.certificate_valid is not None:
        lines.append("  certificate regenerated and checked: "
                     + ("valid" if report.certificate_valid else f"INVALID ({report.certificate_why})"))
    if out.get("mesh_contacts") is not None:
        contacts = out["mesh_contacts"]
        lines.append(f"  URDF collision geometry against the obstacles ({out['mesh_paths_checked']} paths): "
                     + ("no contact" if not contacts else
                        f"{len(contacts)} contact(s); first: {contacts[0]['link']} touches obstacle "
                        f"{contacts[0]['obstacle']} on {contacts[0]['path']} (state {contacts[0]['state']})"))
    if "continuum" in out:
        c = out["continuum"]
        lines.append(f"  continuum claim re-checked ({c['checked']['paths']} paths, {c['checked']['surface_intervals']} "
                     f"surface intervals): {'holds' if c['ok'] else 'FAILS: ' + c['reason']}")
    if result.path is None:
        lines.append("  no path to inject failures into")
    elif args.injections:
        lines.append(f"  {out['injections']} injected locks: {out['recovered']} recovered by reduced-space replanning"
                     + (f", {out['certificate_recovered']} along the certificate's own recovery paths"
                        if out["certificate_recovered"] is not None else ""))
        escalated = sum(i.draws > 1 for i in report.injections)
        if escalated:
            lines.append(f"  {escalated} replan(s) ran out of the {args.time_limit:g} s budget and were drawn again "
                         f"with {ESCALATION * args.time_limit:g} s")
        lines.append(f"  failure rate {100 * out['failure_rate']:.1f}%")
        lines.append(f"  {len(out['failures'])} lock(s) failed, {len(out['unconfirmed'])} unconfirmed (not "
                     "replanned, but the certificate's own recovery holds)")
        for f in out["failures"][:5]:
            lines.append(f"    failed: t={f['time']:.3f} joint {f['joint']}: {f['why']}")
        for f in out["unconfirmed"][:5]:
            lines.append(f"    unconfirmed: t={f['time']:.3f} joint {f['joint']}: {f['why']}")
    if report.dynamic is not None:
        lines += _dynamic_lines(out["dynamic"])
    if result.tolerance is not None:
        lines.append(f"  partial plan: the verdict is about joints {', '.join(str(j + 1) for j in result.tolerance.tolerated())}"
                     f" (its certificate's); the others, not tolerated, were injected too (not in the verdict):")
        measured = report.coverage()
        for u in result.tolerance.untolerated:
            count = sum(i.joint == u.joint for i in report.untolerated)
            lines.append(f"    joint {u.joint + 1}: {100 * measured.get(u.joint, 0.0):.0f}% of {count} locks recovered "
                         f"(the plan states {100 * u.coverage:.0f}% of {u.checked} states)")
    lines.append(f"  verdict: {report.verdict}; survived: {'yes' if report.survived else 'no'}")
    return out, "\n".join(lines)


def _dynamic_lines(d: dict) -> list[str]:
    """The lines of `verify --dynamic`'s part of the report (its JSON, `DynamicReport.to_json`)."""
    claim = {None: "no braking claim", True: "claims brake-safe", False: "claims not brake-safe"}[d["claimed_brake_safe"]]
    lines = [f"  trajectory: {d['timing'].replace('_', '-')} timing, {d['duration_s']:.3g} s, "
             + ("from the file" if d["trajectory_from_file"] else "timed here (the file stores none)")
             + f"; {claim}; braking-box check re-run: "
             + ("brake-safe at every sample" if d["rechecked_brake_safe"] else
                f"{100 * d['rechecked_share_unsafe']:.1f}% of moving locks fail it")
             + ("" if d["claim_holds"] else " -- the claim does NOT hold")]
    lines += [f"    {p}" for p in d["trajectory_problems"]]
    if d["locks"]:
        r = d["recoveries"]
        lines.append(f"  {d['locks']} locks at speed (up to {d['max_speed_deg_s']:.0f} deg/s), braking simulated at "
                     f"the acceleration limits and checked {'in the continuum' if d['continuum'] else 'at samples'}: "
                     f"{d['recovered']} recovered ({r['certified']} on the certificate, {r['replanned']} replanned), "
                     f"{d['unconfirmed']} unconfirmed, {d['failed']} failed")
        for x in d["failures"][:5]:
            lines.append(f"    failed: t={x['time_s']:.3f} s joint {x['joint']}: {x['why']}")
        for x in d["unconfirmed_locks"][:5]:
            lines.append(f"    unconfirmed: t={x['time_s']:.3f} s joint {x['joint']}: {x['why']}")
    return lines


def add_verify(p: argparse.ArgumentParser) -> None:
    from ft_ompl.verification.verdicts import ESCALATION, VERDICTS

    p.add_argument("plan", help="plan file written by ft-ompl plan --out")
    p.add_argument("--injections", type=int, default=200, help="number of injected failures (default 200)")
    p.add_argument("--dynamic", type=int, default=0, metavar="N",
                   help="also N locks at speed along the plan's trajectory (the file's, else its brake-safe timing): "
                        "braking simulated at the acceleration limits, then the run-time recovery, each checked "
                        "independently (default 0)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the injection times and of OMPL's replanners (default 0): the same file and seed "
                        "give the same report")
    p.add_argument("--time-limit", type=float, default=0.5,
                   help=f"CPU time for each recovery replanning, s (default 0.5); one that runs out of it is drawn "
                        f"again with {ESCALATION:g}x as much")
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = "verdicts:\n" + "\n".join(textwrap.fill(f"{name}: {meaning}", width=100, initial_indent="  ",
                                                        subsequent_indent="    ")
                                          for name, meaning in VERDICTS.items())
