"""Scenario files: TOML in, frozen dataclasses out, validated at the edge.

One scenario a file (docs/design.md §11). Degrees and the file's length unit in files;
radians in the returned objects. Every problem raises `ScenarioError`, whose message names the
file and the key and says what was expected.

Schema (keys not listed are errors, so typos do not pass silently):

    name = "..."                              optional, default: file stem
    description = "..."                       optional
    [robot]
    model = "planar" | "dh" | "urdf" | catalog name ("planar3r", "pa10", "pa10_planar", "iiwa14",
            "panda", "xarm7")
    links = [..]                              planar: link lengths
    a = [..]; d = [..]; alpha_deg = [..]; offset_deg = [..]    dh (metres, degrees)
    urdf = "file.urdf"; tip_frame = ".."; package_dirs = [..]   urdf (paths relative to the file)
    task = "planar" | "position" | "pose"     dh/urdf/catalog spatial arms (default "pose")
    tool_length = 0.3                         pa10 only: d7 in metres
    link_radius = 0                           capsule radius of every link
    physical_limits_deg = [[lo, hi] | [], ..] one row per joint; [] means no limit (wraps)
    failure_prone = [1, 2, 3]                 1-based joint numbers, default: the robot's
    velocity_limits_deg = [..]                deg/s per joint, for trajectories (default: the
    acceleration_limits_deg = [..]            catalog's / URDF's, else 90 deg/s and 180 deg/s²)
    [task]
    start = [x, y(, z)]  or  [task.start] position = [..], orientation_rpy_deg = [r, p, y]
                                               (or quaternion_xyzw / quaternion_wxyz)
    goal  = same forms
    waypoints = [[x, y(, z)], ..]  or  [{position = .., orientation_rpy_deg = ..}, ..]
                                               optional: the Cartesian path of the fixed-path
                                               baseline (method "pk") runs start -> waypoints -> goal
    [[obstacles]]
    type = "sphere" (default; a disk for planar arms) | "box" | "capsule"
    center = [..]; radius = r                 sphere
    center = [..]; size = [..]; rpy_deg = [..] (planar: yaw_deg)   box (full edge lengths)
    p0 = [..]; p1 = [..]; radius = r          capsule
    [planner]
    manifold_step_deg, collision_resolution_deg, ik_seeds, alpha_levels,
    shapes, conservative, time_limit_s, seed, grid_step_deg, grid_refine, best_effort
                                              (see `ft_ompl.scenario.settings.PlannerSettings`)
"""

from __future__ import annotations

import copy
import logging
import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ft_ompl.checking.collision import Box, CapsuleObstacle, Obstacle, Sphere
from ft_ompl.robot.kinematics import TaskPoint
from ft_ompl.robot.model import Robot, TaskKind
from ft_ompl.scenario.reader import DEG, FileReader, ScenarioError, kind_name
from ft_ompl.scenario.robot_section import parse_motion_limits, parse_robot
from ft_ompl.scenario.settings import RETIRED_FILE_KEYS, PlannerSettings

log = logging.getLogger(__name__)

__all__ = ["Scenario", "ScenarioError", "load_scenario", "scenario_from_dict", "scenario_to_dict", "random_planar_scenario"]

@dataclass(frozen=True, kw_only=True, eq=False)
class Scenario:
    """A planning problem: robot, start and goal task points, obstacles, planner settings.

    `source` is the scenario as a plain dict (file data, with paths made absolute), so a plan
    file can carry its scenario and be checked without the original file."""

    name: str
    robot: Robot
    start: TaskPoint
    goal: TaskPoint
    obstacles: tuple[Obstacle, ...]
    planner: PlannerSettings
    source: dict
    origin: str = "<scenario>"
    waypoints: tuple[TaskPoint, ...] = ()  # the fixed-path baseline's Cartesian path goes through them
    velocity_limits: np.ndarray | None = None  # rad/s per joint (robot.velocity_limits_deg), for trajectories
    acceleration_limits: np.ndarray | None = None  # rad/s² per joint (robot.acceleration_limits_deg)

    def with_planner(self, **changes: Any) -> Scenario:
        """The same scenario with some planner settings changed (field names of
        `PlannerSettings`, radians); `source` carries them too, so plan files record them."""
        planner = replace(self.planner, **changes)
        field_to_key = {name: key for key, name in PlannerSettings.file_keys().items()}
        stored = planner.to_json()
        source = copy.deepcopy(self.source)
        source["planner"] = dict(source.get("planner", {}))
        source["planner"].update({field_to_key[f]: stored[field_to_key[f]] for f in changes})
        return replace(self, planner=planner, source=source)

    def with_failure_prone(self, joints) -> Scenario:
        """The same scenario with the robot's failure-prone joints (0-based) replaced; `source`
        carries them too (1-based, `robot.failure_prone`), so plan files record them."""
        robot = self.robot.with_options(failure_prone=list(joints))
        source = copy.deepcopy(self.source)
        source["robot"] = dict(source.get("robot", {}))
        source["robot"]["failure_prone"] = [j + 1 for j in robot.failure_prone]
        return replace(self, robot=robot, source=source)


