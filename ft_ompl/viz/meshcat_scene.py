"""Meshcat scenes of a `ViewContent`: the workspace and the joint space, with animations.

The scene has two subtrees, side by side:

- `workspace`: obstacles, the start and goal task points (with orientation triads for pose
  tasks), the robot as capsules (a cylinder plus two spheres per link; planar arms in the z = 0
  plane) and, for URDF robots, its meshes; translucent ghosts at the start and goal
  configurations; the tip traces of the nominal and recovery paths. The robot is animated along
  the nominal path; with a failure it stops at the failure configuration, the locked joint turns
  red (marker, axis and its link), and it follows the recovery path to the goal while a ghost
  continues along the nominal path.
- `joint_space`: three joints (default q1, q2, q3, drawn along x, y, z in radians, scaled to the
  workspace's size): the start and goal self-motion manifolds (shifted modulo 2π next to θs and
  the window), the window, θs, the failure hyperplanes q_i = θs_i (translucent planes), the box V,
  the failure surface as a web of paths, the nominal and recovery paths, and a cursor that moves
  with the animated robot.

`write_html` makes a self-contained page (meshcat's viewer JavaScript embedded, no server, works
offline) from a recording window; `serve` sends the same commands to a live meshcat server.
meshcat is imported only when a scene is built (`meshcat_base.import_meshcat`; STYLE.md: viewers
are optional layers).

Modules: this one builds the scene and its animation; `meshcat_robot` draws and poses the robot;
`meshcat_page` records the commands and writes the page or serves it (its names are re-exported
here); `meshcat_base` holds the palette and small transforms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ft_ompl.viz.content import ViewContent, surface_web
from ft_ompl.viz.meshcat_base import (ALTERNATE, AXES, BLOCKED, GOAL, JOINT, LOCKED, NOMINAL, OBSTACLE, RECOVERY,
                                      ROBOT, START, SURFACE, WINDOW, import_meshcat, pad3, path_length, resample,
                                      rgb_of, rotation_from_to, segment_frame, translation)
from ft_ompl.viz.meshcat_robot import (RobotGeometry, capsule, choose_meshes, draw_robot, joint_frames, material_of,
                                       mesh_objects, pose_robot)
# The page export lives in meshcat_page; its names stay importable from here.
from ft_ompl.viz.meshcat_page import _PAGE, RecordingWindow, _viewer_js, scene_html, serve, write_html  # noqa: F401
from ft_ompl.viz.meshcat_base import ViewerUnavailable  # noqa: F401

__all__ = ["ViewerUnavailable", "RecordingWindow", "SceneInfo", "build_scene", "scene_html", "write_html", "serve"]

# --- the scene ----------------------------------------------------------------------------------------


@dataclass
class SceneInfo:
    """What `build_scene` drew: legend entries (colour, label), text lines, sizes."""

    title: str
    legend: list = field(default_factory=list)
    lines: list = field(default_factory=list)
    frames: int = 0
    fps: int = 30
    workspace_scale: float = 1.0
    meshes: str | None = None


def _workspace_scale(reach: float) -> float:
    """Scene units per model unit: metres stay metres; other units are scaled to reach 1."""
    return 1.0 if 0.25 <= reach <= 4.0 else 1.0 / reach


def _nice_step(x: float) -> float:
    """1, 2 or 5 times a power of ten, at most x."""
    e = 10.0 ** math.floor(math.log10(x))
    return max(m * e for m in (1.0, 2.0, 5.0) if m * e <= x)


def _grid(g, node, reach: float, z: float, info: SceneInfo) -> None:
    step = _nice_step(reach / 3.0)
    half = math.ceil(1.1 * reach / step) * step
    ticks = np.arange(-half, half + 0.5 * step, step)
    lines = [np.array([[t, -half, z], [t, half, z]]) for t in ticks]
    lines += [np.array([[-half, t, z], [half, t, z]]) for t in ticks]
    _segments(g, node, lines, 0xaaaaaa, 0.8)
    info.lines.append(f"workspace (left): grid step {step:g} (model units), base at the centre")


def _obstacles(g, node, content: ViewContent, rv: float) -> None:
    from ft_ompl.collision import Box, CapsuleObstacle, Sphere

    planar = content.robot.is_planar
    mat = material_of(g, OBSTACLE, 0.85 if planar else 0.6)
    slab = 3.0 * rv  # planar obstacles are drawn as prisms this tall, centred on z = 0
    up = np.eye(4)
    up[:3, :3] = rotation_from_to([0, 1.0, 0], [0, 0, 1.0])
    for k, o in enumerate(content.scenario.obstacles):
        n = node[f"o{k}"]
        if isinstance(o, Sphere):
            c = pad3(o.center)
            if planar:
                n.set_object(g.Cylinder(slab, float(o.radius)), mat)
                n.set_transform(translation(c) @ up)
            else:
                n.set_object(g.Sphere(float(o.radius)), mat)
                n.set_transform(translation(c))
        elif isinstance(o, Box):
            size = list(o.size) + ([slab] if len(o.size) == 2 else [])
            T = translation(pad3(o.center))
            T[:3, :3] = np.array(o.rotation, dtype=float)
            n.set_object(g.Box(size), mat)
            n.set_transform(T)
        elif isinstance(o, CapsuleObstacle):
            T, length = segment_frame(pad3(o.p0), pad3(o.p1))
            n.set_transform(T)
            capsule(g, n, length, float(o.radius), mat)


def _markers(g, node, content: ViewContent, rv: float) -> None:
    sc = content.scenario
    reach = content.robot.reach
    for name, tp, color in (("start", sc.start, START), ("goal", sc.goal, GOAL)):
        m = node[name]
        m["ball"].set_object(g.Sphere(2.2 * rv), material_of(g, color, 0.9))
        T = translation(pad3(tp.position))
        if tp.rotation is not None:
            T[:3, :3] = tp.rotation
            m["triad"].set_object(g.triad(0.15 * reach))
        m.set_transform(T)


def _polyline(g, node, pts: np.ndarray, color: int, *, points: float = 0.0, opacity: float = 1.0) -> None:
    pts = np.asarray(pts, dtype=np.float32)
    if len(pts) < 1:
        return
    mat = g.LineBasicMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)
    if len(pts) >= 2:
        node["line"].set_object(g.Line(g.PointsGeometry(pts.T), mat))
    if points > 0:  # meshcat's PointsMaterial always uses vertex colours: give them
        rgb = np.tile(np.array(rgb_of(color), dtype=np.float32)[:, None], (1, len(pts)))
        node["points"].set_object(g.Points(g.PointsGeometry(pts.T, color=rgb), g.PointsMaterial(size=points)))


def _segments(g, node, polylines: list[np.ndarray], color: int, opacity: float = 1.0) -> None:
    pairs = [np.stack([p[:-1], p[1:]], axis=1).reshape(-1, p.shape[1]) for p in polylines if len(p) >= 2]
    if not pairs:
        return
    pts = np.vstack(pairs).astype(np.float32)
    node.set_object(g.LineSegments(g.PointsGeometry(pts.T),
                                   g.LineBasicMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)))


def _tips(robot, Q: np.ndarray) -> np.ndarray:
    from ft_ompl.kinematics import chain_points_batch

    return np.array([pad3(p) for p in chain_points_batch(robot, Q)[:, -1]])


class _JointSpace:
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


def build_scene(vis, content: ViewContent, *, meshes: str = "auto", fps: int = 30, joint_space: bool = True,
                play: bool = True) -> SceneInfo:
    """Draw `content` into the meshcat visualizer `vis` (live or recording) and set its animation.

    `meshes`: "auto", "visual", "collision" or "none" (URDF robots only; capsules are always
    drawn, translucent when meshes are shown). Returns the legend of what was drawn."""
    _, g, Animation = import_meshcat()
    robot = content.robot
    reach = robot.reach
    ws_scale = _workspace_scale(reach)
    geo = RobotGeometry.of(robot)
    rv = geo.radius
    info = SceneInfo(title=content.title, fps=fps, workspace_scale=ws_scale)
    info.lines.append(f"robot {robot.name}: {robot.n} joints, task {robot.task.value}; source {content.source}")
    if content.reason:
        info.lines.append(f"status: {content.status} ({content.reason})")

    # Layout (scene units): the workspace around the robot's base, the joint space to its right.
    # Everything is shifted so the middle of both is the world origin, which is where meshcat's
    # orbit controls look.
    ws_hi = np.full(3, reach * ws_scale)
    ws_lo = -ws_hi
    ws_lo[2] = 0.0 if robot.is_planar else -0.25 * ws_hi[2]
    side = 1.5 * reach * ws_scale
    js_offset = np.array([ws_hi[0] + 0.8 * side, 0.0, 0.5 * side])
    lo, hi = ws_lo.copy(), ws_hi.copy()
    if joint_space:
        lo = np.minimum(lo, js_offset - 0.5 * side)
        hi = np.maximum(hi, js_offset + 0.5 * side)
    center = 0.5 * (lo + hi)

    vis["/Background"].set_property("top_color", [0.97, 0.97, 0.98])
    vis["/Background"].set_property("bottom_color", [0.80, 0.83, 0.88])
    # meshcat's own grid and axes sit at the world origin, which is not the robot's base here:
    # hide them and draw a grid in the model's unit under the workspace.
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    ws = vis["workspace"]
    ws.set_transform(translation(-center) @ np.diag([ws_scale] * 3 + [1.0]))

    _grid(g, ws["grid"], reach, -1.6 * rv if robot.is_planar else 0.0, info)
    _obstacles(g, ws["obstacles"], content, rv)
    _markers(g, ws["markers"], content, rv)
    info.legend += [(OBSTACLE, "obstacles"), (START, "start (task point, configuration)"),
                    (GOAL, "goal (task point, configuration)")]

    mesh_kind = choose_meshes(robot, meshes)
    mesh_objs = mesh_objects(robot, mesh_kind) if mesh_kind else None
    info.meshes = mesh_kind
    if mesh_kind:
        info.lines.append(f"URDF {mesh_kind} meshes shown; the capsules (what is collision checked) are translucent")

    for name, q, color in (("start", content.start_config, START), ("goal", content.goal_config, GOAL)):
        if q is not None:
            node = ws["ghosts"][name]
            draw_robot(g, node, geo, color, 0.28, joints=False)
            pose_robot(node, joint_frames(robot, q[None])[0])

    main = ws["robot"]
    draw_robot(g, main, geo, ROBOT, 0.35 if mesh_objs else 1.0, meshes=mesh_objs)
    info.legend.append((ROBOT, "robot (capsules), animated"))
    rest = content.start_config if content.start_config is not None else np.zeros(robot.n)
    pose_robot(main, joint_frames(robot, rest[None])[0])

    path, fv = content.path, content.failure
    if path is not None:
        _polyline(g, ws["traces"]["nominal"], _tips(robot, path), NOMINAL)
        info.legend.append((NOMINAL, "nominal path (tip trace; joint space)"))
    if fv is not None:
        if fv.after is not None:
            _polyline(g, ws["traces"]["recovery"], _tips(robot, fv.after), RECOVERY)
        for i, q in enumerate(fv.targets[:3]):
            node = ws["ghosts"][f"target{i}"]
            draw_robot(g, node, geo, RECOVERY, 0.22, joints=False)
            pose_robot(node, joint_frames(robot, q[None])[0])
        info.legend.append((LOCKED, f"locked joint {fv.joint + 1}"))
        if fv.after is not None:
            info.legend.append((RECOVERY, f"recovery path ({fv.source})"))
        elif len(fv.targets):
            info.legend.append((RECOVERY, "free goal configurations with the joint locked"))
        valid = {True: "valid", False: "INVALID", None: "not checked"}[fv.valid]
        info.lines.append(f"failure: joint {fv.joint + 1} locks at {math.degrees(fv.value):.2f} deg, "
                          f"t = {fv.t:.3f} of the nominal path; recovery: "
                          + (f"{len(fv.after)} states, {valid}" if fv.after is not None else "none"))
    for k, alt in enumerate(content.alternates[:50]):
        _polyline(g, ws["traces"]["alternates"][f"a{k}"], _tips(robot, alt.configurations), ALTERNATE, opacity=0.6)
    if content.alternates:
        info.legend.append((ALTERNATE, f"alternate trajectories in the file ({len(content.alternates)})"))

    # Locked-joint highlight: hidden (scale ~0) until the failure frame.
    locked = None
    if fv is not None:
        k = fv.joint + 1
        locked = main[f"j{k}"]["locked"]
        red = material_of(g, LOCKED)
        locked["marker"].set_object(g.Sphere(2.2 * rv), red)
        axis = robot.axes[fv.joint]
        rod, _ = segment_frame(-3.5 * rv * axis, 3.5 * rv * axis)
        locked["axis"].set_transform(rod)
        capsule(g, locked["axis"], 7.0 * rv, 0.45 * rv, red)
        for a, T, length, radius in geo.links:
            if a == k:
                locked[f"link{a}"].set_transform(T)
                capsule(g, locked[f"link{a}"], length, 1.15 * radius, red)
        locked.set_transform(np.diag([1e-4] * 3 + [1.0]))

    # Joint space.
    js = None
    if joint_space:
        arrays = [path, content.start_config[None] if content.start_config is not None else None,
                  content.goal_config[None] if content.goal_config is not None else None]
        start_curves = content.manifold_curves("start")
        goal_curves = content.manifold_curves("goal")
        arrays += [c for c, _ in start_curves + goal_curves]
        web = surface_web(content.plan) if content.plan is not None else []
        arrays += web
        if content.plan is not None:
            arrays.append(content.plan.surface.goals)
        if fv is not None:
            arrays += [fv.after, fv.targets if len(fv.targets) else None]
        arrays += [a.configurations for a in content.alternates[:50]]
        js = _JointSpace(content, arrays, side, js_offset - center)
        _draw_joint_space(g, vis["joint_space"], content, js, start_curves, goal_curves, web, info)

    # Animation (with a failure, a ghost goes on along the nominal path).
    ghost = None
    if fv is not None:
        ghost = ws["ghosts"]["nominal"]
        draw_robot(g, ghost, geo, NOMINAL, 0.25, joints=False)
        pose_robot(ghost, joint_frames(robot, content.path[:1])[0])
        info.legend.append((NOMINAL, "ghost: the nominal path without the failure"))
    frames = _animate(vis, Animation, content, main, ghost, locked, js, fps, info)
    if frames is not None:
        vis.set_animation(frames, play=play, repetitions=1_000_000)

    # Camera: from the front, above, far enough to see both subtrees (meshcat's camera is
    # 75° vertical field of view, in a Y-up frame under /Cameras/default/rotated).
    width = float(np.max(hi - lo))
    distance = 0.36 * width / math.tan(math.radians(30.0)) + 0.25 * float((hi - lo)[1])
    direction = np.array([0.0, -0.45, 0.89]) if robot.is_planar else np.array([0.2, -0.9, 0.4])
    eye = distance * direction / np.linalg.norm(direction)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(eye[0]), float(eye[2]), float(-eye[1])])
    for note in content.notes:
        info.lines.append(f"note: {note}")
    return info


def _draw_joint_space(g, node, content: ViewContent, js: _JointSpace, start_curves, goal_curves, web, info) -> None:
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
    _box_edges(g, node["frame"]["box"], lo, hi, 0x999999, 0.5)

    for k, (pts, free) in enumerate(start_curves):
        _polyline(g, node["manifolds"]["start"][f"m{k}"], js.p(pts), START)
        if (~free).any():
            _polyline(g, node["manifolds"]["start"][f"m{k}"]["blocked"], js.p(pts[~free]), BLOCKED, points=0.6 * pt)
    for k, (pts, free) in enumerate(goal_curves):
        _polyline(g, node["manifolds"]["goal"][f"m{k}"], js.p(pts), GOAL)
        if (~free).any():
            _polyline(g, node["manifolds"]["goal"][f"m{k}"]["blocked"], js.p(pts[~free]), BLOCKED, points=0.6 * pt)
    if start_curves or goal_curves:
        info.legend.append((BLOCKED, "manifold samples in collision / out of limits"))

    if content.plan is not None:
        s = content.plan.surface
        _segments(g, node["surface"]["web"], [js.p(q) for q in web], SURFACE, opacity=0.55)
        _polyline(g, node["surface"]["window"], js.p(s.goals), WINDOW, points=1.6 * pt)
        node["surface"]["theta_s"].set_object(g.Sphere(1.4 * r), material_of(g, SURFACE))
        node["surface"]["theta_s"].set_transform(translation(js.p(s.theta_s)[0]))
        box = s.box[js.cols]
        _box_edges(g, node["surface"]["box"], box[:, 0], box[:, 1], SURFACE, 1.0)
        # Failure hyperplanes q_i = θs_i of the projected failure-prone joints.
        for i, j in enumerate(js.cols):
            if j in robot.failure_prone:
                _plane(g, node["hyperplanes"][f"q{j + 1}"], js, i, float(s.theta_s[j]), AXES[i], 0.09)
        info.legend += [(SURFACE, "failure surface (web of paths), θs, box V"), (WINDOW, "window"),
                        (0x888888, "failure hyperplanes q_i = θs_i (axis colours)")]
    elif content.start_config is not None:
        node["start"].set_object(g.Sphere(1.2 * r), material_of(g, START))
        node["start"].set_transform(translation(js.p(content.start_config)[0]))
    if content.goal_config is not None:
        node["goal"].set_object(g.Sphere(1.2 * r), material_of(g, GOAL))
        node["goal"].set_transform(translation(js.p(content.goal_config)[0]))
    if content.path is not None:
        _polyline(g, node["nominal"], js.p(content.path), NOMINAL, points=0.7 * pt)
    fv = content.failure
    if fv is not None:
        if fv.after is not None:
            _polyline(g, node["recovery"], js.p(fv.after), RECOVERY, points=0.7 * pt)
        if len(fv.targets):
            _polyline(g, node["targets"], js.p(fv.targets), RECOVERY, points=1.5 * pt)
        node["failure"].set_object(g.Sphere(1.3 * r), material_of(g, LOCKED))
        node["failure"].set_transform(translation(js.p(fv.configuration)[0]))
        if fv.joint in js.cols:
            _plane(g, node["hyperplanes"]["locked"], js, js.cols.index(fv.joint), fv.value, LOCKED, 0.14)
    for k, alt in enumerate(content.alternates[:50]):
        _polyline(g, node["alternates"][f"a{k}"], js.p(alt.configurations), ALTERNATE, opacity=0.6)
    node["cursor"].set_object(g.Sphere(1.1 * r), material_of(g, JOINT))
    if content.start_config is not None:
        node["cursor"].set_transform(translation(js.p(content.start_config)[0]))


def _box_edges(g, node, lo: np.ndarray, hi: np.ndarray, color: int, opacity: float) -> None:
    """The 12 edges of the axis-aligned box [lo, hi]."""
    corners = np.array([[hi[i] if (c >> i) & 1 else lo[i] for i in range(3)] for c in range(8)])
    edges = [(a, a | 1 << i) for a in range(8) for i in range(3) if not (a >> i) & 1]
    _segments(g, node, [corners[[a, b]] for a, b in edges], color, opacity)


def _plane(g, node, js: _JointSpace, axis: int, value: float, color: int, opacity: float) -> None:
    size = js.hi - js.lo
    size[axis] = 0.004 * js.extent
    center = 0.5 * (js.lo + js.hi)
    center[axis] = value
    node.set_object(g.Box(size.tolist()), material_of(g, color, opacity, depthWrite=False))
    node.set_transform(translation(center))


def _animate(vis, Animation, content: ViewContent, main, ghost_node, locked, js: _JointSpace | None, fps: int,
             info: SceneInfo):
    """Key frames: the robot along the nominal path (with a failure: to the failure point, a
    pause while the locked joint turns red, then the recovery path); a ghost along the whole
    nominal path; the joint-space cursor. Duration follows the joint-space length (~40°/s)."""
    robot = content.robot
    path, fv = content.path, content.failure
    if path is None or len(path) < 2:
        return None
    per_rad = fps / math.radians(40.0)  # frames per radian of joint motion
    total = path_length(path) + (path_length(fv.after) if fv is not None else 0.0)
    per_rad = min(per_rad, 12 * fps / max(total, 1e-9))  # at most ~12 s of motion
    per_rad = max(per_rad, 2 * fps / max(total, 1e-9))  # at least ~2 s

    def frames(q: np.ndarray | None) -> np.ndarray:
        if q is None or len(q) < 2:
            return np.zeros((0, robot.n))
        return resample(q, max(2, int(round(path_length(q) * per_rad)) + 1))

    hold = int(0.5 * fps)
    if fv is None:
        seq = frames(path)
        fail_frame = None
    else:
        first = frames(fv.before)
        if not len(first):
            first = fv.configuration[None]
        fail_frame = len(first)
        seq = np.vstack([first, np.repeat(fv.configuration[None], int(0.8 * fps), axis=0), frames(fv.after)])
    seq = np.vstack([np.repeat(seq[:1], hold, axis=0), seq, np.repeat(seq[-1:], 2 * hold, axis=0)])
    if fail_frame is not None:
        fail_frame += hold
    anim = Animation(default_framerate=fps)
    T = joint_frames(robot, seq)
    for f in range(len(seq)):
        with anim.at_frame(main, f) as fr:
            for k in range(1, robot.n + 1):
                fr[f"j{k}"].set_transform(T[f, k])
    if js is not None:
        cursor = vis["joint_space"]["cursor"]
        P = js.p(seq)
        for f in range(len(seq)):
            with anim.at_frame(cursor, f) as fr:
                fr.set_transform(translation(P[f]))
    if fv is not None:
        ghost = frames(path)
        ghost = np.vstack([np.repeat(ghost[:1], hold, axis=0), ghost])
        ghost = np.vstack([ghost, np.repeat(ghost[-1:], max(0, len(seq) - len(ghost)), axis=0)])[: len(seq)]
        Tg = joint_frames(robot, ghost)
        for f in range(len(seq)):
            with anim.at_frame(ghost_node, f) as fr:
                for k in range(1, robot.n + 1):
                    fr[f"j{k}"].set_transform(Tg[f, k])
        tiny, one = [1e-4] * 3, [1.0] * 3
        for f, s in ((0, tiny), (fail_frame - 1, tiny), (fail_frame, one), (len(seq) - 1, one)):
            with anim.at_frame(locked, max(f, 0)) as fr:
                fr.set_property("scale", "vector3", s)
    info.frames = len(seq)
    info.lines.append(f"animation: {len(seq)} frames at {fps} fps ({len(seq) / fps:.1f} s, looping)")
    return anim
