"""Seeded table-top scenes of the spatial study (docs/design.md §16), for the PA-10 with its
0.3 m tool, the Franka Panda and the KUKA iiwa 14 (base at the origin, z up; metres, radians).

A scene is a table (a box 1.2 m deep x 1.6 m wide, its top at z = 0, its near edge 0.2 m in
front of the base, `TABLE_THICKNESS` thick) and `count` random obstacles above it — spheres of
radius 0.04-0.12 m and boxes of sides 0.05-0.25 m with a random yaw, one or the other with
equal odds, centres uniform over the part of the table's column within the arm's reach of its
shoulder — and a start and a goal pose: positions uniform over the table at 0.05-0.4 m height
within 90 % of the reach, the tool's z axis along -z with a uniform yaw, each with a free
configuration inside the limits (the witness, found by batched IK from `IK_SEEDS` seeds), at
least `MIN_SEPARATION` apart. Obstacles touching the arm's base column or its next two link
capsules at q = 0 (the first three capsules: straight up from the base) are drawn again; so
are poses without a witness.

Scene (robot, count c, index k) of a study seed comes from its own generator
`SeedSequence([seed, robot_id, c, k])` with the fixed ids of `SPATIAL_ROBOTS` (1 PA-10,
2 Panda, 3 iiwa), so it depends on no worker, order or scene count. Its `Scenario.source` is
a scenario-file dict: `scenario_from_dict(source)` rebuilds the same scene, so a study record
reproduces it.

"Reach" here is the length of the chain from the shoulder (joint 2's origin, on joint 1's axis
for all three arms) to the tip: an upper bound on the distance the tip can get from it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import pinocchio as pin

from ft_ompl.checking.collision import Box, CollisionChecker, Sphere
from ft_ompl.robot.kinematics import TaskPoint, solve_ik_batch
from ft_ompl.robot.model import Robot
from ft_ompl.scenario.definition import Scenario, scenario_from_dict
from ft_ompl.scenario.reader import DEG, FileReader
from ft_ompl.scenario.robot_section import parse_robot

__all__ = ["SpatialRobot", "SPATIAL_ROBOTS", "SpatialScene", "TASK_KINDS", "spatial_scenario", "TABLE_DEPTH", "TABLE_WIDTH",
           "TABLE_NEAR_EDGE", "TABLE_THICKNESS", "IK_SEEDS", "MIN_SEPARATION"]

TABLE_DEPTH = 1.2  # along x (m)
TABLE_WIDTH = 1.6  # along y (m)
TABLE_NEAR_EDGE = 0.2  # x of the edge nearest the base (m)
# A table top: thicker than a link capsule's step at the collision resolution (1 deg moves a
# 1.6 m lever 2.8 cm), so no motion check steps a link through it.
TABLE_THICKNESS = 0.05
POSE_HEIGHT = (0.05, 0.4)  # start and goal heights above the table (m)
POSE_REACH = 0.9  # start and goal within this fraction of the reach of the shoulder
MIN_SEPARATION = 0.3  # start-goal distance (m)
SPHERE_RADIUS = (0.04, 0.12)
BOX_SIDE = (0.05, 0.25)
IK_SEEDS = 48  # IK seeds per candidate pose
_MAX_DRAWS = 2000  # candidate obstacles or poses before a scene is declared impossible


@dataclass(frozen=True)
class SpatialRobot:
    """A robot of the spatial study: its fixed id (part of every scene's seed), its
    scenario-file [robot] table, and the table of the model its scenes are drawn with (obstacles
    clear of the base, free witness configurations of start and goal). That drawing model is the
    one the study was defined with and never changes, so every collision geometry plans the same
    scenes; a thicker geometry may then find a witness blocked, which the planning reports."""

    robot_id: int
    table: dict
    scene_table: dict


SPATIAL_ROBOTS: dict[str, SpatialRobot] = {
    "pa10": SpatialRobot(1, {"model": "pa10", "tool_length": 0.3},
                         {"model": "pa10", "tool_length": 0.3, "link_radius": 0.05}),
    "panda": SpatialRobot(2, {"model": "panda"}, {"model": "panda", "geometry": "capsules", "link_radius": 0.05}),
    "iiwa": SpatialRobot(3, {"model": "iiwa14"}, {"model": "iiwa14", "link_radius": 0.06}),
}


@dataclass(frozen=True, kw_only=True, eq=False)
class SpatialScene:
    """A generated scene: the scenario (obstacle 0 is the table) and the free witness
    configurations (radians) of its start and goal poses; `draws` counts the candidates drawn
    (obstacles, start and goal poses, rejected ones included) and `ms` the generation time."""

    scenario: Scenario
    start_q: np.ndarray
    goal_q: np.ndarray
    draws: dict = field(default_factory=dict)
    ms: float = 0.0


@dataclass(frozen=True)
class _Geometry:
    robot: Robot
    shoulder: np.ndarray  # (3,) joint 2's origin
    reach: float  # chain length from the shoulder to the tip
    seed_low: np.ndarray  # IK seed box (n,)
    seed_high: np.ndarray
    base_checker_links: int  # capsules checked against new obstacles


@lru_cache(maxsize=None)
def _geometry(name: str) -> _Geometry:
    robot = parse_robot(FileReader(f"<spatial study: {name}>"), {"robot": dict(SPATIAL_ROBOTS[name].scene_table)}, None)
    pts = robot.chain_points_at(np.zeros(robot.n))
    reach = float(np.linalg.norm(np.diff(pts[2:], axis=0), axis=1).sum())
    low = np.where(np.isfinite(robot.limits[:, 0]), robot.limits[:, 0], -np.pi)
    high = np.where(np.isfinite(robot.limits[:, 1]), robot.limits[:, 1], np.pi)
    return _Geometry(robot=robot, shoulder=pts[2].copy(), reach=reach, seed_low=low, seed_high=high,
                     base_checker_links=min(3, len(robot.capsules)))


def _table() -> dict:
    return {"type": "box", "center": [TABLE_NEAR_EDGE + TABLE_DEPTH / 2, 0.0, -TABLE_THICKNESS / 2],
            "size": [TABLE_DEPTH, TABLE_WIDTH, TABLE_THICKNESS]}


def _in_table_column(rng: np.random.Generator, geo: _Geometry, z: tuple[float, float], reach: float) -> np.ndarray:
    """A point uniform over {table's x-y rectangle} x [z0, z1] within `reach` of the shoulder
    (rejection sampling)."""
    low = np.array([TABLE_NEAR_EDGE, -TABLE_WIDTH / 2, z[0]])
    high = np.array([TABLE_NEAR_EDGE + TABLE_DEPTH, TABLE_WIDTH / 2, z[1]])
    for _ in range(_MAX_DRAWS):
        p = rng.uniform(low, high)
        if np.linalg.norm(p - geo.shoulder) <= reach:
            return p
    raise RuntimeError("no point of the table's column is within reach")  # not for these arms


def _obstacle(rng: np.random.Generator, geo: _Geometry) -> tuple[dict, Sphere | Box]:
    """One random obstacle: its file table and the collision object it parses to."""
    center = _in_table_column(rng, geo, (0.0, geo.shoulder[2] + geo.reach), geo.reach)
    if rng.uniform() < 0.5:
        radius = float(rng.uniform(*SPHERE_RADIUS))
        return {"center": center.tolist(), "radius": radius}, Sphere(center=tuple(center), radius=radius)
    size = rng.uniform(*BOX_SIDE, size=3)
    yaw_deg = float(rng.uniform(-180.0, 180.0))
    rot = pin.rpy.rpyToMatrix(0.0, 0.0, yaw_deg * DEG)
    entry = {"type": "box", "center": center.tolist(), "size": size.tolist(), "rpy_deg": [0.0, 0.0, yaw_deg]}
    return entry, Box(center=tuple(center), size=tuple(size), rotation=tuple(tuple(float(x) for x in r) for r in rot))


def _touches_base(geo: _Geometry, obstacle: Sphere | Box) -> bool:
    """Whether the obstacle meets the base column or the next two link capsules at q = 0."""
    clearance = CollisionChecker(geo.robot, [obstacle], self_collision=False).link_clearance_batch(np.zeros(geo.robot.n))
    return bool((clearance[0, : geo.base_checker_links] <= 0.0).any())


def _down_pose(position: np.ndarray, yaw_deg: float) -> tuple[dict, TaskPoint]:
    """A tool-down pose (tool z along -z, yaw about the world z): its file table and its task
    point, the rotation computed as the scenario reader computes it (so the two agree exactly)."""
    rpy = [180.0, 0.0, yaw_deg]
    rot = pin.rpy.rpyToMatrix(*(np.array(rpy) * DEG))
    return {"position": position.tolist(), "orientation_rpy_deg": rpy}, TaskPoint(position=position.copy(), rotation=rot)


def _witness(rng: np.random.Generator, geo: _Geometry, checker: CollisionChecker, target: TaskPoint) -> np.ndarray | None:
    """A free configuration inside the limits reaching `target` (batched IK from random seeds),
    or None."""
    robot = geo.robot
    seeds = rng.uniform(geo.seed_low, geo.seed_high, size=(IK_SEEDS, robot.n))
    q, ok, _ = solve_ik_batch(robot, target, seeds, clamp_to_limits=bool(np.isfinite(robot.limits).any()))
    ok &= robot.within_limits(q)
    idx = np.nonzero(ok)[0]
    if idx.size == 0:
        return None
    free = checker.is_free_batch(q[idx])
    return q[idx[np.argmax(free)]].copy() if free.any() else None


def _pose(rng: np.random.Generator, geo: _Geometry, checker: CollisionChecker, draws: dict, key: str,
          away_from: np.ndarray | None = None) -> tuple[dict, TaskPoint, np.ndarray]:
    for _ in range(_MAX_DRAWS):
        draws[key] = draws.get(key, 0) + 1
        position = _in_table_column(rng, geo, POSE_HEIGHT, POSE_REACH * geo.reach)
        yaw_deg = float(rng.uniform(-180.0, 180.0))
        if away_from is not None and np.linalg.norm(position - away_from) < MIN_SEPARATION:
            continue
        entry, target = _down_pose(position, yaw_deg)
        q = _witness(rng, geo, checker, target)
        if q is not None:
            return entry, target, q
    raise RuntimeError(f"no {key} pose with a free configuration in {_MAX_DRAWS} draws")


TASK_KINDS = ("pose", "axis", "position")  # the study's task kinds, on the same scenes


def _task_entry(entry: dict, task: str) -> dict:
    """A scene's tool-down pose as a task point of `task`: the pose; its position and the tool
    axis straight down (the yaw left free); or its position alone."""
    if task == "pose":
        return entry
    if task == "axis":
        return {"position": entry["position"], "axis": [0.0, 0.0, -1.0]}
    return {"position": entry["position"]}


def spatial_scenario(robot: str, seed: int, count: int, index: int, *, planner: dict | None = None,
                     name: str | None = None, geometry: str | None = None, task: str = "pose") -> SpatialScene:
    """Scene (count, index) of the spatial study with this seed for `robot` (a key of
    `SPATIAL_ROBOTS`); `planner` is the scenario's [planner] table (its seed defaults to one
    drawn from the scene's seed sequence); `geometry` the robot's collision geometry ("urdf" or
    "capsules" for a URDF arm; None: the robot's default); `task` one of `TASK_KINDS` (the tool-
    down poses as poses, as tool axes pointing down with the yaw free, or as positions). The scene
    is the same for any geometry and task kind: the poses and their witnesses are drawn alike."""
    if task not in TASK_KINDS:
        raise ValueError(f"unknown task kind {task!r}; choose from {', '.join(TASK_KINDS)}")
    if robot not in SPATIAL_ROBOTS:
        raise ValueError(f"unknown study robot {robot!r}; choose from {', '.join(SPATIAL_ROBOTS)}")
    t0 = time.perf_counter()
    geo = _geometry(robot)
    seq = np.random.SeedSequence([int(seed), SPATIAL_ROBOTS[robot].robot_id, int(count), int(index)])
    planner_seed = int(seq.generate_state(1)[0] % (2**31 - 1))
    rng = np.random.default_rng(seq)
    draws = {"obstacles": 0}
    entries, obstacles = [], []
    while len(obstacles) < count:
        draws["obstacles"] += 1
        if draws["obstacles"] > _MAX_DRAWS:
            raise RuntimeError(f"no room for {count} obstacles")
        entry, obs = _obstacle(rng, geo)
        if not _touches_base(geo, obs):
            entries.append(entry)
            obstacles.append(obs)
    table = _table()
    table_box = Box(center=tuple(table["center"]), size=tuple(table["size"]))
    checker = CollisionChecker(geo.robot, [table_box, *obstacles])
    start_entry, _, start_q = _pose(rng, geo, checker, draws, "start")
    goal_entry, _, goal_q = _pose(rng, geo, checker, draws, "goal", away_from=np.array(start_entry["position"]))
    label = name or f"study-{robot}-s{seed}-c{count}-k{index}"
    data = {
        "name": label,
        "description": f"spatial study scene: {robot} at a table with {count} obstacles (obstacle 0 is the table)",
        "robot": dict(SPATIAL_ROBOTS[robot].table) | ({"geometry": geometry} if geometry else {})
                 | ({"task": task} if task != "pose" else {}),
        "task": {"start": _task_entry(start_entry, task), "goal": _task_entry(goal_entry, task)},
        "obstacles": [table, *entries],
        "planner": {"seed": planner_seed} | dict(planner or {}),
    }
    sc = scenario_from_dict(data, origin=label)
    return SpatialScene(scenario=sc, start_q=start_q, goal_q=goal_q, draws=draws, ms=1e3 * (time.perf_counter() - t0))
