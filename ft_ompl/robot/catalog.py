"""Named robots.

Sources: the PA-10 and KUKA iiwa 14 from their standard DH tables (docs/design.md §12), their
link geometry as stated at each; the
Franka Panda and the UFactory xArm7 from the URDFs that the `example-robot-data` wheel installs
(read from disk, never downloaded). Lengths in metres, angles in radians.
"""

from __future__ import annotations

import sysconfig
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ft_ompl.robot.model import LinkCapsule, Robot, RobotError, TaskKind, dh_robot, planar_robot, urdf_robot, \
    with_link_capsules

__all__ = ["CATALOG", "catalog_robot", "example_robot_data_dir", "MOTION_LIMITS_DEG", "default_motion_limits"]

_DEG = np.pi / 180.0


def _symmetric(deg: list[float]) -> np.ndarray:
    return np.array([[-x, x] for x in deg]) * _DEG


def planar3r(**kw: Any) -> Robot:
    """Planar 3R with unit links and no joint limits."""
    return planar_robot([1.0, 1.0, 1.0], name="planar3r", **kw)


def pa10_planar(**kw: Any) -> Robot:
    """The PA-10 used as a planar 3R (its joints 2, 4, 6), with their physical limits."""
    kw.setdefault("limits", _symmetric([90, 135, 160]))
    return planar_robot([0.45, 0.50, 0.45], name="pa10_planar", **kw)


# The PA-10's link capsules: (link, frame, p0, p1, radius) with the frame the joint that carries
# the link (0: the base), the segment's ends in that frame (m) and the radius (m). Fitted
# (`ft_ompl.robot.urdf_geometry.fit_capsules`, its triangles kept whole) to the link meshes of
# OpenRAVE's PA-10 model (rdiankov/openrave, src/robots/mitsubishi-pa10.zae, commit 3191901 of
# 2014-07-09: eight meshes, links 0-7, whose joint axes and heights at q = 0 are this chain's),
# with the meshes' vertices moved into these DH frames at q = 0; ends rounded to the mm and radii
# rounded up to the mm after 1 mm was added, so that every triangle of every mesh stays inside a
# capsule (checked when the table was made; the meshes are not shipped). The elbow link takes two.
PA10_LINK_CAPSULES = (
    ("link0", 0, (0.016, 0.018, 0.077), (0.016, 0.018, 0.077), 0.184),
    ("link1", 1, (0.0, -0.004, 0.292), (0.0, 0.004, 0.292), 0.144),
    ("link2", 2, (0.0, -0.22, 0.004), (-0.002, 0.001, -0.013), 0.115),
    ("link3", 3, (0.0, -0.001, 0.408), (0.0, 0.0, 0.417), 0.135),
    ("link4", 4, (-0.009, -0.055, -0.002), (-0.001, -0.221, 0.001), 0.061),
    ("link4", 4, (-0.001, -0.005, -0.006), (-0.001, -0.003, -0.007), 0.085),
    ("link5", 5, (0.0, -0.002, 0.298), (0.0, -0.001, 0.497), 0.077),
    ("link6", 6, (0.0, 0.118, 0.001), (-0.001, -0.052, 0.006), 0.049),
    ("link7", 7, (0.0, 0.0, 0.08), (0.0, 0.0, 0.08), 0.039),
)
PA10_FLANGE = 0.08  # m from the wrist centre to the tool flange (d7 at the flange)


def pa10(tool_length: float = PA10_FLANGE, tool_radius: float = 0.05, **kw: Any) -> Robot:
    """Mitsubishi PA-10, 7 DOF, pose task. `tool_length` is d7: 0.08 m at the flange; the classic
    failure-tolerance studies use 0.3 m. No joint limits by default (as in those studies).

    Collision geometry: the capsules of the real links (`PA10_LINK_CAPSULES`, base and flange
    included) and, past the flange, the tool as a rod of `tool_radius` (m) to the tip. A
    `link_radius` asks for the chain-capsule model instead (one capsule of that radius per chain
    segment, thinner than the arm; `geometry="capsules"` is that model at 0.05 m).

    Joint 4 (the elbow) has no self-motion for a pose task (spherical shoulder and wrist), so the
    default failure-prone set leaves it out."""
    kw.setdefault("failure_prone", [0, 1, 2, 4, 5, 6])
    chain_model = "link_radius" in kw
    kw.setdefault("link_radius", 0.05)
    robot = dh_robot(
        a=[0.0] * 7,
        d=[0.315, 0, 0.45, 0, 0.50, 0, tool_length],
        alpha=np.array([-90, 90, -90, 90, -90, 90, 0]) * _DEG,
        name="pa10",
        **kw,
    )
    if chain_model:
        return robot
    caps = [LinkCapsule(a=a, p0=p0, p1=p1, radius=r, link=link) for link, a, p0, p1, r in PA10_LINK_CAPSULES]
    if tool_length > PA10_FLANGE + 1e-9:
        caps.append(LinkCapsule(a=7, p0=(0.0, 0.0, PA10_FLANGE), p1=(0.0, 0.0, float(tool_length)),
                                radius=float(tool_radius), link="tool"))
    return with_link_capsules(robot, tuple(caps))


