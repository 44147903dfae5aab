"""The [robot] table of a scenario file: model (planar, DH, URDF or a catalog arm), task kind,
link radius, physical limits, failure-prone joints and the motion limits of trajectories.
Degrees in files, radians in the `Robot` (docs/design.md §11, §12)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ft_ompl.robot.model import Robot, RobotError, TaskKind, dh_robot, planar_robot, urdf_robot
from ft_ompl.robot.catalog import CATALOG, URDF_ARMS, catalog_robot
from ft_ompl.scenario.reader import DEG, FileReader, kind_name

__all__ = ["ROBOT_KEYS", "parse_robot", "parse_motion_limits"]

ROBOT_KEYS = {"model", "links", "a", "d", "alpha_deg", "offset_deg", "urdf", "tip_frame", "package_dirs",
               "task", "tool_length", "link_radius", "geometry", "padding", "physical_limits_deg", "failure_prone",
               "velocity_limits_deg", "acceleration_limits_deg", "tool_axis"}


def _parse_limits(rd: FileReader, value: Any, n: int) -> np.ndarray:
    key = "robot.physical_limits_deg"
    if not isinstance(value, list):
        raise rd.fail(key, f"expected an array of [low, high] pairs, got {kind_name(value)}")
    if len(value) != n:
        raise rd.fail(key, f"expected {n} rows (one per joint), got {len(value)}")
    rows = []
    for i, row in enumerate(value):
        if isinstance(row, list) and len(row) == 0:
            rows.append([-math.inf, math.inf])
            continue
        lo, hi = rd.vector(row, f"{key}[{i}]", length=2)
        if lo > hi:
            raise rd.fail(f"{key}[{i}]", f"low ({lo:g}) is above high ({hi:g})")
        rows.append([lo * DEG, hi * DEG])
    return np.array(rows)


def parse_robot(rd: FileReader, data: dict, base_dir: Path | None) -> Robot:
    r = rd.table(data, "robot")
    rd.check_keys(r, "robot", ROBOT_KEYS)
    if "model" not in r:
        raise rd.fail("robot.model", "missing key (planar, dh, urdf or a catalog name)")
    model = rd.string(r["model"], "robot.model")
    options: dict[str, Any] = {}
    if "link_radius" in r:
        options["link_radius"] = rd.number(r["link_radius"], "robot.link_radius", nonnegative=True)
    if "geometry" in r:
        geometry = rd.string(r["geometry"], "robot.geometry")
        if geometry not in ("urdf", "capsules"):
            raise rd.fail("robot.geometry", f"expected 'urdf' (enclose the URDF's collision geometry) or 'capsules', "
                                            f"got {geometry!r}")
        options["geometry"] = geometry
    if "padding" in r:
        options["padding"] = rd.number(r["padding"], "robot.padding", nonnegative=True)
        if options.get("geometry", "urdf") != "urdf":
            raise rd.fail("robot.padding", "only with geometry = 'urdf' (it pads the enclosing capsules)")
    if model == "urdf" and "link_radius" in r:  # a radius asks for the capsule model
        options.setdefault("geometry", "capsules")
    if model in URDF_ARMS and "link_radius" in r and options.get("geometry", "urdf") == "urdf" or (
            model == "urdf" and "link_radius" in r and options["geometry"] == "urdf"):
        raise rd.fail("robot.link_radius", "only with geometry = 'capsules' on a URDF arm (its enclosing capsules take "
                                           "their radii from the URDF's collision geometry; use robot.padding)")
    task = TaskKind.POSE
    if "task" in r:
        name = rd.string(r["task"], "robot.task")
        try:
            task = TaskKind(name)
        except ValueError:
            raise rd.fail("robot.task", f"expected planar, position, axis or pose, got {name!r}") from None

    def only_for(keys: set[str], which: str) -> None:
        for k in keys & set(r):
            raise rd.fail(f"robot.{k}", f"only allowed with model = {which!r}")

    try:
        if model != "urdf" and model not in URDF_ARMS:
            only_for({"geometry", "padding"}, "urdf (or a URDF arm of the catalog)")
        if model == "planar":
            only_for({"a", "d", "alpha_deg", "offset_deg", "urdf", "tip_frame", "package_dirs", "tool_length", "task"}, "dh/urdf")
            if "links" not in r:
                raise rd.fail("robot.links", "missing key (link lengths of the planar arm)")
            links = rd.vector(r["links"], "robot.links", positive=True)
            if len(links) < 2:
                raise rd.fail("robot.links", f"expected at least 2 links, got {len(links)}")
            robot = planar_robot(links, name=f"planar{len(links)}r", **options)
        elif model == "dh":
            only_for({"links", "urdf", "tip_frame", "package_dirs", "tool_length"}, "planar/urdf")
            cols = {}
            for k in ("a", "d", "alpha_deg"):
                if k not in r:
                    raise rd.fail(f"robot.{k}", "missing key (DH column)")
                cols[k] = rd.vector(r[k], f"robot.{k}")
            n = len(cols["a"])
            for k in ("d", "alpha_deg"):
                if len(cols[k]) != n:
                    raise rd.fail(f"robot.{k}", f"expected {n} numbers (as many as robot.a), got {len(cols[k])}")
            offset = rd.vector(r["offset_deg"], "robot.offset_deg", length=n) if "offset_deg" in r else [0.0] * n
            robot = dh_robot(a=cols["a"], d=cols["d"], alpha=np.array(cols["alpha_deg"]) * DEG,
                             offset=np.array(offset) * DEG, name="dh", task=task, **options)
        elif model == "urdf":
            only_for({"links", "a", "d", "alpha_deg", "offset_deg", "tool_length"}, "planar/dh")
            for k in ("urdf", "tip_frame"):
                if k not in r:
                    raise rd.fail(f"robot.{k}", "missing key")
            path = Path(rd.string(r["urdf"], "robot.urdf"))
            if base_dir is not None and not path.is_absolute():
                path = base_dir / path
            if not path.is_file():
                raise rd.fail("robot.urdf", f"file not found: {path}")
            dirs = r.get("package_dirs", [])
            if not isinstance(dirs, list) or not all(isinstance(x, str) for x in dirs):
                raise rd.fail("robot.package_dirs", "expected an array of directory names")
            dirs = [str(base_dir / x) if base_dir is not None and not Path(x).is_absolute() else x for x in dirs]
            r["urdf"], r["package_dirs"] = str(path.resolve()), dirs
            robot = urdf_robot(path, rd.string(r["tip_frame"], "robot.tip_frame"), package_dirs=dirs, task=task, **options)
        elif model in CATALOG:
            only_for({"links", "a", "d", "alpha_deg", "offset_deg", "urdf", "tip_frame", "package_dirs"}, "planar/dh/urdf")
            if "tool_length" in r:
                if model != "pa10":
                    raise rd.fail("robot.tool_length", "only the pa10 takes a tool length")
                options["tool_length"] = rd.number(r["tool_length"], "robot.tool_length", nonnegative=True)
            if "task" in r:
                if model in ("planar3r", "pa10_planar") and task is not TaskKind.PLANAR:
                    raise rd.fail("robot.task", f"{model} is a planar arm; its task is 'planar'")
                if model not in ("planar3r", "pa10_planar"):
                    if task is TaskKind.PLANAR:
                        raise rd.fail("robot.task", f"{model} is a spatial arm; use 'position', 'axis' or 'pose'")
                    options["task"] = task
            robot = catalog_robot(model, **options)
        else:
            raise rd.fail("robot.model", f"unknown model {model!r} (planar, dh, urdf, or one of {', '.join(sorted(CATALOG))})")
    except RobotError as exc:
        raise rd.fail("robot", str(exc)) from None

    if "physical_limits_deg" in r:
        try:
            robot = robot.with_options(limits=_parse_limits(rd, r["physical_limits_deg"], robot.n))
        except RobotError as exc:
            raise rd.fail("robot.physical_limits_deg", str(exc)) from None
    if "failure_prone" in r:
        key = "robot.failure_prone"
        value = r["failure_prone"]
        if not isinstance(value, list):
            raise rd.fail(key, f"expected an array of 1-based joint numbers, got {kind_name(value)}")
        joints = [rd.integer(v, f"{key}[{i}]") for i, v in enumerate(value)]
        for i, j in enumerate(joints):
            if not 1 <= j <= robot.n:
                raise rd.fail(f"{key}[{i}]", f"joint {j} does not exist (the arm has joints 1..{robot.n})")
        robot = robot.with_options(failure_prone=[j - 1 for j in joints])
    if "tool_axis" in r:
        if robot.task is not TaskKind.AXIS:
            raise rd.fail("robot.tool_axis", f"only with task = 'axis' (the robot's task is {robot.task.value})")
        try:
            robot = robot.with_options(tool_axis=rd.vector(r["tool_axis"], "robot.tool_axis", length=3))
        except RobotError as exc:
            raise rd.fail("robot.tool_axis", str(exc)) from None
    return robot


def parse_motion_limits(rd: FileReader, data: dict, robot: Robot) -> tuple[np.ndarray | None, np.ndarray | None]:
    """robot.velocity_limits_deg (deg/s) and robot.acceleration_limits_deg (deg/s²): one
    positive number per joint each, or absent (None)."""
    r = data.get("robot", {})
    out = []
    for key in ("velocity_limits_deg", "acceleration_limits_deg"):
        value = r.get(key)
        out.append(None if value is None else
                   np.array(rd.vector(value, f"robot.{key}", length=robot.n, positive=True)) * DEG)
    return out[0], out[1]
