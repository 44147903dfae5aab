"""Figures of the failure-tolerant workspace (matplotlib, drawn off screen with the Agg canvas).

- `plot_workspace`: W_0, W_1 … W_n and W_F overlaid, like the textbook figure, with the true
  boundary pieces of W_F coloured by kind; from a `BoundaryWorkspace` (polygons) or a
  `GridWorkspace` (cell masks).
- `plot_slices`: A_WF along each design variable through an optimum (`WorkspaceOptimum`).

Both return a matplotlib `Figure` and write it to `path` when given (format from the suffix).
Degrees on axes; lengths in the links' unit.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, PathPatch
from matplotlib.path import Path as MplPath

from ft_ompl.workspace import KINDS, BoundaryWorkspace, GridWorkspace, WorkspaceOptimum

__all__ = ["plot_workspace", "plot_slices"]

_JOINT_COLOURS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown")
_KIND_COLOURS = {
    "singular": "black",
    "artificial edge": "tab:red",
    "artificial tangent": "tab:pink",
    "mixed edge": "tab:olive",
    "physical edge": "tab:brown",
    "physical tangent": "tab:cyan",
    "crossing": "tab:green",
}


def _save(fig: Figure, path: str | Path | None) -> Figure:
    FigureCanvasAgg(fig)
    if path is not None:
        fig.savefig(str(path), dpi=150, bbox_inches="tight")
    return fig


def _polygon_path(geom: Any) -> MplPath | None:
    """A matplotlib path (with holes) for a shapely Polygon or MultiPolygon; None if empty."""
    import shapely

    verts: list[np.ndarray] = []
    codes: list[np.ndarray] = []
    for poly in shapely.get_parts(geom):
        if poly.is_empty or poly.geom_type != "Polygon":
            continue
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords)
            if len(xy) < 3:
                continue
            c = np.full(len(xy), MplPath.LINETO, dtype=np.uint8)
            c[0] = MplPath.MOVETO
            c[-1] = MplPath.CLOSEPOLY
            verts.append(xy)
            codes.append(c)
    if not verts:
        return None
    return MplPath(np.concatenate(verts), np.concatenate(codes))


def _draw_region(ax: Any, geom: Any, **kw: Any) -> bool:
    path = _polygon_path(geom)
    if path is None:
        return False
    ax.add_patch(PathPatch(path, **kw))
    return True


def _draw_mask(ax: Any, grid: GridWorkspace, mask: np.ndarray, colour: str, filled: bool, alpha: float) -> None:
    """A cell mask of a polar grid as a filled area or an outline (contour at ½)."""
    step_r = max(1, mask.shape[0] // 300)
    step_t = max(1, mask.shape[1] // 720)
    m = mask[::step_r, ::step_t].astype(float)
    rc = 0.5 * (grid.rho_edges[1:] + grid.rho_edges[:-1])[::step_r]
    tc = 0.5 * (grid.theta_edges[1:] + grid.theta_edges[:-1])[::step_t]
    # Close the seam at ±π so that contours join.
    m = np.concatenate([m, m[:, :1]], axis=1)
    tc = np.append(tc, tc[0] + 2 * math.pi)
    x = rc[:, None] * np.cos(tc)[None, :]
    y = rc[:, None] * np.sin(tc)[None, :]
    if not m.any():
        return
    if filled:
        ax.contourf(x, y, m, levels=[0.5, 1.5], colors=[colour], alpha=alpha)
    else:
        ax.contour(x, y, m, levels=[0.5], colors=[colour], linewidths=1.0)


def plot_workspace(result: BoundaryWorkspace | GridWorkspace, path: str | Path | None = None, *,
                   title: str | None = None) -> Figure:
    """W_0 (grey), each W_i of a failure-prone joint (coloured outline, light fill) and W_F (solid),
    with the true boundary pieces of W_F coloured by kind (boundary method only)."""
    design = result.design
    fig = Figure(figsize=(7.5, 7.0))
    ax = fig.add_subplot(1, 1, 1)
    handles: list[Any] = []
    reach = design.reach
    ax.add_patch(Circle((0, 0), reach, fill=False, ls=":", lw=0.8, color="grey"))
    handles.append(Line2D([], [], ls=":", color="grey", label="reach"))
    if isinstance(result, BoundaryWorkspace):
        if _draw_region(ax, result.w0, facecolor="0.88", edgecolor="0.55", lw=0.8):
            handles.append(Patch(facecolor="0.88", edgecolor="0.55", label="$W_0$ (before a failure)"))
        for i, region in enumerate(result.wi):
            if region is None:
                continue
            col = _JOINT_COLOURS[i]
            if _draw_region(ax, region, facecolor=col, edgecolor="none", alpha=0.10):
                _draw_region(ax, region, facecolor="none", edgecolor=col, lw=1.1)
                handles.append(Patch(facecolor=col, alpha=0.3, edgecolor=col, label=f"$W_{i + 1}$ (joint {i + 1} locked)"))
        if _draw_region(ax, result.wf, facecolor="tab:green", edgecolor="none", alpha=0.55):
            handles.append(Patch(facecolor="tab:green", alpha=0.55, label=f"$W_F$, area {result.area:.4g}"))
        seen = set()
        for piece in sorted(result.pieces, key=lambda p: KINDS.index(p.kind)):
            col = _KIND_COLOURS.get(piece.kind, "k")
            ax.plot(piece.xy[:, 0], piece.xy[:, 1], color=col, lw=2.2, solid_capstyle="butt")
            if piece.kind not in seen:
                seen.add(piece.kind)
                handles.append(Line2D([], [], color=col, lw=2.2, label=f"boundary: {piece.kind}"))
    else:
        _draw_mask(ax, result, result.w0, "0.85", True, 1.0)
        _draw_mask(ax, result, result.w0, "0.55", False, 1.0)
        handles.append(Patch(facecolor="0.85", edgecolor="0.55", label="$W_0$ (before a failure)"))
        for i, mask in enumerate(result.wi):
            if mask is None:
                continue
            col = _JOINT_COLOURS[i]
            _draw_mask(ax, result, mask, col, True, 0.10)
            _draw_mask(ax, result, mask, col, False, 1.0)
            handles.append(Patch(facecolor=col, alpha=0.3, edgecolor=col, label=f"$W_{i + 1}$ (joint {i + 1} locked)"))
        _draw_mask(ax, result, result.wf, "tab:green", True, 0.55)
        handles.append(Patch(facecolor="tab:green", alpha=0.55,
                             label=f"$W_F$, area {result.area:.4g} ± {result.area_error:.2g}"))
    ax.plot([0], [0], "k+", ms=10)
    ax.set_xlim(-1.05 * reach, 1.05 * reach)
    ax.set_ylim(-1.05 * reach, 1.05 * reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    lim = limits_label(design)
    ax.set_title(title or f"links {', '.join(f'{v:.3g}' for v in design.links)}; artificial limits {lim} ({result.method})",
                 fontsize=9)
    ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.85)
    return _save(fig, path)


def limits_label(design: Any) -> str:
    """The artificial limits as ±a° when they are centred on zero, [lo°, hi°] otherwise."""
    if design.is_symmetric:
        return ", ".join(f"±{v:.1f}°" for v in np.degrees(design.artificial_half_ranges()))
    return ", ".join("free" if not np.isfinite(r).all() else f"[{math.degrees(r[0]):.1f}°, {math.degrees(r[1]):.1f}°]"
                     for r in design.artificial_limits)


def plot_slices(optimum: WorkspaceOptimum, path: str | Path | None = None) -> Figure:
    """A_WF along each variable through the optimum, the others held (limits in degrees)."""
    n = len(optimum.slices)
    fig = Figure(figsize=(3.2 * n, 3.0))
    for k, sl in enumerate(optimum.slices):
        ax = fig.add_subplot(1, n, k + 1)
        is_angle = sl.name[0] in "ac"
        scale = 180 / math.pi if is_angle else 1.0
        ax.plot(sl.values * scale, sl.areas, "-", color="tab:blue", lw=1.2)
        ax.axvline(sl.optimum * scale, color="tab:red", lw=0.8, ls="--")
        ax.plot([sl.optimum * scale], [optimum.area], "o", color="tab:red", ms=4)
        # The link coordinates of the optimiser: s1 shares the total between l1 and l2 + l3, s2
        # shares l2 + l3 between l2 and l3 (each link keeps a minimum length).
        links = {"s1": "s1: l1 vs l2 + l3", "s2": "s2: l2 vs l3"}
        what = "half-range" if sl.name[0] == "a" else "centre"
        label = f"{what} of joint {sl.name[1:]} (deg)" if is_angle else links.get(sl.name, sl.name)
        ax.set_xlabel(label, fontsize=8)
        if k == 0:
            ax.set_ylabel("$A_{WF}$")
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(f"A_WF through the optimum (area {optimum.area:.5g}, links "
                 f"{', '.join(f'{v:.4g}' for v in optimum.design.links)})", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)