# The iiwa 14's link radii (m) per chain segment — shoulder (joints 1-2), upper arm (3-4), forearm
# (5-6), wrist and flange (7 to the tip) — the largest radius of the links each segment spans in
# the collision cylinders of Drake's iiwa14 model (RobotLocomotion/drake,
# manipulation/models/iiwa_description/urdf/iiwa14_primitive_collision.urdf: links 1-2 0.101 m,
# 3-4 0.092 m, 5 0.07 m; links 6-7 are meshes within about 0.087 m of their axis, taken as 0.09).
IIWA14_LINK_RADII = (0.101, 0.101, 0.092, 0.09)


def iiwa14(**kw: Any) -> Robot:
    """KUKA LBR iiwa 14 R820 from its DH table, with its physical joint limits and the radii of
    its real links (`IIWA14_LINK_RADII`; the base below joint 1 is not modelled).

    Spherical shoulder and wrist, like the PA-10: joint 4 has no self-motion for a pose task."""
    kw.setdefault("limits", _symmetric([170, 120, 170, 120, 170, 120, 175]))
    kw.setdefault("failure_prone", [0, 1, 2, 4, 5, 6])
    kw.setdefault("link_radius", IIWA14_LINK_RADII)
    return dh_robot(
        a=[0.0] * 7,
        d=[0.36, 0, 0.42, 0, 0.40, 0, 0.126],
        alpha=np.array([-90, 90, 90, -90, -90, 90, 0]) * _DEG,
        name="iiwa14",
        **kw,
    )


@lru_cache(maxsize=1)
def example_robot_data_dir() -> Path:
    """The `share` directory of the installed example-robot-data wheel (holds its URDFs)."""
    candidates = [Path(sysconfig.get_paths()[k]) / "cmeel.prefix" / "share" for k in ("purelib", "platlib")]
    for c in candidates:
        if (c / "example-robot-data" / "robots").is_dir():
            return c
    raise RobotError(
        "example-robot-data is not installed (pip install example-robot-data); "
        f"looked in {', '.join(map(str, candidates))}"
    )


def _erd_urdf(relative: str) -> str:
    return str(example_robot_data_dir() / "example-robot-data" / "robots" / relative)


def _erd_arm(name: str, relative: str, tip_frame: str, **kw: Any) -> Robot:
    kw.setdefault("link_radius", 0.05)
    return urdf_robot(_erd_urdf(relative), tip_frame, name=name, package_dirs=[str(example_robot_data_dir())], **kw)


def panda(**kw: Any) -> Robot:
    """Franka Emika Panda (URDF from example-robot-data); tip at the hand's TCP, fingers locked."""
    return _erd_arm("panda", "panda_description/urdf/panda.urdf", "panda_hand_tcp", **kw)


def xarm7(**kw: Any) -> Robot:
    """UFactory xArm7 (URDF from example-robot-data); tip at link_eef."""
    return _erd_arm("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef", **kw)


def _ur(name: str, relative: str, **kw: Any) -> Robot:
    kw.setdefault("task", TaskKind.AXIS)
    tool_axis = kw.pop("tool_axis", None)
    robot = _erd_arm(name, relative, "tool0", **kw)
    return robot if tool_axis is None else robot.with_options(tool_axis=tool_axis)


def ur5(**kw: Any) -> Robot:
    """Universal Robots UR5 (URDF from example-robot-data), tip at the flange (tool0), axis task
    by default: 6 joints and m = 5 leave r = 1. With the tool axis along the flange normal (the
    default, z of tool0 = the last joint's axis) only the last joint has self-motion; an angled
    `tool_axis` brings the others in (README, "Axis tasks")."""
    return _ur("ur5", "ur_description/urdf/ur5_robot.urdf", **kw)


