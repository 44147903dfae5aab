"""Building a failure surface over a window (docs/design.md §6): `build_surface`.

Linear paths first; where one collides, monotone quadratics in one joint j (coarse-to-fine α),
the same j for the whole surface, switching to the next joint and redoing the failed samples
when some sample cannot be connected. Then the paths between neighbouring samples are checked by
the continuity rule (`ft_ompl.methods.surface.continuity`), so that checked paths are at most the
collision resolution apart everywhere. The surface itself, and recovery along it, are
`ft_ompl.methods.surface.failure_surface`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ft_ompl.checking.monotonic import Shapes, cubic_order, quadratic_order
from ft_ompl.checking.validation import PathValidator
from ft_ompl.methods.surface.continuity import STOPPED, TIME_LIMIT, between_paths_ok, check_paths_in_batches
from ft_ompl.methods.surface.failure_surface import FailureSurface
from ft_ompl.selfmotion.necessary import Window

__all__ = ["SurfaceOutcome", "SurfaceCache", "build_surface"]


@dataclass
class SurfaceOutcome:
    """What one surface attempt produced, and its counts."""

    surface: FailureSurface | None
    reason: str = ""
    needed_shape: bool = False
    joints_tried: list[int] = field(default_factory=list)


def _joint_order(theta: np.ndarray, goals: np.ndarray) -> list[int]:
    """Joints to carry the non-linear shape, largest mean |Δ| at the failed samples first
    (a joint that barely moves has no room to bend)."""
    spread = np.abs(goals - theta).mean(axis=0)
    return [int(j) for j in np.argsort(-spread, kind="stable") if spread[j] > 1e-9]


def _shape_candidates(levels: int, families: tuple[str, ...]) -> list[np.ndarray]:
    """Batches of (s0, s1) slopes in search order: the extreme quadratics first (α = ±Δ, then
    ±Δ/2), then the finer dyadic levels, then the cubics if enabled."""
    groups: list[np.ndarray] = []
    if "quadratic" in families:
        order = [c for c in quadratic_order(levels) if c != 0.0]  # c = 0 is the linear path
        groups.append(np.array([(1 + c, 1 - c) for c in order[:4]]))
        if len(order) > 4:
            groups.append(np.array([(1 + c, 1 - c) for c in order[4:]]))
    if "cubic" in families:
        groups.append(np.array(cubic_order(max(1, levels - 1))))
    return groups


@dataclass
class SurfaceCache:
    """Path-check results shared by the windows of one start θs (keyed by θs and goal sample).

    linear: (θs, key) -> the linear path is valid.
    shape: (θs, key, joint) -> the (s0, s1) found for that joint, or None if none works.
    """

    linear: dict = field(default_factory=dict)
    shape: dict = field(default_factory=dict)

    def blocked(self, theta_key: bytes, key, joints: list[int]) -> bool:
        """Known to be unconnectable by every joint's shapes."""
        return bool(joints) and all(self.shape.get((theta_key, key, j), 1) is None for j in joints)


