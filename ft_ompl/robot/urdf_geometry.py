"""A URDF arm's own collision geometry, and the capsules that enclose it (docs/design.md §12).

The planners check capsules (compiled kernels, continuum bounds); a certificate about the real arm
needs capsules that contain every link's collision geometry. Here:

- `collision_model(robot)`: the URDF's collision geometry (meshes and primitives, coal objects
  through pinocchio) on the robot's reduced chain: joints outside the chain (fingers) are fixed
  at the value the robot model froze them at, so the hand and fingers ride on the last joint.
- `enclosing_capsules(robot, padding)`: one capsule (two where one would be loose) per link that
  has collision geometry, in the frame of the joint that carries the link, fitted so that they
  **enclose** the geometry: a mesh
  is the convex hull of its vertices for this purpose, and a convex capsule that holds every
  vertex holds the hull; a box is the hull of its corners, a sphere and a capsule the hulls of
  their end balls (exact); a cylinder is enclosed by the capsule on its axis with its radius.
  Fitting tries the three principal axes of the points and a range of radii and keeps the
  smallest capsule; every point is then within radius − padding of the segment. Two capsules
  are not convex together, so a split link gives each capsule every whole piece (triangle,
  primitive) that reaches its side: vertices alone would let a triangle bulge out between them.
- `self_collision_pairs(robot, capsules, srdf)`: the capsule pairs worth checking: not on the
  same frame (rigid together), not on adjacent links (they touch at their joint), not disabled
  by the robot's SRDF (as MoveIt does), and apart at the reference configuration.

Units: metres and radians; points are in the frame of the joint that carries them.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ft_ompl.robot.geometry import LinkCapsule, segment_point_distance, segment_segment_distance

__all__ = ["UrdfArm", "LinkGeometry", "CapsuleFit", "collision_model", "link_geometry", "link_geometry_objects", "fit_capsule", "fit_capsules", "enclosing_capsules",
           "urdf_adjacent_pairs", "srdf_disabled_pairs", "self_collision_pairs"]


class UrdfArm(Protocol):
    """What the fitting reads of an arm: `ft_ompl.robot.model.Robot` is one (the robot model
    builds its capsules from what is fitted here, so this module does not import it)."""

    name: str
    model: Any  # pinocchio.Model
    joint_names: tuple[str, ...]
    geometry: str
    urdf_path: str | None
    package_dirs: tuple[str, ...]

    def reference_configuration(self) -> np.ndarray: ...

    def capsule_segments_at(self, q: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True, kw_only=True, eq=False)
class LinkGeometry:
    """The collision geometry of one URDF link as balls (centre, radius) in the frame of joint
    `frame` (0: the base): mesh vertices and box corners have radius 0; whatever encloses every
    ball encloses the link."""

    link: str
    frame: int
    centres: np.ndarray  # (P, 3)
    radii: np.ndarray  # (P,)
    # The convex pieces the link is the union of (a mesh's triangles, a primitive's balls), each
    # as rows of indices into `centres`: a piece whose balls lie in one capsule lies in it.
    pieces: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True, kw_only=True)
class CapsuleFit:
    """The capsule fitted to one link: segment p0–p1 (metres, in the frame of joint `frame`)
    and radius (the padding included)."""

    link: str
    frame: int
    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    radius: float


def collision_model(robot: UrdfArm):
    """The URDF's collision `pinocchio.GeometryModel` on the robot's own (reduced) model, or None
    for a robot without a URDF. Meshes are read from the robot's package directories."""
    import pinocchio as pin

    if robot.urdf_path is None:
        return None
    full = pin.buildModelFromUrdf(robot.urdf_path)
    geom = pin.buildGeomFromUrdf(full, robot.urdf_path, pin.GeometryType.COLLISION,
                                 package_dirs=list(robot.package_dirs))
    keep = set(robot.joint_names)
    lock = [k for k in range(1, full.njoints) if full.names[k] not in keep]
    if not lock:
        return geom
    q0 = np.clip(pin.neutral(full), full.lowerPositionLimit, full.upperPositionLimit)
    _, reduced = pin.buildReducedModel(full, geom, lock, q0)
    return reduced


