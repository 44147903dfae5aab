"""`view`: a meshcat scene (live or a self-contained page) or a matplotlib figure of a scenario
or a plan file."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ft_ompl.cli.common import InputError, json_default

__all__ = ["cmd_view", "add_view"]



def _time_and_joint(given, message: str) -> tuple[float, int] | None:
    """(T, joint 0-based) from an option's two values "T J" (J 1-based), or None if not given."""
    if given is None:
        return None
    try:
        t, joint = float(given[0]), float(given[1])
    except ValueError:
        raise InputError(message) from None
    if not (math.isfinite(t) and joint.is_integer()):
        raise InputError(message)
    return t, int(joint) - 1


def cmd_view(args: argparse.Namespace) -> tuple[dict | None, str]:
    from ft_ompl.viz.content import ViewError, load_view
    from ft_ompl.viz.meshcat_scene import ViewerUnavailable

    failure = _time_and_joint(args.failure, "--failure needs a time T in [0, 1] and a joint number J")
    at_speed = _time_and_joint(args.lock_at_speed, "--lock-at-speed needs a time T in seconds and a joint number J")
    if failure is not None and at_speed is not None:
        raise InputError("give --failure or --lock-at-speed, not both")
    joints = None if args.joints is None else [j - 1 for j in args.joints]
    budget = args.replan_budget
    if not (math.isfinite(budget) and budget >= 0):
        raise InputError(f"--replan-budget needs a number of seconds >= 0, got {budget:g}")
    try:
        content = load_view(args.source, failure=failure, show_failure=not args.no_failure, joints=joints,
                            manifolds=args.manifolds, replan_budget=budget if budget > 0 else None,
                            lock_at_speed=at_speed)
    except ViewError as exc:
        raise InputError(str(exc)) from None
    out: dict = {"source": args.source, "title": content.title, "method": content.method, "status": content.status,
                 "failure": None, "notes": list(content.notes)}
    fv = content.failure
    if fv is not None:
        out["failure"] = {"time": fv.t, "joint": fv.joint + 1, "value": fv.value, "recovery": fv.source, "certified": fv.source == "certificate",
                          "recovery_states": 0 if fv.after is None else len(fv.after), "valid": fv.valid}
        if fv.time is not None:
            out["failure"].update({"time_s": fv.time, "braking_s": fv.braking_s,
                                   "recovery_duration_s": None if fv.trajectory is None else fv.trajectory.duration})
    lines = [content.title + (f" ({content.reason})" if content.reason else "")]
    if args.plot:
        from ft_ompl.viz.figures import plot_view

        try:
            plot_view(content, args.plot)
        except OSError as exc:
            raise InputError(f"{args.plot}: cannot write the figure ({exc.strerror or exc})") from None
        out["plot"] = args.plot
        lines.append(f"  figure: {args.plot}")
    try:
        if args.html:
            from ft_ompl.viz.meshcat_scene import write_html

            try:
                info = write_html(content, args.html, meshes=args.meshes)
            except OSError as exc:
                raise InputError(f"{args.html}: cannot write the page ({exc.strerror or exc})") from None
            size = Path(args.html).stat().st_size
            out.update({"html": args.html, "bytes": size, "frames": info.frames, "meshes": info.meshes})
            lines.append(f"  page: {args.html} ({size / 1e6:.1f} MB, self-contained: open it in a browser, works offline)")
            lines += [f"  {x}" for x in info.lines[1:]]
            return out, "\n".join(lines)
        from ft_ompl.viz.meshcat_scene import serve

        vis, url, info = serve(content, meshes=args.meshes)
    except ViewerUnavailable as exc:
        raise InputError(str(exc)) from None
    out.update({"url": url, "frames": info.frames, "meshes": info.meshes})
    lines.append(f"  meshcat server: {url}  (open it in a browser; Ctrl-C to stop)")
    lines += [f"  {x}" for x in info.lines[1:]]
    sys.stdout.write((json.dumps(out, default=json_default) if args.json else "\n".join(lines)) + "\n")
    sys.stdout.flush()
    _wait_for_interrupt()
    return None, ""


def _wait_for_interrupt() -> None:
    """Keep the live meshcat server (a child process) running until Ctrl-C or SIGTERM; either
    way Python exits normally, so meshcat's exit handler stops the server."""
    import signal
    import time

    def stop(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, stop)  # also when started in the background (SIGINT ignored)
    signal.signal(signal.SIGTERM, stop)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass


def add_view(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", metavar="SCENARIO|PLAN.json", help="scenario TOML file or plan file (any method)")
    p.add_argument("--html", metavar="OUT.html", help="write a self-contained page (no server) instead of serving")
    p.add_argument("--failure", nargs=2, metavar=("T", "J"),
                   help="show joint J (1-based) locking at fraction T in [0, 1] of the nominal path "
                        "(default for plans with recovery paths: T 0.5, the failure-prone joint moving most)")
    p.add_argument("--lock-at-speed", nargs=2, metavar=("T", "J"),
                   help="show joint J (1-based) locking at T seconds along the plan's trajectory (plan --trajectory), "
                        "moving: the arm brakes at its acceleration limits, then follows the run-time recovery, "
                        "animated at the trajectory's clock")
    p.add_argument("--no-failure", action="store_true", help="show no failure")
    p.add_argument("--replan-budget", type=float, default=1.0, metavar="S",
                   help="plans without a certificate: replan the recovery of the --failure in the reduced space "
                        "within S seconds, drawn as not certified (default 1; 0: no replanning)")
    p.add_argument("--joints", type=int, nargs=3, metavar="J", help="joints of the joint-space projection (1-based, default 1 2 3)")
    p.add_argument("--manifolds", action=argparse.BooleanOptionalAction, default=None,
                   help="trace the start and goal manifolds (default: for planar 3R arms, whose closed form is fast)")
    p.add_argument("--meshes", choices=["auto", "visual", "collision", "none"], default="auto",
                   help="URDF robots: which meshes to draw besides the capsules (default auto: visual unless > 4 MB)")
    p.add_argument("--plot", metavar="FILE.png", help="also write a matplotlib figure of the same content")
