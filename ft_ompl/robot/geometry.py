"""A link's collision capsule (`LinkCapsule`), and the closest-distance primitives between
points and segments, batched over leading axes.

All functions broadcast: inputs are (..., d) arrays for any d (2 for planar arms, 3 in space).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LinkCapsule", "segment_point_distance", "segment_segment_distance"]


@dataclass(frozen=True, kw_only=True)
class LinkCapsule:
    """Collision capsule of one link, rigid in the frame of joint `a` (1-based; 0 means the fixed
    base), so it moves with joints 1..a.

    A chain capsule (p0 and p1 None, the capsule model) is the segment between chain points `a`
    and `a + 1` (chain points as in `Robot.chain_points_at`: 0 the base origin, k = 1..n the
    origin of joint k, n + 1 the tip). An enclosing capsule of a URDF link (`link`) is the
    segment p0–p1 given in that frame's coordinates (metres)."""

    a: int
    radius: float
    p0: tuple[float, float, float] | None = None
    p1: tuple[float, float, float] | None = None
    link: str = ""

    @property
    def b(self) -> int:
        """The chain point a chain capsule ends at."""
        return self.a + 1

    @property
    def on_chain(self) -> bool:
        return self.p0 is None


_EPS = 1e-300


def segment_point_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance from points c to segments [a, b] (degenerate segments are points)."""
    ab = b - a
    ac = c - a
    den = np.einsum("...i,...i->...", ab, ab)
    t = np.clip(np.einsum("...i,...i->...", ac, ab) / np.maximum(den, _EPS), 0.0, 1.0)
    diff = ac - t[..., None] * ab
    return np.sqrt(np.einsum("...i,...i->...", diff, diff))


def segment_segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision
    Detection, section 5.1.9), vectorised; degenerate segments are handled as points.

    Exact to rounding, except for nearly parallel segments, where the cancellation in
    a·e - b² limits it to about 1e-8 of the segment lengths."""
    p1, q1, p2, q2 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (p1, q1, p2, q2)))
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
    a_ok = a > _EPS
    e_ok = e > _EPS
    a_safe = np.where(a_ok, a, 1.0)
    e_safe = np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    # General case: closest point of the infinite lines, clamped onto segment 1. For (nearly)
    # parallel segments any s works once t is clamped and s recomputed below, so take s = 0.
    parallel = denom <= 1e-14 * a * e
    s = np.where(parallel, 0.0, (b * f - c * e) / np.where(parallel, 1.0, denom))
    s = np.clip(s, 0.0, 1.0)
    t = (b * s + f) / e_safe
    # Re-clamp t and recompute s where t left [0, 1].
    s = np.where(t < 0.0, np.clip(-c / a_safe, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a_safe, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    # Degenerate segments.
    s = np.where(a_ok, np.where(e_ok, s, np.clip(-c / a_safe, 0.0, 1.0)), 0.0)
    t = np.where(e_ok, np.where(a_ok, t, np.clip(f / e_safe, 0.0, 1.0)), 0.0)
    diff = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    dist = np.sqrt(np.einsum("...i,...i->...", diff, diff))
    # For (nearly) parallel segments s = 0 is only optimal up to rounding; there the answer is
    # attained at an end point, so take the best end-point distance as well.
    ends = np.minimum(
        np.minimum(segment_point_distance(p2, q2, p1), segment_point_distance(p2, q2, q1)),
        np.minimum(segment_point_distance(p1, q1, p2), segment_point_distance(p1, q1, q2)),
    )
    return np.where(parallel, np.minimum(dist, ends), dist)
