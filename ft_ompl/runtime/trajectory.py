"""Time-parametrised trajectories of checked joint paths under per-joint velocity and
acceleration limits.

A plan's paths are polylines in joint space, collision checked at their samples (consecutive
samples at most the collision resolution apart in every joint). A spline *through* the samples
can cut corners between them; here the geometry is fixed first and only its timing is computed:

1. **Geometry** (`BlendedPath`): the polyline with every interior corner replaced by a
   quadratic Bézier blend whose control points are the corner and the two points at distance
   b ≤ `blend` (Euclidean, along the two segments; at most half of either segment). A Bézier
   curve lies in the convex hull of its control points, all within b of the corner in every
   joint, so **every point of the path is within `blend` (max-norm) of the polyline**; with
   `blend` ≤ the collision resolution the trajectory stays inside the checked resolution.
   The path is C¹ (the blend's tangents match the segments at its ends), parametrised by s
   (arc length on the lines, 2b per blend). A joint that is constant along the polyline has
   exactly zero coefficients: it stays bit-for-bit constant with zero velocity.
2. **Timing**: TOPP-RA (`toppra`, Pham & Pham, "A new approach to time-optimal path
   parameterization based on reachability analysis", IEEE T-RO 2018) computes the time-optimal
   s(t) under the joint velocity and acceleration limits, rest to rest, on grid points at every
   piece boundary. It parametrises the given path: q(t) = path(s(t))
   exactly. Limits are enforced at the grid points; the samples are then checked densely and,
   if a sample exceeds a limit (inside a blend, between grid points), the whole trajectory is
   slowed uniformly (time × k: velocity / k, acceleration / k²) so every sample satisfies them.

Why toppra and not ruckig (measured on the bundled plans, see the commit "trajectory: ..."):
ruckig's open-source version has no intermediate waypoints (they need its cloud/pro API), so
following the polyline with it means rest-to-rest segments, stopping at every 1° sample, and a
path-following trajectory several times longer; TOPP-RA parametrises the whole path at once.

Braking (`braking`): from a measured velocity every free joint decelerates at its own limit
until it stops (the least excursion each joint can have); the motion is monotone in every
joint and is collision checked through its samples like any path.

Units: radians, seconds; limits rad/s and rad/s² (degrees only in files and on the CLI).
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import replace

import numpy as np

from ft_ompl.plans.trajectory import Trajectory  # re-exported: the plan's record of a timing
from ft_ompl.robot.motion_limits import MotionLimits, motion_limits, scenario_limits  # re-exported: limits live there
from ft_ompl.runtime.polyline_simplify import simplify  # re-exported

__all__ = ["MotionLimits", "Trajectory", "BlendedPath", "motion_limits", "scenario_limits", "parametrize", "braking",
           "plan_trajectory", "path_tolerances", "simplify", "DEFAULT_DT", "parametrize_free", "braking_positions"]

log = logging.getLogger(__name__)
# toppra warns (and we fall back, see `parametrize`) when a piece is badly conditioned; keep it quiet.
logging.getLogger("toppra").setLevel(logging.ERROR)

DEFAULT_DT = 0.01  # s between trajectory samples


# --- geometry ------------------------------------------------------------------------------------


class BlendedPath:
    """The polyline `points` (M, n) with quadratic-Bézier corner blends of at most `blend`
    (rad, max-norm deviation), as a toppra geometric path over s in [0, length]. Each piece is
    q(w) = c0 + c1 w + c2 w², w = s − s_start (see the module docstring)."""

    def __init__(self, points: np.ndarray, blend: float) -> None:
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        keep = np.concatenate([[True], np.abs(np.diff(pts, axis=0)).max(axis=1) > 0.0])
        pts = pts[keep]
        self.points = pts
        self.blend = float(blend)
        n = pts.shape[1]
        if len(pts) < 2:
            self._breaks = np.array([0.0, 0.0])
            self._coef = np.zeros((1, 3, n))
            self._coef[0, 0] = pts[0]
            self._blend_pieces = np.zeros(0, dtype=int)
            return
        seg = np.diff(pts, axis=0)
        length = np.linalg.norm(seg, axis=1)
        d = seg / length[:, None]
        d[seg == 0.0] = 0.0  # joints that do not move keep exactly zero coefficients
        b = np.zeros(len(pts))
        b[1:-1] = np.minimum(self.blend, 0.5 * np.minimum(length[:-1], length[1:]))
        # Pieces in order: line k (segment k minus the blends at its ends), then the blend at
        # vertex k + 1; zero-length lines and blends are left out.
        line_len = length - b[:-1] - b[1:]
        m = len(seg)
        coef = np.zeros((2 * m - 1, 3, n))
        coef[0::2, 0] = pts[:-1] + b[:-1, None] * d
        coef[0::2, 1] = d
        bk = b[1:-1]
        coef[1::2, 0] = pts[1:-1] - bk[:, None] * d[:-1]
        coef[1::2, 1] = d[:-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            coef[1::2, 2] = np.where(bk[:, None] > 0, (d[1:] - d[:-1]) / (4.0 * bk[:, None]), 0.0)
        span = np.zeros(2 * m - 1)
        span[0::2] = line_len
        span[1::2] = 2.0 * bk
        keep_piece = span > 1e-12  # (a line between two blends that meet has length 0 up to rounding)
        kinds = np.zeros(2 * m - 1, dtype=bool)
        kinds[1::2] = True
        self._coef = coef[keep_piece]
        self._breaks = np.concatenate([[0.0], np.cumsum(span[keep_piece])])
        self._blend_pieces = np.nonzero(kinds[keep_piece])[0]

    # toppra's AbstractGeometricPath interface (duck-typed: toppra is imported lazily)
    @property
    def dof(self) -> int:
        return self.points.shape[1]

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self._breaks[-1]])

    @property
    def waypoints(self):
        return None

    @property
    def length(self) -> float:
        return float(self._breaks[-1])

    def __call__(self, s, order: int = 0) -> np.ndarray:
        scalar = np.ndim(s) == 0
        s = np.atleast_1d(np.asarray(s, dtype=float))
        k = np.clip(np.searchsorted(self._breaks, s, side="right") - 1, 0, len(self._coef) - 1)
        w = np.clip(s - self._breaks[k], 0.0, None)[:, None]
        c = self._coef[k]
        if order == 0:
            out = c[:, 0] + w * c[:, 1] + w * w * c[:, 2]
        elif order == 1:
            out = c[:, 1] + 2.0 * w * c[:, 2]
        elif order == 2:
            out = 2.0 * c[:, 2]
        else:
            out = np.zeros((len(s), self.dof))
        return out[0] if scalar else out

    def eval(self, s):
        return self(s, 0)

    def evald(self, s):
        return self(s, 1)

    def evaldd(self, s):
        return self(s, 2)

    def gridpoints(self) -> np.ndarray:
        """The piece boundaries, intervals split to at most length / 16 (so a path of few pieces
        still has room to speed up and slow down): where TOPP-RA enforces the limits; in
        between, the samples are checked after the solve."""
        h = self.length / 16.0
        b = self._breaks
        parts = np.maximum(1, np.ceil(np.diff(b) / h - 1e-9).astype(int))
        if (parts == 1).all():
            return b
        fine = [b[k] + (b[k + 1] - b[k]) * np.arange(parts[k]) / parts[k] for k in range(len(parts))]
        return np.concatenate(fine + [b[-1:]])


# --- trajectories ------------------------------------------------------------------------------------


def _still(q: np.ndarray, limits: MotionLimits) -> Trajectory:
    q = np.atleast_2d(q)[:1]
    z = np.zeros_like(q)
    return Trajectory(t=np.zeros(1), q=q.copy(), qd=z, qdd=z.copy(), limits=limits)


SHARP_CORNER_DEG = 45.0  # corners turning more than this are stopped at, not blended


def parametrize(points: np.ndarray, limits: MotionLimits, *, blend: float, dt: float = DEFAULT_DT,
                simplify_tolerance: float = 0.0, speed_cap=None) -> Trajectory:
    """The time-optimal rest-to-rest trajectory along the polyline `points` (M, n), simplified
    first (`simplify`, within `simplify_tolerance`: fewer corners to blend and to time), with
    corner blends of at most `blend` rad, sampled every `dt` s (and at the end). Every sample is
    within `simplify_tolerance + blend` of the polyline (max-norm) and within the limits.

    The arm stops exactly at corners sharper than `SHARP_CORNER_DEG` (a reversal, e.g. after
    braking, cannot be blended well: TOPP-RA is badly conditioned where the path speed vanishes)
    and the pieces between are timed one by one; a piece TOPP-RA cannot time is split at its
    middle vertex, down to single segments, which are timed in closed form.

    `speed_cap(q, dq)` (configurations and path tangents (M, n) -> velocity limits (M, n), rad/s)
    lowers the velocity limits along the path where it is evaluated: at TOPP-RA's grid points
    (linear in between), at a segment's samples for the closed form (their smallest). Used for
    brake-safe timing (`ft_ompl.runtime.brake_safety`)."""
    pts = simplify(points, simplify_tolerance)
    keep = np.concatenate([[True], np.abs(np.diff(pts, axis=0)).max(axis=1) > 0.0])
    pts = pts[keep]
    if len(pts) < 2:
        return _still(pts, limits)
    d = np.diff(pts, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    sharp = np.nonzero((d[:-1] * d[1:]).sum(axis=1) < math.cos(math.radians(SHARP_CORNER_DEG)))[0] + 1
    cuts = [0, *sharp.tolist(), len(pts) - 1]
    out: Trajectory | None = None
    for a, b in zip(cuts[:-1], cuts[1:]):
        piece = _piece(pts[a : b + 1], limits, blend, dt, speed_cap)
        out = piece if out is None else out.then(piece)
    fixed = (pts == pts[0]).all(axis=0)  # joints that never move: exact
    out.q[:, fixed] = pts[0, fixed]
    return Trajectory(t=out.t, q=out.q, qd=out.qd, qdd=out.qdd, limits=limits, blend=float(blend + simplify_tolerance))


# Blend and simplification scales tried in turn by `parametrize_free`, before stopping at every vertex.
BLEND_SCALES = (1.0, 0.25, 1.0 / 16.0)


def parametrize_free(points: np.ndarray, limits: MotionLimits, free, *, blend: float, dt: float = DEFAULT_DT,
                     simplify_tolerance: float = 0.0, speed_cap=None) -> Trajectory:
    """`parametrize`, for a polyline checked free: its corner blends and simplification leave
    the polyline (by up to `blend + simplify_tolerance`) into space nobody checked, so the
    trajectory's samples are checked with `free(q (K, n)) -> bool` and, where they fail, timed
    again with both scaled down (`BLEND_SCALES`), and last with a stop at every vertex of the
    polyline, which follows it exactly."""
    for scale in BLEND_SCALES:
        traj = parametrize(points, limits, blend=scale * blend, dt=dt, simplify_tolerance=scale * simplify_tolerance,
                           speed_cap=speed_cap)
        if free(traj.q):
            return traj
    pts = simplify(points, 0.0)  # drops only vertices on a straight line
    out = _still(pts[:1], limits)
    for a, b in zip(pts[:-1], pts[1:]):
        if (a != b).any():
            out = out.then(_piece(np.stack([a, b]), limits, 0.0, dt, speed_cap))
    fixed = (pts == pts[0]).all(axis=0)
    out.q[:, fixed] = pts[0, fixed]
    return Trajectory(t=out.t, q=out.q, qd=out.qd, qdd=out.qdd, limits=limits, blend=0.0)


def _piece(pts: np.ndarray, limits: MotionLimits, blend: float, dt: float, speed_cap=None) -> Trajectory:
    """One rest-to-rest piece: TOPP-RA on the blended polyline, else split (see `parametrize`)."""
    if len(pts) == 2:
        if speed_cap is not None:  # the segment's slowest point caps the whole segment
            along = pts[0] + np.linspace(0.0, 1.0, 9)[:, None] * (pts[1] - pts[0])
            caps = speed_cap(along, np.broadcast_to(pts[1] - pts[0], along.shape))
            limits = replace(limits, velocity=np.minimum(np.asarray(limits.velocity), caps.min(axis=0)))
        return _line(pts[0], pts[1], limits, dt)
    try:
        return _toppra(pts, limits, blend, dt, speed_cap)
    except RuntimeError:
        m = len(pts) // 2
        log.debug("TOPP-RA could not time a piece of %d vertices: split at vertex %d", len(pts), m)
        return _piece(pts[: m + 1], limits, blend, dt, speed_cap).then(_piece(pts[m:], limits, blend, dt, speed_cap))


def _line(a: np.ndarray, b: np.ndarray, limits: MotionLimits, dt: float) -> Trajectory:
    """Time-optimal rest-to-rest motion along the segment a -> b (trapezoidal or triangular
    speed profile along it, every joint in proportion)."""
    delta = b - a
    length = float(np.linalg.norm(delta))
    if length == 0.0:
        return _still(a, limits)
    u = np.abs(delta) / length
    with np.errstate(divide="ignore"):
        vs = float(np.min(np.where(u > 0, limits.velocity / u, np.inf)))
        acc = float(np.min(np.where(u > 0, limits.acceleration / u, np.inf)))
    t_acc = vs / acc
    if acc * t_acc * t_acc >= length:  # triangle: never reaches the top speed
        t_acc = math.sqrt(length / acc)
        vs = acc * t_acc
    cruise = (length - acc * t_acc * t_acc) / vs
    total = 2 * t_acc + cruise
    count = max(2, int(math.ceil(total / dt - 1e-9)) + 1)
    t = np.linspace(0.0, total, count)
    s = np.where(t < t_acc, 0.5 * acc * t * t,
                 np.where(t <= t_acc + cruise, 0.5 * acc * t_acc * t_acc + vs * (t - t_acc),
                          length - 0.5 * acc * (total - t) ** 2))
    sd = np.where(t < t_acc, acc * t, np.where(t <= t_acc + cruise, vs, acc * (total - t)))
    sdd = np.where(t < t_acc, acc, np.where(t <= t_acc + cruise, 0.0, -acc))
    e = delta / length
    q = a + np.clip(s, 0.0, length)[:, None] * e
    q[-1] = b
    qd = sd[:, None] * e
    qd[0] = qd[-1] = 0.0
    return Trajectory(t=t, q=q, qd=qd, qdd=sdd[:, None] * e, limits=limits)


@functools.lru_cache(maxsize=32)
def _toppra_constraints(velocity: bytes, acceleration: bytes) -> tuple:
    """toppra's joint velocity and acceleration constraints for limits given as float64 bytes.
    They depend on the limits only (the path and grid come in `compute_constraint_params`), and
    building them costs more than a short solve (toppra formats the limits into a string)."""
    import toppra.constraint as tc

    v, a = np.frombuffer(velocity), np.frombuffer(acceleration)
    return (tc.JointVelocityConstraint(np.column_stack([-v, v])),
            tc.JointAccelerationConstraint(np.column_stack([-a, a]),
                                           discretization_scheme=tc.DiscretizationType.Interpolation))


@functools.cache
def _seidel_toppra() -> type:
    """toppra.algorithm.TOPPRA with its seidel solver wrapper built directly: TOPPRA's own
    constructor probes the installed solvers (importlib look-ups) on every call, about as
    long as the solve of a short path; the wrapper it then builds for "seidel" is this one."""
    import toppra.algorithm as ta
    from toppra.algorithm.algorithm import ParameterizationAlgorithm
    from toppra.solverwrapper.cy_seidel_solverwrapper import seidelWrapper

    class SeidelTOPPRA(ta.TOPPRA):
        def __init__(self, constraint_list, path, gridpoints) -> None:  # noqa: D107
            ParameterizationAlgorithm.__init__(self, constraint_list, path, gridpoints=gridpoints)
            self.solver_wrapper = seidelWrapper(self.constraints, self.path, self.gridpoints, solve_lp1d=True)

    return SeidelTOPPRA


def _toppra(pts: np.ndarray, limits: MotionLimits, blend: float, dt: float, speed_cap=None) -> Trajectory:
    """TOPP-RA (seidel solver) on the blended polyline; RuntimeError if it fails."""
    path = BlendedPath(pts, blend)
    if path.length <= 0.0:
        return _still(path.points, limits)
    constraints = list(_toppra_constraints(np.ascontiguousarray(limits.velocity, dtype=float).tobytes(),
                                           np.ascontiguousarray(limits.acceleration, dtype=float).tobytes()))
    grid = path.gridpoints()
    if speed_cap is not None:
        import toppra.constraint as tc

        caps = np.minimum(np.asarray(speed_cap(path(grid, 0), path(grid, 1)), dtype=float),
                          np.asarray(limits.velocity, dtype=float))

        def vlim(s_value):
            c = np.array([np.interp(s_value, grid, caps[:, k]) for k in range(caps.shape[1])])
            return np.column_stack([-c, c])

        constraints[0] = tc.JointVelocityConstraintVarying(vlim)
    instance = _seidel_toppra()(constraints, path, grid)
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    if sd is None or not np.isfinite(sd).all() or not (sd > 0).any():
        raise RuntimeError("TOPP-RA found no parametrisation")
    # s(t) with constant path acceleration between grid points (what TOPP-RA's solution means),
    # evaluated here in numpy (toppra's own parametrizer object costs more than the solve).
    sd = np.maximum(sd, 0.0)
    ds = np.diff(grid)
    sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
    dt_i = 2.0 * ds / np.maximum(sd[:-1] + sd[1:], 1e-300)
    t_grid = np.concatenate([[0.0], np.cumsum(dt_i)])
    duration = float(t_grid[-1])

    def evaluate(ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        i = np.clip(np.searchsorted(t_grid, ts, side="right") - 1, 0, len(ds) - 1)
        tau = np.clip(ts - t_grid[i], 0.0, dt_i[i])
        s_t = np.minimum(grid[i] + sd[i] * tau + 0.5 * sdd[i] * tau * tau, grid[i + 1])
        sd_t = np.maximum(sd[i] + sdd[i] * tau, 0.0)[:, None]
        dq = path(s_t, 1)
        return path(s_t, 0), dq * sd_t, path(s_t, 2) * sd_t**2 + dq * sdd[i][:, None]

    count = max(2, int(math.ceil(duration / dt - 1e-9)) + 1)
    ts = np.linspace(0.0, duration, count)
    # Check densely (between grid points too) before choosing the uniform slow-down.
    _, dqd, dqdd = evaluate(np.linspace(0.0, duration, 4 * count))
    k = _slowdown(dqd, dqdd, limits)
    q, qd, qdd = evaluate(ts)
    qd, qdd = qd / k, qdd / (k * k)
    k2 = _slowdown(qd, qdd, limits)  # the samples themselves, after the first slow-down
    qd, qdd = qd / k2, qdd / (k2 * k2)
    k *= k2
    q[0], q[-1] = path.points[0], path.points[-1]
    qd[0] = qd[-1] = 0.0
    fixed = (path.points == path.points[0]).all(axis=0)  # joints that never move: exact
    q[:, fixed] = path.points[0, fixed]
    qd[:, fixed] = 0.0
    qdd[:, fixed] = 0.0
    return Trajectory(t=ts * k, q=q, qd=qd, qdd=qdd, limits=limits, blend=float(blend))


def _slowdown(qd: np.ndarray, qdd: np.ndarray, limits: MotionLimits) -> float:
    """The time factor k >= 1 that brings every sample within the limits (velocity / k,
    acceleration / k²), with a hair of margin."""
    rv = float((np.abs(qd) / limits.velocity).max(initial=0.0))
    ra = float((np.abs(qdd) / limits.acceleration).max(initial=0.0))
    k = max(1.0, rv, math.sqrt(ra))
    return k * (1.0 + 1e-9) if k > 1.0 else 1.0


def braking_positions(q0: np.ndarray, v0: np.ndarray, limits: MotionLimits, tau: np.ndarray) -> np.ndarray:
    """(K, n) rad: the braking motion from (q0, v0) at times tau (K,) s: every joint at constant
    deceleration a_k until it stops at |v0_k| / a_k, then still (a joint with v0_k = 0 stays
    exactly where it is)."""
    q0, v0 = np.asarray(q0, dtype=float), np.asarray(v0, dtype=float)
    acc = np.asarray(limits.acceleration, dtype=float)
    s = np.minimum(np.asarray(tau, dtype=float)[:, None], np.abs(v0) / acc)
    q = q0 + v0 * s - 0.5 * np.sign(v0) * acc * s * s
    q[:, v0 == 0.0] = q0[v0 == 0.0]
    return q


def braking(q0: np.ndarray, v0: np.ndarray, limits: MotionLimits, *, dt: float = DEFAULT_DT) -> Trajectory:
    """Brake from (q0, v0) to rest, every joint at its own acceleration limit (constant
    deceleration until it stops at T_j = |v0_j| / a_j): each joint goes the least distance it
    can, v0_j² / (2 a_j), and the motion is monotone in every joint (inside the box between q0
    and the stop), so its samples, at most `dt` apart, check it like any path. A joint with
    zero velocity stays exactly where it is."""
    q0 = np.asarray(q0, dtype=float)
    v0 = np.asarray(v0, dtype=float)
    t_stop = np.abs(v0) / limits.acceleration
    stop = float(t_stop.max(initial=0.0))
    if stop <= 0.0:
        return _still(q0, limits)
    count = max(2, int(math.ceil(stop / dt - 1e-9)) + 1)
    t = np.linspace(0.0, stop, count)[:, None]
    tau = np.minimum(t, t_stop)
    dec = np.sign(v0) * limits.acceleration
    q = braking_positions(q0, v0, limits, t[:, 0])
    qd = np.where(t < t_stop, v0 - dec * tau, 0.0)
    qdd = np.where(t < t_stop, -dec, 0.0)
    still = v0 == 0.0
    qd[:, still] = 0.0
    qdd[:, still] = 0.0
    qd[-1] = 0.0
    return Trajectory(t=t[:, 0], q=q, qd=qd, qdd=qdd, limits=limits)


def plan_trajectory(result, *, dt: float = DEFAULT_DT) -> Trajectory | None:
    """The nominal trajectory of a plan result (its path, blends of half the collision
    resolution, the scenario's limits), or None for a plan without a path."""
    if result.path is None:
        return None
    from ft_ompl.plans.validator import make_validator

    res = float(result.scenario.planner.collision_resolution)
    validator = make_validator(result.scenario, conservative=False)
    # No simplification here: a smooth nominal path is cheap to time once, and staying as close
    # to it as possible keeps a lock measured along the trajectory on the certificate.
    return parametrize_free(result.path, scenario_limits(result.scenario), validator.check_polyline, dt=dt,
                            blend=0.5 * res)


def path_tolerances(resolution: float) -> dict:
    """How far a trajectory may leave a path checked at `resolution`: Douglas–Peucker within a
    quarter of it, corner blends within half (three quarters in all)."""
    return {"blend": 0.5 * resolution, "simplify_tolerance": 0.25 * resolution}
