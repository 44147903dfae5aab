"""Failure-tolerant workspace of a planar 3R arm with artificial joint limits (DESIGN.md section 9).

Joints have physical limits B_i (possibly none) and, before any failure, artificial limits
A_i ⊆ B_i. After joint i fails it is locked somewhere in A_i, the artificial limits are released
and the other joints use their full B. With C_A = Π A_i, C_B = Π B_i and f the tip position:

- W_0 = f(C_A), reachable before a failure;
- W_i = ∩_{c ∈ A_i} f({q ∈ C_B : q_i = c}), reachable after joint i locks anywhere in A_i;
- W_F = W_0 ∩ (∩_{i ∈ F} W_i), the failure-tolerant workspace; A_WF its area.

Pointwise test of a task point x with preimage P(x) = f⁻¹(x) (a set of closed curves):

- Condition 1 (x ∈ W_0): P(x) meets C_A.
- Condition 2 (x ∈ W_i): A_i lies inside the projection on axis i of P(x) ∩ C_B (on the circle
  when joint i has no physical limit). *Every* connected component of P(x) ∩ C_B counts, not only
  the one the arm is on when the joint fails: with joint i locked at c the arm moves in the slice
  {q ∈ C_B : q_i = c}, which is a box (or a torus where the other joints wrap) and hence
  connected, so the arm can reach any preimage point of that slice without leaving C_B.
  (Obstacles are not part of this problem.)

The preimage has a closed form for the 3R: parameterise it by the absolute angle φ = q1+q2+q3 of
the last link; the wrist w = x − l3 (cos φ, sin φ) must lie in the annulus |l1−l2| ≤ |w| ≤ l1+l2,
which gives the admissible φ intervals exactly, and two-link inverse kinematics gives (q1, q2)
on both elbow branches, which meet at the interval ends. Every curve is sampled with points
clustered at those ends (where q2 has a square-root singularity) plus the φ values where some
joint is extremal along the curve (n_J,i = 0; closed form too), so the ranges of every joint are
exact at the samples; between samples the curve is taken as straight in joint space (error
O(h²)). Because the preimage of (ρ, θ) is the preimage of (ρ, 0) with q1 shifted by θ, one
sampled curve per radius serves a whole ring of task points.

Two ways to get the regions and A_WF:

- `grid_workspace`: the pointwise test on a polar task-space grid (rings × angle bins). On each
  ring, Condition 1 and Condition 2 for joint 1 reduce to unions of angle intervals (computed
  exactly, then rasterised); Condition 2 for joints 2 and 3 does not depend on the angle when
  joint 1 has no physical limit, and is tested cell by cell otherwise (slower). The area comes
  with an error estimate from coarser resolutions.
- `boundary_workspace`: the boundary method. All candidate boundaries of a planar 3R are arcs of
  circles (two joints at special values — artificial or physical limits, or a value that makes a
  two-joint sub-arm singular — while the third turns) plus, when physical limits exist, the
  paths traced by crossings of two boundary arcs of the post-failure reach set as the lock value
  varies. They are noded at their intersections (shapely), the faces of the arrangement are
  tested at one interior point each with the pointwise test, and W_0, W_i, W_F are unions of
  faces (polygons); true boundary pieces are the candidate pieces between faces that differ.

`cross_check` compares them; `optimize_workspace` maximises A_WF over symmetric artificial limits
(and optionally the link lengths at a fixed total length).

References: R. G. Roberts, R. S. Jamisola, A. A. Maciejewski, "Identifying the failure-tolerant
workspace boundaries of a kinematically redundant manipulator", ICRA 2007; R. C. Hoover et al.,
"Designing a failure-tolerant workspace for kinematically redundant robots", IEEE T-ASE 12(4),
2015; A. M. Bader, A. A. Maciejewski, "Maximizing the failure-tolerant workspace area for planar
redundant robots", Mech. Mach. Theory 143, 2020.

Units: radians and the links' length unit inside; degrees only at the edges (CLI, tables).
Joint indices are 0-based in code.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ft_ompl.robot import Robot

__all__ = [
    "WorkspaceError",
    "WorkspaceDesign",
    "PointClassification",
    "classify_points",
    "GridOptions",
    "GridWorkspace",
    "grid_workspace",
    "KINDS",
    "CandidateCurve",
    "candidate_curves",
    "BoundaryOptions",
    "BoundaryPiece",
    "BoundaryWorkspace",
    "boundary_workspace",
    "boundary_area",
    "CrossCheck",
    "cross_check",
    "OptimizeOptions",
    "OptimizationRun",
    "WorkspaceSlice",
    "WorkspaceOptimum",
    "optimize_workspace",
]

log = logging.getLogger(__name__)

TWO_PI = 2.0 * math.pi
# Limit comparisons are widened by this much (rad): a preimage point exactly on a limit counts,
# whatever the rounding of the arithmetic that put it there.
_TOL = 1e-9


class WorkspaceError(ValueError):
    """A design the workspace methods cannot handle (not a planar 3R, bad limits, …)."""


def _wrap(a: np.ndarray | float) -> np.ndarray:
    """Angles to [−π, π)."""
    return (np.asarray(a) + math.pi) % TWO_PI - math.pi


# --- design --------------------------------------------------------------------------------------


def _limits_array(limits: np.ndarray | Sequence[Sequence[float]] | None, name: str) -> np.ndarray:
    if limits is None:
        return np.tile([-np.inf, np.inf], (3, 1))
    arr = np.array(limits, dtype=float)
    if arr.shape != (3, 2):
        raise WorkspaceError(f"{name} must have shape (3, 2), got {arr.shape}")
    if np.isnan(arr).any():
        raise WorkspaceError(f"{name} contain NaN")
    return arr


def _normalise_limits(arr: np.ndarray, name: str) -> np.ndarray:
    """Rows covering the full circle become (−inf, inf); others must lie in [−π, π]."""
    out = arr.copy()
    for k, (lo, hi) in enumerate(arr):
        if lo > hi:
            raise WorkspaceError(f"{name}: joint {k + 1}: lower limit is above the upper limit")
        if hi - lo >= TWO_PI - 1e-12 or not (np.isfinite(lo) and np.isfinite(hi)):
            if np.isfinite(lo) != np.isfinite(hi):
                raise WorkspaceError(f"{name}: joint {k + 1}: limits must be both finite or both absent")
            out[k] = (-np.inf, np.inf)
        elif lo < -math.pi - 1e-12 or hi > math.pi + 1e-12:
            raise WorkspaceError(
                f"{name}: joint {k + 1}: limits must lie within [-180, 180] deg or cover the full circle, "
                f"got [{math.degrees(lo):g}, {math.degrees(hi):g}] deg"
            )
    return out


@dataclass(frozen=True, kw_only=True, eq=False)
class WorkspaceDesign:
    """A planar 3R design: link lengths, physical limits B, artificial limits A, failure-prone set F.

    `physical_limits` and `artificial_limits` are (3, 2) arrays in radians; a row (−inf, inf) (or
    any row covering the full circle) means no limit — the joint wraps. Every A_i must lie in B_i.
    `failure_prone` holds 0-based joint indices (default: all three).
    """

    links: tuple[float, float, float]
    physical_limits: np.ndarray
    artificial_limits: np.ndarray
    failure_prone: tuple[int, ...] = (0, 1, 2)

    def __post_init__(self) -> None:
        links = tuple(float(x) for x in self.links)
        if len(links) != 3:
            raise WorkspaceError(
                f"the workspace methods handle planar arms of 3 joints (closed-form preimage); got {len(links)} links"
            )
        for k, length in enumerate(links):
            if not math.isfinite(length) or length <= 0:
                raise WorkspaceError(f"link {k + 1} must have a positive finite length, got {length}")
        phys = _normalise_limits(_limits_array(self.physical_limits, "physical limits"), "physical limits")
        art = _normalise_limits(_limits_array(self.artificial_limits, "artificial limits"), "artificial limits")
        for k in range(3):
            if np.isfinite(phys[k]).all() and not (
                art[k, 0] >= phys[k, 0] - 1e-12 and art[k, 1] <= phys[k, 1] + 1e-12
            ):
                raise WorkspaceError(
                    f"joint {k + 1}: artificial limits [{math.degrees(art[k, 0]):g}, {math.degrees(art[k, 1]):g}] deg "
                    f"are not inside the physical limits [{math.degrees(phys[k, 0]):g}, {math.degrees(phys[k, 1]):g}] deg"
                )
        prone = tuple(sorted(set(int(j) for j in self.failure_prone)))
        bad = [j for j in prone if not 0 <= j < 3]
        if bad:
            raise WorkspaceError(f"failure-prone joint {bad[0] + 1} does not exist (the arm has 3 joints)")
        phys.setflags(write=False)
        art.setflags(write=False)
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "physical_limits", phys)
        object.__setattr__(self, "artificial_limits", art)
        object.__setattr__(self, "failure_prone", prone)

    # --- constructors ------------------------------------------------------------------------
    @classmethod
    def symmetric(
        cls,
        links: Sequence[float],
        artificial: Sequence[float | None],
        physical: Sequence[float | None] | None = None,
        failure_prone: Sequence[int] | None = None,
    ) -> WorkspaceDesign:
        """Design with symmetric limits A_i = [−a_i, a_i], B_i = [−b_i, b_i] from half-ranges in
        radians. A physical half-range None (or ≥ π) means no physical limit (`physical=None`: none
        at all); an artificial half-range None means no artificial limit: A_i = B_i."""
        phys = _symmetric_rows(physical, "physical")
        art = _symmetric_rows(artificial, "artificial")
        for k, a in enumerate(artificial):
            if a is None:
                art[k] = phys[k]
        return cls(
            links=tuple(links),
            physical_limits=phys,
            artificial_limits=art,
            failure_prone=(0, 1, 2) if failure_prone is None else tuple(failure_prone),
        )

    @classmethod
    def from_robot(cls, robot: Robot, artificial: Sequence[float | None]) -> WorkspaceDesign:
        """Design from a planar `Robot` (its links, physical limits and failure-prone joints) and
        symmetric artificial half-ranges in radians (None: A_i = B_i)."""
        if not robot.is_planar or robot.link_lengths is None:
            raise WorkspaceError(f"robot {robot.name!r} is not a planar arm")
        if robot.n != 3:
            raise WorkspaceError(f"the workspace methods handle planar arms of 3 joints; {robot.name!r} has {robot.n}")
        if len(artificial) != 3:
            raise WorkspaceError(f"artificial half-ranges: need 3 values, got {len(artificial)}")
        art = np.array(robot.limits, dtype=float).copy()
        for k, a in enumerate(artificial):
            if a is not None:
                art[k] = (-float(a), float(a))
        return cls(links=robot.link_lengths, physical_limits=robot.limits, artificial_limits=art,
                   failure_prone=robot.failure_prone)

    def with_artificial(self, artificial: Sequence[float | None]) -> WorkspaceDesign:
        """Same arm, other symmetric artificial half-ranges (radians; None: A_i = B_i)."""
        art = _symmetric_rows(artificial, "artificial")
        for k, a in enumerate(artificial):
            if a is None:
                art[k] = self.physical_limits[k]
        return WorkspaceDesign(links=self.links, physical_limits=self.physical_limits,
                               artificial_limits=art, failure_prone=self.failure_prone)

    def with_links(self, links: Sequence[float]) -> WorkspaceDesign:
        """Same limits and failure-prone joints, other link lengths."""
        return WorkspaceDesign(links=tuple(links), physical_limits=self.physical_limits,
                               artificial_limits=self.artificial_limits, failure_prone=self.failure_prone)

    # --- views -------------------------------------------------------------------------------
    @property
    def reach(self) -> float:
        """l1 + l2 + l3: radius of the disk that holds every reachable point."""
        return float(sum(self.links))

    @property
    def physical_wraps(self) -> np.ndarray:
        """(3,) bool: joints without physical limit."""
        return ~np.isfinite(self.physical_limits[:, 0])

    @property
    def artificial_wraps(self) -> np.ndarray:
        """(3,) bool: joints without artificial limit (A_i is the full circle)."""
        return ~np.isfinite(self.artificial_limits[:, 0])

    def artificial_half_ranges(self) -> np.ndarray:
        """(3,) half-widths of A in radians (π where A_i is the full circle)."""
        a = self.artificial_limits
        return np.where(self.artificial_wraps, math.pi, (a[:, 1] - a[:, 0]) / 2)

    def to_json(self) -> dict:
        """Links, limits as [lo, hi] rows in degrees (None: no limit), 1-based failure-prone joints."""

        def rows(lim: np.ndarray) -> list:
            return [None if not np.isfinite(r).all() else [math.degrees(r[0]), math.degrees(r[1])] for r in lim]

        return {
            "links": list(self.links),
            "artificial_limits_deg": rows(self.artificial_limits),
            "physical_limits_deg": rows(self.physical_limits),
            "failure_prone": [j + 1 for j in self.failure_prone],
        }


def _symmetric_rows(half: Sequence[float | None] | None, name: str) -> np.ndarray:
    if half is None:
        return np.tile([-np.inf, np.inf], (3, 1))
    half = list(half)
    if len(half) != 3:
        raise WorkspaceError(f"{name} half-ranges: need 3 values (one per joint), got {len(half)}")
    rows = []
    for k, h in enumerate(half):
        if h is None or (math.isfinite(h) and h >= math.pi - 1e-12) or h == math.inf:
            rows.append((-np.inf, np.inf))
        elif not math.isfinite(h) or h < 0:
            raise WorkspaceError(f"{name} half-range of joint {k + 1} must be in [0, 180] deg, got {h!r} rad")
        else:
            rows.append((-h, h))
    return np.array(rows, dtype=float)


# --- preimage sampling ---------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class _Segments:
    """Straight joint-space segments approximating the preimage of the points (ρ, 0), one row per
    radius: start[j] and delta[j] are (N, S) arrays for joint j (start wrapped to [−π, π), delta the
    wrapped step to the next sample); `ok` (N, S) marks segments of reachable radii. q1 here is the
    angle offset ψ: the preimage of (ρ, θ) has q1 = θ + ψ."""

    start: tuple[np.ndarray, np.ndarray, np.ndarray]
    delta: tuple[np.ndarray, np.ndarray, np.ndarray]
    ok: np.ndarray
    reachable: np.ndarray  # (N,)


def _piece_samples(links: tuple[float, float, float], rho: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample values u ∈ [u_lo, u_hi] of the last link's angle φ (relative to the direction of the
    point, here the +x axis) with the wrist in the two-link annulus, clustered at both ends, plus
    the values where q1 or q3 is extremal along the preimage. Returns (u (N, m + 8), u_lo, reachable)."""
    l1, l2, l3 = links
    # cos φ bounds: |w|² = ρ² + l3² − 2 l3 ρ cos φ between (l1 − l2)² and (l1 + l2)².
    c_lo = (rho**2 + l3**2 - (l1 - l2) ** 2) / (2 * l3 * rho)
    c_hi = (rho**2 + l3**2 - (l1 + l2) ** 2) / (2 * l3 * rho)
    reachable = (c_lo >= -1.0) & (c_hi <= 1.0)
    u_lo = np.arccos(np.clip(c_lo, -1.0, 1.0))
    u_hi = np.arccos(np.clip(c_hi, -1.0, 1.0))
    t = np.linspace(0.0, 1.0, m)
    reg = u_lo[:, None] + (u_hi - u_lo)[:, None] * (0.5 - 0.5 * np.cos(math.pi * t))[None, :]
    # Extremes of q1 (sub-arm 2-3 straight or folded: q3 ∈ {0, π}): |x − (l2 ± l3) e^{iφ}| = l1.
    # Extremes of q3 (base, joint 2 and tip collinear: joint 2 at ±l1 x̂): |(ρ ∓ l1) − l3 e^{iφ}| = l2.
    # (Extremes of q2 are at φ ∈ {0, π}: the ends u_lo = 0 or u_hi = π when they are admissible.)
    with np.errstate(divide="ignore", invalid="ignore"):
        cands = [
            (rho**2 + (l2 + l3) ** 2 - l1**2) / (2 * rho * (l2 + l3)),
            (rho**2 + (l3 - l2) ** 2 - l1**2) / (2 * rho * (l3 - l2)) if abs(l3 - l2) > 1e-12 * l3 else np.full_like(rho, np.nan),
            ((rho - l1) ** 2 + l3**2 - l2**2) / (2 * l3 * (rho - l1)),
            ((rho + l1) ** 2 + l3**2 - l2**2) / (2 * l3 * (rho + l1)),
        ]
        special = np.arccos(np.stack(cands, axis=1))  # NaN where |cos| > 1 or undefined
    # Where the wrist passes close to the base (ρ ≈ l3) the angle of w, hence q1 and q3, swings
    # over a range of φ about |ρ − l3| / l3 wide: resolve it.
    delta = np.abs(rho - l3) / l3
    swing = delta[:, None] * np.array([0.3, 1.0, 3.0, 10.0])[None, :]
    swing = np.where(delta[:, None] < 0.05, swing, np.nan)
    special = np.concatenate([special, swing], axis=1)
    with np.errstate(invalid="ignore"):
        inside = (special > u_lo[:, None]) & (special < u_hi[:, None])
    special = np.where(inside, special, u_lo[:, None])
    return np.sort(np.concatenate([reg, special], axis=1), axis=1), u_lo, reachable


