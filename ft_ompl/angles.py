"""Angles on the circle and configurations on the torus.

Joints without limits wrap: their values are equal modulo 2π. Joints with limits do not.
`wraps` is always an (n,) bool array (see `Robot.wraps`).

`wrap_angle` is the scalar, compiled (numba) form of `wrap_to_pi` for use inside kernels; it
computes the same expression in the same order, so kernel and numpy results agree bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["TWO_PI", "wrap_to_pi", "torus_difference", "torus_distance", "nearest_representative", "wrap_angle",
           "union_length", "circle_union_length"]

TWO_PI = 2.0 * np.pi


def wrap_to_pi(x: np.ndarray) -> np.ndarray:
    """Angles mapped into [-π, π)."""
    return (np.asarray(x) + np.pi) % TWO_PI - np.pi


def torus_difference(a: np.ndarray, b: np.ndarray, wraps: np.ndarray) -> np.ndarray:
    """a - b with wrapping joints reduced into [-π, π) (broadcasts over leading axes)."""
    diff = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return np.where(wraps, wrap_to_pi(diff), diff)


def torus_distance(a: np.ndarray, b: np.ndarray, wraps: np.ndarray) -> np.ndarray:
    """Euclidean length of `torus_difference(a, b)` over the last axis."""
    return np.linalg.norm(torus_difference(a, b, wraps), axis=-1)


def nearest_representative(q: np.ndarray, reference: np.ndarray, wraps: np.ndarray) -> np.ndarray:
    """The copy of q (shifted by multiples of 2π in wrapping joints) nearest to `reference`."""
    return np.asarray(reference, dtype=float) + torus_difference(q, reference, wraps)


@njit(cache=True)
def wrap_angle(x: float) -> float:
    """One angle (rad) mapped into [-π, π) (compiled `wrap_to_pi`)."""
    return (x + np.pi) % (2.0 * np.pi) - np.pi


def union_length(intervals: list[tuple[float, float]]) -> float:
    """Measure of a union of intervals [a, b] on the line."""
    if not intervals:
        return 0.0
    intervals = sorted(intervals)
    total, (lo, hi) = 0.0, intervals[0]
    for a, b in intervals[1:]:
        if a > hi:
            total += hi - lo
            lo, hi = a, b
        else:
            hi = max(hi, b)
    return total + hi - lo


def circle_union_length(intervals: list[tuple[float, float]]) -> float:
    """Measure of a union of arcs [a, b] on the circle (b - a >= 2π covers everything)."""
    pieces = []
    for a, b in intervals:
        if b - a >= TWO_PI:
            return TWO_PI
        a0 = a % TWO_PI
        b0 = a0 + (b - a)
        if b0 <= TWO_PI:
            pieces.append((a0, b0))
        else:
            pieces += [(a0, TWO_PI), (0.0, b0 - TWO_PI)]
    return min(TWO_PI, union_length(pieces))