# --- task ---------------------------------------------------------------------------------------


def _rotation(rd: FileReader, t: dict, key: str) -> np.ndarray | None:
    given = [k for k in ("orientation_rpy_deg", "quaternion_xyzw", "quaternion_wxyz") if k in t]
    if len(given) > 1:
        raise rd.fail(f"{key}.{given[1]}", f"give one orientation, not both {given[0]} and {given[1]}")
    if not given:
        return None
    k = given[0]
    if k == "orientation_rpy_deg":
        rpy = np.array(rd.vector(t[k], f"{key}.{k}", length=3)) * DEG
        return pin.rpy.rpyToMatrix(*rpy)
    quat = rd.vector(t[k], f"{key}.{k}", length=4)
    x, y, z, w = quat if k == "quaternion_xyzw" else quat[1:] + quat[:1]
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm < 1e-9:
        raise rd.fail(f"{key}.{k}", "quaternion has zero length")
    return pin.Quaternion(w / norm, x / norm, y / norm, z / norm).toRotationMatrix()


def _parse_point(rd: FileReader, task: dict, which: str, robot: Robot) -> TaskPoint:
    key = f"task.{which}"
    if which not in task:
        raise rd.fail(key, "missing key (the task point)")
    value = task[which]
    dim = 2 if robot.is_planar else 3
    axis = None
    if isinstance(value, dict):
        rd.check_keys(value, key, {"position", "orientation_rpy_deg", "quaternion_xyzw", "quaternion_wxyz", "axis"})
        if "position" not in value:
            raise rd.fail(f"{key}.position", "missing key")
        position = rd.vector(value["position"], f"{key}.position", length=dim)
        rotation = _rotation(rd, value, key)
        pos_key = f"{key}.position"
        if "axis" in value:
            if robot.task is not TaskKind.AXIS:
                raise rd.fail(f"{key}.axis", f"the robot's task is {robot.task.value}; a tool axis direction is part of "
                                             "an axis task only ([robot] task = \"axis\")")
            if rotation is not None:
                raise rd.fail(f"{key}.axis", "give the tool axis direction or an orientation, not both")
            axis = np.array(rd.vector(value["axis"], f"{key}.axis", length=3))
            if not np.linalg.norm(axis) > 1e-9:
                raise rd.fail(f"{key}.axis", "the direction [x, y, z] must not be zero")
    else:
        position = rd.vector(value, key, length=dim)
        rotation = None
        pos_key = key
    if robot.task is TaskKind.AXIS:
        if axis is None and rotation is None:
            raise rd.fail(key, "an axis task needs the tool axis direction (axis = [x, y, z], or an orientation whose "
                               "tool axis is used)")
        if axis is None:  # an orientation: its tool axis is the target, its roll is dropped
            axis = rotation @ np.asarray(robot.tool_axis)
        _check_reach(rd, robot, np.array(position), pos_key)
        return TaskPoint(position=position, axis=axis)
    if robot.task is TaskKind.POSE and rotation is None:
        raise rd.fail(key, "a pose task needs an orientation (orientation_rpy_deg, quaternion_xyzw or quaternion_wxyz)")
    if robot.task is not TaskKind.POSE and rotation is not None:
        raise rd.fail(key, f"the robot's task is {robot.task.value}; an orientation is not part of it")
    _check_reach(rd, robot, np.array(position), pos_key)
    return TaskPoint(position=position, rotation=rotation)