def build_surface(window: Window, validator: PathValidator, *, alpha_levels: int = 4,
                  shapes: tuple[str, ...] = ("quadratic",), should_stop: Callable[[], bool] = lambda: False,
                  cache: SurfaceCache | None = None) -> SurfaceOutcome:
    """Try to build a failure surface over `window` (see the module docstring).

    Failed samples are visited in v order, those already known to be hard first; each first
    tries its neighbour's shape (which keeps the surface smooth and costs one path), then the
    candidates in search order, in batches. A sample with no valid shape in joint j sends the
    search to the next joint at once. With a `cache`, results for goal samples that another
    window of the same θs already checked are reused (same θs and goal sample: same paths).
    """
    theta = window.theta_s
    goals = window.samples
    count = len(goals)
    cache = cache if cache is not None else SurfaceCache()
    tkey = theta.tobytes()
    keys = window.keys or (None,) * count
    outcome = SurfaceOutcome(surface=None)
    # Linear paths (cached ones reused).
    ok = np.zeros(count, dtype=bool)
    todo = []
    for k, key in enumerate(keys):
        hit = cache.linear.get((tkey, key)) if key is not None else None
        if hit is None:
            todo.append(k)
        else:
            ok[k] = hit
    if todo:
        idx = np.array(todo)
        checked = check_paths_in_batches(validator, theta, goals[idx], Shapes.linear(len(idx)), should_stop)
        if checked is None:
            outcome.reason = TIME_LIMIT
            return outcome
        ok[idx] = checked
        for k in todo:
            if keys[k] is not None:
                cache.linear[(tkey, keys[k])] = bool(ok[k])
    failed = np.nonzero(~ok)[0]
    s0, s1 = np.ones(count), np.ones(count)
    shape_joint = -1
    if failed.size:
        outcome.needed_shape = True
        groups = _shape_candidates(alpha_levels, shapes)
        order = _joint_order(theta, goals[failed])
        if any(keys[k] is not None and cache.blocked(tkey, keys[k], order) for k in failed):
            outcome.reason = "a window sample cannot be connected by any monotone path tried (known)"
            return outcome
        hard: list[int] = []
        for j in order:
            if should_stop():
                outcome.reason = TIME_LIMIT
                return outcome
            outcome.joints_tried.append(j)
            t0, t1 = np.ones(count), np.ones(count)
            blocked = None
            previous: tuple[int, float, float] | None = None
            visit = hard + [int(k) for k in failed if int(k) not in hard]
            for k in visit:
                found = _cached_shape(cache, tkey, keys[k], j)
                if found == "unknown":
                    found = _find_shape(validator, theta, goals[k], j, groups, previous if previous and previous[0] == k - 1 else None)
                    if keys[k] is not None:
                        cache.shape[(tkey, keys[k], j)] = found
                if found is None:
                    blocked = k
                    break
                t0[k], t1[k] = found
                previous = (k, found[0], found[1])
            if blocked is None:
                shape_joint, s0, s1 = j, t0, t1
                break
            if blocked not in hard:
                hard.insert(0, blocked)
        else:
            outcome.reason = "a window sample cannot be connected by any monotone path tried"
            return outcome
    surface = FailureSurface(theta_s=theta.copy(), samples=goals.copy(), v=window.v.copy(), crossing=dict(window.crossing),
                             shape_joint=shape_joint, s0=s0, s1=s1)
    gap = between_paths_ok(surface, validator, should_stop)
    if gap == STOPPED:
        outcome.reason = TIME_LIMIT
        return outcome
    if gap is not None:
        outcome.reason = f"surface not continuous between window samples {gap} and {gap + 1}"
        return outcome
    outcome.surface = surface
    return outcome


def _cached_shape(cache: SurfaceCache, tkey: bytes, key, joint: int):
    if key is None:
        return "unknown"
    return cache.shape.get((tkey, key, joint), "unknown")


def _find_shape(validator: PathValidator, theta: np.ndarray, goal: np.ndarray, joint: int,
                groups: list[np.ndarray], neighbour: tuple[int, float, float] | None) -> tuple[float, float] | None:
    """The first (s0, s1) of joint `joint` whose path to `goal` is valid: the neighbour's shape
    first, then the candidates in search order; None if none is."""
    if neighbour is not None:
        one = Shapes(joint=np.array([joint]), s0=np.array([neighbour[1]]), s1=np.array([neighbour[2]]))
        if validator.check_paths(theta, goal[None], one)[0]:
            return (neighbour[1], neighbour[2])
    for cand in groups:
        passed = validator.check_paths(theta, np.repeat(goal[None], len(cand), axis=0),
                                       Shapes(joint=np.full(len(cand), joint), s0=cand[:, 0].copy(), s1=cand[:, 1].copy()))
        if passed.any():
            first = int(np.argmax(passed))
            return (float(cand[first, 0]), float(cand[first, 1]))
    return None
