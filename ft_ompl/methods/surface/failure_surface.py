"""Failure surfaces, the certificate they give, and recovery along them (docs/design.md §2, §6).

A failure surface over a window g(v), v in [0, 1], is S(u, v) = θs + H(u; v)·(g(v) − θs), with
H(u) = u in every joint but one shaped joint j, whose H is a monotone Hermite curve (see
`ft_ompl.checking.monotonic`). g and the shape parameters are interpolated linearly between the window
samples. Every S(·, v) is monotone in every joint, so the level set S_i = c of a locked joint i
is a graph over v and runs from the failure point to the goal edge u = 1 — the recovery path.

Construction over a window (`ft_ompl.methods.surface.construction.build_surface`): linear
paths first, monotone quadratics in one joint where they collide, then the continuity rule
(`ft_ompl.methods.surface.continuity`), which makes the sampled certificate cover the surface
at the resolution in both directions; in conservative (continuum) mode every cell between
neighbouring checked paths is certified with the per-link bounds (`ft_ompl.checking.continuum`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ft_ompl.robot.kinematics import Kinematics, TaskPoint
from ft_ompl.checking.monotonic import Shapes, hermite, path_states
from ft_ompl.checking.validation import PathValidator, densify, point_at_fraction
from ft_ompl.plans.certificate import RecoveryPath

__all__ = ["FailureSurface", "RecoveryPath", "recover"]



@dataclass(frozen=True, kw_only=True, eq=False)
class FailureSurface:
    """S(u, v) over a window. Arrays in radians; `shape_joint` is -1 when all paths are linear."""

    theta_s: np.ndarray
    samples: np.ndarray  # (K, n) window samples g(v_k)
    v: np.ndarray  # (K,)
    crossing: dict[int, int]
    shape_joint: int
    s0: np.ndarray  # (K,)
    s1: np.ndarray  # (K,)

    @property
    def shapes(self) -> Shapes:
        joint = np.where((self.shape_joint >= 0) & ~((self.s0 == 1.0) & (self.s1 == 1.0)), self.shape_joint, -1)
        return Shapes(joint=joint.astype(int), s0=self.s0.copy(), s1=self.s1.copy())

    @property
    def box(self) -> np.ndarray:
        """(n, 2) the failure hypercuboid V: bounding box of θs and the window."""
        pts = np.vstack([self.samples, self.theta_s])
        return np.column_stack([pts.min(axis=0), pts.max(axis=0)])

    # --- evaluation ------------------------------------------------------------------------------
    def _interp(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Goal configurations (V, n) and slopes (V,), (V,) at parameters v (V,)."""
        v = np.clip(np.atleast_1d(np.asarray(v, dtype=float)), 0.0, 1.0)
        k = np.clip(np.searchsorted(self.v, v, side="right") - 1, 0, len(self.v) - 2)
        span = self.v[k + 1] - self.v[k]
        lam = np.where(span > 0, (v - self.v[k]) / np.where(span > 0, span, 1.0), 0.0)
        g = self.samples[k] + lam[:, None] * (self.samples[k + 1] - self.samples[k])
        s0 = self.s0[k] + lam * (self.s0[k + 1] - self.s0[k])
        s1 = self.s1[k] + lam * (self.s1[k + 1] - self.s1[k])
        return g, s0, s1

    def evaluate(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """S(u, v) for matching arrays u, v (M,) -> (M, n)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        if len(self.v) == 1:
            g, s0, s1 = self.samples[[0] * len(u)], self.s0[[0] * len(u)], self.s1[[0] * len(u)]
        else:
            g, s0, s1 = self._interp(v)
        out = self.theta_s + u[:, None] * (g - self.theta_s)
        if self.shape_joint >= 0:
            j = self.shape_joint
            out[:, j] = self.theta_s[j] + hermite(u, s0, s1) * (g[:, j] - self.theta_s[j])
        return out

    def path(self, v: float, resolution: float) -> np.ndarray:
        """S(·, v) sampled so consecutive states differ by at most `resolution` in every joint."""
        g, s0, s1 = self._interp(np.array([v])) if len(self.v) > 1 else (self.samples[:1], self.s0[:1], self.s1[:1])
        shapes = Shapes(joint=np.array([self.shape_joint]), s0=s0, s1=s1)
        steps = np.abs(g[0] - self.theta_s).max() * float(shapes.slope_max()[0])
        count = int(max(2, math.ceil(steps / resolution - 1e-12) + 1))
        return path_states(self.theta_s, g, shapes, np.linspace(0.0, 1.0, count))[0]

    def sample_paths(self, resolution: float) -> list[np.ndarray]:
        """The path of every window sample (one configuration list per v)."""
        return [self.path(float(v), resolution) for v in self.v]

    # --- recovery --------------------------------------------------------------------------------
    def solve_u(self, joint: int, value: float, v: np.ndarray) -> np.ndarray:
        """u (V,) with S_joint(u, v) = value, by bisection (S_joint is monotone in u)."""
        v = np.atleast_1d(np.asarray(v, dtype=float))
        lo, hi = np.zeros(len(v)), np.ones(len(v))
        if len(self.v) > 1:
            g, s0, s1 = self._interp(v)
        else:
            g, s0, s1 = self.samples[[0] * len(v)], self.s0[[0] * len(v)], self.s1[[0] * len(v)]
        increasing = g[:, joint] >= self.theta_s[joint]
        theta_j, delta = self.theta_s[joint], g[:, joint] - self.theta_s[joint]
        shaped = joint == self.shape_joint
        if not shaped:  # S_joint is linear in u: the root in closed form (what the bisection converges to)
            with np.errstate(divide="ignore", invalid="ignore"):
                u = np.clip((value - theta_j) / delta, 0.0, 1.0)
            return np.where(delta == 0.0, np.where(theta_j < value, 1.0, 0.0), u)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            # = self.evaluate(mid, v)[:, joint], with the interpolation of v done once
            s = theta_j + (hermite(mid, s0, s1) if shaped else mid) * delta
            below = np.where(increasing, s < value, s > value)
            lo = np.where(below, mid, lo)
            hi = np.where(below, hi, mid)
        return 0.5 * (lo + hi)

    def level_crossings(self, joint: int, value: float) -> np.ndarray:
        """v where the window polyline has g_joint(v) = value (sorted)."""
        g = self.samples[:, joint] - value
        out = []
        for k in range(len(g) - 1):
            a, b = g[k], g[k + 1]
            if a == 0.0:
                out.append(self.v[k])
            elif a * b < 0:
                out.append(self.v[k] + (self.v[k + 1] - self.v[k]) * a / (a - b))
        if g[-1] == 0.0:
            out.append(self.v[-1])
        return np.array(out)


class _NumpyLevel:
    """The level-set operations `recover` walks with, in numpy. The run-time
    `ft_ompl.methods.surface.level_walk.LevelWalker` has the same four methods, compiled, with the same results
    to the last bit, and passes itself as `recover`'s `level`."""

    def __init__(self, surface: FailureSurface, resolution: float) -> None:
        self.surface, self.resolution = surface, resolution

    def path(self, v: float) -> np.ndarray:
        return self.surface.path(v, self.resolution)

    def level_crossings(self, joint: int, value: float) -> np.ndarray:
        return self.surface.level_crossings(joint, value)

    def solve_u(self, joint: int, value: float, v: np.ndarray) -> np.ndarray:
        return self.surface.solve_u(joint, value, v)

    def walk(self, joint: int, value: float, v0: float, v1: float, u0: float) -> np.ndarray:
        return _level_walk(self.surface, joint, value, v0, v1, u0, self.resolution)


def recover(surface: FailureSurface, nominal_v: float, t: float, joint: int, *, validator: PathValidator,
            kin: Kinematics, goal: TaskPoint, level=None) -> RecoveryPath:
    """Lock `joint` at the configuration reached at fraction t (by joint-space length) of the
    nominal path S(·, nominal_v) as executed (sampled at the resolution and followed linearly),
    and follow the level set S_joint = const to the goal edge, then onto the goal manifold (IK of
    the locked arm from the window polyline point). `level`: the level-set operations at the
    validator's resolution (default numpy; `LevelWalker` for the run-time's compiled ones)."""
    level = level or _NumpyLevel(surface, validator.resolution)
    nominal = level.path(nominal_v)
    q_fail, k = point_at_fraction(nominal, t)
    value = float(q_fail[joint])
    theta_j = float(surface.theta_s[joint])
    g_nom = nominal[-1]
    tol = 1e-12 * max(1.0, abs(value))

    if abs(g_nom[joint] - theta_j) <= tol:
        # The nominal path never moves this joint: keep following it.
        path = np.vstack([q_fail, nominal[k + 1 :]])
    elif abs(value - theta_j) <= tol:
        # Locked at its start value (the failure is at θs): take the path of the window's crossing.
        v1 = float(surface.v[surface.crossing[joint]]) if joint in surface.crossing else float(
            level.level_crossings(joint, value)[0])
        path = np.vstack([q_fail, level.path(v1)])
    else:
        crossings = level.level_crossings(joint, value)
        if crossings.size == 0:
            return RecoveryPath(joint=joint, value=value, t=t, configurations=q_fail[None], valid=False,
                                reason="the window has no goal configuration with this joint value")
        v1 = float(crossings[np.argmin(np.abs(crossings - nominal_v))])
        u_f = float(level.solve_u(joint, value, np.array([nominal_v]))[0])
        path = np.vstack([q_fail, level.walk(joint, value, nominal_v, v1, u_f)])
    return land_and_check(path, joint, value, t, validator=validator, kin=kin, goal=goal)


def land_and_check(path: np.ndarray, joint: int, value: float, t: float, *, validator: PathValidator,
                   kin: Kinematics, goal: TaskPoint) -> RecoveryPath:
    """The end of every level-set recovery: the joint set exactly to `value` (rad) on the walked
    states, a landing exactly on the goal manifold by IK of the locked arm, and the independent
    check of the whole polyline at the validator's resolution."""
    path[:, joint] = value
    result = kin.solve_ik(goal, path[-1], locked_joint=joint, max_iterations=40)
    if result.converged:
        landing = result.q.copy()
        landing[joint] = value
        path = np.vstack([path, landing])
    valid = validator.check_polyline(path) if result.converged else False
    reason = "" if valid else ("no goal configuration on this level" if not result.converged else "recovery path collides")
    return RecoveryPath(joint=joint, value=value, t=t, configurations=densify(path, validator.resolution), valid=valid,
                        reason=reason)


def _level_walk(surface: FailureSurface, joint: int, value: float, v0: float, v1: float, u0: float,
                res: float) -> np.ndarray:
    """States S(u(v), v) for v from v0 to v1 with S_joint = value, refined to the resolution."""
    between = surface.v[(surface.v > min(v0, v1)) & (surface.v < max(v0, v1))]
    vs = np.unique(np.concatenate([[v0, v1], between]))
    if v1 < v0:
        vs = vs[::-1]
    u = surface.solve_u(joint, value, vs)
    for _ in range(20):
        u[0] = u0
        u[-1] = 1.0
        q = surface.evaluate(u, vs)
        gaps = np.abs(np.diff(q, axis=0)).max(axis=1)
        coarse = np.nonzero(gaps > res)[0]
        if coarse.size == 0:
            return q
        mids = 0.5 * (vs[coarse] + vs[coarse + 1])
        # Only the new v need solving (solve_u works element by element: the same u as solving all).
        u = np.insert(u, coarse + 1, surface.solve_u(joint, value, mids))
        vs = np.insert(vs, coarse + 1, mids)
    u[0], u[-1] = u0, 1.0
    return refine_steep_level(surface, joint, value, u, vs, surface.evaluate(u, vs), res)


def refine_steep_level(surface: FailureSurface, joint: int, value: float, u: np.ndarray, vs: np.ndarray,
                       q: np.ndarray, res: float, rounds: int = 60) -> np.ndarray:
    """Finish a level walk (states q at (u, vs) on S_joint = value) whose gaps halving v could not
    close: a lock within a hair of θs runs along the edge u ≈ 0 and climbs to the goal edge in a
    sliver of v narrower than twenty halvings, so the walk jumped across the surface, off it.
    Each gap left is halved in u instead: the state at u = (u_a + u_b)/2 on the level, its v found
    by bisection between v_a and v_b (S_joint is monotone in u along every path, so the level
    crosses that interval). A gap with no crossing, or already below 1e-15 in u, is left as it is
    (the collision check of the recovery then judges the straight segment)."""
    for _ in range(rounds):
        gaps = np.abs(np.diff(q, axis=0)).max(axis=1)
        coarse = np.nonzero((gaps > res) & (np.abs(np.diff(u)) > 1e-15))[0]
        if coarse.size == 0:
            break
        um = 0.5 * (u[coarse] + u[coarse + 1])
        lo, hi = vs[coarse].copy(), vs[coarse + 1].copy()
        f_lo = surface.evaluate(um, lo)[:, joint] - value
        f_hi = surface.evaluate(um, hi)[:, joint] - value
        ok = f_lo * f_hi <= 0.0
        if not ok.any():
            break
        coarse, um, lo, hi, f_lo = coarse[ok], um[ok], lo[ok], hi[ok], f_lo[ok]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            same = (surface.evaluate(um, mid)[:, joint] - value) * f_lo > 0.0
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        vm = 0.5 * (lo + hi)
        q = np.insert(q, coarse + 1, surface.evaluate(um, vm), axis=0)
        u, vs = np.insert(u, coarse + 1, um), np.insert(vs, coarse + 1, vm)
    return q


