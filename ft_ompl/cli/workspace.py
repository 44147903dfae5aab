"""Failure-tolerant workspace commands (DESIGN.md section 9): `workspace` and `optimize-workspace`."""

from __future__ import annotations

import argparse
import math
from typing import Sequence

import numpy as np

from ft_ompl.cli.common import InputError

__all__ = ["cmd_workspace", "add_workspace", "cmd_optimize_workspace", "add_optimize_workspace"]



def _half_ranges(values: Sequence[str] | None, flag: str, *, allow_none: bool) -> list[float | None] | None:
    """Symmetric half-ranges in degrees from the command line (3 values; 'none' = no limit) to radians."""
    if values is None:
        return None
    if len(values) != 3:
        raise InputError(f"{flag}: give 3 half-ranges in degrees (one per joint), got {len(values)}")
    out: list[float | None] = []
    for k, v in enumerate(values):
        if v.lower() in ("none", "inf", "-"):
            if not allow_none:
                raise InputError(f"{flag}: joint {k + 1}: a number of degrees is needed, got {v!r}")
            out.append(None)
            continue
        try:
            x = float(v)
        except ValueError:
            raise InputError(f"{flag}: joint {k + 1}: not a number: {v!r}") from None
        if not math.isfinite(x) or x < 0 or x > 180 or (allow_none and x == 0):
            bound = "(0, 180]" if allow_none else "[0, 180]"
            raise InputError(f"{flag}: joint {k + 1}: half-range must be in {bound} deg, got {v}")
        out.append(math.radians(x))
    return out


def _workspace_base(args: argparse.Namespace, artificial: list[float | None] | None):
    """The design of --links or --robot (a planar 3R of the catalog: `WorkspaceDesign.from_robot`),
    with --physical-deg and --failure-prone overriding the arm's, and the artificial
    half-ranges (radians; None: as wide as the physical limits allow)."""
    from dataclasses import replace

    from ft_ompl.robots import catalog_robot
    from ft_ompl.workspace import WorkspaceDesign, WorkspaceError

    if (args.links is None) == (args.robot is None):
        raise InputError("give the arm as --links L1 L2 L3 or as --robot NAME (a planar 3R of the catalog)")
    physical = _half_ranges(args.physical_deg, "--physical-deg", allow_none=True)
    prone = None
    if args.failure_prone is not None:
        bad = [j for j in args.failure_prone if not 1 <= j <= 3]
        if bad:
            raise InputError(f"--failure-prone: joint {bad[0]} does not exist (joints are numbered 1 to 3)")
        prone = [j - 1 for j in args.failure_prone]
    artificial = [None] * 3 if artificial is None else artificial
    try:
        if args.robot is not None:
            robot = catalog_robot(args.robot)  # an unknown name is a RobotError: exit 2
            try:
                arm = WorkspaceDesign.from_robot(robot, [None] * 3)
            except WorkspaceError:
                raise InputError(f"--robot: {args.robot} is not a planar 3R arm (the workspace commands need one)") from None
            links, prone = arm.links, arm.failure_prone if prone is None else tuple(prone)
            if physical is None:  # the catalog arm's own physical limits
                _check_inside(artificial, [None if arm.physical_wraps[k] else
                                           float(min(-arm.physical_limits[k, 0], arm.physical_limits[k, 1]))
                                           for k in range(3)])
                return replace(arm.with_artificial(artificial), failure_prone=prone)
        else:
            links = args.links
        if len(links) != 3:
            raise InputError(f"--links: the workspace commands handle planar 3R arms: give 3 link lengths, got {len(links)}")
        for k, length in enumerate(links):
            if not (math.isfinite(length) and length > 0):
                raise InputError(f"--links: link {k + 1} must be a positive length, got {length:g}")
        if physical is not None:
            _check_inside(artificial, physical)
        return WorkspaceDesign.symmetric(links, artificial, physical, prone)
    except WorkspaceError as exc:
        raise InputError(str(exc)) from None


def _check_inside(artificial: Sequence[float | None], physical: Sequence[float | None]) -> None:
    """Artificial half-ranges must fit the physical ones (radians; None: no limit)."""
    for k in range(3):
        a, b = artificial[k], physical[k]
        if a is not None and b is not None and a > b + 1e-12:
            raise InputError(f"--artificial-deg: joint {k + 1}: artificial half-range {math.degrees(a):g} deg "
                             f"exceeds the physical {math.degrees(b):g} deg")