def ur10(**kw: Any) -> Robot:
    """Universal Robots UR10 (URDF from example-robot-data); as `ur5`."""
    return _ur("ur10", "ur_description/urdf/ur10_robot.urdf", **kw)


# Catalog arms read from a URDF: their geometry is the URDF's own by default (`urdf_robot`).
URDF_ARMS = ("panda", "xarm7", "ur5", "ur10")

CATALOG: dict[str, Callable[..., Robot]] = {
    "planar3r": planar3r,
    "pa10_planar": pa10_planar,
    "pa10": pa10,
    "iiwa14": iiwa14,
    "panda": panda,
    "xarm7": xarm7,
    "ur5": ur5,
    "ur10": ur10,
}


def catalog_robot(name: str, **options: Any) -> Robot:
    """Build the catalog robot `name`; options go to its factory (limits, failure_prone, …)."""
    try:
        factory = CATALOG[name]
    except KeyError:
        raise RobotError(f"unknown robot {name!r}; the catalog has {', '.join(sorted(CATALOG))}") from None
    return factory(**options)


# Task kinds the catalog robots are built for, for callers that need it before building.
DEFAULT_TASK = {name: (TaskKind.PLANAR if name.startswith("planar") or name == "pa10_planar" else
                       TaskKind.AXIS if name in ("ur5", "ur10") else TaskKind.POSE)
                for name in CATALOG}


# Joint velocity (deg/s) and acceleration (deg/s²) limits of the catalog arms, for trajectories
# (`ft_ompl.runtime.trajectory`). Velocities: PA-10 from Mitsubishi's specification (1, 1, 2, 2, 2π, 2π,
# 2π rad/s), iiwa 14 from KUKA's data sheet, Panda from Franka's data sheet (its URDF has the same
# velocities), xArm7 from its URDF (3.14 rad/s). Accelerations: the Panda's are Franka's published
# ones; the others are not published, so they default to reaching full speed in 0.5 s (2 × the
# velocity per second). Planar arms (and DH/URDF arms not listed) get the generic default of
# `ft_ompl.runtime.trajectory` (90 deg/s, 180 deg/s²). A scenario overrides both with
# robot.velocity_limits_deg / robot.acceleration_limits_deg.
_PA10_VEL = [57.3, 57.3, 114.6, 114.6, 360.0, 360.0, 360.0]
MOTION_LIMITS_DEG: dict[str, tuple[list[float] | None, list[float] | None]] = {
    "pa10": (_PA10_VEL, [2 * v for v in _PA10_VEL]),
    "pa10_planar": ([_PA10_VEL[1], _PA10_VEL[3], _PA10_VEL[5]], [2 * _PA10_VEL[1], 2 * _PA10_VEL[3], 2 * _PA10_VEL[5]]),
    "iiwa14": ([85, 85, 100, 75, 130, 135, 135], [170, 170, 200, 150, 260, 270, 270]),
    "panda": (None, list(np.degrees([15, 7.5, 10, 12.5, 15, 20, 20]))),
    "xarm7": (None, None),
}


def default_motion_limits(robot: Robot) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """(velocity rad/s, acceleration rad/s², source) for a robot: the table above by robot
    name, velocities from the URDF where the table has none (accelerations then 2 × velocity);
    None where neither knows (the caller applies its generic default)."""
    vel, acc = MOTION_LIMITS_DEG.get(robot.name, (None, None))
    source = "catalog" if robot.name in MOTION_LIMITS_DEG else "default"
    v = None if vel is None else np.array(vel, dtype=float) * _DEG
    if v is None and robot.urdf_path is not None:
        urdf_v = np.asarray(robot.model.velocityLimit, dtype=float)
        if np.isfinite(urdf_v).all() and (urdf_v > 0).all() and (urdf_v < 100).all():  # DH chains carry 1e3 placeholders
            v, source = urdf_v.copy(), "urdf" if robot.name not in MOTION_LIMITS_DEG else "urdf+catalog"
    a = None if acc is None else np.array(acc, dtype=float) * _DEG
    if a is None and v is not None:
        a = 2.0 * v
    if v is not None and len(v) != robot.n:  # a catalog name reused for another arm
        return None, None, "default"
    return v, a, source
