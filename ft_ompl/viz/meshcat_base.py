"""Shared pieces of the meshcat viewer: the palette, the guarded meshcat import and the small
transforms the robot geometry, the scene and the page export all use. Colours are 0xRRGGBB;
lengths in the robot's unit; angles in radians.
"""

from __future__ import annotations


import numpy as np


__all__ = ["polyline", "segments", "ViewerUnavailable", "ROBOT", "JOINT", "START", "GOAL", "OBSTACLE", "NOMINAL", "RECOVERY", "LOCKED", "WINDOW", "SURFACE", "BLOCKED", "ALTERNATE", "REPLANNED", "GRID", "FRAME", "MESH", "AXES", "recovery_color", "coverage_color", "triad", "import_meshcat", "hex_color", "rgb_of", "translation", "rotation_from_to", "segment_frame", "pad3", "resample", "path_length"]

# Colours (0xRRGGBB).
ROBOT = 0x4a78b5
JOINT = 0x203a5c
START = 0x2ca02c
GOAL = 0xd62728
OBSTACLE = 0x8c8c8c
NOMINAL = 0x1f77b4
RECOVERY = 0xff7f0e
LOCKED = 0xff0000
WINDOW = 0xff9900
SURFACE = 0x9467bd
BLOCKED = 0x111111
ALTERNATE = 0xbcbd22
REPLANNED = 0xe377c2  # a recovery replanned for a plan without a certificate: not certified
GRID = 0xaaaaaa
FRAME = 0x999999  # the joint-space panel's bounding box
MESH = 0xd0d0d0  # URDF meshes
AXES = (0xd62728, 0x2ca02c, 0x1f5fbf)  # x, y, z axes (joint space, orientation triads)


class ViewerUnavailable(RuntimeError):
    """meshcat (or a mesh file it needs) is not available."""


def import_meshcat():
    """The meshcat modules, imported on first use."""
    try:
        import meshcat
        import meshcat.geometry as g
        from meshcat.animation import Animation
    except ImportError as exc:  # an optional layer: say what is missing, in one line
        raise ViewerUnavailable(f"the meshcat viewer needs the meshcat package (pip install meshcat): {exc}") from None
    return meshcat, g, Animation


def recovery_color(source: str) -> int:
    """The colour of a recovery path from `FailureView.source`: replanned ones stand apart."""
    return RECOVERY if source in ("certificate", "plan file") else REPLANNED


def triad(g, node, length: float) -> None:
    """x, y, z axes of length `length` from the node's origin, in the AXES colours."""
    pts = np.zeros((6, 3), dtype=np.float32)
    for i in range(3):
        pts[2 * i + 1, i] = length
    rgb = np.repeat(np.array([rgb_of(c) for c in AXES], dtype=np.float32), 2, axis=0)
    node.set_object(g.LineSegments(g.PointsGeometry(pts.T, color=rgb.T), g.LineBasicMaterial(vertexColors=True)))


def hex_color(color: int) -> str:
    return f"#{color:06x}"


def rgb_of(color: int) -> list[float]:
    return [(color >> 16 & 255) / 255.0, (color >> 8 & 255) / 255.0, (color & 255) / 255.0]


# --- transforms ------------------------------------------------------------------------------------


def translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = np.asarray(p, dtype=float)[:3]
    return T


def rotation_from_to(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A rotation taking unit vector a to the direction of b (Rodrigues)."""
    a = np.asarray(a, dtype=float) / np.linalg.norm(a)
    nb = float(np.linalg.norm(b))
    if nb == 0.0:
        return np.eye(3)
    b = np.asarray(b, dtype=float) / nb
    v = np.cross(a, b)
    c = float(a @ b)
    if c < -1.0 + 1e-12:  # opposite: turn by π about any axis orthogonal to a
        axis = np.cross(a, [1.0, 0, 0]) if abs(a[0]) < 0.9 else np.cross(a, [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def segment_frame(p0, p1) -> tuple[np.ndarray, float]:
    """Transform whose local +Y runs from p0 towards p1, origin at p0; and the length."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    T = np.eye(4)
    T[:3, :3] = rotation_from_to([0, 1.0, 0], p1 - p0)
    T[:3, 3] = p0
    return T, float(np.linalg.norm(p1 - p0))


def pad3(p) -> np.ndarray:
    out = np.zeros(3)
    p = np.asarray(p, dtype=float)
    out[: len(p)] = p
    return out


def resample(q: np.ndarray, count: int) -> np.ndarray:
    """`count` configurations evenly spaced by joint-space arc length along the polyline q."""
    if len(q) == 1 or count <= 1:
        return np.repeat(q[:1], max(count, 1), axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    if s[-1] == 0:
        return np.repeat(q[:1], count, axis=0)
    t = np.linspace(0.0, s[-1], count)
    return np.column_stack([np.interp(t, s, q[:, j]) for j in range(q.shape[1])])


def path_length(q: np.ndarray | None) -> float:
    return 0.0 if q is None or len(q) < 2 else float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum())


def coverage_color(count: int, low: int, high: int) -> int:
    """The nominal path's colour where `count` of `high` failure-prone joints are recoverable
    (`low` of them everywhere, the tolerated ones): from orange at `low` to NOMINAL at `high`."""
    w = 1.0 if high <= low else (count - low) / (high - low)
    rgb = [round(255 * ((1 - w) * x + w * y)) for x, y in zip(rgb_of(RECOVERY), rgb_of(NOMINAL))]
    return (rgb[0] << 16) | (rgb[1] << 8) | rgb[2]


def polyline(g, node, pts: np.ndarray, color: int, *, points: float = 0.0, opacity: float = 1.0) -> None:
    pts = np.asarray(pts, dtype=np.float32)
    if len(pts) < 1:
        return
    mat = g.LineBasicMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)
    if len(pts) >= 2:
        node["line"].set_object(g.Line(g.PointsGeometry(pts.T), mat))
    if points > 0:  # meshcat's PointsMaterial always uses vertex colours: give them
        rgb = np.tile(np.array(rgb_of(color), dtype=np.float32)[:, None], (1, len(pts)))
        node["points"].set_object(g.Points(g.PointsGeometry(pts.T, color=rgb), g.PointsMaterial(size=points)))


def segments(g, node, polylines: list[np.ndarray], color: int, opacity: float = 1.0) -> None:
    pairs = [np.stack([p[:-1], p[1:]], axis=1).reshape(-1, p.shape[1]) for p in polylines if len(p) >= 2]
    if not pairs:
        return
    pts = np.vstack(pairs).astype(np.float32)
    node.set_object(g.LineSegments(g.PointsGeometry(pts.T),
                                   g.LineBasicMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)))