def _area_block(res) -> dict:
    out = {
        "area": res.area,
        "area_error": res.area_error,
        "w0_area": res.w0_area,
        "per_joint_area": [None if not math.isfinite(v) else float(v) for v in res.per_joint_area],
        "elapsed_s": res.elapsed_s,
    }
    if res.method == "grid":
        out.update(rings=len(res.rho_edges) - 1, angle_bins=res.options.angle_bins, cell_size=res.cell_size)
    else:
        out.update(candidates=res.candidates, faces=res.faces, boundary_length=res.boundary_length)
    return out


def cmd_workspace(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.workspace import (BoundaryOptions, GridOptions, WorkspaceError, boundary_workspace,
                                   cross_check, grid_workspace)

    design = _workspace_base(args, _half_ranges(args.artificial_deg, "--artificial-deg", allow_none=False))
    try:
        grid_opts = GridOptions(rings=args.rings, angle_bins=args.angle_bins)
        bnd_opts = BoundaryOptions()
    except WorkspaceError as exc:
        raise InputError(str(exc)) from None
    grid = bnd = check = None
    if args.method == "both":
        check = cross_check(design, grid_opts, bnd_opts)
        grid, bnd = check.grid, check.boundary
    elif args.method == "grid":
        grid = grid_workspace(design, grid_opts)
    else:
        bnd = boundary_workspace(design, bnd_opts)
    main_res = bnd if bnd is not None else grid
    out = {"method": args.method, "design": design.to_json(), **{k: v for k, v in _area_block(main_res).items()
                                                               if k in ("area", "area_error", "w0_area", "per_joint_area")}}
    if grid is not None:
        out["grid"] = _area_block(grid)
    if bnd is not None:
        out["boundary"] = _area_block(bnd)
    if check is not None:
        out["cross_check"] = {
            "area_difference": check.area_difference,
            "relative_difference": check.relative_difference,
            "disagreeing_cells": check.disagreeing_cells,
            "max_disagreement_distance": check.max_disagreement_distance,
            "cell_size": check.cell_size,
            "agrees": check.agrees,
        }
    out["plot"] = None
    if args.plot:
        from ft_ompl.viz.workspace_plot import plot_workspace

        plot_workspace(main_res, args.plot)
        out["plot"] = args.plot
    lines = [f"failure-tolerant workspace ({args.method}): links {', '.join(f'{v:g}' for v in design.links)}; "
             f"F = joints {', '.join(str(j + 1) for j in design.failure_prone) or 'none'}",
             f"  A_WF   {out['area']:.6g}  (± {out['area_error']:.2g})",
             f"  W_0    {out['w0_area']:.6g}"]
    for k, v in enumerate(out["per_joint_area"]):
        if v is not None:
            lines.append(f"  W_{k + 1}    {v:.6g}")
    if grid is not None and bnd is not None:
        lines.append(f"  grid {grid.area:.6g} ± {grid.area_error:.2g}, boundary {bnd.area:.6g}: relative difference "
                     f"{check.relative_difference:.2%}, {'agree' if check.agrees else 'DISAGREE'}")
    if args.plot:
        lines.append(f"  figure: {args.plot}")
    return out, "\n".join(lines)


def _add_workspace_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--links", type=float, nargs="+", metavar="L", help="link lengths (3 values)")
    p.add_argument("--robot", metavar="NAME",
                   help="a planar 3R of the catalog instead of --links (e.g. pa10_planar): its links, physical "
                        "limits and failure-prone joints (--physical-deg and --failure-prone override them)")
    p.add_argument("--physical-deg", nargs="+", metavar="B",
                   help="physical limits as symmetric half-ranges in degrees, one per joint ('none' or 180: no "
                        "limit); omit for no physical limits")
    p.add_argument("--failure-prone", type=int, nargs="*", metavar="I",
                   help="joints that may fail, 1-based (default: all; give none for F empty)")


def add_workspace(p: argparse.ArgumentParser) -> None:
    _add_workspace_common(p)
    p.add_argument("--artificial-deg", nargs="+", required=True, metavar="A",
                   help="artificial limits as symmetric half-ranges in degrees (A_i = [-a_i, a_i]), one per joint")
    p.add_argument("--method", choices=("grid", "boundary", "both"), default="boundary",
                   help="pointwise test on a polar grid, the boundary method, or both cross-checked (default boundary)")
    p.add_argument("--rings", type=int, default=600, help="grid: rings over the reach (default 600)")
    p.add_argument("--angle-bins", type=int, default=2880, help="grid: angle bins (default 2880)")
    p.add_argument("--plot", metavar="FILE", help="write the figure of W_0, W_i and W_F (PNG, PDF, SVG)")


def cmd_optimize_workspace(args: argparse.Namespace) -> tuple[dict, str]:
    from ft_ompl.workspace import OptimizeOptions, WorkspaceError, optimize_workspace

    if args.total_length is not None and not args.design_links:
        raise InputError("--total-length only applies with --design-links")
    if args.total_length is not None and not (math.isfinite(args.total_length) and args.total_length > 0):
        raise InputError(f"--total-length must be positive, got {args.total_length:g}")
    base = _workspace_base(args, None)
    try:
        opts = OptimizeOptions(design_links=args.design_links, total_length=args.total_length,
                               restarts=args.restarts, popsize=args.popsize, maxiter=args.maxiter,
                               polish=args.polish_evals > 0, polish_maxfev=max(1, args.polish_evals),
                               slice_points=args.slice_points)
    except WorkspaceError as exc:
        raise InputError(str(exc)) from None
    best = optimize_workspace(base, opts, rng=np.random.default_rng(args.seed), progress=not args.json)
    art = [float(v) for v in np.degrees(best.design.artificial_half_ranges())]  # 180: no limit
    runs = []
    for r in best.runs:
        d = r.design
        runs.append({"seed": r.seed, "area": r.area, "search_area": r.search_area, "evaluations": r.evaluations,
                     "artificial_deg": [float(v) for v in np.degrees(d.artificial_half_ranges())],
                     "links": list(d.links)})
    out = {
        "area": best.area,
        "artificial_deg": art,
        "links": list(best.design.links),
        "physical_limits_deg": best.design.to_json()["physical_limits_deg"],
        "failure_prone": [j + 1 for j in best.design.failure_prone],
        "grid_area": best.grid_area,
        "grid_error": best.grid_error,
        "runs": runs,
        "spread": best.spread,
        "slices": [{"name": s.name, "unit": "deg" if s.name.startswith("a") else "coordinate",
                    "values": (np.degrees(s.values) if s.name.startswith("a") else s.values).tolist(),
                    "areas": s.areas.tolist()} for s in best.slices],
        "evaluations": best.evaluations,
        "elapsed_s": best.elapsed_s,
        "plot": None,
        "slices_plot": None,
    }
    if args.plot:
        from ft_ompl.viz.workspace_plot import plot_workspace
        from ft_ompl.workspace import boundary_workspace

        plot_workspace(boundary_workspace(best.design), args.plot)
        out["plot"] = args.plot
    if args.slices_plot:
        from ft_ompl.viz.workspace_plot import plot_slices

        plot_slices(best, args.slices_plot)
        out["slices_plot"] = args.slices_plot
    lines = [
        f"best A_WF {best.area:.6g} (grid {best.grid_area:.6g} ± {best.grid_error:.2g}) in {best.elapsed_s:.1f} s, "
        f"{best.evaluations} evaluations",
        "  artificial half-ranges (deg): " + ", ".join(f"{a:.3f}" for a in art),
        "  links: " + ", ".join(f"{v:.5g}" for v in best.design.links),
        "  restarts: " + "; ".join(f"{r['area']:.6g}" for r in runs) + f" (spread {best.spread:.2g})",
    ]
    for key in ("plot", "slices_plot"):
        if out[key]:
            lines.append(f"  figure: {out[key]}")
    return out, "\n".join(lines)


def add_optimize_workspace(p: argparse.ArgumentParser) -> None:
    _add_workspace_common(p)
    p.add_argument("--design-links", action="store_true", help="also choose the link lengths (at a fixed total length)")
    p.add_argument("--total-length", type=float, help="total link length with --design-links (default: sum of --links)")
    p.add_argument("--restarts", type=int, default=2, help="independent global searches (default 2)")
    p.add_argument("--popsize", type=int, default=10, help="differential evolution population factor (default 10)")
    p.add_argument("--maxiter", type=int, default=50, help="differential evolution generations (default 50)")
    p.add_argument("--polish-evals", type=int, default=400,
                   help="Nelder-Mead evaluations to polish each run's best point (default 400; 0: no polish)")
    p.add_argument("--slice-points", type=int, default=37, help="samples per slice through the optimum (default 37)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--plot", metavar="FILE", help="write the figure of the optimal workspace")
    p.add_argument("--slices-plot", metavar="FILE", help="write the slices of A_WF through the optimum")


# Command table: name -> (help, function, argument adder). Adding a command is one row.
