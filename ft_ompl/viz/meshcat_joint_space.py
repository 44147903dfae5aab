"""The joint-space half of a meshcat scene: three joints of the configurations (radians, drawn
along x, y, z and scaled beside the workspace), with the manifolds, the window, θs, the failure
hyperplanes, the box V, the failure surface's web and the paths (`JointSpace`,
`draw_joint_space`)."""

from __future__ import annotations

import math

import numpy as np

from ft_ompl.viz.content import ViewContent
from ft_ompl.viz.meshcat_base import (ALTERNATE, AXES, BLOCKED, FRAME, GOAL, JOINT, LOCKED, NOMINAL, RECOVERY,
                                      START, SURFACE, WINDOW, polyline, recovery_color, rgb_of, segments,
                                      translation)
from ft_ompl.viz.meshcat_robot import material_of

__all__ = ["JointSpace", "draw_joint_space"]


class JointSpace:
    """Projection of configurations on 3 joints, mapped into the scene beside the workspace."""

    def __init__(self, content: ViewContent, arrays: list[np.ndarray], side: float, offset: np.ndarray) -> None:
        self.cols = list(content.joints)
        pts = np.vstack([a[:, self.cols] for a in arrays if a is not None and len(a)] or [np.zeros((1, 3))])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        # No axis thinner than a third of the widest (or than 20°, for a single point).
        grow = np.maximum(0.0, np.maximum((hi - lo).max() / 3.0, math.radians(20.0)) - (hi - lo))
        lo, hi = lo - 0.5 * grow, hi + 0.5 * grow
        pad = 0.06 * (hi - lo).max()
        self.lo, self.hi = lo - pad, hi + pad
        self.extent = float((self.hi - self.lo).max())
        self.center = 0.5 * (self.lo + self.hi)
        self.scale = side / self.extent  # scene units per radian
        self.offset = offset

    def transform(self) -> np.ndarray:
        T = np.diag([self.scale] * 3 + [1.0])
        T[:3, 3] = self.offset - self.scale * self.center
        return T

    def p(self, Q: np.ndarray) -> np.ndarray:
        return np.atleast_2d(Q)[:, self.cols]