def _shape_balls(shape) -> tuple[np.ndarray, np.ndarray]:
    """(centres (P, 3), radii (P,)) whose convex hull contains the coal shape, in its own frame."""
    import coal

    if isinstance(shape, coal.Box):
        h = np.asarray(shape.halfSide, dtype=float)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float) * h
        return corners, np.zeros(8)
    if isinstance(shape, coal.Sphere):
        return np.zeros((1, 3)), np.array([float(shape.radius)])
    if isinstance(shape, (coal.Capsule, coal.Cylinder)):
        z = float(shape.halfLength)
        return np.array([[0.0, 0.0, -z], [0.0, 0.0, z]]), np.full(2, float(shape.radius))
    if hasattr(shape, "num_vertices"):  # BVH models (meshes) and convex hulls
        pts = np.array([np.asarray(shape.vertex(i), dtype=float) for i in range(shape.num_vertices)])
        return pts.reshape(-1, 3), np.zeros(len(pts))
    raise ValueError(f"collision geometry of type {type(shape).__name__} is not supported")


def link_geometry_objects(robot: UrdfArm, geom) -> list[tuple[np.ndarray, float]]:
    """Per geometry object, a ball (centre (3,), radius) in the object's own frame that holds it."""
    out = []
    for obj in geom.geometryObjects:
        centres, radii = _shape_balls(obj.geometry)
        centre = centres.mean(axis=0)
        out.append((centre, float((np.linalg.norm(centres - centre, axis=1) + radii).max())))
    return out