def _ring_segments(links: tuple[float, float, float], rho: np.ndarray, samples: int) -> _Segments:
    """Preimage segments of the points (ρ, 0) for an array of radii ρ ≥ 0."""
    l1, l2, l3 = links
    rho = np.maximum(np.asarray(rho, dtype=float), 1e-12 * (l1 + l2 + l3))
    u, u_lo, reachable = _piece_samples(links, rho, samples)
    inner_junction = u_lo > 0.0  # the first sample has the wrist at |l1 − l2|: q2 = ±π exactly
    outer_junction = u[:, -1] < math.pi  # the last sample has the wrist at l1 + l2: q2 = 0 exactly
    starts: list[list[np.ndarray]] = [[], [], []]
    deltas: list[list[np.ndarray]] = [[], [], []]
    for piece in (1.0, -1.0):  # φ ∈ [u_lo, u_hi] and its mirror [−u_hi, −u_lo]
        phi = piece * u
        wx = rho[:, None] - l3 * np.cos(phi)
        wy = -l3 * np.sin(phi)
        c2 = np.clip((wx**2 + wy**2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
        # Snap the junctions, where rounding would otherwise leave the two branches ~1e-8 apart.
        c2[:, 0] = np.where(inner_junction, -1.0, c2[:, 0])
        c2[:, -1] = np.where(outer_junction, 1.0, c2[:, -1])
        base = np.arctan2(wy, wx)
        for branch in (1.0, -1.0):  # elbow branches; they meet where q2 ∈ {0, π}
            q2 = branch * np.arccos(c2)
            q1 = base - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
            q3 = phi - q1 - q2
            for j, q in enumerate((q1, q2, q3)):
                qw = _wrap(q) if j != 1 else q
                starts[j].append(qw[:, :-1])
                deltas[j].append(_wrap(q[:, 1:] - q[:, :-1]))
    oks = [np.broadcast_to(reachable[:, None], (len(rho), 4 * (u.shape[1] - 1)))]
    # With l1 = l2 and ρ = l3 the wrist can sit on the base, folded (q2 = π), and q1 turns freely
    # there: a whole circle of the preimage that no value of φ resolves. Add it as its own piece.
    degenerate = (abs(l1 - l2) <= 1e-12 * (l1 + l2)) & (np.abs(rho - l3) <= 1e-12 * l3)
    if degenerate.any():
        t = np.linspace(-math.pi, math.pi, samples + 1)[None, :].repeat(len(rho), axis=0)
        circle = (t, np.full_like(t, math.pi), -t - math.pi)
        for j, q in enumerate(circle):
            starts[j].append(_wrap(q[:, :-1]) if j != 1 else q[:, :-1])
            deltas[j].append(_wrap(q[:, 1:] - q[:, :-1]))
        oks.append(np.broadcast_to(degenerate[:, None], (len(rho), samples)))
    start = tuple(np.concatenate(s, axis=1) for s in starts)
    delta = tuple(np.concatenate(d, axis=1) for d in deltas)
    ok = np.concatenate(oks, axis=1)
    return _Segments(start=start, delta=delta, ok=ok, reachable=reachable)  # type: ignore[arg-type]


# --- interval helpers ----------------------------------------------------------------------------


def _clip(
    starts: Sequence[np.ndarray], deltas: Sequence[np.ndarray], lims: Sequence[tuple[float, float]], ok: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parameter range [t0, t1] ⊆ [0, 1] of each segment s + t·d inside lo ≤ s + t·d ≤ hi for every
    (s, d, (lo, hi)) given (limits widened by _TOL). Returns (t0, t1, ok)."""
    t0 = np.zeros(ok.shape)
    t1 = np.ones(ok.shape)
    for s, d, (lo, hi) in zip(starts, deltas, lims):
        lo, hi = lo - _TOL, hi + _TOL
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo - s) / d
            tb = (hi - s) / d
        flat = d == 0.0
        inside = (s >= lo) & (s <= hi)
        enter = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
        leave = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
        np.maximum(t0, enter, out=t0)
        np.minimum(t1, leave, out=t1)
    return t0, t1, ok & (t0 <= t1)


def _range_on(s: np.ndarray, d: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Range [lo, hi] of s + t·d over t ∈ [t0, t1] (unwrapped: may leave [−π, π))."""
    with np.errstate(invalid="ignore"):  # empty ranges (t0 = inf) give NaN; callers mask them
        a = s + t0 * d
        b = s + t1 * d
    return np.minimum(a, b), np.maximum(a, b)


def _covers(lo: np.ndarray, hi: np.ndarray, ok: np.ndarray, target_lo: np.ndarray, target_hi: np.ndarray) -> np.ndarray:
    """Whether the union of the intervals [lo, hi] (rows of (..., K), where `ok`) covers the target
    interval of each row, angles on the circle (the intervals are also tried shifted by ±2π; each
    must be shorter than 2π unless it is meant to cover everything). Gaps below _TOL are ignored."""
    tl = np.asarray(target_lo, dtype=float)[..., None]
    th = np.asarray(target_hi, dtype=float)[..., None]
    # Shift every interval so that it starts in [tl, tl + 2π); a copy 2π lower catches the ones
    # that wrap round onto the target's start.
    shift = TWO_PI * np.floor((lo - tl) / TWO_PI)
    with np.errstate(invalid="ignore"):
        lo = lo - shift
        hi = hi - shift
    lo = np.concatenate([lo - TWO_PI, lo], axis=-1)
    hi = np.concatenate([hi - TWO_PI, hi], axis=-1)
    ok = np.concatenate([ok, ok], axis=-1)
    clo = np.maximum(lo, tl)
    chi = np.minimum(hi, th)
    use = ok & (clo <= chi + _TOL)
    clo = np.where(use, clo, np.inf)
    chi = np.where(use, chi, -np.inf)
    order = np.argsort(clo, axis=-1)
    clo = np.take_along_axis(clo, order, axis=-1)
    chi = np.take_along_axis(chi, order, axis=-1)
    reach = np.maximum.accumulate(chi, axis=-1)
    # Reached so far before interval k: the target's start for k = 0.
    before = np.concatenate([tl, np.maximum(reach[..., :-1], tl)], axis=-1)
    gap = (clo > before + _TOL) & (before < th - _TOL)
    return ~gap.any(axis=-1) & (reach[..., -1] >= th[..., 0] - _TOL)


def _in_circular(theta: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """θ ∈ [lo, hi] on the circle (intervals of length ≥ 2π contain everything; NaN: no)."""
    with np.errstate(invalid="ignore"):
        return (hi - lo >= TWO_PI - _TOL) | (np.mod(theta - lo, TWO_PI) <= hi - lo + _TOL)


# --- per-ring conditions -------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class _RingSets:
    """What the pointwise test needs on each ring (radius), angle-independent parts precomputed.

    c1_lo/c1_hi/c1_ok: θ-intervals of Condition 1, one per segment: x = (ρ, θ) ∈ W_0 iff θ lies in one.
    u_lo/u_hi/u_ok: ψ-ranges of the segments inside B2 × B3 (for Condition 2 of joint 1: A_1 − θ
    must lie in their union).
    lock_ok: (N, 3) Condition 2 for joints 2 and 3 when joint 1 has no physical limit (then it does
    not depend on θ); None otherwise. Column 0 is unused (True).
    """

    segments: _Segments
    c1_lo: np.ndarray
    c1_hi: np.ndarray
    c1_ok: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray
    u_ok: np.ndarray
    lock_ok: np.ndarray | None


def _limited(lim: np.ndarray, joints: Sequence[int]) -> list[int]:
    return [j for j in joints if np.isfinite(lim[j, 0])]


def _ring_sets(design: WorkspaceDesign, rho: np.ndarray, samples: int) -> _RingSets:
    seg = _ring_segments(design.links, rho, samples)
    A, B = design.artificial_limits, design.physical_limits
    s, d = seg.start, seg.delta
    # Condition 1: segment parts inside A2 × A3, then q1 = θ + ψ ∈ A1.
    js = _limited(A, (1, 2))
    t0, t1, ok = _clip([s[j] for j in js], [d[j] for j in js], [tuple(A[j]) for j in js], seg.ok)
    plo, phi = _range_on(s[0], d[0], t0, t1)
    if np.isfinite(A[0, 0]):
        c1_lo, c1_hi = A[0, 0] - phi - _TOL, A[0, 1] - plo + _TOL
    else:
        c1_lo, c1_hi = np.full(ok.shape, -math.pi), np.full(ok.shape, math.pi)
    # Condition 2, joint 1: ψ-ranges of the parts inside B2 × B3.
    js = _limited(B, (1, 2))
    t0, t1, u_ok = _clip([s[j] for j in js], [d[j] for j in js], [tuple(B[j]) for j in js], seg.ok)
    u_lo, u_hi = _range_on(s[0], d[0], t0, t1)
    lock_ok = None
    if not np.isfinite(B[0, 0]):
        lock_ok = np.ones((len(rho), 3), dtype=bool)
        for i in (1, 2):
            if i in design.failure_prone:
                lock_ok[:, i] = _lock_coverage(design, seg, i, None)
    return _RingSets(segments=seg, c1_lo=c1_lo, c1_hi=c1_hi, c1_ok=ok, u_lo=u_lo, u_hi=u_hi, u_ok=u_ok,
                     lock_ok=lock_ok)


def _lock_coverage(design: WorkspaceDesign, seg: _Segments, i: int, theta: np.ndarray | None,
                   rows: np.ndarray | None = None) -> np.ndarray:
    """Condition 2 for joint i ∈ {1, 2} (0-based): A_i inside the projection on q_i of the preimage
    within C_B. With `theta` None joint 1 is unlimited and the answer is one per ring; otherwise
    `theta` (C,) are angles of task points on the rings `rows` (C,) and q1 = θ + ψ must lie in B1."""
    A, B = design.artificial_limits, design.physical_limits
    other = 3 - i  # the joint among {1, 2} that is not i
    if theta is None:
        s = [x for x in seg.start]
        d = [x for x in seg.delta]
        ok = seg.ok
    else:
        s = [x[rows] for x in seg.start]
        d = [x[rows] for x in seg.delta]
        ok = seg.ok[rows]
        s[0] = _wrap(s[0] + theta[:, None])
    starts, dels, lims = [], [], []
    if np.isfinite(B[other, 0]):
        starts.append(s[other]), dels.append(d[other]), lims.append(tuple(B[other]))
    if theta is not None:
        starts.append(s[0]), dels.append(d[0]), lims.append(tuple(B[0]))
    t0, t1, ok = _clip(starts, dels, lims, ok)
    lo, hi = _range_on(s[i], d[i], t0, t1)
    if np.isfinite(A[i, 0]):
        tl, th = A[i, 0], A[i, 1]
    else:
        tl, th = -math.pi, math.pi
    n = ok.shape[0]
    return _covers(lo, hi, ok, np.full(n, tl), np.full(n, th))


def _joint1_coverage(design: WorkspaceDesign, rs: _RingSets, theta: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Condition 2 for joint 1 at task points (ρ_rows, θ): A_1 − θ inside the ψ-ranges within B2 × B3."""
    A = design.artificial_limits
    if np.isfinite(A[0, 0]):
        tl, th = A[0, 0] - theta, A[0, 1] - theta
    else:
        tl, th = np.full(theta.shape, -math.pi), np.full(theta.shape, math.pi)
    return _covers(rs.u_lo[rows], rs.u_hi[rows], rs.u_ok[rows], tl, th)


# --- pointwise classification --------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class PointClassification:
    """Membership of task points: `w0` (N,), `wi` (N, 3) (True for joints outside F), `wf` (N,)."""

    w0: np.ndarray
    wi: np.ndarray
    wf: np.ndarray


def classify_points(design: WorkspaceDesign, points: np.ndarray, *, samples: int = 64,
                    wf_only: bool = False) -> PointClassification:
    """The pointwise test (Conditions 1 and 2) at task points `points` (N, 2), in the links' unit.

    `samples`: samples per piece of preimage curve (4 pieces per point). With `wf_only` each
    Condition 2 is only evaluated where the earlier conditions hold (then `wi` is only meaningful
    there), which is all W_F needs."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    rho = np.hypot(pts[:, 0], pts[:, 1])
    theta = np.arctan2(pts[:, 1], pts[:, 0])
    n = len(rho)
    w0 = np.zeros(n, dtype=bool)
    wi = np.ones((n, 3), dtype=bool)
    for chunk in _chunks(n, max(1, 400_000 // (4 * samples))):
        rs = _ring_sets(design, rho[chunk], samples)
        th = theta[chunk]
        c1 = (rs.c1_ok & _in_circular(th[:, None], rs.c1_lo, rs.c1_hi)).any(axis=1)
        w0[chunk] = c1
        alive = c1.copy() if wf_only else np.ones(len(th), dtype=bool)
        out = np.ones((len(th), 3), dtype=bool)
        for i in design.failure_prone:
            rows = np.nonzero(alive)[0]
            if not len(rows):
                break
            if i == 0:
                ok = _joint1_coverage(design, rs, th[rows], rows)
            elif rs.lock_ok is not None:
                ok = rs.lock_ok[rows, i]
            else:
                ok = _lock_coverage(design, rs.segments, i, th[rows], rows)
            out[rows, i] = ok
            if wf_only:
                alive[rows[~ok]] = False
        wi[chunk] = out
    wf = w0 & wi.all(axis=1)
    return PointClassification(w0=w0, wi=wi, wf=wf)


def _chunks(n: int, size: int) -> list[slice]:
    return [slice(k, min(n, k + size)) for k in range(0, n, size)]


# --- polar grid ----------------------------------------------------------------------------------


def _rasterise(lo: np.ndarray, hi: np.ndarray, ok: np.ndarray, bins: int) -> np.ndarray:
    """(N, bins) bool: angle bins (centres −π + (k + ½)·2π/bins) inside the union, on the circle,
    of the intervals [lo, hi] of each row (where `ok`)."""
    n = lo.shape[0]
    width = TWO_PI / bins
    with np.errstate(invalid="ignore"):
        ka = np.ceil((lo + math.pi) / width - 0.5)
        kb = np.floor((hi + math.pi) / width - 0.5)
    count = np.where(ok, kb - ka + 1, 0)
    count = np.nan_to_num(count, nan=0.0)
    full = (count >= bins).any(axis=1)
    use = ok & (count > 0) & (count < bins)
    rows = np.broadcast_to(np.arange(n)[:, None], lo.shape)[use]
    start = np.mod(ka[use], bins).astype(np.int64)
    stop = start + count[use].astype(np.int64)
    stride = bins + 1
    first = np.minimum(stop, bins)
    wrapped = stop > bins
    idx = np.concatenate([rows * stride + start, rows * stride + first,
                          rows[wrapped] * stride, rows[wrapped] * stride + stop[wrapped] - bins])
    wts = np.concatenate([np.ones(len(start)), -np.ones(len(start)),
                          np.ones(wrapped.sum()), -np.ones(wrapped.sum())])
    diff = np.bincount(idx, weights=wts, minlength=n * stride).reshape(n, stride)
    out = np.cumsum(diff[:, :bins], axis=1) > 0.5
    out[full] = True
    return out


def _merge_circular(lo: np.ndarray, hi: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Connected components, on the circle, of the union of the intervals of each row: (N, K)
    arrays (u, v, is_component) with one component per flagged entry, u ∈ [−π, π), v ≥ u; a
    component with v − u ≥ 2π is the whole circle. Intervals touching within _TOL merge."""
    shift = TWO_PI * np.floor((np.nan_to_num(lo) + math.pi) / TWO_PI)
    lo = np.where(ok, lo - shift, np.inf)
    hi = np.where(ok, hi - shift, -np.inf)
    # A copy 2π higher merges components across the seam at π.
    lo = np.concatenate([lo, lo + TWO_PI], axis=1)
    hi = np.concatenate([hi, hi + TWO_PI], axis=1)
    order = np.argsort(lo, axis=1)
    lo = np.take_along_axis(lo, order, axis=1)
    hi = np.take_along_axis(hi, order, axis=1)
    reach = np.maximum.accumulate(hi, axis=1)
    prev = np.concatenate([np.full((lo.shape[0], 1), -np.inf), reach[:, :-1]], axis=1)
    starts = ~(lo <= prev + _TOL)  # also True for the unused (inf) tail, which ends the last component
    k = lo.shape[1]
    pos = np.where(starts, np.arange(k)[None, :], k)
    nxt = np.minimum.accumulate(pos[:, ::-1], axis=1)[:, ::-1]
    nxt = np.concatenate([nxt[:, 1:], np.full((lo.shape[0], 1), k)], axis=1)  # next start after each entry
    v = np.take_along_axis(reach, nxt - 1, axis=1)
    comp = starts & np.isfinite(lo) & (lo < math.pi)  # keep the copy's components only as merged tails
    return lo, v, comp


@dataclass(frozen=True, kw_only=True)
class GridOptions:
    """Resolution of the polar grid: `rings` radii over [0, reach], `angle_bins` angles over the
    circle, `samples` per preimage piece; `error_estimate`: also evaluate at half the rings and half
    the angle bins and report the differences; `per_joint`: W_i for every i ∈ F over the whole disk
    (when joint 1 has a physical limit this is the slow cell-by-cell test; W_F alone only needs it
    where the other conditions hold)."""

    rings: int = 600
    angle_bins: int = 2880
    samples: int = 64
    error_estimate: bool = True
    per_joint: bool = True

    def __post_init__(self) -> None:
        if self.rings < 4 or self.angle_bins < 8 or self.samples < 4:
            raise WorkspaceError("grid options: need rings >= 4, angle_bins >= 8, samples >= 4")


@dataclass(frozen=True, kw_only=True, eq=False)
class GridWorkspace:
    """Result of the pointwise method on a polar grid.

    `w0`, `wf` (rings, angle_bins) and `wi` (3, rings, angle_bins) are memberships of the cell
    centres (ρ_j, θ_k); rows of `wi` for joints outside F (or not computed) are None. Areas in the
    links' unit squared; `per_joint_area[i]` is the area of W_i (NaN when not computed).
    `area_error` estimates the error of `area` (the change when the rings or the angle bins are
    halved); `cell_size` is the largest cell extent (radial or tangential), the resolution to which
    boundaries are located.
    """

    design: WorkspaceDesign
    options: GridOptions
    rho_edges: np.ndarray
    theta_edges: np.ndarray
    w0: np.ndarray
    wi: tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]
    wf: np.ndarray
    area: float
    w0_area: float
    per_joint_area: np.ndarray
    area_error: float
    cell_size: float
    elapsed_s: float

    @property
    def method(self) -> str:
        return "grid"

    def cell_areas(self) -> np.ndarray:
        """(rings, 1) area of one cell of each ring."""
        r = self.rho_edges
        return ((r[1:] ** 2 - r[:-1] ** 2) / 2 * (TWO_PI / self.options.angle_bins))[:, None]

    def cell_centres(self) -> np.ndarray:
        """(rings, angle_bins, 2) task-space centres of the cells."""
        rc = 0.5 * (self.rho_edges[1:] + self.rho_edges[:-1])
        tc = 0.5 * (self.theta_edges[1:] + self.theta_edges[:-1])
        return np.stack([rc[:, None] * np.cos(tc)[None, :], rc[:, None] * np.sin(tc)[None, :]], axis=-1)


def _ring_edges(design: WorkspaceDesign, rings: int) -> np.ndarray:
    """Ring edges: uniform over [0, reach], moved onto the radii of the candidate boundaries that
    are circles about the base (where the measure of a ring's angle set jumps), so that the
    midpoint rule across rings stays second order."""
    edges = np.linspace(0.0, design.reach, rings + 1)
    radii = np.array(_base_circle_radii(design))
    radii = radii[(radii > 0) & (radii < design.reach)]
    if not len(radii):
        return edges
    width = design.reach / rings
    k = np.clip(np.rint(radii / width).astype(int), 1, rings - 1)
    edges[k] = radii  # each special radius replaces its nearest inner edge
    return np.unique(edges)


def _grid_masks(design: WorkspaceDesign, rings: int, bins: int, samples: int, per_joint: bool
                ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray | None], np.ndarray, np.ndarray]:
    """Memberships on a polar grid: (rho_edges, w0, wi list, wf, theta centres)."""
    edges = _ring_edges(design, rings)
    rho = 0.5 * (edges[1:] + edges[:-1])
    theta = -math.pi + (np.arange(bins) + 0.5) * (TWO_PI / bins)
    rs = _ring_sets(design, rho, samples)
    A = design.artificial_limits
    w0 = _rasterise(rs.c1_lo, rs.c1_hi, rs.c1_ok, bins)
    wi: list[np.ndarray | None] = [None, None, None]
    if 0 in design.failure_prone:
        u, v, comp = _merge_circular(rs.u_lo, rs.u_hi, rs.u_ok)
        if np.isfinite(A[0, 0]):
            width = A[0, 1] - A[0, 0]
            fits = comp & (v - u >= width - _TOL)
            lo, hi = A[0, 1] - v, A[0, 0] - u
            hi = np.where(v - u >= TWO_PI - _TOL, lo + TWO_PI, hi)
        else:
            fits = comp & (v - u >= TWO_PI - _TOL)
            lo, hi = np.full(u.shape, -math.pi), np.full(u.shape, math.pi)
        wi[0] = _rasterise(lo, hi, fits, bins)
    wf = w0.copy()
    if wi[0] is not None:
        wf &= wi[0]
    locks = [i for i in (1, 2) if i in design.failure_prone]
    if rs.lock_ok is not None:
        for i in locks:
            wi[i] = np.broadcast_to(rs.lock_ok[:, i][:, None], w0.shape).copy()
            wf &= wi[i]
    else:
        # Joint 1 is limited: Conditions 2 of joints 2 and 3 depend on θ; scan the rings that matter.
        for i in locks:
            need = (np.ones_like(wf) if per_joint else wf) & rs.segments.reachable[:, None]
            mask = _scan_lock_coverage(design, rs.segments, i, theta, need)
            wi[i] = mask if per_joint else None
            wf &= mask
    return edges, w0, wi, wf, theta


_SCAN_STEP = 8  # angle bins between the samples of the θ-dependent lock test (then bisected)


def _lock_cells(design: WorkspaceDesign, seg: _Segments, i: int, theta: np.ndarray,
                rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    out = np.zeros(len(rows), dtype=bool)
    for ch in _chunks(len(rows), max(1, 300_000 // seg.ok.shape[1])):
        out[ch] = _lock_coverage(design, seg, i, theta[cols[ch]], rows[ch])
    return out


def _scan_lock_coverage(design: WorkspaceDesign, seg: _Segments, i: int, theta: np.ndarray,
                        need: np.ndarray) -> np.ndarray:
    """Condition 2 of joint i on the bins where `need` (rings × bins) is True (False elsewhere), for
    a limited joint 1: test every _SCAN_STEP-th bin near a needed one, then bisect each gap whose
    ends differ to find the bin where the answer changes (features narrower than the step may be
    missed)."""
    rings_n, bins = need.shape
    step = _SCAN_STEP if bins % _SCAN_STEP == 0 else 1
    out = np.zeros((rings_n, bins), dtype=bool)
    coarse = np.arange(0, bins, step)
    # Gap k covers bins coarse[k] .. coarse[k] + step − 1; a coarse sample is needed when a gap on
    # either side of it holds a needed bin.
    gap_need = need.reshape(rings_n, bins // step, step).any(axis=2)
    sample_need = gap_need | np.roll(gap_need, 1, axis=1)
    rr, kk = np.nonzero(sample_need)
    if not len(rr):
        return out
    val = np.zeros(sample_need.shape, dtype=bool)
    val[rr, kk] = _lock_cells(design, seg, i, theta, rr, coarse[kk])
    full = np.repeat(val, step, axis=1)
    if step > 1:
        right = np.roll(val, -1, axis=1)
        gr, gk = np.nonzero(gap_need & (val != right))
        lo = coarse[gk].astype(np.int64)
        hi = lo + step
        left_val = val[gr, gk]
        while len(lo) and (hi - lo > 1).any():
            mid = (lo + hi) // 2
            m = _lock_cells(design, seg, i, theta, gr, mid % bins)
            same = m == left_val
            lo = np.where(same, mid, lo)
            hi = np.where(same, hi, mid)
        for off in range(1, step):
            idx = coarse[gk] + off
            flip = idx >= hi
            full[gr[flip], idx[flip] % bins] = ~left_val[flip]
    out[:] = full[:, :bins]
    return out & need


def grid_workspace(design: WorkspaceDesign, options: GridOptions | None = None) -> GridWorkspace:
    """W_0, W_i (i ∈ F) and W_F by the pointwise test on a polar grid, with A_WF and an error estimate."""
    opts = options or GridOptions()
    t0 = time.perf_counter()
    edges, w0, wi, wf, _ = _grid_masks(design, opts.rings, opts.angle_bins, opts.samples, opts.per_joint)
    cell = ((edges[1:] ** 2 - edges[:-1] ** 2) / 2 * (TWO_PI / opts.angle_bins))[:, None]
    area = float((wf * cell).sum())
    per_joint = np.full(3, np.nan)
    for i in range(3):
        if wi[i] is not None:
            per_joint[i] = float((wi[i] * cell).sum())
    err = 0.0
    if opts.error_estimate:
        e2, _, _, wf_r, _ = _grid_masks(design, opts.rings // 2, opts.angle_bins, opts.samples, False)
        c2 = ((e2[1:] ** 2 - e2[:-1] ** 2) / 2 * (TWO_PI / opts.angle_bins))[:, None]
        err += abs(float((wf_r * c2).sum()) - area)
        # Halving the angle bins: merge neighbouring bins, counting a merged bin by its first half.
        half = wf[:, 0::2] if opts.angle_bins % 2 == 0 else wf
        err += abs(float((half * cell * 2).sum()) - area) if opts.angle_bins % 2 == 0 else 0.0
    elapsed = time.perf_counter() - t0
    return GridWorkspace(
        design=design,
        options=opts,
        rho_edges=edges,
        theta_edges=np.linspace(-math.pi, math.pi, opts.angle_bins + 1),
        w0=w0,
        wi=tuple(wi),  # type: ignore[arg-type]
        wf=wf,
        area=area,
        w0_area=float((w0 * cell).sum()),
        per_joint_area=per_joint,
        area_error=err,
        cell_size=float(max(np.diff(edges).max(), design.reach * TWO_PI / opts.angle_bins)),
        elapsed_s=elapsed,
    )


# --- boundary method -----------------------------------------------------------------------------

# Kinds of candidate boundary, for labels and plots. "edge": two joints at limits while the third
# turns; "tangent": one joint j at a limit and the other two forming a singular sub-arm, where the
# self-motion is tangent to that limit (n_J,j = 0, see _singular_partner); "singular": the whole
# arm stretched or folded (det J Jᵀ = 0); "crossing": where two boundary arcs of the post-failure
# reach set cross (or, when concentric, have equal radii), traced as the lock value varies.
KINDS = (
    "singular",
    "artificial edge",
    "artificial tangent",
    "mixed edge",
    "physical edge",
    "physical tangent",
    "crossing",
)


@dataclass(frozen=True, kw_only=True, eq=False)
class CandidateCurve:
    """A candidate boundary: task-space polyline `xy` (P, 2) of kind `kind` (one of KINDS).

    Arcs of one circle are merged into one candidate (so that coincident arcs from different
    conditions share their vertices): `centre`, `radius` describe the circle and `members` holds
    (kind, start angle, end angle) of every arc on it (angles of the tip about the centre, rad)."""

    kind: str
    xy: np.ndarray
    centre: np.ndarray | None = None
    radius: float | None = None
    members: tuple[tuple[str, float, float], ...] = ()

    def kind_at(self, point: np.ndarray) -> str:
        """Kind of the candidate at a point on it (the first in KINDS among the arcs through it)."""
        if self.centre is None or not self.members:
            return self.kind
        ang = math.atan2(point[1] - self.centre[1], point[0] - self.centre[0])
        here = {k for k, a0, a1 in self.members if bool(_in_circular(np.array(ang), a0, a1))}
        for kind in KINDS:
            if kind in here:
                return kind
        return self.kind


def _tip(links: tuple[float, float, float], q1: np.ndarray, q2: np.ndarray, q3: np.ndarray) -> np.ndarray:
    l1, l2, l3 = links
    a1 = q1
    a2 = q1 + q2
    a3 = a2 + q3
    return np.stack([l1 * np.cos(a1) + l2 * np.cos(a2) + l3 * np.cos(a3),
                     l1 * np.sin(a1) + l2 * np.sin(a2) + l3 * np.sin(a3)], axis=-1)


def _singular_partner(links: tuple[float, float, float], j: int, v: np.ndarray) -> tuple[int, int, list[np.ndarray]]:
    """With joint j held at v, the two values of the partner joint that make the other two joints'
    sub-arm singular (the self-motion is then tangent to q_j = v: n_J,j = 0), and the joint that
    turns along the resulting arc. Returns (partner, free, [value_a, value_b])."""
    l1, l2, l3 = links
    v = np.asarray(v, dtype=float)
    if j == 0:  # joints 2, 3 straight or folded; joint 2 turns
        return 2, 1, [np.zeros_like(v), np.full_like(v, math.pi)]
    if j == 1:  # base, joint 3 and tip collinear; joint 1 turns
        a = np.arctan2(l2 * np.sin(v), l1 + l2 * np.cos(v)) - v
        return 2, 0, [_wrap(a), _wrap(a + math.pi)]
    # j == 2: base, joint 2 and tip collinear; joint 1 turns
    a = -np.arctan2(l3 * np.sin(v), l2 + l3 * np.cos(v))
    return 1, 0, [_wrap(a), _wrap(a + math.pi)]


def _in_limits(lim: np.ndarray, j: int, v: np.ndarray | float) -> np.ndarray | bool:
    if not np.isfinite(lim[j, 0]):
        return np.ones(np.shape(v), dtype=bool) if np.ndim(v) else True
    vw = _wrap(v)
    return (vw >= lim[j, 0] - _TOL) & (vw <= lim[j, 1] + _TOL)


def _joint_values(design: WorkspaceDesign, j: int) -> list[tuple[float, str]]:
    """Special values of joint j: its artificial and physical limits, tagged."""
    out = []
    for lim, tag in ((design.artificial_limits, "artificial"), (design.physical_limits, "physical")):
        if np.isfinite(lim[j, 0]):
            out += [(float(lim[j, 0]), tag), (float(lim[j, 1]), tag)]
    return out


def _base_circle_radii(design: WorkspaceDesign) -> list[float]:
    """Radii of the candidate arcs centred at the base (joint 1 turning)."""
    B = design.physical_limits
    pairs: list[tuple[float, float]] = [(a, b) for a in (0.0, math.pi) for b in (0.0, math.pi)]
    pairs += [(v2, v3) for v2, _ in _joint_values(design, 1) for v3, _ in _joint_values(design, 2)]
    for j in (1, 2):
        for v, _ in _joint_values(design, j):
            partner, free, values = _singular_partner(design.links, j, np.array(v))
            pairs += [(v, float(p)) if j == 1 else (float(p), v) for p in values]
    out = []
    for v2, v3 in pairs:
        if _in_limits(B, 1, v2) and _in_limits(B, 2, v3):
            out.append(float(np.hypot(*_tip(design.links, np.array(0.0), np.array(v2), np.array(v3)))))
    return out


def _arc_spec(design: WorkspaceDesign, fixed: dict[int, float], free: int, overshoot: float
              ) -> tuple[np.ndarray, float, float, float] | None:
    """Circle traced by the tip when joint `free` sweeps its physical range and the others hold
    `fixed`: (centre, radius, start angle, end angle) of the tip about the centre; None when the
    radius is zero. The range is widened by `overshoot` (task-space length) at open ends."""
    l1, l2, _ = design.links
    q = [np.array(fixed.get(j, 0.0)) for j in range(3)]
    q[free] = np.array(0.0)
    if free == 0:
        centre = np.zeros(2)
    elif free == 1:
        centre = np.array([l1 * math.cos(q[0]), l1 * math.sin(q[0])])
    else:
        centre = np.array([l1 * math.cos(q[0]) + l2 * math.cos(q[0] + q[1]),
                           l1 * math.sin(q[0]) + l2 * math.sin(q[0] + q[1])])
    v0 = _tip(design.links, *q) - centre
    radius = float(np.hypot(*v0))
    if radius < 1e-9 * design.reach:
        return None
    base = math.atan2(v0[1], v0[0])
    B = design.physical_limits
    if not np.isfinite(B[free, 0]):
        return centre, radius, base - math.pi, base + math.pi
    widen = overshoot / radius
    return centre, radius, base + B[free, 0] - widen, base + B[free, 1] + widen


def _circle_meets(c1: np.ndarray, r1: float, c2: np.ndarray, r2: float, scale: float) -> list[np.ndarray]:
    """Crossing points of two circles; one point where they touch (within 1e-9·scale)."""
    dvec = c2 - c1
    d = float(np.hypot(*dvec))
    tiny = 1e-9 * scale
    if d < tiny:
        return []
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h2 = r1 * r1 - a * a
    e = dvec / d
    base = c1 + a * e
    if h2 < -2 * tiny * max(r1, r2):
        return []
    if h2 <= (tiny * 1e3) ** 2:  # touching (or crossing at a hair's breadth): one shared point
        return [base]
    h = math.sqrt(h2)
    perp = np.array([-e[1], e[0]])
    return [base + h * perp, base - h * perp]


def _merge_angles(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Union of angular intervals on the circle; [(a, a + 2π)] when they cover it."""
    iv = sorted((float(_wrap(a0)), float(_wrap(a0)) + (a1 - a0)) for a0, a1 in intervals)
    merged: list[list[float]] = []
    for a0, a1 in iv:
        if merged and a0 <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], a1)
        else:
            merged.append([a0, a1])
    if len(merged) > 1 and merged[-1][1] >= merged[0][0] + TWO_PI:  # the last one wraps onto the first
        merged[0][0] = merged[-1][0] - TWO_PI
        merged[0][1] = max(merged[0][1], merged[-1][1] - TWO_PI)
        merged.pop()
    for m in merged:
        if m[1] - m[0] >= TWO_PI:
            return [(m[0], m[0] + TWO_PI)]
    return [(a, b) for a, b in merged]


def candidate_curves(design: WorkspaceDesign, *, step: float = math.radians(0.5),
                     crossing_step: float = math.radians(0.25)) -> list[CandidateCurve]:
    """Every candidate boundary of W_0, W_i (i ∈ F) and W_F (DESIGN.md section 9), as polylines.

    Arcs: (a) a joint at an artificial limit with the sub-arm of the other two singular
    ("artificial tangent"); (b) a joint at an artificial limit and another at a physical limit
    ("mixed edge"); (c) a joint at a physical limit with the other two singular ("physical
    tangent"); (d) the whole arm singular ("singular"); plus the edges of C_A ("artificial edge")
    and of C_B ("physical edge"). The turning joint sweeps its physical range (a superset of every
    range that matters), extended by a little at open ends so that arcs that should meet do cross.
    Arcs on one circle are merged and sampled at common angles (every `step` rad about the centre).
    Crossing paths are added when there are physical limits (see `_crossing_paths`).
    `crossing_step`: sampling of the lock value along crossing paths.
    """
    B = design.physical_limits
    overshoot = design.reach * max(step, 1e-3) ** 2  # > 8× the sagitta of a chord of any arc
    circles: list[tuple[np.ndarray, float, list[tuple[str, float, float]]]] = []
    seen: set[tuple] = set()

    def add(kind: str, fixed: dict[int, float], free: int) -> None:
        key = (kind, free) + tuple(sorted((j, round(float(_wrap(v)), 12)) for j, v in fixed.items()))
        if key in seen:
            return
        seen.add(key)
        for j, v in fixed.items():
            if not _in_limits(B, j, v):
                return
        spec = _arc_spec(design, fixed, free, overshoot)
        if spec is None:
            return
        centre, radius, a0, a1 = spec
        for cc, rr, members in circles:
            if abs(rr - radius) + float(np.abs(cc - centre).sum()) < 1e-9 * design.reach:
                members.append((kind, a0, a1))
                return
        circles.append((centre, radius, [(kind, a0, a1)]))

    # Whole-arm singularities: q2, q3 ∈ {0, π}, joint 1 turns.
    for v2 in (0.0, math.pi):
        for v3 in (0.0, math.pi):
            add("singular", {1: v2, 2: v3}, 0)
    # Edges: two joints at limits, the third turns.
    for free in range(3):
        j, l = [x for x in range(3) if x != free]
        for vj, tj in _joint_values(design, j):
            for vl, tl in _joint_values(design, l):
                kind = "mixed edge" if tj != tl else f"{tj} edge"
                add(kind, {j: vj, l: vl}, free)
    # Tangents: one joint at a limit, the sub-arm of the other two singular.
    for j in range(3):
        for vj, tj in _joint_values(design, j):
            partner, free, values = _singular_partner(design.links, j, np.array(vj))
            for vp in values:
                add(f"{tj} tangent", {j: vj, partner: float(vp)}, free)
    # Concentric boundary arcs of a post-failure reach set that swap order as the lock value varies
    # (the inner limit of one elbow branch overtakes the other's): the circle where their radii
    # are equal bounds W_i, like a crossing of non-concentric arcs.
    for fixed in _equal_radius_locks(design, crossing_step):
        add("crossing", fixed, 0)
    # Where two circles cross or touch, both polylines get a vertex at the very same point, so that
    # noding finds the crossing even when it is nearly tangent (chords of two tangent circles
    # would otherwise miss each other and join the faces on both sides of the tangency).
    shared: list[list[tuple[float, np.ndarray]]] = [[] for _ in circles]
    for a in range(len(circles)):
        for b in range(a + 1, len(circles)):
            for pt in _circle_meets(circles[a][0], circles[a][1], circles[b][0], circles[b][1], design.reach):
                for k in (a, b):
                    cc = circles[k][0]
                    shared[k].append((math.atan2(pt[1] - cc[1], pt[0] - cc[0]), pt))
    out: list[CandidateCurve] = []
    for (centre, radius, members), extra in zip(circles, shared):
        kind = min((m[0] for m in members), key=KINDS.index)
        for a0, a1 in _merge_angles([(m[1], m[2]) for m in members]):
            closed = a1 - a0 >= TWO_PI
            if closed:
                count = int(round(TWO_PI / step))
                ang = a0 + np.arange(count) * (TWO_PI / count)
            else:
                k0, k1 = math.floor(a0 / step) + 1, math.ceil(a1 / step) - 1
                ang = np.concatenate([[a0], np.arange(k0, k1 + 1) * step, [a1]])
            xy = centre[None, :] + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
            if extra:
                ea = np.array([e[0] for e in extra])
                ea = a0 + np.mod(ea - a0, TWO_PI)  # into [a0, a0 + 2π)
                keep = ea < a1 if not closed else np.ones(len(ea), bool)
                ang = np.concatenate([ang, ea[keep]])
                xy = np.vstack([xy, np.array([e[1] for e in extra])[keep]])
                order = np.argsort(ang, kind="stable")
                ang, xy = ang[order], xy[order]
            if closed:
                xy = np.vstack([xy, xy[:1]])
            out.append(CandidateCurve(kind=kind, xy=xy, centre=centre, radius=radius, members=tuple(members)))
    tol = 1e-7 * design.reach
    for path in _crossing_paths(design, crossing_step):
        # A crossing that moves along a circle already in the set (e.g. the two elbow branches of
        # an edge configuration) adds nothing, and a second sampling of it would make slivers.
        if any(np.abs(np.hypot(*(path.xy[1:-1] - c.centre).T) - c.radius).max(initial=0.0) < tol
               for c in out if c.centre is not None):
            continue
        if any(len(o.xy) == len(path.xy) and np.abs(o.xy - path.xy).max() < tol
               or len(o.xy) == len(path.xy) and np.abs(o.xy[::-1] - path.xy).max() < tol
               for o in out if o.kind == "crossing"):
            continue
        out.append(path)
    return out


def _family_circles(design: WorkspaceDesign, i: int) -> list[tuple[str, Callable[[np.ndarray], tuple]]]:
    """Boundary arcs of the post-failure reach set f({q ∈ C_B : q_i = c}) as functions of the lock
    value c: each returns (centre (…, 2), v0 (…, 2), free joint, fixed-values-valid (…)) where the
    arc is centre + v0·e^{i q_free} for q_free in B_free."""
    B = design.physical_limits
    links = design.links
    fams: list[tuple[str, Callable[[np.ndarray], tuple]]] = []

    def circle(fixed: Callable[[np.ndarray], dict[int, np.ndarray]], free: int) -> Callable[[np.ndarray], tuple]:
        def f(c: np.ndarray) -> tuple:
            vals = fixed(c)
            q = [vals.get(j, np.zeros_like(c)) for j in range(3)]
            q[free] = np.zeros_like(c)
            l1, l2 = links[0], links[1]
            if free == 0:
                centre = np.zeros(c.shape + (2,))
            elif free == 1:
                centre = np.stack([l1 * np.cos(q[0]), l1 * np.sin(q[0])], axis=-1)
            else:
                centre = np.stack([l1 * np.cos(q[0]) + l2 * np.cos(q[0] + q[1]),
                                   l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1])], axis=-1)
            v0 = _tip(links, *q) - centre
            ok = np.ones(c.shape, dtype=bool)
            for j, v in vals.items():
                ok &= _in_limits(B, j, v)
            return centre, v0, free, ok, q
        return f

    for j in range(3):
        if j == i or not np.isfinite(B[j, 0]):
            continue
        free = 3 - i - j
        for v in (float(B[j, 0]), float(B[j, 1])):
            fams.append(("physical", circle(lambda c, j=j, v=v: {i: c, j: np.full_like(c, v)}, free)))
    partner, free, _ = _singular_partner(links, i, np.zeros(1))
    for branch in (0, 1):
        fams.append(("singular", circle(
            lambda c, b=branch: {i: c, partner: _singular_partner(links, i, c)[2][b]}, free)))
    return fams


def _equal_radius_locks(design: WorkspaceDesign, step: float) -> list[dict[int, float]]:
    """For locks of joint 2 or 3 (0-based 1, 2): the lock values c where two boundary arcs of the
    post-failure reach set that are circles about the base have equal radii (sign changes of the
    difference, located by bisection), as the fixed joint values of the circle there."""
    A = design.artificial_limits
    out: list[dict[int, float]] = []
    for i in design.failure_prone:
        if i == 0:
            continue  # its concentric arcs (about joint 2) have constant radii
        lo, hi = (A[i] if np.isfinite(A[i, 0]) else (-math.pi, math.pi))
        c = np.linspace(lo, hi, max(3, int(math.ceil((hi - lo) / step)) + 1))
        fams = [f for _, f in _family_circles(design, i) if f(np.zeros(1))[2] == 0]

        def radius(f: Callable, cc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            _, v0, _, ok, _ = f(cc)
            return np.hypot(v0[..., 0], v0[..., 1]), ok

        for a in range(len(fams)):
            for b in range(a + 1, len(fams)):
                ra, oka = radius(fams[a], c)
                rb, okb = radius(fams[b], c)
                dr = ra - rb
                roots = list(c[(dr == 0) & oka & okb])
                for k in np.nonzero((dr[:-1] * dr[1:] < 0) & oka[:-1] & okb[:-1] & oka[1:] & okb[1:])[0]:
                    x0, x1 = c[k], c[k + 1]
                    s0 = dr[k]
                    for _ in range(60):
                        xm = 0.5 * (x0 + x1)
                        sm = radius(fams[a], np.array([xm]))[0][0] - radius(fams[b], np.array([xm]))[0][0]
                        if (sm > 0) == (s0 > 0):
                            x0 = xm
                        else:
                            x1 = xm
                    roots.append(0.5 * (x0 + x1))
                for r in roots:
                    q = fams[a](np.array([r]))[4]
                    out.append({j: float(np.asarray(q[j]).ravel()[0]) for j in (1, 2)})
    return out


def _crossings(f: Callable, g: Callable, c: np.ndarray, sign: float, B: np.ndarray, scale: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Crossing point (sign ±) of the arcs f(c) and g(c): (valid, point (…, 2), no-crossing-at-all).

    Circles that touch within 1e-7·scale do not count as crossing: some pairs are tangent for every
    c (they share a configuration, e.g. q2 at a limit and q3 = 0), and their "crossing" is noise."""
    cf, vf, kf, okf, qcf = f(c)
    cg, vg, kg, okg, qcg = g(c)
    rf = np.hypot(vf[..., 0], vf[..., 1])
    rg = np.hypot(vg[..., 0], vg[..., 1])
    dvec = cg - cf
    d = np.hypot(dvec[..., 0], dvec[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        e = dvec / d[..., None]
        a = (rf**2 - rg**2 + d**2) / (2 * d)
        h2 = rf**2 - a**2
    tiny = 1e-7 * scale
    apart = (d > tiny) & (rf > tiny) & (rg > tiny)
    meets = apart & (h2 > tiny**2)
    h = np.sqrt(np.where(meets, h2, 0.0))
    perp = np.stack([-e[..., 1], e[..., 0]], axis=-1)
    p = cf + a[..., None] * e + sign * h[..., None] * perp
    qf = np.arctan2((p - cf)[..., 1], (p - cf)[..., 0]) - np.arctan2(vf[..., 1], vf[..., 0])
    qg = np.arctan2((p - cg)[..., 1], (p - cg)[..., 0]) - np.arctan2(vg[..., 1], vg[..., 0])
    valid = meets & okf & okg & _in_limits(B, kf, qf) & _in_limits(B, kg, qg)
    # Arcs through one configuration touch there without crossing sheets: not a crossing path
    # (its image is an arc already among the candidates, or a smooth join of two boundary arcs).
    qcf = list(qcf)
    qcg = list(qcg)
    qcf[kf] = qf
    qcg[kg] = qg
    same = np.ones(c.shape, dtype=bool)
    for a, b in zip(qcf, qcg):
        same &= np.abs(_wrap(np.asarray(a) - np.asarray(b))) < 1e-6
    valid &= ~same
    return valid, p, ~meets


def _crossing_paths(design: WorkspaceDesign, step: float) -> list[CandidateCurve]:
    """Paths traced, as the lock value c of a failure-prone joint i sweeps A_i, by the crossings of
    two boundary arcs of the post-failure reach set f({q ∈ C_B : q_i = c}). Where two sheets of that
    set overlap, such a crossing is a reflex corner and its path can bound W_i; with no physical
    limits the arcs are concentric and never cross. Run ends are located by bisection; a run that
    ends because the two arcs stop crossing ends at their tangency point (both signs meet there)."""
    B, A = design.physical_limits, design.artificial_limits
    if not np.isfinite(B[:, 0]).any():
        return []
    ext = design.reach * 1e-5  # overshoot of open ends, so that they cross what they end on
    out: list[CandidateCurve] = []
    for i in design.failure_prone:
        lo, hi = (A[i] if np.isfinite(A[i, 0]) else (-math.pi, math.pi))
        margin = 1e-4
        count = max(3, int(math.ceil((hi - lo + 2 * margin) / step)) + 1)
        c = np.linspace(lo - margin, hi + margin, count)
        fams = _family_circles(design, i)
        for a_idx in range(len(fams)):
            for b_idx in range(a_idx + 1, len(fams)):
                f, g = fams[a_idx][1], fams[b_idx][1]
                for sign in (1.0, -1.0):
                    valid, p, apart = _crossings(f, g, c, sign, B, design.reach)
                    if not valid.any():
                        continue
                    out.extend(_runs_to_paths(f, g, c, sign, B, valid, p, ext, design.reach))
    return out


def _runs_to_paths(f: Callable, g: Callable, c: np.ndarray, sign: float, B: np.ndarray,
                   valid: np.ndarray, p: np.ndarray, ext: float, scale: float) -> list[CandidateCurve]:
    """Polylines of the runs of valid samples, with both ends located by bisection in c."""
    v = valid.astype(np.int8)
    edges = np.diff(np.concatenate([[0], v, [0]]))
    starts = np.nonzero(edges == 1)[0]
    stops = np.nonzero(edges == -1)[0]  # exclusive
    # Every run end that is not the end of the sampled range: (valid sample, invalid neighbour).
    inside = np.concatenate([starts, stops - 1])
    outside = np.concatenate([starts - 1, stops])
    real = (outside >= 0) & (outside < len(c))
    ci = c[inside[real]].astype(float)
    co = c[np.clip(outside[real], 0, len(c) - 1)].astype(float)
    for _ in range(30):
        cm = 0.5 * (ci + co)
        ok = _crossings(f, g, cm, sign, B, scale)[0]
        ci = np.where(ok, cm, ci)
        co = np.where(ok, co, cm)
    _, p_in, _ = _crossings(f, g, ci, sign, B, scale)
    _, p_touch, _ = _crossings(f, g, ci, 0.0, B, scale)
    apart = _crossings(f, g, co, sign, B, scale)[2]
    # Where the arcs stop crossing, end exactly at their tangency point (h = 0): the other sign's
    # path ends there too. Elsewhere the end is open and gets extended.
    end_pt = np.where(apart[:, None], p_touch, p_in)
    end_of: dict[int, tuple[np.ndarray, bool]] = {}
    for k, idx in enumerate(np.nonzero(real)[0]):
        end_of[int(idx)] = (end_pt[k], not bool(apart[k]))
    n_runs = len(starts)
    paths = []
    for r, (s0, s1) in enumerate(zip(starts, stops)):
        head = end_of.get(r)
        tail = end_of.get(n_runs + r)
        seq = []
        if head is not None:
            seq.append(head[0][None, :])
        seq.append(p[s0:s1])
        if tail is not None:
            seq.append(tail[0][None, :])
        xy = np.concatenate(seq, axis=0)
        if len(xy) < 2:
            continue
        # Extend open ends a little along the path so that they cross the curves they end on.
        for at, nb, extend in ((0, 1, head is None or head[1]), (-1, -2, tail is None or tail[1])):
            if extend:
                dvec = xy[at] - xy[nb]
                nrm = np.hypot(*dvec)
                if nrm > 0:
                    new = xy[at] + dvec / nrm * ext
                    xy = np.vstack([new[None, :], xy]) if at == 0 else np.vstack([xy, new[None, :]])
        paths.append(CandidateCurve(kind="crossing", xy=xy))
    return paths


@dataclass(frozen=True, kw_only=True)
class BoundaryOptions:
    """`arc_step`: angular sampling of candidate arcs (rad); `crossing_step`: lock-value sampling of
    crossing paths (rad); `samples`: preimage samples per piece in the face tests."""

    arc_step: float = math.radians(0.5)
    crossing_step: float = math.radians(0.25)
    samples: int = 64

    def __post_init__(self) -> None:
        if not (0 < self.arc_step <= math.radians(10) and 0 < self.crossing_step <= math.radians(10)):
            raise WorkspaceError("boundary options: steps must be in (0, 10] deg")


@dataclass(frozen=True, kw_only=True, eq=False)
class BoundaryPiece:
    """A stretch of the true boundary of W_F on one candidate of kind `kind`."""

    kind: str
    xy: np.ndarray


@dataclass(frozen=True, kw_only=True, eq=False)
class BoundaryWorkspace:
    """Result of the boundary method: shapely geometries `w0`, `wi` (None for joints outside F)
    and `wf`; areas in the links' unit squared; `pieces`: the true boundary of W_F, labelled by
    kind; `boundary_length` per kind; `area_error`: bound on the effect of polyline sampling."""

    design: WorkspaceDesign
    options: BoundaryOptions
    w0: object
    wi: tuple[object | None, object | None, object | None]
    wf: object
    area: float
    w0_area: float
    per_joint_area: np.ndarray
    pieces: tuple[BoundaryPiece, ...]
    boundary_length: dict[str, float]
    candidates: int
    faces: int
    area_error: float
    elapsed_s: float

    @property
    def method(self) -> str:
        return "boundary"


def _boundary_faces(design: WorkspaceDesign, opts: BoundaryOptions, wf_only: bool
                    ) -> tuple[list[CandidateCurve], object, np.ndarray, PointClassification, np.ndarray]:
    """Candidates, their noded union, the faces of the arrangement, the classification of one
    interior point of each face, and the face areas."""
    import shapely

    curves = candidate_curves(design, step=opts.arc_step, crossing_step=opts.crossing_step)
    noded = shapely.unary_union([shapely.LineString(c.xy) for c in curves])
    faces = np.array(list(shapely.get_parts(shapely.polygonize(list(shapely.get_parts(noded))))), dtype=object)
    if not len(faces):
        empty = PointClassification(w0=np.zeros(0, bool), wi=np.zeros((0, 3), bool), wf=np.zeros(0, bool))
        return curves, noded, faces, empty, np.zeros(0)
    pts = shapely.get_coordinates(shapely.point_on_surface(faces))
    cls = classify_points(design, pts, samples=opts.samples, wf_only=wf_only)
    return curves, noded, faces, cls, shapely.area(faces)


def boundary_area(design: WorkspaceDesign, options: BoundaryOptions | None = None) -> float:
    """A_WF by the boundary method, without building the region polygons."""
    _, _, _, cls, areas = _boundary_faces(design, options or BoundaryOptions(), True)
    return float(areas[cls.wf].sum())


def boundary_workspace(design: WorkspaceDesign, options: BoundaryOptions | None = None) -> BoundaryWorkspace:
    """W_0, W_i and W_F as polygons by the boundary method: candidates noded into an arrangement,
    one pointwise test per face (at a point inside it), regions as unions of faces."""
    import shapely

    opts = options or BoundaryOptions()
    t0 = time.perf_counter()
    curves, noded, faces, cls, areas = _boundary_faces(design, opts, False)

    def region(mask: np.ndarray) -> object:
        return shapely.union_all(faces[mask]) if mask.any() else shapely.Polygon()

    wf = region(cls.wf)
    w0 = region(cls.w0)
    wi = tuple(region(cls.wi[:, i]) if i in design.failure_prone else None for i in range(3))
    per_joint = np.array([float(areas[cls.wi[:, i]].sum()) if i in design.failure_prone else np.nan for i in range(3)])
    pieces, lengths = _true_boundary(curves, noded, wf, design.reach)
    perimeter = sum(lengths.values())
    # A chord of an arc of radius r over the angle δ cuts off at most r·δ²/8 per unit length.
    area_error = perimeter * design.reach * max(opts.arc_step, opts.crossing_step) ** 2 / 8
    return BoundaryWorkspace(
        design=design,
        options=opts,
        w0=w0,
        wi=wi,  # type: ignore[arg-type]
        wf=wf,
        area=float(areas[cls.wf].sum()),
        w0_area=float(areas[cls.w0].sum()),
        per_joint_area=per_joint,
        pieces=pieces,
        boundary_length=lengths,
        candidates=len(curves),
        faces=len(faces),
        area_error=area_error,
        elapsed_s=time.perf_counter() - t0,
    )


def _true_boundary(curves: list[CandidateCurve], noded: object, region: object, reach: float
                   ) -> tuple[tuple[BoundaryPiece, ...], dict[str, float]]:
    """Noded edges with the region on exactly one side, each labelled with the kind of the
    candidate it lies on."""
    import shapely

    edges = np.array(list(shapely.get_parts(noded)), dtype=object)
    if region.is_empty or not len(edges):
        return (), {}
    mids = shapely.line_interpolate_point(edges, 0.5, normalized=True)
    a = shapely.line_interpolate_point(edges, 0.49, normalized=True)
    b = shapely.line_interpolate_point(edges, 0.51, normalized=True)
    m, pa, pb = (shapely.get_coordinates(x) for x in (mids, a, b))
    tangent = pb - pa
    norm = np.hypot(tangent[:, 0], tangent[:, 1])
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1) / np.where(norm > 0, norm, 1.0)[:, None]
    eps = reach * 1e-7
    left = shapely.contains_xy(region, m[:, 0] + eps * normal[:, 0], m[:, 1] + eps * normal[:, 1])
    right = shapely.contains_xy(region, m[:, 0] - eps * normal[:, 0], m[:, 1] - eps * normal[:, 1])
    true = (left != right) & (norm > 0)
    tree = shapely.STRtree([shapely.LineString(c.xy) for c in curves])
    nearest = tree.query_nearest(mids[true], return_distance=False, all_matches=False)
    idx = nearest[1]
    pieces = []
    lengths: dict[str, float] = {}
    for e, k, mid in zip(edges[true], idx, m[true]):
        kind = curves[k].kind_at(mid)
        pieces.append(BoundaryPiece(kind=kind, xy=shapely.get_coordinates(e)))
        lengths[kind] = lengths.get(kind, 0.0) + float(e.length)
    return tuple(pieces), lengths


# --- cross-check ---------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class CrossCheck:
    """Agreement of the two methods on one design.

    `area_difference` = boundary area − grid area; `relative_difference` divides by the larger
    area (0 when both are 0). `disagreeing_cells`: grid cells (of W_F) whose centre the polygons
    classify differently; `max_disagreement_distance`: the farthest such centre from the polygon
    boundary (the methods agree on the boundary to this distance); `cell_size`: the grid's
    resolution. `agrees` applies the acceptance test: relative difference ≤ `area_tolerance` (or,
    for regions too small for the grid, absolute difference ≤ twice the grid's area error
    estimate) and every disagreement within one cell size of the boundary."""

    grid: GridWorkspace
    boundary: BoundaryWorkspace
    area_difference: float
    relative_difference: float
    disagreeing_cells: int
    max_disagreement_distance: float
    cell_size: float
    agrees: bool


def cross_check(design: WorkspaceDesign, grid: GridOptions | None = None, boundary: BoundaryOptions | None = None,
                *, area_tolerance: float = 0.01) -> CrossCheck:
    """Run both methods on `design` and compare areas and boundaries (the grid is the referee)."""
    import shapely

    g = grid_workspace(design, grid or GridOptions(per_joint=False))
    b = boundary_workspace(design, boundary)
    diff = b.area - g.area
    big = max(b.area, g.area)
    rel = abs(diff) / big if big > 0 else 0.0
    xy = g.cell_centres()
    inside = shapely.contains_xy(b.wf, xy[..., 0], xy[..., 1]) if not b.wf.is_empty else np.zeros(g.wf.shape, bool)
    bad = inside != g.wf
    dist = 0.0
    if bad.any():
        pts = shapely.points(xy[bad])
        dist = float(shapely.distance(b.wf.boundary, pts).max()) if not b.wf.is_empty else math.inf
    floor = 2 * g.area_error
    agrees = (rel <= area_tolerance or abs(diff) <= floor) and dist <= g.cell_size
    return CrossCheck(grid=g, boundary=b, area_difference=diff, relative_difference=rel,
                      disagreeing_cells=int(bad.sum()), max_disagreement_distance=dist,
                      cell_size=g.cell_size, agrees=agrees)


# --- optimisation --------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class OptimizeOptions:
    """Options of `optimize_workspace`.

    `design_links`: also choose the link lengths, at the fixed `total_length` (default: the sum of
    the given links), each at least `min_link_fraction` of it. The global search is scipy's
    differential evolution (`popsize`, `maxiter`, `tol`), run `restarts` times from independent
    seeds; every run's best point is then polished by Nelder–Mead (derivative-free, so the ridges
    where the active boundary switches do not stall it) on the accurate evaluator. `search`: the
    evaluator of the global search — "boundary" (exact, the default when there are no physical
    limits) or "grid" (coarse `search_grid`, faster when physical limits make the boundary method
    slow); "auto" picks. `slice_points`: samples per slice of A_WF through the optimum."""

    design_links: bool = False
    total_length: float | None = None
    min_link_fraction: float = 0.05
    popsize: int = 10
    maxiter: int = 50
    tol: float = 1e-4
    restarts: int = 2
    search: str = "auto"
    search_grid: GridOptions = field(default_factory=lambda: GridOptions(
        rings=150, angle_bins=720, samples=48, error_estimate=False, per_joint=False))
    search_boundary: BoundaryOptions = field(default_factory=lambda: BoundaryOptions(
        arc_step=math.radians(1.0), crossing_step=math.radians(0.5)))
    final_boundary: BoundaryOptions = field(default_factory=BoundaryOptions)
    polish: bool = True
    polish_maxfev: int = 400
    slice_points: int = 37

    def __post_init__(self) -> None:
        if self.search not in ("auto", "grid", "boundary"):
            raise WorkspaceError(f"search must be auto, grid or boundary, got {self.search!r}")
        if not 0 < self.min_link_fraction < 1 / 3:
            raise WorkspaceError("min_link_fraction must be in (0, 1/3)")
        if self.restarts < 1 or self.popsize < 2 or self.maxiter < 1 or self.slice_points < 2:
            raise WorkspaceError("restarts >= 1, popsize >= 2, maxiter >= 1 and slice_points >= 2 are needed")


@dataclass(frozen=True, kw_only=True, eq=False)
class OptimizationRun:
    """One global search + polish: its best variables and design, its area by the boundary method
    (`area`; `search_area` by the search evaluator before polishing) and evaluations spent."""

    seed: int
    design: WorkspaceDesign
    x: np.ndarray
    area: float
    search_area: float
    evaluations: int


@dataclass(frozen=True, kw_only=True, eq=False)
class WorkspaceSlice:
    """A_WF along one variable through the optimum: `values` (rad for limits, the links' unit for
    lengths) and `areas`, with the other variables at the optimum."""

    name: str
    values: np.ndarray
    areas: np.ndarray
    optimum: float


@dataclass(frozen=True, kw_only=True, eq=False)
class WorkspaceOptimum:
    """Result of `optimize_workspace`: the best `design` (its artificial limits and links are the
    answer) and its area by the boundary method (`area`) and a fine grid (`grid_area` ±
    `grid_error`); `runs`: every restart, so their agreement can be judged; `slices` of A_WF
    through the optimum; `evaluations` and `elapsed_s` in all."""

    design: WorkspaceDesign
    area: float
    grid_area: float
    grid_error: float
    variables: tuple[str, ...]
    x: np.ndarray
    runs: tuple[OptimizationRun, ...]
    slices: tuple[WorkspaceSlice, ...]
    evaluations: int
    elapsed_s: float

    @property
    def spread(self) -> float:
        """Largest minus smallest polished area over the restarts (0 when they agree)."""
        areas = [r.area for r in self.runs]
        return float(max(areas) - min(areas))


class _Problem:
    """Maps the optimisation variables to designs: the symmetric artificial half-range of each
    failure-prone joint (joints outside F keep A_i = B_i, which only enlarges W_0), then,
    with `design_links`, two coordinates in [0, 1]² of the link simplex."""

    def __init__(self, base: WorkspaceDesign, opts: OptimizeOptions) -> None:
        self.base = base
        self.opts = opts
        B = base.physical_limits
        self.half_b = np.where(np.isfinite(B[:, 0]), np.minimum(-B[:, 0], B[:, 1]), math.pi)
        if (self.half_b < 0).any():
            raise WorkspaceError("symmetric artificial limits need 0 inside every physical range")
        self.joints = list(base.failure_prone)
        self.total = float(opts.total_length if opts.total_length is not None else sum(base.links))
        if not (math.isfinite(self.total) and self.total > 0):
            raise WorkspaceError(f"total length must be positive, got {self.total}")
        self.names = tuple(f"a{j + 1}" for j in self.joints) + (("s1", "s2") if opts.design_links else ())
        self.bounds = [(0.0, float(self.half_b[j])) for j in self.joints]
        if opts.design_links:
            self.bounds += [(0.0, 1.0), (0.0, 1.0)]

    def links(self, x: np.ndarray) -> tuple[float, float, float]:
        if not self.opts.design_links:
            return self.base.links
        s1, s2 = float(x[-2]), float(x[-1])
        f = self.opts.min_link_fraction
        share = np.array([s1, (1 - s1) * s2, (1 - s1) * (1 - s2)])
        return tuple(float(v) for v in self.total * (f + (1 - 3 * f) * share))  # type: ignore[return-value]

    def link_coordinates(self, links: Sequence[float]) -> tuple[float, float]:
        """Inverse of `links` for the simplex part."""
        f = self.opts.min_link_fraction
        share = (np.asarray(links, dtype=float) / self.total - f) / (1 - 3 * f)
        s1 = float(np.clip(share[0], 0, 1))
        s2 = float(np.clip(share[1] / (1 - s1), 0, 1)) if s1 < 1 else 0.5
        return s1, s2

    def design(self, x: np.ndarray) -> WorkspaceDesign:
        half = [None if not np.isfinite(self.base.physical_limits[k, 0]) else float(self.half_b[k]) for k in range(3)]
        for v, j in zip(x[: len(self.joints)], self.joints):
            half[j] = float(np.clip(v, 0.0, self.half_b[j]))
        return self.base.with_links(self.links(x)).with_artificial(half)


def _snap_to_bounds(x: np.ndarray, area: float, bounds: list[tuple[float, float]],
                    evaluate: Callable[[np.ndarray], float], near: float = 0.02) -> tuple[np.ndarray, float]:
    """Optima often sit on the box (a joint held still before a failure, a_i = 0, or left free,
    a_i = b_i), which a search only approaches: move each variable within `near` of its span from
    a bound onto the bound when that does not lose area."""
    x = x.copy()
    for k, (lo, hi) in enumerate(bounds):
        for bound in (lo, hi):
            if abs(x[k] - bound) <= near * (hi - lo) and x[k] != bound:
                trial = x.copy()
                trial[k] = bound
                value = evaluate(trial)
                if value >= area:
                    x, area = trial, value
    return x, area


def _search_method(base: WorkspaceDesign, opts: OptimizeOptions) -> str:
    if opts.search != "auto":
        return opts.search
    return "grid" if np.isfinite(base.physical_limits[:, 0]).any() else "boundary"


def optimize_workspace(base: WorkspaceDesign, options: OptimizeOptions | None = None, *,
                       rng: np.random.Generator | None = None) -> WorkspaceOptimum:
    """Maximise A_WF over symmetric artificial limits A_i = [−a_i, a_i] ⊆ B_i of the failure-prone
    joints (and the link lengths, with `design_links`), for the arm, physical limits and F of `base`
    (its artificial limits are ignored).

    Global search: differential evolution, `restarts` times from seeds drawn from `rng`; each
    run's best point is polished with Nelder–Mead on the boundary method, then variables close to
    a bound are tried on it (optima often have a joint held still or left free). The best point
    is reported with its area by the boundary method and by a fine grid, and slices of A_WF
    through it (every variable over its whole range, the others held)."""
    from scipy.optimize import differential_evolution, minimize

    opts = options or OptimizeOptions()
    rng = rng if rng is not None else np.random.default_rng(0)
    prob = _Problem(base, opts)
    t0 = time.perf_counter()
    method = _search_method(base, opts)
    count = {"n": 0}

    def search_area(x: np.ndarray) -> float:
        count["n"] += 1
        d = prob.design(x)
        if method == "grid":
            return grid_workspace(d, opts.search_grid).area
        return boundary_area(d, opts.search_boundary)

    def fine_area(x: np.ndarray) -> float:
        count["n"] += 1
        return boundary_area(prob.design(x), opts.final_boundary)

    runs = []
    for _ in range(opts.restarts):
        seed = int(rng.integers(2**31 - 1))
        n0 = count["n"]
        res = differential_evolution(lambda x: -search_area(x), prob.bounds, popsize=opts.popsize,
                                     maxiter=opts.maxiter, tol=opts.tol, seed=seed, polish=False,
                                     init="sobol", updating="immediate")
        x = np.asarray(res.x, dtype=float)
        best = fine_area(x)
        if opts.polish:
            span = np.array([hi - lo for lo, hi in prob.bounds])
            simplex = np.vstack([x] + [np.clip(x + 0.05 * span * np.eye(len(x))[k], *np.array(prob.bounds).T)
                                       for k in range(len(x))])
            pol = minimize(lambda v: -fine_area(v), x, method="Nelder-Mead", bounds=prob.bounds,
                           options={"maxfev": opts.polish_maxfev, "xatol": 1e-4, "fatol": 1e-7,
                                    "initial_simplex": simplex})
            if -pol.fun > best:
                x, best = np.asarray(pol.x, dtype=float), float(-pol.fun)
        x, best = _snap_to_bounds(x, best, prob.bounds, fine_area)
        log.info("workspace optimisation run seed %d: area %.6g at %s", seed, best, np.round(x, 5))
        runs.append(OptimizationRun(seed=seed, design=prob.design(x), x=x, area=best, search_area=-float(res.fun),
                                    evaluations=count["n"] - n0))
    top = max(runs, key=lambda r: r.area)
    design = prob.design(top.x)
    area = boundary_area(design, opts.final_boundary)
    g = grid_workspace(design, GridOptions(per_joint=False))
    slices = []
    for k, name in enumerate(prob.names):
        lo, hi = prob.bounds[k]
        vals = np.linspace(lo, hi, opts.slice_points)
        areas = []
        for v in vals:
            x = top.x.copy()
            x[k] = v
            areas.append(search_area(x))
        slices.append(WorkspaceSlice(name=name, values=vals, areas=np.array(areas), optimum=float(top.x[k])))
    return WorkspaceOptimum(design=design, area=area, grid_area=g.area, grid_error=g.area_error,
                            variables=prob.names, x=top.x, runs=tuple(runs), slices=tuple(slices),
                            evaluations=count["n"], elapsed_s=time.perf_counter() - t0)
