"""The planar 3R closed form: every configuration of a task point x from the end-link angle
φ = q1 + q2 + q3 (DESIGN.md section 4).

The wrist w = x − l3 (cos φ, sin φ) is reached by the two-link arm (l1, l2) on either elbow
branch (elbow = ±1: q2 = ±arccos(...)). This module is the one home of that closed form; the
self-motion tracer (`ft_ompl.selfmotion.planar3r_manifolds`, its fast path and the generic
tracer's test oracle), its compiled resampler (`resample`) and the workspace preimage
(`ft_ompl.workspace.preimage`) and the workspace's candidate boundaries
(`ft_ompl.workspace.candidates`: tip positions, singular sub-arm configurations) all use it.

Angles in radians; lengths in the arm's unit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ft_ompl.angles import TWO_PI, nearest_angle, wrap_to_pi

__all__ = ["phi_intervals", "wrist_through_base", "configurations", "elbow_cosine", "shoulder_angle",
           "tip", "singular_partner",
           "configuration_into", "resample"]


def phi_intervals(links: tuple[float, float, float], x: np.ndarray) -> list[tuple[float, float]] | None:
    """Intervals of φ where the wrist x - l3 (cos φ, sin φ) is reachable by the first two links.

    Returns None for the whole circle, [] when no φ works, else a list of [a, b] (b > a,
    radians, possibly extending past π)."""
    l1, l2, l3 = links
    r = float(np.hypot(*x))
    rmin, rmax = abs(l1 - l2), l1 + l2
    # |w|² = r² + l3² - 2 r l3 cos(φ - θ): reachable while rmin <= |w| <= rmax.
    theta = math.atan2(x[1], x[0])
    if r < 1e-15:
        ok = rmin <= l3 <= rmax
        return None if ok else []

    def cos_bound(radius: float) -> float:
        return (r * r + l3 * l3 - radius * radius) / (2 * r * l3)

    c_hi = cos_bound(rmin)  # |w| >= rmin  <=>  cos(φ-θ) <= c_hi
    c_lo = cos_bound(rmax)  # |w| <= rmax  <=>  cos(φ-θ) >= c_lo
    # Allowed set of ψ = φ - θ: c_lo <= cos ψ <= c_hi.
    if c_lo > 1 + 1e-15 or c_hi < -1 - 1e-15 or c_lo > c_hi:
        return []
    a_hi = math.acos(min(1.0, max(-1.0, c_hi)))  # cos ψ <= c_hi  <=>  |ψ| >= a_hi
    a_lo = math.acos(min(1.0, max(-1.0, c_lo)))  # cos ψ >= c_lo  <=>  |ψ| <= a_lo
    if c_hi >= 1 and c_lo <= -1:
        return None
    if c_hi >= 1:  # only the outer bound: |ψ| <= a_lo
        return [(theta - a_lo, theta + a_lo)]
    if c_lo <= -1:  # only the inner bound: |ψ| >= a_hi
        return [(theta + a_hi, theta + TWO_PI - a_hi)]
    return [(theta + a_hi, theta + a_lo), (theta - a_lo, theta - a_hi)]


def wrist_through_base(links: tuple[float, float, float], x: np.ndarray) -> bool:
    l1, l2, l3 = links
    tol = 1e-9 * (l1 + l2 + l3)
    return abs(l1 - l2) < tol and abs(float(np.hypot(*x)) - l3) < tol


def configurations(links: tuple[float, float, float], x: np.ndarray, phi: np.ndarray,
                     elbow: float | np.ndarray) -> np.ndarray:
    """(K, 3) configurations (rad) for end-link angles phi (K,) on elbow branches elbow = ±1."""
    l1, l2, l3 = links
    wx = x[0] - l3 * np.cos(phi)
    wy = x[1] - l3 * np.sin(phi)
    q2 = elbow * np.arccos(elbow_cosine(l1, l2, wx, wy))
    q1 = shoulder_angle(l1, l2, np.arctan2(wy, wx), q2)
    q3 = phi - q1 - q2
    return np.column_stack([q1, q2, q3])


def elbow_cosine(l1: float, l2: float, wx: np.ndarray, wy: np.ndarray) -> np.ndarray:
    """cos q2 of the two-link arm (l1, l2) reaching the wrist (wx, wy), clipped into [-1, 1]."""
    return np.clip((wx * wx + wy * wy - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0)


def shoulder_angle(l1: float, l2: float, wrist_angle: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """q1 of the two-link arm (l1, l2) with elbow angle q2 whose wrist lies in the direction
    `wrist_angle` (rad) from the base."""
    return wrist_angle - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))


def tip(links: tuple[float, float, float], q1: np.ndarray, q2: np.ndarray, q3: np.ndarray) -> np.ndarray:
    """Tip positions (..., 2) of the planar 3R at joint angles q1, q2, q3 (rad, broadcast)."""
    l1, l2, l3 = links
    a1 = q1
    a2 = q1 + q2
    a3 = a2 + q3
    return np.stack([l1 * np.cos(a1) + l2 * np.cos(a2) + l3 * np.cos(a3),
                     l1 * np.sin(a1) + l2 * np.sin(a2) + l3 * np.sin(a3)], axis=-1)


def singular_partner(links: tuple[float, float, float], j: int, v: np.ndarray) -> tuple[int, int, list[np.ndarray]]:
    """With joint j held at v, the two values of the partner joint that make the other two joints'
    sub-arm singular (the self-motion is then tangent to q_j = v: n_J,j = 0), and the joint that
    turns along the resulting arc. Returns (partner, free, [value_a, value_b])."""
    l1, l2, l3 = links
    v = np.asarray(v, dtype=float)
    if j == 0:  # joints 2, 3 straight or folded; joint 2 turns
        return 2, 1, [np.zeros_like(v), np.full_like(v, math.pi)]
    if j == 1:  # base, joint 3 and tip collinear; joint 1 turns
        a = np.arctan2(l2 * np.sin(v), l1 + l2 * np.cos(v)) - v
        return 2, 0, [wrap_to_pi(a), wrap_to_pi(a + math.pi)]
    # j == 2: base, joint 2 and tip collinear; joint 1 turns
    a = -np.arctan2(l3 * np.sin(v), l2 + l3 * np.cos(v))
    return 1, 0, [wrap_to_pi(a), wrap_to_pi(a + math.pi)]


# --- compiled: the curve resampled at equal joint-space arc length -----------------------------------


@njit(cache=True)
def configuration_into(l1, l2, l3, x, y, phi, elbow, out):
    """The configuration (3,) into out for the end-link angle phi on elbow branch elbow (±1)
    (compiled `configurations` for one angle)."""
    wx = x - l3 * np.cos(phi)
    wy = y - l3 * np.sin(phi)
    c2 = min(1.0, max(-1.0, (wx * wx + wy * wy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)))
    q2 = elbow * np.arccos(c2)
    q1 = np.arctan2(wy, wx) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    out[0] = q1
    out[1] = q2
    out[2] = phi - q1 - q2


@njit(cache=True)
def resample(l1, l2, l3, x, y, phi, elbow, step, closed):
    """Samples (K, 3) at equal joint-space arc length ~ step along the closed-form curve through
    the end-link angles `phi` on elbow branches `elbow` (±1), continuous (unwrapped).

    The φ grid is refined where a chord exceeds step/2 (q1 turns fast when the wrist passes near
    the base); samples are then placed by arc length and evaluated exactly."""
    n = phi.shape[0]
    q = np.empty((n, 3))
    tmp = np.empty(3)
    for k in range(n):
        configuration_into(l1, l2, l3, x, y, phi[k], elbow[k], q[k])
        if k:
            for i in range(3):
                q[k, i] = nearest_angle(q[k, i], q[k - 1, i])
    for _ in range(16):
        extra = 0
        for k in range(n - 1):
            d2 = 0.0
            for i in range(3):
                d2 += (q[k + 1, i] - q[k, i]) ** 2
            if elbow[k] == elbow[k + 1] and d2 > 0.25 * step * step:
                extra += 1
        if extra == 0:
            break
        phi2 = np.empty(n + extra)
        el2 = np.empty(n + extra)
        q2 = np.empty((n + extra, 3))
        j = 0
        for k in range(n):
            phi2[j] = phi[k]
            el2[j] = elbow[k]
            for i in range(3):  # element-wise: an array-slice copy costs seconds of compiling
                q2[j, i] = q[k, i]
            j += 1
            if k < n - 1:
                d2 = 0.0
                for i in range(3):
                    d2 += (q[k + 1, i] - q[k, i]) ** 2
                if elbow[k] == elbow[k + 1] and d2 > 0.25 * step * step:
                    phi2[j] = 0.5 * (phi[k] + phi[k + 1])
                    el2[j] = elbow[k]
                    configuration_into(l1, l2, l3, x, y, phi2[j], el2[j], tmp)
                    for i in range(3):
                        q2[j, i] = nearest_angle(tmp[i], q[k, i])
                    j += 1
        phi, elbow, q, n = phi2, el2, q2, n + extra
    s = np.empty(n)  # np.empty, not np.zeros: one allocator to compile
    s[0] = 0.0
    for k in range(n - 1):
        d2 = 0.0
        for i in range(3):
            d2 += (q[k + 1, i] - q[k, i]) ** 2
        s[k + 1] = s[k] + np.sqrt(d2)
    total = s[n - 1]
    if total < 1e-12:
        return q[:1].copy()
    count = max(1, int(np.rint(total / step)))  # np.round(x) is rint, without its compiling
    size = count if closed else count + 1
    out = np.empty((size, 3))
    k = 0
    for m in range(size):
        target = total * m / count
        while k < n - 2 and s[k + 1] <= target:
            k += 1
        seg = s[k + 1] - s[k]
        frac = (target - s[k]) / seg if seg > 0 else 0.0
        phi_t = phi[k] + frac * (phi[k + 1] - phi[k])
        el = elbow[k] if (elbow[k] == elbow[k + 1] or frac < 0.5) else elbow[k + 1]
        configuration_into(l1, l2, l3, x, y, phi_t, el, tmp)
        for i in range(3):
            ref = q[k, i] + frac * (q[k + 1, i] - q[k, i])
            out[m, i] = nearest_angle(tmp[i], ref)
    return out