def _check_reach(rd: FileReader, robot: Robot, position: np.ndarray, key: str) -> None:
    """Reject points no configuration can reach: beyond the arm's total length from joint 1,
    and (planar arms without limits) inside the annulus' hole."""
    origin = robot.chain_points_at(np.zeros(robot.n))[1][: len(position)]
    dist = float(np.linalg.norm(position - origin))
    reach = robot.reach
    slack = 1e-9 * reach
    if dist > reach + slack:
        raise rd.fail(key, f"outside the reachable workspace: {dist:g} from the base, the arm reaches {reach:g}")
    if robot.is_planar and robot.link_lengths and not np.isfinite(robot.limits).any():
        inner = max(0.0, 2 * max(robot.link_lengths) - sum(robot.link_lengths))
        if dist < inner - slack:
            raise rd.fail(key, f"inside the unreachable hole of the workspace: {dist:g} from the base, "
                               f"the arm cannot come closer than {inner:g}")


# --- obstacles ----------------------------------------------------------------------------------


def _parse_obstacles(rd: FileReader, data: dict, robot: Robot) -> tuple[Obstacle, ...]:
    value = data.get("obstacles", [])
    if not isinstance(value, list):
        raise rd.fail("obstacles", "expected an array of tables ([[obstacles]])")
    dim = robot.workspace_dim
    out: list[Obstacle] = []
    for i, o in enumerate(value):
        key = f"obstacles[{i}]"
        if not isinstance(o, dict):
            raise rd.fail(key, f"expected a table, got {kind_name(o)}")
        kind = rd.string(o.get("type", "sphere"), f"{key}.type")
        if kind == "sphere":
            rd.check_keys(o, key, {"type", "center", "radius"})
            for k in ("center", "radius"):
                if k not in o:
                    raise rd.fail(f"{key}.{k}", "missing key")
            out.append(Sphere(center=tuple(rd.vector(o["center"], f"{key}.center", length=dim)),
                              radius=rd.number(o["radius"], f"{key}.radius", positive=True)))
        elif kind == "box":
            angle_key = "yaw_deg" if robot.is_planar else "rpy_deg"
            rd.check_keys(o, key, {"type", "center", "size", angle_key})
            for k in ("center", "size"):
                if k not in o:
                    raise rd.fail(f"{key}.{k}", "missing key")
            if robot.is_planar:
                yaw = rd.number(o.get(angle_key, 0.0), f"{key}.{angle_key}") * DEG
                rot = pin.rpy.rpyToMatrix(0.0, 0.0, yaw)
            else:
                rot = pin.rpy.rpyToMatrix(*(np.array(rd.vector(o.get(angle_key, [0, 0, 0]), f"{key}.{angle_key}", length=3)) * DEG))
            out.append(Box(center=tuple(rd.vector(o["center"], f"{key}.center", length=dim)),
                           size=tuple(rd.vector(o["size"], f"{key}.size", length=dim, positive=True)),
                           rotation=tuple(tuple(float(x) for x in row) for row in rot)))
        elif kind == "capsule":
            rd.check_keys(o, key, {"type", "p0", "p1", "radius"})
            for k in ("p0", "p1", "radius"):
                if k not in o:
                    raise rd.fail(f"{key}.{k}", "missing key")
            out.append(CapsuleObstacle(p0=tuple(rd.vector(o["p0"], f"{key}.p0", length=dim)),
                                       p1=tuple(rd.vector(o["p1"], f"{key}.p1", length=dim)),
                                       radius=rd.number(o["radius"], f"{key}.radius", positive=True)))
        else:
            raise rd.fail(f"{key}.type", f"expected sphere, box or capsule, got {kind!r}")
    return tuple(out)


# --- planner settings -----------------------------------------------------------------------------


def _parse_planner(rd: FileReader, data: dict) -> PlannerSettings:
    p = rd.table(data, "planner", required=False)
    keys = PlannerSettings.file_keys()
    rd.check_keys(p, "planner", set(keys) | set(RETIRED_FILE_KEYS))
    kw: dict[str, Any] = {}
    for file_key, value in p.items():
        if file_key in RETIRED_FILE_KEYS:
            log.warning("%s: planner.%s is ignored: %s", rd.origin, file_key, RETIRED_FILE_KEYS[file_key])
            continue
        key = f"planner.{file_key}"
        name = keys[file_key]
        if file_key.endswith("_deg"):
            deg = rd.number(value, key, positive=True)
            if deg > 30:
                raise rd.fail(key, f"expected at most 30 degrees, got {deg:g}")
            kw[name] = deg * DEG
        elif name in ("ik_seeds", "alpha_levels", "seed"):
            kw[name] = rd.integer(value, key, minimum=1 if name == "ik_seeds" else 0)
        elif name == "grid_refine":
            kw[name] = rd.integer(value, key, minimum=0)
            if kw[name] > 3:
                raise rd.fail(key, f"expected at most 3 (memory grows 8x per halving), got {kw[name]}")
        elif name == "time_limit":
            kw[name] = rd.number(value, key, positive=True)
        elif name in ("conservative", "best_effort"):
            if not isinstance(value, bool):
                raise rd.fail(key, f"expected true or false, got {kind_name(value)}")
            kw[name] = value
        elif name == "shapes":
            allowed = {"quadratic", "cubic"}
            if not isinstance(value, list) or not all(isinstance(s, str) and s in allowed for s in value):
                raise rd.fail(key, "expected an array of shape names from: cubic, quadratic")
            kw[name] = tuple(value)
    return PlannerSettings(**kw)


