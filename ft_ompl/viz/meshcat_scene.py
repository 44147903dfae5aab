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
meshcat is imported only when a scene is built (`meshcat_base.import_meshcat`: viewers are
optional layers, docs/design.md §17).

Modules: this one builds the scene and its animation; `meshcat_robot` draws and poses the robot;
`meshcat_page` records the commands and writes the page or serves it (its names are re-exported
here); `meshcat_joint_space` draws the joint-space half; `meshcat_camera` frames the camera on the
scene's bounding box; `meshcat_base` holds the palette, lines and small transforms. Every colour
drawn has a legend entry (`SceneInfo.legend`, shown on the page).
"""

from __future__ import annotations

import contextlib
import math
import sys
from pathlib import Path

import numpy as np

from ft_ompl.viz.content import ViewContent, surface_web
from ft_ompl.viz.meshcat_base import (ALTERNATE, AXES, GOAL, GRID, JOINT, LOCKED, MESH, NOMINAL, OBSTACLE,
                                      RECOVERY, ROBOT, START, import_meshcat, pad3, path_length, polyline,
                                      recovery_color, coverage_color, resample, rotation_from_to, segment_frame, segments,
                                      translation, triad)
from ft_ompl.viz.meshcat_robot import (RobotGeometry, capsule, choose_meshes, draw_robot, joint_frames, material_of,
                                       mesh_objects, pose_robot)
from ft_ompl.viz.meshcat_camera import fit_distance, set_camera, view_direction, workspace_box
from ft_ompl.viz.meshcat_joint_space import JointSpace, draw_joint_space
from ft_ompl.viz.meshcat_page import (_PAGE, RecordingWindow, SceneInfo, _viewer_js,  # noqa: F401  (the page's parts)
                                      page_html)
from ft_ompl.viz.meshcat_base import ViewerUnavailable  # noqa: F401

__all__ = ["ViewerUnavailable", "RecordingWindow", "SceneInfo", "build_scene", "scene_html", "write_html", "serve"]

# --- the scene ----------------------------------------------------------------------------------------


def _workspace_scale(reach: float) -> float:
    """Scene units per model unit: metres stay metres; other units are scaled to reach 1."""
    return 1.0 if 0.25 <= reach <= 4.0 else 1.0 / reach


def _nice_step(x: float) -> float:
    """1, 2 or 5 times a power of ten, at most x."""
    e = 10.0 ** math.floor(math.log10(x))
    return max(m * e for m in (1.0, 2.0, 5.0) if m * e <= x)


def _grid_size(reach: float) -> tuple[float, float]:
    """(step, half width) of the workspace grid, model units: a little wider than the reach."""
    step = _nice_step(reach / 3.0)
    return step, math.ceil(1.1 * reach / step) * step


def _grid(g, node, reach: float, z: float, info: SceneInfo) -> None:
    step, half = _grid_size(reach)
    ticks = np.arange(-half, half + 0.5 * step, step)
    lines = [np.array([[t, -half, z], [t, half, z]]) for t in ticks]
    lines += [np.array([[-half, t, z], [half, t, z]]) for t in ticks]
    segments(g, node, lines, GRID, 0.8)
    info.lines.append(f"workspace (left): grid step {step:g} (model units), base at the centre")
    info.legend.append((GRID, f"grid (step {step:g} model units)"))


def _obstacles(g, node, content: ViewContent, rv: float) -> None:
    from ft_ompl.checking.collision import Box, CapsuleObstacle, Sphere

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
            triad(g, m["triad"], 0.15 * reach)
        m.set_transform(T)


def _tips(robot, Q: np.ndarray) -> np.ndarray:
    from ft_ompl.robot.kinematics import chain_points_batch

    return np.array([pad3(p) for p in chain_points_batch(robot, Q)[:, -1]])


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

    # Layout (scene units): the box of everything the workspace draws, the joint-space panel to
    # its right; the scene is shifted so the middle of both is the world origin, which is where
    # meshcat's orbit controls look (meshcat_camera).
    path, fv = content.path, content.failure
    shown = [path, content.start_config, content.goal_config]
    if fv is not None:
        shown += [fv.after, fv.targets[:3] if len(fv.targets) else None]
    shown += [a.configurations for a in content.alternates[:50]]
    grid_z = -1.6 * rv if robot.is_planar else 0.0
    ws_lo, ws_hi = workspace_box(content, shown, radius=1.35 * rv, grid_half=_grid_size(reach)[1], grid_z=grid_z,
                                 slab=3.0 * rv)
    ws_lo, ws_hi = ws_lo * ws_scale, ws_hi * ws_scale
    lo, hi = ws_lo.copy(), ws_hi.copy()
    js = None
    if joint_space:
        start_curves = content.manifold_curves("start")
        goal_curves = content.manifold_curves("goal")
        web = surface_web(content.plan) if content.plan is not None else []
        arrays = [path, content.start_config[None] if content.start_config is not None else None,
                  content.goal_config[None] if content.goal_config is not None else None]
        arrays += [c for c, _ in start_curves + goal_curves] + web
        if content.plan is not None:
            arrays.append(content.plan.surface.samples)
        if fv is not None:
            arrays += [fv.after, fv.targets if len(fv.targets) else None]
        arrays += [a.configurations for a in content.alternates[:50]]
        side = 1.5 * reach * ws_scale  # the panel's longest edge
        js = JointSpace(content, arrays, side, np.zeros(3))
        half = 0.5 * js.scale * (js.hi - js.lo)
        offset = np.array([ws_hi[0] + 0.3 * side + half[0], 0.5 * (ws_lo[1] + ws_hi[1]), ws_lo[2] + half[2]])
        lo, hi = np.minimum(lo, offset - half), np.maximum(hi, offset + half)
    center = 0.5 * (lo + hi)
    if js is not None:
        js.offset = offset - center

    vis["/Background"].set_property("top_color", [0.97, 0.97, 0.98])
    vis["/Background"].set_property("bottom_color", [0.80, 0.83, 0.88])
    # meshcat's own grid and axes sit at the world origin, which is not the robot's base here:
    # hide them and draw a grid in the model's unit under the workspace.
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    ws = vis["workspace"]
    ws.set_transform(translation(-center) @ np.diag([ws_scale] * 3 + [1.0]))

    _grid(g, ws["grid"], reach, grid_z, info)
    _obstacles(g, ws["obstacles"], content, rv)
    _markers(g, ws["markers"], content, rv)
    info.legend += [(OBSTACLE, "obstacles"), (START, "start (task point, configuration, manifolds)"),
                    (GOAL, "goal (task point, configuration, manifolds)")]
    if any(tp.rotation is not None for tp in (content.scenario.start, content.scenario.goal)):
        info.legend += [(c, f"{a} axis of the task orientation triads") for c, a in zip(AXES, "xyz")]

    mesh_kind = choose_meshes(robot, meshes)
    mesh_objs = mesh_objects(robot, mesh_kind) if mesh_kind else None
    info.meshes = mesh_kind
    if mesh_kind:
        info.lines.append(f"URDF {mesh_kind} meshes shown; the capsules (what is collision checked) are translucent")
        info.legend.append((MESH, f"URDF {mesh_kind} meshes"))

    for name, q, color in (("start", content.start_config, START), ("goal", content.goal_config, GOAL)):
        if q is not None:
            node = ws["ghosts"][name]
            draw_robot(g, node, geo, color, 0.28, joints=False)
            pose_robot(node, joint_frames(robot, q[None])[0])

    main = ws["robot"]
    draw_robot(g, main, geo, ROBOT, 0.35 if mesh_objs else 1.0, meshes=mesh_objs)
    info.legend += [(ROBOT, "robot (capsules), animated"), (JOINT, "robot joints; joint-space cursor")]
    rest = content.start_config if content.start_config is not None else np.zeros(robot.n)
    pose_robot(main, joint_frames(robot, rest[None])[0])

    covered = content.covered_joints()
    if path is not None and covered is None:
        polyline(g, ws["traces"]["nominal"], _tips(robot, path), NOMINAL)
        info.legend.append((NOMINAL, "nominal path (tip trace; joint space)"))
    elif path is not None:  # a partial plan: each run of states with the same count of covered joints
        tips, asked = _tips(robot, path), len(content.tolerance.requested)
        low = len(content.tolerance.tolerated())
        cuts = [0, *(np.nonzero(np.diff(covered))[0] + 1), len(path)]
        for k, (a, b) in enumerate(zip(cuts[:-1], cuts[1:])):
            polyline(g, ws["traces"]["nominal"][f"run{k}"], tips[a:min(b + 1, len(path))],
                     coverage_color(covered[a], low, asked))
        for c in sorted(set(covered.tolist()), reverse=True):
            info.legend.append((coverage_color(c, low, asked),
                                f"nominal path: {c} of {asked} failure-prone joints recoverable here"
                                + ("" if c == low else " (sampled replans)")))
    if fv is not None:
        if fv.after is not None:
            polyline(g, ws["traces"]["recovery"], _tips(robot, fv.after), recovery_color(fv.source))
        for i, q in enumerate(fv.targets[:3]):
            node = ws["ghosts"][f"target{i}"]
            draw_robot(g, node, geo, RECOVERY, 0.22, joints=False)
            pose_robot(node, joint_frames(robot, q[None])[0])
        info.legend.append((LOCKED, f"locked joint {fv.joint + 1} (its hyperplane in joint space)"))
        if fv.after is not None:
            info.legend.append((recovery_color(fv.source), f"recovery path ({fv.source})"))
        if len(fv.targets):
            info.legend.append((RECOVERY, "free goal configurations with the joint locked"))
        valid = {True: "valid", False: "INVALID", None: "not checked"}[fv.valid]
        when = (f"t = {fv.time:.3f} s of the trajectory, moving; braking {fv.braking_s:.2f} s at the "
                f"acceleration limits, then" if fv.time is not None else f"t = {fv.t:.3f} of the nominal path;")
        info.lines.append(f"failure: joint {fv.joint + 1} locks at {math.degrees(fv.value):.2f} deg, {when} recovery: "
                          + (f"{len(fv.after)} states from the {fv.source}, {valid}" if fv.after is not None else "none"))
    for k, alt in enumerate(content.alternates[:50]):
        polyline(g, ws["traces"]["alternates"][f"a{k}"], _tips(robot, alt.configurations), ALTERNATE, opacity=0.6)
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
        for c, (a, T, length, radius) in enumerate(geo.links):
            if a == k:
                locked[f"link{c}"].set_transform(T)
                capsule(g, locked[f"link{c}"], length, 1.15 * radius, red)
        locked.set_transform(np.diag([1e-4] * 3 + [1.0]))

    if js is not None:
        draw_joint_space(g, vis["joint_space"], content, js, start_curves, goal_curves, web, info)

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

    # Camera: the whole scene box in view, looking at its centre (the origin).
    w = view_direction(robot.is_planar)
    distance = fit_distance(lo - center, hi - center, np.zeros(3), w)
    set_camera(vis, distance * w)
    info.camera = (distance * w, np.zeros(3), (lo - center, hi - center))
    size = hi - lo
    info.lines.append(f"camera: framed on the scene box {size[0]:.3g} x {size[1]:.3g} x {size[2]:.3g} (scene units), "
                      f"at distance {distance:.3g}")
    for note in content.notes:
        info.lines.append(f"note: {note}")
    return info


def _animate(vis, Animation, content: ViewContent, main, ghost_node, locked, js: JointSpace | None, fps: int,
             info: SceneInfo):
    """Key frames: the robot along the nominal path (with a failure: to the failure point, a
    pause while the locked joint turns red, then the recovery path); a ghost along the whole
    nominal path; the joint-space cursor. Duration follows the joint-space length (~40°/s), or
    with a nominal trajectory (plan --trajectory) its own clock (recoveries timed the same way)."""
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

    clock = content.trajectory  # a nominal trajectory (plan --trajectory): real time, its own clock
    if clock is not None:
        from ft_ompl.runtime.trajectory import parametrize, path_tolerances

        def timed(traj) -> np.ndarray:
            return np.array([traj.at(t)[0] for t in np.arange(0.0, traj.duration, 1.0 / fps)] + [traj.q[-1]])

        nominal_frames = timed(clock)
        res = float(content.scenario.planner.collision_resolution)

        def frames(q: np.ndarray | None) -> np.ndarray:  # noqa: F811 - the timed version
            if q is None or len(q) < 2:
                return np.zeros((0, robot.n))
            if q is path:
                return nominal_frames
            if q is getattr(fv, "before", None):  # the nominal trajectory up to the failure configuration
                if fv.time is not None:  # a lock at speed: up to its time
                    return np.vstack([nominal_frames[: int(math.ceil(fv.time * fps - 1e-9))], fv.configuration[None]])
                k = int(np.argmin(np.abs(nominal_frames - fv.configuration).max(axis=1)))
                return np.vstack([nominal_frames[: k + 1], fv.configuration[None]])
            if q is getattr(fv, "after", None) and fv.trajectory is not None:  # braking, then the recovery
                return timed(fv.trajectory)[1:]
            return timed(parametrize(q, clock.limits, **path_tolerances(res)))

    hold = int(0.5 * fps)
    if fv is None:
        seq = frames(path)
        fail_frame = None
    else:
        first = frames(fv.before)
        if not len(first):
            first = fv.configuration[None]
        fail_frame = len(first)
        # A lock at speed goes on braking at once; otherwise the arm pauses where it locked.
        pause = 0 if fv.trajectory is not None and clock is not None else int(0.8 * fps)
        seq = np.vstack([first, np.repeat(fv.configuration[None], pause, axis=0), frames(fv.after)])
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
    info.lines.append(f"animation: {len(seq)} frames at {fps} fps ({len(seq) / fps:.1f} s, looping"
                      + (", in real time: the trajectory's clock)" if clock is not None else ")"))
    return anim


# --- outputs: the offline page and a live server -------------------------------------------------


def scene_html(content: ViewContent, *, legend: bool = True, **kw) -> tuple[str, SceneInfo]:
    """A self-contained HTML page of the scene (no server, no network) and its legend.
    Keyword arguments are those of `build_scene`."""
    meshcat, _, _ = import_meshcat()
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    info = build_scene(vis, content, **kw)
    return page_html(window, info, legend), info


def write_html(content: ViewContent, out: str | Path, **kw) -> SceneInfo:
    """Write the self-contained page of `scene_html` to `out`."""
    page, info = scene_html(content, **kw)
    Path(out).write_text(page, encoding="utf-8")
    return info


def serve(content: ViewContent, *, zmq_url: str | None = None, **kw):
    """Send the scene to a meshcat server: a new one on localhost (meshcat starts it as a
    subprocess that ends with this process), or the one at `zmq_url`. Returns (visualizer, web
    URL, SceneInfo). meshcat's own messages go to stderr."""
    meshcat, _, _ = import_meshcat()
    with contextlib.redirect_stdout(sys.stderr):
        vis = meshcat.Visualizer(zmq_url=zmq_url)
    vis["workspace"].delete()
    vis["joint_space"].delete()
    info = build_scene(vis, content, **kw)
    return vis, vis.url(), info
