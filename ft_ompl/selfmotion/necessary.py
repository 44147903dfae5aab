"""The necessary condition (NC) and the start sampler (docs/design.md §5).

A start configuration θs can only be failure tolerant if, for every failure-prone joint i, the
goal arc crosses the failure hyperplane H_i(θs) = {q : q_i = θs_i} (modulo 2π for joints that
wrap). A *window* is a stretch of a goal arc from one crossing to another that contains a
crossing of every failure-prone joint; minimal windows come from one two-pointer sweep over the
crossing events in arc order.

Order of the sampler (`StartSampler`): free start samples by decreasing arc margin — how deep
the shallowest failure-prone coordinate of θs sits inside the goal arc's range of that joint —
and, for each start, its minimal windows by decreasing window margin (the same depth measured
inside the window's range). Deep starts leave the most room for monotone paths.

The NC is necessary, not sufficient: it ignores obstacles between θs and the arc.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np

from ft_ompl.angles import TWO_PI, nearest_representative
from ft_ompl.robot.kinematics import Kinematics, TaskPoint
from ft_ompl.selfmotion.manifolds import FreeArc

__all__ = [
    "CrossingEvents",
    "crossing_events",
    "minimal_windows",
    "minimal_windows_brute_force",
    "arc_ranges",
    "nc_mask",
    "joint_nc",
    "tolerance_ceiling",
    "arc_margins",
    "Window",
    "window_between",
    "StartSampler",
]


@dataclass(frozen=True, kw_only=True)
class CrossingEvents:
    """Crossings of the hyperplanes through θ along a polyline, in order.

    position: (E,) polyline parameter k + τ (segment k, fraction τ), increasing.
    joint: (E,) the joint (0-based) whose hyperplane is crossed.
    level: (E,) the crossed value θ_i + 2πm (unwrapped, in the polyline's coordinates).
    """

    position: np.ndarray
    joint: np.ndarray
    level: np.ndarray


def crossing_events(polyline: np.ndarray, theta: np.ndarray, joints: Sequence[int], wraps: np.ndarray,
                    *, tol: float = 1e-12) -> CrossingEvents:
    """Where the polyline (N, n) passes through θ_i (+2πm if joint i wraps), for i in `joints`.

    A segment [g_k, g_k+1] crosses at τ in [0, 1) (the last segment also at τ = 1), so a
    crossing exactly at a sample is counted once. Which segment holds a crossing is decided by
    the signs of g − level at its ends (half-open: the end sample belongs to the next segment),
    not by the computed τ, so a level within rounding of a sample is counted exactly once too. A
    joint constant along a segment (|Δ| ≤ `tol`) crosses only if equal to the level within
    `tol`, at τ = 0.
    """
    joints = np.asarray(joints, dtype=int)
    if len(polyline) < 2 or joints.size == 0:
        empty = np.zeros(0)
        return CrossingEvents(position=empty, joint=np.zeros(0, dtype=int), level=empty)
    a = polyline[:-1, joints] - theta[joints]
    b = polyline[1:, joints] - theta[joints]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    wrap = np.asarray(wraps)[joints]
    m = np.where(wrap, np.ceil((lo - tol) / TWO_PI), 0.0)
    # Candidate levels per segment and joint (segments span far less than 2π, so one at most in
    # practice; still, take every level in [lo, hi] to be exact); the sign test below decides.
    count = np.where(wrap, np.floor((hi + tol) / TWO_PI) - m + 1, ((lo <= tol) & (hi >= -tol)).astype(float))
    count = np.maximum(count, 0).astype(int)
    seg_idx, col = np.nonzero(count)
    positions, joints_out, levels = [], [], []
    last = len(polyline) - 2
    below_one = np.nextafter(1.0, 0.0)
    for k, c in zip(seg_idx, col):
        for extra in range(count[k, c]):
            level = (m[k, c] + extra) * TWO_PI if wrap[c] else 0.0
            da, db = a[k, c] - level, b[k, c] - level
            den = db - da
            if abs(den) <= tol:  # constant along the segment
                if abs(da) > tol:
                    continue
                tau = 0.0
            else:
                if not ((da <= 0.0 < db) or (da >= 0.0 > db) or (k == last and db == 0.0)):
                    continue
                tau = min(max(-da / den, 0.0), 1.0 if (k == last and db == 0.0) else below_one)
            positions.append(k + tau)
            joints_out.append(joints[c])
            levels.append(level + theta[joints[c]])
    order = np.lexsort((np.array(joints_out, dtype=int), np.array(positions)))
    return CrossingEvents(position=np.array(positions)[order], joint=np.array(joints_out, dtype=int)[order],
                          level=np.array(levels)[order])


def minimal_windows(position: np.ndarray, joint: np.ndarray, joints: Sequence[int],
                    *, period: float | None = None) -> list[tuple[int, int]]:
    """Minimal windows as (first event, last event) index pairs, by one two-pointer sweep.

    A window contains an event of every joint in `joints`; it is minimal when neither end event
    can be dropped. With `period` (a closed arc of that many segments) the events are taken as
    cyclic: indices then run into a second lap (index + E, position + period) and windows
    shorter than one period are reported once, by their first event in the first lap.
    """
    need = set(int(j) for j in joints)
    if not need:
        return []
    pos, jnt = np.asarray(position, dtype=float), np.asarray(joint, dtype=int)
    count_events = len(pos)
    if period is not None:
        pos = np.concatenate([pos, pos + period])
        jnt = np.concatenate([jnt, jnt])
    counts: dict[int, int] = {}
    covered = 0
    left = 0
    out: list[tuple[int, int]] = []
    for right in range(len(pos)):
        j = int(jnt[right])
        if j in need:
            counts[j] = counts.get(j, 0) + 1
            if counts[j] == 1:
                covered += 1
        while covered == len(need):
            jl = int(jnt[left])
            if jl in need and counts[jl] == 1:
                break  # the left end is needed: [left, right] is minimal at this right end
            if jl in need:
                counts[jl] -= 1
            left += 1
        if covered == len(need):
            # Minimal on the right too only if the right end's joint occurs once in the window.
            if counts[j] == 1 and j in need:
                if period is None or (left < count_events and pos[right] - pos[left] < period):
                    out.append((left, right))
    return out


def minimal_windows_brute_force(position: np.ndarray, joint: np.ndarray, joints: Sequence[int],
                                *, period: float | None = None) -> list[tuple[int, int]]:
    """Reference for `minimal_windows`: every covering [i, j], kept when no proper sub-window covers."""
    need = set(int(j) for j in joints)
    pos, jnt = np.asarray(position, dtype=float), np.asarray(joint, dtype=int)
    count_events = len(pos)
    if period is not None:
        pos = np.concatenate([pos, pos + period])
        jnt = np.concatenate([jnt, jnt])

    def covers(i: int, j: int) -> bool:
        return need <= set(int(x) for x in jnt[i : j + 1])

    out = []
    starts = range(count_events) if period is not None else range(len(pos))
    for i in starts:
        for j in range(i, len(pos)):
            if period is not None and pos[j] - pos[i] >= period:
                break
            if covers(i, j) and not covers(i + 1, j) and not covers(i, j - 1):
                out.append((i, j))
    return out if need else []


# --- the cheap test: arc ranges -----------------------------------------------------------------


def arc_ranges(arc) -> np.ndarray:
    """(n, 2) [min, max] of each joint over a free arc (a closed arc that winds a joint covers 2π),
    or the ranges a free component of a sampled set (r >= 2) states itself."""
    if not isinstance(arc, FreeArc):
        return arc.ranges()
    pts = arc.samples
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if arc.closed:
        hi = np.where(arc.manifold.shift != 0, lo + TWO_PI, hi)
    return np.column_stack([lo, hi])


def arc_margins(theta: np.ndarray, ranges: np.ndarray, joints: Sequence[int], wraps: np.ndarray) -> np.ndarray:
    """(S,) depth (rad) of the shallowest failure-prone coordinate of each start θ (S, n) inside
    the arc's ranges (n, 2); negative where some hyperplane misses the arc (NC fails).

    Wrapping joints are compared on the circle: the best 2π shift of θ_i is used."""
    joints = np.asarray(joints, dtype=int)
    if joints.size == 0:
        return np.full(len(theta), np.inf)
    lo, hi = ranges[joints, 0], ranges[joints, 1]
    t = theta[:, joints]
    wrap = np.asarray(wraps)[joints]
    span = hi - lo
    # Shift θ_i into [lo, lo + 2π) for wrapping joints; inside the range iff that is <= hi.
    rel = np.where(wrap, np.mod(t - lo, TWO_PI), t - lo)
    full = wrap & (span >= TWO_PI)
    depth = np.where(full, np.pi, np.minimum(rel, span - rel))
    # For a wrapping joint outside the range, the distance is to the nearer end on the circle.
    depth = np.where(wrap & ~full & (rel > span), -np.minimum(rel - span, TWO_PI - rel), depth)
    return depth.min(axis=1)


def nc_mask(theta: np.ndarray, arcs: Sequence[FreeArc], joints: Sequence[int], wraps: np.ndarray) -> np.ndarray:
    """(S, A) bool: whether every failure-prone hyperplane through θ (S, n) meets arc a."""
    return np.column_stack([arc_margins(theta, arc_ranges(a), joints, wraps) >= 0 for a in arcs]).reshape(len(theta), len(arcs))


def joint_nc(theta: np.ndarray, arcs: Sequence[FreeArc], joints: Sequence[int], wraps: np.ndarray) -> np.ndarray:
    """(S, J) bool: for each start θ (S, n) and each joint of `joints`, whether the hyperplane
    q_j = θ_j meets some free goal arc (or component) — the necessary condition for tolerating
    that joint's lock from θ alone: locked at the very start, the arm must still reach the goal."""
    theta = np.atleast_2d(theta)
    if not arcs or not len(theta):
        return np.zeros((len(theta), len(joints)), dtype=bool)
    return np.column_stack([nc_mask(theta, arcs, [j], wraps).any(axis=1) for j in joints]).reshape(len(theta), len(joints))


def tolerance_ceiling(theta: np.ndarray, arcs: Sequence[FreeArc], joints: Sequence[int], wraps: np.ndarray) -> int:
    """The most joints of `joints` whose lock one start of θ (S, n) can tolerate by `joint_nc`:
    no plan from these starts tolerates more (at the resolution the starts and arcs are sampled
    at), whatever the method; 0 without a free start or goal."""
    mask = joint_nc(theta, arcs, joints, wraps)
    return int(mask.sum(axis=1).max()) if mask.size else 0


# --- windows ------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class Window:
    """A window of a goal arc for one start θs: the goal configurations g(v), v in [0, 1].

    theta_s: the representative of θs whose failure-prone coordinates lie inside the window's
        ranges (shifted by 2π where needed), radians.
    samples: (K, n) configurations of the goal arc from the first crossing to the last: the exact
        end crossings, the arc samples between them and the exact crossing of every failure-prone
        joint, in arc order (all on the goal manifold).
    v: (K,) arc-length parameter, 0 at the first sample and 1 at the last.
    crossing: joint -> index of the sample where that joint's coordinate equals theta_s exactly.
    margin: depth (rad) of the shallowest failure-prone coordinate of theta_s inside the window.
    keys: per sample, (arc index, unrolled sample index) for samples of the arc itself, None for
        the exact crossings — the same key means the same goal configuration, so results of
        path checks can be shared between windows of one start.
    """

    arc_index: int
    theta_s: np.ndarray
    samples: np.ndarray
    v: np.ndarray
    crossing: dict[int, int]
    margin: float
    keys: tuple = ()

    @property
    def box(self) -> np.ndarray:
        """(n, 2) the failure hypercuboid V: the bounding box of θs and the window."""
        pts = np.vstack([self.samples, self.theta_s])
        return np.column_stack([pts.min(axis=0), pts.max(axis=0)])


def _unrolled(arc: FreeArc) -> tuple[np.ndarray, float | None]:
    """The arc's polyline; a closed arc gets its first sample (shifted) appended and is periodic."""
    if arc.closed:
        return np.vstack([arc.samples, arc.samples[:1] + arc.manifold.shift]), float(len(arc.samples))
    return arc.samples, None


def _point_at(polyline: np.ndarray, position: float, shift: np.ndarray, period: float | None) -> np.ndarray:
    lap = 0
    if period is not None and position >= period:
        position -= period
        lap = 1
    k = min(int(np.floor(position)), len(polyline) - 2)
    tau = position - k
    return polyline[k] + tau * (polyline[k + 1] - polyline[k]) + lap * shift


def _project_locked(kin: Kinematics | None, target: TaskPoint | None, q: np.ndarray, joint: int, value: float) -> np.ndarray:
    """q moved onto the manifold with q[joint] = value exactly (IK of the locked arm)."""
    q = q.copy()
    q[joint] = value
    if kin is None or target is None:
        return q
    result = kin.solve_ik(target, q, locked_joint=joint, max_iterations=30)
    if not result.converged:
        return q
    out = result.q
    out[joint] = value
    return out


def window_between(arc: FreeArc, arc_index: int, theta: np.ndarray, events: CrossingEvents, first: int, last: int,
                   joints: Sequence[int], wraps: np.ndarray, kin: Kinematics | None = None,
                   target: TaskPoint | None = None) -> Window:
    """Build the window from event `first` to event `last` (indices as from `minimal_windows`)."""
    polyline, period = _unrolled(arc)
    shift = arc.manifold.shift
    e_count = len(events.position)

    def ev(i: int) -> tuple[float, int, float]:
        lap = i // e_count if period is not None else 0
        j = i % e_count if period is not None else i
        return (float(events.position[j] + lap * period) if period is not None else float(events.position[j]),
                int(events.joint[j]), float(events.level[j] + lap * shift[events.joint[j]]))

    p_first, _, _ = ev(first)
    p_last, _, _ = ev(last)
    # Every failure-prone joint's first crossing inside the window, as an exact sample.
    exact: dict[int, tuple[float, float]] = {}
    for i in range(first, last + 1):
        p, j, level = ev(i)
        if j not in exact:
            exact[j] = (p, level)
    items: list[tuple[float, np.ndarray, int]] = []  # (position, configuration, joint or -1)
    for j, (p, level) in exact.items():
        items.append((p, _project_locked(kin, target, _point_at(polyline, p, shift, period), j, level), j))
    k0 = int(np.floor(p_first)) + 1
    k1 = int(np.ceil(p_last)) - 1
    for k in range(k0, k1 + 1):
        p = float(k)
        if period is not None and k >= period:
            q = polyline[k - int(period)] + shift
        else:
            q = polyline[k]
        items.append((p, q, -1))
    items.sort(key=lambda it: (it[0], -it[2]))
    # Drop arc samples that coincide with an exact crossing.
    merged: list[tuple[float, np.ndarray, int]] = []
    for it in items:
        if merged and abs(it[0] - merged[-1][0]) < 1e-9:
            if it[2] >= 0:
                merged[-1] = it
            continue
        merged.append(it)
    samples = np.array([it[1] for it in merged])
    crossing = {it[2]: idx for idx, it in enumerate(merged) if it[2] >= 0}
    chord = np.linalg.norm(np.diff(samples, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(chord)])
    v = cum / cum[-1] if cum[-1] > 0 else np.zeros(len(samples))
    theta_rep = _representative(theta, samples, crossing, joints, wraps, exact)
    lo, hi = samples.min(axis=0), samples.max(axis=0)
    jj = np.asarray(joints, dtype=int)
    margin = float(np.min(np.minimum(theta_rep[jj] - lo[jj], hi[jj] - theta_rep[jj]))) if jj.size else np.inf
    keys = tuple((arc_index, int(round(it[0]))) if it[2] < 0 else None for it in merged)
    return Window(arc_index=arc_index, theta_s=theta_rep, samples=samples, v=v, crossing=crossing, margin=margin,
                  keys=keys)


def _representative(theta: np.ndarray, samples: np.ndarray, crossing: dict[int, int], joints, wraps,
                    exact: dict[int, tuple[float, float]]) -> np.ndarray:
    """θ shifted by 2π per wrapping joint: failure-prone joints to the crossed level, the others
    next to the window's middle (so no path goes the long way round)."""
    mid = 0.5 * (samples.min(axis=0) + samples.max(axis=0))
    rep = np.where(wraps, nearest_representative(theta, mid, wraps), np.asarray(theta, dtype=float))
    for i in exact:
        if wraps[i]:
            rep[i] = exact[i][1]
    return rep


class StartSampler:
    """Feasible (θs, window) pairs from the free start samples, in the documented order.

    The cheap test (arc ranges, vectorised over all start samples) runs at construction;
    windows are built lazily, start by start, as the sampler is iterated.
    """

    def __init__(self, starts: np.ndarray, arcs: Sequence[FreeArc], joints: Sequence[int], wraps: np.ndarray,
                 *, kin: Kinematics | None = None, goal: TaskPoint | None = None) -> None:
        self.starts = np.atleast_2d(np.asarray(starts, dtype=float))
        self.arcs = list(arcs)
        self.joints = tuple(int(j) for j in joints)
        self.wraps = np.asarray(wraps)
        self.kin, self.goal = kin, goal
        if self.arcs and len(self.starts):
            margins = np.column_stack([arc_margins(self.starts, arc_ranges(a), self.joints, self.wraps) for a in self.arcs])
        else:
            margins = np.zeros((len(self.starts), 0))
        self.margins = margins  # (S, A)
        best = margins.max(axis=1) if margins.shape[1] else np.full(len(self.starts), -np.inf)
        self.feasible = best >= 0  # (S,) the NC holds for some arc
        order = np.argsort(-best, kind="stable")
        self.order = order[self.feasible[order]]

    @property
    def feasible_fraction(self) -> float:
        return float(self.feasible.mean()) if len(self.feasible) else 0.0

    def windows_for(self, start_index: int) -> list[Window]:
        """All minimal windows of one start over the arcs its hyperplanes all meet, best first."""
        theta = self.starts[start_index]
        out = []
        for a, arc in enumerate(self.arcs):
            if self.margins[start_index, a] < 0:
                continue
            polyline, period = _unrolled(arc)
            events = crossing_events(polyline, theta, self.joints, self.wraps)
            if period is not None:
                # Drop the duplicate of the first sample's crossing at the end of a closed loop.
                keep = events.position < period
                events = CrossingEvents(position=events.position[keep], joint=events.joint[keep], level=events.level[keep])
            for first, last in minimal_windows(events.position, events.joint, self.joints, period=period):
                out.append(window_between(arc, a, theta, events, first, last, self.joints, self.wraps, self.kin, self.goal))
        out.sort(key=lambda w: -w.margin)
        return out

    def __iter__(self) -> Iterator[tuple[int, Window]]:
        """(start index, window) pairs in order."""
        for s in self.order:
            for window in self.windows_for(int(s)):
                yield int(s), window
