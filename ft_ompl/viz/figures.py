"""Matplotlib figures (Agg backend, files only): manifold projections, κ maps and plans.

`plot_view` draws a `ft_ompl.viz.content.ViewContent` (a scenario or a plan of any method): the
workspace (obstacles, start and goal, the arm along the nominal path and, with a failure, along
its recovery path with the locked joint marked) beside a 3-joint projection of the joint space
(start and goal manifolds shifted next to θs and the window, the surface as a web of paths, the
box V, the failure hyperplanes through θs), and the three 2-D projections of those joints. The
`draw_*` functions draw one panel into given axes, for reports that compose their own figures.
Angles are plotted in degrees.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["plot_manifolds", "plot_kappa_map", "plot_plan", "plot_view", "draw_workspace", "draw_joint_space",
           "draw_projection", "plot_study_curves"]

# Colours shared with the meshcat scene (ft_ompl.viz.meshcat_scene).
_C = {"start": "#2ca02c", "goal": "#d62728", "obstacle": "0.55", "nominal": "#1f77b4", "recovery": "#ff7f0e",
      "locked": "#ff0000", "window": "#ff9900", "surface": "#9467bd", "blocked": "k", "alternate": "#bcbd22"}
_AXES = ("#d62728", "#2ca02c", "#1f5fbf")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_manifolds(
    manifolds: Sequence,
    free: Sequence[np.ndarray],
    path: str | Path,
    *,
    joints: tuple[int, int, int] = (0, 1, 2),
    title: str = "",
) -> Path:
    """3-joint projection (degrees) of self-motion manifolds; free samples green, blocked red.

    `free[k]` is the (N_k,) bool free flag of manifold k's samples; `joints` are 0-based."""
    plt = _pyplot()
    fig = plt.figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot(projection="3d")
    for k, (m, ok) in enumerate(zip(manifolds, free)):
        pts = np.degrees(m.samples[:, list(joints)])
        ax.plot(*pts.T, color="0.6", lw=0.6)
        ax.scatter(*pts[ok].T, s=3, color="tab:green", label="free" if k == 0 else None)
        ax.scatter(*pts[~ok].T, s=3, color="tab:red", label="blocked" if k == 0 else None)
    ax.set_xlabel(f"q{joints[0] + 1} (deg)")
    ax.set_ylabel(f"q{joints[1] + 1} (deg)")
    ax.set_zlabel(f"q{joints[2] + 1} (deg)")
    ax.set_title(title or f"{len(manifolds)} self-motion manifold(s)")
    if manifolds:
        ax.legend(loc="upper left")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_self_motion_set(samples: np.ndarray, free: np.ndarray, path: str | Path, *, title: str = "",
                         pairs: int = 6) -> Path:
    """The samples of a self-motion set of r >= 2 projected on joint pairs (degrees): (q1, q2),
    (q1, q3), … up to `pairs` panels; free samples green, blocked red."""
    plt = _pyplot()
    n = samples.shape[1]
    chosen = [(i, j) for i in range(n) for j in range(i + 1, n)][:pairs]
    cols = min(3, len(chosen))
    rows = -(-len(chosen) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.3 * rows), squeeze=False)
    pts = np.degrees(samples)
    for ax, (i, j) in zip(axes.ravel(), chosen):
        ax.scatter(pts[free, i], pts[free, j], s=1, color="tab:green", label="free")
        ax.scatter(pts[~free, i], pts[~free, j], s=1, color="tab:red", label="blocked")
        ax.set_xlabel(f"q{i + 1} (deg)")
        ax.set_ylabel(f"q{j + 1} (deg)")
    for ax in axes.ravel()[len(chosen):]:
        ax.set_axis_off()
    axes[0, 0].legend(loc="upper right", markerscale=6, fontsize="small")
    fig.suptitle(title or f"self-motion set, {len(samples)} samples")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_kappa_map(xs: np.ndarray, ys: np.ndarray, kappa_min: np.ndarray, path: str | Path, *, title: str = "") -> Path:
    """Map of κ_min (degrees) over a grid of planar task points; white where unreachable."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 5.2))
    mesh = ax.pcolormesh(xs, ys, np.degrees(kappa_min), shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="κ_min (deg)")
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title or "worst-case global failure tolerance κ_min")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_plan(result, path: str | Path, *, joints: tuple[int, int, int] = (0, 1, 2), snapshots: int = 6,
              failure: tuple[float, int] | None = None) -> Path:
    """A plan at a glance (`plot_view` of the result). `failure` = (t, joint 0-based); by default
    certified plans show the failure of `ft_ompl.viz.content.default_failure`."""
    from ft_ompl.viz.content import view_content

    content = view_content(result.scenario, result, joints=joints, failure=failure)
    return plot_view(content, path, snapshots=snapshots)


def plot_view(content, path: str | Path, *, snapshots: int = 6) -> Path:
    """Workspace and joint space of a `ViewContent` in one figure (PNG, SVG, … by suffix)."""
    plt = _pyplot()
    fig = plt.figure(figsize=(15.0, 9.6))
    grid = fig.add_gridspec(2, 3, height_ratios=[1.25, 1.0])
    planar = content.robot.is_planar
    ax_ws = fig.add_subplot(grid[0, 0]) if planar else fig.add_subplot(grid[0, 0], projection="3d")
    draw_workspace(ax_ws, content, snapshots=snapshots)
    ax_js = fig.add_subplot(grid[0, 1:], projection="3d")
    draw_joint_space(ax_js, content)
    a, b, c = range(3)
    for k, (i, j) in enumerate(((a, b), (a, c), (b, c))):
        draw_projection(fig.add_subplot(grid[1, k]), content, i, j)
    fig.suptitle(_caption(content), fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _caption(content) -> str:
    text = content.title + (f" ({content.reason})" if content.reason else "")
    fv = content.failure
    if fv is not None:
        rec = "no recovery path" if fv.after is None else f"recovery from the {fv.source}" + (
            "" if fv.valid is None else (", valid" if fv.valid else ", INVALID"))
        text += f"\nfailure: joint {fv.joint + 1} locks at {np.degrees(fv.value):.1f}° at t = {fv.t:.2f}; {rec}"
    return text


def _obstacles_2d(ax, obstacles) -> None:
    from matplotlib.patches import Circle, Rectangle

    from ft_ompl.checking.collision import Box, CapsuleObstacle, Sphere

    for o in obstacles:
        if isinstance(o, Sphere):
            ax.add_patch(Circle(o.center[:2], o.radius, color=_C["obstacle"]))
        elif isinstance(o, Box):
            w, h = o.size[:2]
            ax.add_patch(Rectangle((o.center[0] - w / 2, o.center[1] - h / 2), w, h, color=_C["obstacle"],
                                   angle=float(np.degrees(np.arctan2(o.rotation[1][0], o.rotation[0][0]))),
                                   rotation_point="center"))
        elif isinstance(o, CapsuleObstacle):
            ax.plot([o.p0[0], o.p1[0]], [o.p0[1], o.p1[1]], color=_C["obstacle"], lw=2 * o.radius,
                    solid_capstyle="round")


def _obstacles_3d(ax, obstacles) -> None:
    from ft_ompl.checking.collision import Box, CapsuleObstacle, Sphere

    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)])
    for o in obstacles:
        if isinstance(o, Sphere):
            x, y, z = np.asarray(o.center)[:, None, None] + o.radius * sphere
            ax.plot_wireframe(x, y, z, color=_C["obstacle"], lw=0.4)
        elif isinstance(o, Box):
            R, c, h = np.array(o.rotation), np.asarray(o.center), 0.5 * np.asarray(o.size)
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h @ R.T + c
            for a in range(8):
                for i in range(3):
                    b = a ^ (1 << (2 - i))
                    if b > a:
                        ax.plot(*corners[[a, b]].T, color=_C["obstacle"], lw=0.8)
        elif isinstance(o, CapsuleObstacle):
            ax.plot(*np.array([o.p0, o.p1]).T, color=_C["obstacle"], lw=6, solid_capstyle="round")


def _arm(ax, points: np.ndarray, color, *, lw: float = 1.6, alpha: float = 1.0, locked: int | None = None) -> None:
    """Chain points (base, joints 1..n, tip) as a polyline; `locked` (0-based) circled red."""
    ax.plot(*points.T, "-o", color=color, ms=2.5, lw=lw, alpha=alpha)
    if locked is not None:
        ax.plot(*points[locked + 1].T, "o", mfc="none", mec=_C["locked"], ms=9, mew=2)


def draw_workspace(ax, content, *, snapshots: int = 6) -> None:
    """The workspace: obstacles, start and goal, the arm along the nominal path (blues) and, with
    a failure, along the recovery path (oranges; the locked joint circled red). Planar arms in 2-D
    axes, spatial arms in 3-D axes."""
    from ft_ompl.robot.kinematics import chain_points_batch

    plt = _pyplot()
    sc = content.scenario
    robot = sc.robot
    planar = robot.is_planar
    (_obstacles_2d if planar else _obstacles_3d)(ax, sc.obstacles)
    reach = robot.reach
    fv = content.failure

    def chain(q: np.ndarray) -> np.ndarray:
        return chain_points_batch(robot, np.atleast_2d(q))

    def snaps(q: np.ndarray, cmap, label: str, locked: int | None = None) -> None:
        pts = chain(q)
        ax.plot(*pts[:, -1].T, color=cmap(0.75), lw=1, label=label)
        for k, idx in enumerate(np.linspace(0, len(pts) - 1, snapshots).astype(int)):
            _arm(ax, pts[idx], cmap(0.3 + 0.6 * k / max(1, snapshots - 1)), locked=locked)

    if content.path is not None:
        snaps(content.path if fv is None else fv.before, plt.cm.Blues, "tip, nominal path")
        if fv is not None:
            tips = chain(content.path)[:, -1]
            ax.plot(*tips.T, color=_C["nominal"], lw=0.8, ls="--", alpha=0.6)
    else:
        for q, color in ((content.start_config, _C["start"]), (content.goal_config, _C["goal"])):
            if q is not None:
                _arm(ax, chain(q)[0], color, alpha=0.8)
    if fv is not None:
        if fv.after is not None:
            snaps(fv.after, plt.cm.Oranges, f"tip, recovery (joint {fv.joint + 1} locked)", locked=fv.joint)
        else:
            _arm(ax, chain(fv.configuration)[0], _C["locked"], locked=fv.joint)
        for q in fv.targets[:3]:
            _arm(ax, chain(q)[0], _C["recovery"], alpha=0.5)
    for alt in content.alternates[:50]:
        ax.plot(*chain(alt.configurations)[:, -1].T, color=_C["alternate"], lw=0.6, alpha=0.7)
    for name, tp, marker in (("start", sc.start, "s"), ("goal", sc.goal, "*")):
        ax.plot(*tp.position, marker, color=_C[name], ms=12 if marker == "*" else 8, label=name)
        if tp.rotation is not None and not planar:
            for i in range(3):
                ax.quiver(*tp.position, *(0.12 * reach * tp.rotation[:, i]), color=_AXES[i], lw=1)
    if planar:
        from matplotlib.patches import Circle

        ax.add_patch(Circle((0, 0), reach, fill=False, ls=":", color="0.7"))
        ax.set_aspect("equal")
        ax.set_xlim(-1.05 * reach, 1.05 * reach)
        ax.set_ylim(-1.05 * reach, 1.05 * reach)
    else:
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
        ax.set_zlim(-0.3 * reach, reach)
        ax.set_box_aspect((1.0, 1.0, 0.65))
        ax.set_zlabel("z")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title("workspace", fontsize=9)


def _web(content) -> list[np.ndarray]:
    from ft_ompl.viz.content import surface_web

    return [] if content.plan is None else surface_web(content.plan)


def draw_joint_space(ax3, content) -> None:
    """3-joint projection (degrees) of the joint space into 3-D axes."""
    cols = list(content.joints)
    deg = lambda q: np.degrees(np.atleast_2d(q)[:, cols])  # noqa: E731
    for which in ("start", "goal"):
        for k, (pts, free) in enumerate(content.manifold_curves(which)):
            ax3.plot(*deg(pts).T, color=_C[which], lw=0.8, alpha=0.6, label=f"{which} manifold" if k == 0 else None)
            if (~free).any():
                ax3.scatter(*deg(pts[~free]).T, s=2, color=_C["blocked"])
    plan = content.plan
    if plan is not None:
        s = plan.surface
        for k, q in enumerate(_web(content)):
            ax3.plot(*deg(q).T, color=_C["surface"], lw=0.4, alpha=0.6, label="surface" if k == 0 else None)
        ax3.plot(*deg(s.samples).T, color=_C["window"], lw=2.0, label="window")
        ax3.scatter(*deg(s.theta_s).T, color=_C["surface"], s=30, label="θs")
        box = np.degrees(s.box[cols])
        corners = np.array([[box[i, (c >> i) & 1] for i in range(3)] for c in range(8)])
        for a in range(8):
            for i in range(3):
                if not (a >> i) & 1:
                    ax3.plot(*corners[[a, a | 1 << i]].T, color=_C["surface"], lw=0.6, alpha=0.7)
        lim = [ax3.get_xlim(), ax3.get_ylim(), ax3.get_zlim()]
        for i, j in enumerate(cols):
            if j in content.robot.failure_prone:
                _plane3d(ax3, i, float(np.degrees(s.theta_s[j])), lim, _AXES[i])
    elif content.start_config is not None:
        ax3.scatter(*deg(content.start_config).T, color=_C["start"], s=30, label="start configuration")
    if content.goal_config is not None and plan is None:
        ax3.scatter(*deg(content.goal_config).T, color=_C["goal"], s=30, label="goal configuration")
    if content.path is not None:
        ax3.plot(*deg(content.path).T, color=_C["nominal"], lw=1.5, label="nominal path")
    fv = content.failure
    if fv is not None:
        if fv.after is not None:
            ax3.plot(*deg(fv.after).T, color=_C["recovery"], lw=1.5, label=f"recovery (q{fv.joint + 1} locked)")
        if len(fv.targets):
            ax3.scatter(*deg(fv.targets).T, color=_C["recovery"], s=12, label="locked-joint goals")
        ax3.scatter(*deg(fv.configuration).T, color=_C["locked"], s=30, label="failure")
    for alt in content.alternates[:50]:
        ax3.plot(*deg(alt.configurations).T, color=_C["alternate"], lw=0.6, alpha=0.7)
    ax3.set_xlabel(f"q{cols[0] + 1} (deg)")
    ax3.set_ylabel(f"q{cols[1] + 1} (deg)")
    ax3.set_zlabel(f"q{cols[2] + 1} (deg)")
    ax3.legend(loc="upper left", fontsize=7)
    ax3.set_title("joint space" + (": failure hyperplanes through θs, box V" if plan is not None else ""), fontsize=9)


def _plane3d(ax3, axis: int, value: float, lim, color) -> None:
    others = [i for i in range(3) if i != axis]
    a, b = np.meshgrid(np.linspace(*lim[others[0]], 2), np.linspace(*lim[others[1]], 2))
    xyz = [None, None, None]
    xyz[axis], xyz[others[0]], xyz[others[1]] = np.full_like(a, value), a, b
    ax3.plot_surface(*xyz, color=color, alpha=0.12, linewidth=0)


def draw_projection(ax, content, i: int, j: int) -> None:
    """2-D projection (degrees) on the i-th and j-th joints of `content.joints` (0, 1 or 2)."""
    from matplotlib.patches import Rectangle

    cols = [content.joints[i], content.joints[j]]
    deg = lambda q: np.degrees(np.atleast_2d(q)[:, cols])  # noqa: E731
    for which in ("start", "goal"):
        for pts, free in content.manifold_curves(which):
            ax.plot(*deg(pts).T, color=_C[which], lw=0.8, alpha=0.6)
            if (~free).any():
                ax.scatter(*deg(pts[~free]).T, s=1.5, color=_C["blocked"])
    plan = content.plan
    if plan is not None:
        s = plan.surface
        for q in _web(content):
            ax.plot(*deg(q).T, color=_C["surface"], lw=0.4, alpha=0.6)
        ax.plot(*deg(s.samples).T, color=_C["window"], lw=2.0)
        th = deg(s.theta_s)[0]
        ax.plot(*th, "o", color=_C["surface"], ms=5)
        box = np.degrees(s.box[cols])
        ax.add_patch(Rectangle((box[0, 0], box[1, 0]), box[0, 1] - box[0, 0], box[1, 1] - box[1, 0], fill=False,
                               ec=_C["surface"], lw=0.8))
        if cols[0] in content.robot.failure_prone:
            ax.axvline(th[0], color=_AXES[i], lw=0.8, ls="--")
        if cols[1] in content.robot.failure_prone:
            ax.axhline(th[1], color=_AXES[j], lw=0.8, ls="--")
    if content.path is not None:
        ax.plot(*deg(content.path).T, color=_C["nominal"], lw=1.4)
    else:
        for q, name in ((content.start_config, "start"), (content.goal_config, "goal")):
            if q is not None:
                ax.plot(*deg(q)[0], "o", color=_C[name], ms=5)
    fv = content.failure
    if fv is not None:
        if fv.after is not None:
            ax.plot(*deg(fv.after).T, color=_C["recovery"], lw=1.4)
        if len(fv.targets):
            ax.scatter(*deg(fv.targets).T, color=_C["recovery"], s=10)
        ax.plot(*deg(fv.configuration)[0], "o", color=_C["locked"], ms=5)
        if fv.joint in cols:
            (ax.axvline if fv.joint == cols[0] else ax.axhline)(np.degrees(fv.value), color=_C["locked"], lw=0.8)
    for alt in content.alternates[:50]:
        ax.plot(*deg(alt.configurations).T, color=_C["alternate"], lw=0.6, alpha=0.7)
    ax.set_xlabel(f"q{cols[0] + 1} (deg)")
    ax.set_ylabel(f"q{cols[1] + 1} (deg)")
    ax.set_title(f"q{cols[0] + 1}–q{cols[1] + 1}", fontsize=9)


def plot_study_curves(counts: Sequence[int], series: dict[str, Sequence[float | None]], path: str | Path, *,
                      ylabel: str, title: str = "", log: bool = False,
                      xlabel: str = "obstacles (disks of diameter 40)") -> Path:
    """Lines of study aggregates against the obstacle count (None: no value)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, ys in series.items():
        xs = [c for c, y in zip(counts, ys) if y is not None]
        vals = [y for y in ys if y is not None]
        if vals:
            ax.plot(xs, vals, marker="o", ms=3, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