def link_geometry(robot: UrdfArm, geom) -> list[LinkGeometry]:
    """Per URDF link, its collision geometry as balls in the frame of the joint carrying it, with
    the convex pieces (triangles, primitives) it is made of."""
    import pinocchio as pin

    model = robot.model
    per: dict[tuple[str, int], list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    for obj in geom.geometryObjects:
        link = model.frames[obj.parentFrame].name if obj.parentFrame < len(model.frames) else obj.name
        centres, radii = _shape_balls(obj.geometry)
        scale = np.asarray(getattr(obj, "meshScale", np.ones(3)), dtype=float)
        if hasattr(obj.geometry, "num_vertices") and not np.allclose(scale, 1.0):
            centres = centres * scale  # (pinocchio applies the scale to meshes it loads; kept for others)
        placement: pin.SE3 = obj.placement
        world = centres @ np.asarray(placement.rotation).T + np.asarray(placement.translation)
        per.setdefault((link, int(obj.parentJoint)), []).append((world, radii, _pieces(obj.geometry, len(world))))
    out = []
    for (link, frame), parts in per.items():
        offsets = np.cumsum([0] + [len(c) for c, _, _ in parts])
        out.append(LinkGeometry(link=link, frame=frame, centres=np.vstack([c for c, _, _ in parts]),
                                radii=np.concatenate([r for _, r, _ in parts]),
                                pieces=tuple(piece + off for (_, _, piece), off in zip(parts, offsets))))
    return out


def _pieces(shape, count: int) -> np.ndarray:
    """The convex pieces of a shape as rows of point indices: a mesh's triangles, or the whole
    primitive (a box's corners, a cylinder's end balls) as one row."""
    if getattr(shape, "num_tris", 0):
        tris = [shape.tri_indices(i) for i in range(shape.num_tris)]
        return np.array([[t[0], t[1], t[2]] for t in tris], dtype=np.int64)
    return np.arange(count, dtype=np.int64)[None, :]


def _hull(c: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The balls that matter for a convex enclosure: the points (radius 0) on their convex hull
    (a mesh has thousands of vertices, its hull a few hundred) and every ball of positive radius."""
    points = np.unique(c[s == 0.0], axis=0)
    if len(points) >= 8:
        from scipy.spatial import ConvexHull, QhullError

        try:
            points = points[ConvexHull(points).vertices]
        except QhullError:  # flat or degenerate: every point stays
            pass
    balls = s > 0.0
    return np.vstack([points, c[balls]]), np.concatenate([np.zeros(len(points)), s[balls]])


def _fit_on_axis(c: np.ndarray, s: np.ndarray, axis: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The shortest segment on the line through the balls' mean along `axis` whose capsule of
    `radius` holds every ball (centre c_i, radius s_i), or None if the radius is too small."""
    mid = c.mean(axis=0)
    rel = c - mid
    t = rel @ axis
    perp = np.linalg.norm(rel - t[:, None] * axis, axis=1)
    room = (radius - s) ** 2 - perp ** 2
    if (room < 0).any():
        return None
    reach = np.sqrt(room)
    t0, t1 = float((t + reach).min()), float((t - reach).max())
    if t0 > t1:  # every ball fits around one point of the axis: any point of [t1, t0] will do
        t0 = t1 = 0.5 * (t0 + t1)
    return mid + t0 * axis, mid + t1 * axis


def fit_capsule(centres: np.ndarray, radii: np.ndarray, padding: float = 0.0) -> tuple[np.ndarray, np.ndarray, float]:
    """(p0, p1, radius): a capsule holding every ball (centres (P, 3), radii (P,)) with at least
    `padding` to spare, the smallest (by volume) over the balls' three principal axes and radii
    from the tightest possible up to twice that."""
    c, s = _hull(np.asarray(centres, dtype=float), np.asarray(radii, dtype=float))
    rel = c - c.mean(axis=0)
    _, _, vt = np.linalg.svd(rel if len(rel) > 1 else np.eye(3), full_matrices=False)
    best = None
    for axis in vt:
        axis = axis / np.linalg.norm(axis)
        t = rel @ axis
        tight = float((np.linalg.norm(rel - t[:, None] * axis, axis=1) + s).max())
        for radius in tight * np.linspace(1.0, 2.0, 21) + 1e-12:
            seg = _fit_on_axis(c, s, axis, radius)
            if seg is None:
                continue
            length = float(np.linalg.norm(seg[1] - seg[0]))
            volume = math.pi * radius ** 2 * length + 4.0 / 3.0 * math.pi * radius ** 3
            if best is None or volume < best[0]:
                best = (volume, seg[0], seg[1], radius)
    _, p0, p1, radius = best
    return p0, p1, float(radius + padding)


def _volume(p0: np.ndarray, p1: np.ndarray, radius: float) -> float:
    return math.pi * radius ** 2 * float(np.linalg.norm(p1 - p0)) + 4.0 / 3.0 * math.pi * radius ** 3


# A link is split in two capsules when that saves at least this share of the single capsule's
# volume (its hull is an L or a housing beside an arm); more capsules per link would cost the
# kernels more than they save.
SPLIT_SAVING = 0.25
_SPLIT_QUANTILES = (0.25, 0.4, 0.5, 0.6, 0.75)


def fit_capsules(centres: np.ndarray, radii: np.ndarray, padding: float = 0.0,
                 pieces: tuple[np.ndarray, ...] = ()) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """One capsule holding every ball (`fit_capsule`), or two when two save `SPLIT_SAVING` of the
    volume: a plane across one of the balls' principal axes splits them, and each capsule holds
    the balls on its side and every piece (rows of ball indices: triangles, primitives) with a
    ball there. A piece is convex and wholly inside a capsule, so the two hold every piece (and a
    closed surface made of them, its inside too); balls in no piece are pieces of their own."""
    c = np.asarray(centres, dtype=float)
    s = np.asarray(radii, dtype=float)
    hull_c, hull_s = _hull(c, s)
    one = fit_capsule(hull_c, hull_s, padding)
    best, best_volume = [one], _volume(*one)
    if len(c) < 4:
        return best
    mid = hull_c.mean(axis=0)
    _, _, vt = np.linalg.svd(hull_c - mid, full_matrices=False)
    for axis in vt:
        t = (c - mid) @ axis
        for q in _SPLIT_QUANTILES:
            low = t <= np.quantile(t, q)
            sides = [low.copy(), ~low]
            for rows in pieces:
                for side, own in zip(sides, (low, ~low)):
                    side[rows[own[rows].any(axis=1)]] = True
            if any(side.sum() < 2 or side.all() for side in sides):
                continue
            parts = [fit_capsule(c[side], s[side], padding) for side in sides]
            volume = sum(_volume(*x) for x in parts)
            if volume < best_volume:
                best, best_volume = parts, volume
    return best if len(best) == 1 or best_volume <= (1.0 - SPLIT_SAVING) * _volume(*one) else [one]


_FITTED: dict[tuple, list[CapsuleFit]] = {}  # per URDF file (and its time stamp), chain and padding


def enclosing_capsules(robot: UrdfArm, padding: float, geom=None) -> list[CapsuleFit]:
    """One capsule per link with collision geometry, enclosing it with `padding` (m) to spare
    (checked here, point by point: a fit that does not hold raises ValueError). Fitted once per
    process for a URDF file, chain and padding (a study builds the same arm for every scene)."""
    key = None
    if geom is None and robot.urdf_path is not None:
        st = Path(robot.urdf_path).stat()
        key = (robot.urdf_path, st.st_size, st.st_mtime_ns, robot.joint_names, robot.package_dirs, float(padding))
        if key in _FITTED:
            return list(_FITTED[key])
        stored = _read_fits(key)
        if stored is not None:
            _FITTED[key] = stored
            return list(stored)
    fits = _fit_all(robot, padding, geom)
    if key is not None:
        _FITTED[key] = list(fits)
        _write_fits(key, fits)
    return fits


def _fits_file(key: tuple) -> Path:
    """Where the fits of `key` are kept between processes: beside the compiled kernels, keyed by
    the URDF file, the chain, the padding and this module's source (a change refits)."""
    from ft_ompl.kernels.cache import cache_dir

    source = Path(__file__).read_bytes()
    digest = hashlib.sha256(json.dumps([str(k) for k in key]).encode() + source).hexdigest()[:32]
    return cache_dir() / "capsules" / f"{digest}.json"


def _read_fits(key: tuple) -> list[CapsuleFit] | None:
    try:
        rows = json.loads(_fits_file(key).read_text(encoding="utf-8"))
        return [CapsuleFit(link=r["link"], frame=int(r["frame"]), p0=tuple(r["p0"]), p1=tuple(r["p1"]),
                           radius=float(r["radius"])) for r in rows]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _write_fits(key: tuple, fits: list[CapsuleFit]) -> None:
    path = _fits_file(key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")  # study workers may write the same fit
        tmp.write_text(json.dumps([f.__dict__ for f in fits]), encoding="utf-8")
        tmp.replace(path)
    except OSError:
        pass  # a read-only cache: the next process fits again


def pieces_enclosed(g: LinkGeometry, fits: list[tuple], padding: float = 0.0) -> bool:
    """Whether every ball of the link lies in one of the capsules (p0, p1, radius) with `padding`
    to spare, and every piece wholly in one capsule (so the convex piece does too)."""
    inside = np.stack([segment_point_distance(np.asarray(p0), np.asarray(p1), g.centres) + g.radii <= radius - padding + 1e-9
                       for p0, p1, radius in fits])  # (capsules, balls)
    return bool(inside.any(axis=0).all()) and all(inside[:, rows].all(axis=2).any(axis=0).all() for rows in g.pieces)


def _fit_all(robot: UrdfArm, padding: float, geom=None) -> list[CapsuleFit]:
    geom = collision_model(robot) if geom is None else geom
    if geom is None or not len(geom.geometryObjects):
        raise ValueError(f"{robot.name}: the URDF has no collision geometry to enclose")
    out = []
    for g in sorted(link_geometry(robot, geom), key=lambda g: g.frame):
        fits = fit_capsules(g.centres, g.radii, padding, g.pieces)
        if not pieces_enclosed(g, fits, padding):
            raise ValueError(f"{robot.name}: the capsules fitted to link {g.link} do not enclose it")
        out += [CapsuleFit(link=g.link, frame=g.frame, p0=tuple(map(float, p0)), p1=tuple(map(float, p1)), radius=radius)
                for p0, p1, radius in fits]
    return out


def urdf_adjacent_pairs(urdf: str | Path) -> set[frozenset[str]]:
    """The (parent link, child link) pairs of every joint of a URDF: links that touch at their joint."""
    root = ET.parse(urdf).getroot()
    out = set()
    for joint in root.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            out.add(frozenset((parent.get("link"), child.get("link"))))
    return out


def srdf_disabled_pairs(srdf: str | Path | None) -> set[frozenset[str]]:
    """The link pairs an SRDF's <disable_collisions> entries exclude (empty without a file)."""
    if srdf is None or not Path(srdf).is_file():
        return set()
    root = ET.parse(srdf).getroot()
    return {frozenset((e.get("link1"), e.get("link2"))) for e in root.iter("disable_collisions")
            if e.get("link1") and e.get("link2")}


def self_collision_pairs(robot: UrdfArm, capsules: tuple[LinkCapsule, ...], disabled: set[frozenset[str]],
                         adjacent: set[frozenset[str]]) -> tuple[tuple[int, int], ...]:
    """Capsule pairs to check for self-collision: on different frames, not adjacent links, not
    disabled, and apart at the reference configuration (a pair that overlaps there is a
    structural contact, as an SRDF's "Default" pairs)."""
    seg = robot.capsule_segments_at(robot.reference_configuration())
    pairs = []
    for i, ci in enumerate(capsules):
        for j in range(i + 1, len(capsules)):
            cj = capsules[j]
            names = frozenset((ci.link, cj.link))
            if ci.a == cj.a or names in disabled or names in adjacent:
                continue
            if float(segment_segment_distance(seg[i, 0], seg[i, 1], seg[j, 0], seg[j, 1])) > ci.radius + cj.radius:
                pairs.append((i, j))
    return tuple(pairs)