# --- entry points ---------------------------------------------------------------------------------


def scenario_from_dict(data: dict, *, origin: str = "<scenario>", base_dir: Path | None = None) -> Scenario:
    """Validate scenario data (as read from TOML) and build the `Scenario`."""
    rd = FileReader(origin)
    if not isinstance(data, dict):
        raise rd.fail("", "expected a table at the top level")
    data = copy.deepcopy(data)
    rd.check_keys(data, "", {"name", "description", "robot", "task", "obstacles", "planner"})
    robot = parse_robot(rd, data, base_dir)
    velocity_limits, acceleration_limits = parse_motion_limits(rd, data, robot)
    task = rd.table(data, "task")
    rd.check_keys(task, "task", {"start", "goal", "waypoints"})
    start = _parse_point(rd, task, "start", robot)
    goal = _parse_point(rd, task, "goal", robot)
    via = task.get("waypoints", [])
    if not isinstance(via, list):
        raise rd.fail("task.waypoints", f"expected an array of task points, got {kind_name(via)}")
    waypoints = tuple(_parse_point(rd, {f"waypoints[{k}]": w}, f"waypoints[{k}]", robot) for k, w in enumerate(via))
    obstacles = _parse_obstacles(rd, data, robot)
    planner = _parse_planner(rd, data)
    name = rd.string(data["name"], "name") if "name" in data else Path(origin).stem
    return Scenario(name=name, robot=robot, start=start, goal=goal, obstacles=obstacles,
                    planner=planner, source=data, origin=origin, waypoints=waypoints,
                    velocity_limits=velocity_limits, acceleration_limits=acceleration_limits)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    path = Path(path)
    origin = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(origin, "", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(origin, "", f"cannot read the file ({exc.__class__.__name__}: {exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(origin, "", f"not valid TOML ({exc})") from None
    return scenario_from_dict(data, origin=origin, base_dir=path.parent)


def scenario_to_dict(scenario: Scenario) -> dict:
    """The scenario's data, as read (urdf paths absolute); `scenario_from_dict` inverts it."""
    return copy.deepcopy(scenario.source)


def random_planar_scenario(rng: np.random.Generator, obstacle_count: int, *, links: tuple[float, ...] = (100.0, 100.0, 100.0),
                           obstacle_radius: float = 20.0, planner: dict | None = None, name: str = "random") -> Scenario:
    """A scenario of the statistical study (docs/design.md §10): a planar arm with unit-less
    links, `obstacle_count` disks uniform over the reachable disk, the start on the x-axis
    between 1/3 and 2/3 of the reach from the base, and the goal uniform within 2/3 of the
    reach of that start segment and inside the reachable workspace."""
    reach = float(sum(links))
    radius = np.sqrt(rng.uniform(0.0, 1.0, obstacle_count)) * reach
    angle = rng.uniform(-np.pi, np.pi, obstacle_count)
    centers = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    x0, x1, spread = reach / 3, 2 * reach / 3, 2 * reach / 3
    start = np.array([rng.uniform(x0, x1), 0.0])
    while True:
        goal = rng.uniform([x0 - spread, -spread], [x1 + spread, spread])
        near = np.hypot(goal[0] - np.clip(goal[0], x0, x1), goal[1]) <= spread
        if near and np.hypot(*goal) <= reach * (1 - 1e-9):
            break
    data = {
        "name": name,
        "robot": {"model": "planar", "links": list(links)},
        "task": {"start": start.tolist(), "goal": goal.tolist()},
        "obstacles": [{"center": c.tolist(), "radius": obstacle_radius} for c in centers],
        "planner": dict(planner or {}),
    }
    return scenario_from_dict(data, origin=name)