def draw_joint_space(g, node, content: ViewContent, js: JointSpace, start_curves, goal_curves, web, info) -> None:
    node.set_transform(js.transform())
    robot = content.robot
    r = 0.012 * js.extent  # radians (sphere radii, inside the scaled node)
    pt = r * js.scale  # point sizes are in scene units (three.js ignores the node's scale)
    names = [f"q{j + 1}" for j in js.cols]
    info.lines.append(f"joint space (rad, right): x = {names[0]} (red axis), y = {names[1]} (green), z = {names[2]} (blue)")
    lo, hi = js.lo, js.hi
    # Frame: axes from the low corner, and the bounding box.
    axes = []
    colors = []
    for i in range(3):
        e = lo.copy()
        e[i] = hi[i]
        axes += [lo, e]
        colors += [rgb_of(AXES[i])] * 2
    node["frame"]["axes"].set_object(g.LineSegments(
        g.PointsGeometry(np.array(axes, dtype=np.float32).T, color=np.array(colors, dtype=np.float32).T),
        g.LineBasicMaterial(vertexColors=True)))
    _box_edges(g, node["frame"]["box"], lo, hi, FRAME, 0.5)
    info.legend += [(c, f"joint-space {a} axis ({name})") for c, a, name in zip(AXES, "xyz", names)]
    info.legend.append((FRAME, "joint-space bounding box"))

    for k, (pts, free) in enumerate(start_curves):
        polyline(g, node["manifolds"]["start"][f"m{k}"], js.p(pts), START)
        if (~free).any():
            polyline(g, node["manifolds"]["start"][f"m{k}"]["blocked"], js.p(pts[~free]), BLOCKED, points=0.6 * pt)
    for k, (pts, free) in enumerate(goal_curves):
        polyline(g, node["manifolds"]["goal"][f"m{k}"], js.p(pts), GOAL)
        if (~free).any():
            polyline(g, node["manifolds"]["goal"][f"m{k}"]["blocked"], js.p(pts[~free]), BLOCKED, points=0.6 * pt)
    if start_curves or goal_curves:
        info.legend.append((BLOCKED, "manifold samples in collision / out of limits"))

    if content.plan is not None:
        s = content.plan.surface
        segments(g, node["surface"]["web"], [js.p(q) for q in web], SURFACE, opacity=0.55)
        polyline(g, node["surface"]["window"], js.p(s.samples), WINDOW, points=1.6 * pt)
        node["surface"]["theta_s"].set_object(g.Sphere(1.4 * r), material_of(g, SURFACE))
        node["surface"]["theta_s"].set_transform(translation(js.p(s.theta_s)[0]))
        box = s.box[js.cols]
        _box_edges(g, node["surface"]["box"], box[:, 0], box[:, 1], SURFACE, 1.0)
        # Failure hyperplanes q_i = θs_i of the projected failure-prone joints.
        for i, j in enumerate(js.cols):
            if j in robot.failure_prone:
                _plane(g, node["hyperplanes"][f"q{j + 1}"], js, i, float(s.theta_s[j]), AXES[i], 0.09)
        info.legend += [(SURFACE, "failure surface (web of paths), θs, box V"), (WINDOW, "window")]
        prone = [j for j in js.cols if j in robot.failure_prone]
        info.lines.append("failure hyperplanes q_i = θs_i: translucent planes in their axis's colour"
                          + (f" ({', '.join(f'q{j + 1}' for j in prone)})" if prone else " (none projected)"))
    elif content.start_config is not None:
        node["start"].set_object(g.Sphere(1.2 * r), material_of(g, START))
        node["start"].set_transform(translation(js.p(content.start_config)[0]))
    if content.goal_config is not None:
        node["goal"].set_object(g.Sphere(1.2 * r), material_of(g, GOAL))
        node["goal"].set_transform(translation(js.p(content.goal_config)[0]))
    if content.path is not None:
        polyline(g, node["nominal"], js.p(content.path), NOMINAL, points=0.7 * pt)
    fv = content.failure
    if fv is not None:
        if fv.after is not None:
            polyline(g, node["recovery"], js.p(fv.after), recovery_color(fv.source), points=0.7 * pt)
        if len(fv.targets):
            polyline(g, node["targets"], js.p(fv.targets), RECOVERY, points=1.5 * pt)
        node["failure"].set_object(g.Sphere(1.3 * r), material_of(g, LOCKED))
        node["failure"].set_transform(translation(js.p(fv.configuration)[0]))
        if fv.joint in js.cols:
            _plane(g, node["hyperplanes"]["locked"], js, js.cols.index(fv.joint), fv.value, LOCKED, 0.14)
    for k, alt in enumerate(content.alternates[:50]):
        polyline(g, node["alternates"][f"a{k}"], js.p(alt.configurations), ALTERNATE, opacity=0.6)
    node["cursor"].set_object(g.Sphere(1.1 * r), material_of(g, JOINT))
    if content.start_config is not None:
        node["cursor"].set_transform(translation(js.p(content.start_config)[0]))


def _box_edges(g, node, lo: np.ndarray, hi: np.ndarray, color: int, opacity: float) -> None:
    """The 12 edges of the axis-aligned box [lo, hi]."""
    corners = np.array([[hi[i] if (c >> i) & 1 else lo[i] for i in range(3)] for c in range(8)])
    edges = [(a, a | 1 << i) for a in range(8) for i in range(3) if not (a >> i) & 1]
    segments(g, node, [corners[[a, b]] for a, b in edges], color, opacity)


def _plane(g, node, js: JointSpace, axis: int, value: float, color: int, opacity: float) -> None:
    size = js.hi - js.lo
    size[axis] = 0.004 * js.extent
    center = 0.5 * (js.lo + js.hi)
    center[axis] = value
    node.set_object(g.Box(size.tolist()), material_of(g, color, opacity, depthWrite=False))
    node.set_transform(translation(center))
