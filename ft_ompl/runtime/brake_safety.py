"""Can a moving arm brake after a lock? A check of a timed nominal path (docs/design.md §19).

A certificate is about paths: wherever the arm is when joint j locks, a recovery exists from
there. A moving arm cannot stop where it is. Model: at the lock joint j stops at once; every
other joint k decelerates at its acceleration limit a_k and travels q̇_k²/(2 a_k) in the
direction it was moving. So the braking motion stays in the box between q(t) and its stop
(q_j held), and from the rest state the arm can go straight back to q(t) (the box is convex)
and follow the certificate's recovery.

`brake_check` tests, at every sample of a trajectory and for every failure-prone joint, a
sufficient condition for that box to be collision free and within the limits: the stop is
within the limits and, for every clearance group, the clearances at q(t) and at the stop
together exceed the group's displacement bound across the box (the two-end rule of
`ft_ompl.checking.continuum`: every point p of the box has |p − q| + |stop − p| = |stop − q|
joint by joint, and the bound is linear in those, with levers valid over the box). Where the
test fails the box may still be free; where it holds, every configuration of the box is free.
The check is about the samples of the trajectory (its dt); between them the speeds change by at
most one step of acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ft_ompl.plans.validator import make_validator
from ft_ompl.runtime.trajectory import DEFAULT_DT, Trajectory, parametrize_free, plan_trajectory, scenario_limits
from ft_ompl.scenario.definition import Scenario

__all__ = ["BrakeCheck", "braking_reach", "brake_check", "speed_caps", "brake_safe_trajectory",
           "time_optimal_trajectory"]


@dataclass(frozen=True, kw_only=True, eq=False)
class BrakeCheck:
    """`safe[k, i]`: the braking box at sample k with joint `joints[i]` locked passed the test."""

    times: np.ndarray
    joints: tuple[int, ...]
    safe: np.ndarray

    @property
    def brake_safe(self) -> bool:
        return bool(self.safe.all())

    def unsafe_intervals(self) -> list[tuple[int, float, float]]:
        """(joint, first time, last time) of each run of samples that failed the test (s)."""
        out = []
        for i, joint in enumerate(self.joints):
            bad = ~self.safe[:, i]
            edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
            out += [(joint, float(self.times[a]), float(self.times[b - 1])) for a, b in zip(edges[::2], edges[1::2])]
        return sorted(out, key=lambda x: (x[1], x[0]))

    def share_unsafe(self) -> float:
        """The share of (sample, joint) pairs that failed the test."""
        return float((~self.safe).mean()) if self.safe.size else 0.0

    @staticmethod
    def describe_json(data: dict | None) -> str:
        """`describe` of a stored check (a plan file's `trajectory.brake_check`)."""
        if data is None:
            return "not checked"
        if data["brake_safe"]:
            return f"brake-safe at every sample (every failure-prone lock: {data['samples']} samples)"
        runs = data.get("unsafe", [])
        shown = "; ".join(f"joint {r['joint']} locked at t = {r['from_s']:.2f}-{r['to_s']:.2f} s" for r in runs[:4])
        more = f" and {len(runs) - 4} more" if len(runs) > 4 else ""
        return (f"not brake-safe: {100 * data['share_unsafe']:.1f}% of moving locks fail the braking-box test "
                f"({shown}{more})")

    def to_json(self) -> dict:
        return {"brake_safe": self.brake_safe, "samples": len(self.times), "share_unsafe": self.share_unsafe(),
                "unsafe": [{"joint": j + 1, "from_s": a, "to_s": b} for j, a, b in self.unsafe_intervals()]}


class _BrakingBoxes:
    """The box test of one scenario: its conservative validator (clearance groups and their
    displacement bounds) and limits, built once for every box a timing tests."""

    def __init__(self, scenario: Scenario) -> None:
        validator = make_validator(scenario, conservative=True)
        self.validator, self.links = validator, validator.links
        self.lo, self.hi = scenario.robot.limits[:, 0], scenario.robot.limits[:, 1]

    def at(self, q: np.ndarray) -> np.ndarray:
        """(M, G + n·L) the data rows (clearances and levers) at configurations (M, n): one end of
        every box around them, whatever its size."""
        return self.validator.group_clearance(np.ascontiguousarray(np.atleast_2d(q), dtype=float))

    def passes(self, q: np.ndarray, around: np.ndarray, reach: np.ndarray) -> np.ndarray:
        """(M,) bool: the boxes between q (M, n) (`at(q)` given as `around`) and q + reach (the
        braking stops) lie within the limits and every configuration in them is free: by the
        clearance at q alone where that covers the bound, else by the two-end rule (module
        docstring), which needs the clearances at the stops."""
        links = self.links
        stop = q + reach
        spread = np.abs(reach)
        clear_q = links.clearance(around)
        ok = ((stop >= self.lo) & (stop <= self.hi)).all(axis=-1) & (clear_q > 0).all(axis=-1)
        alone = ok & (clear_q > links.bound_spread(spread, links.levers_at(around))).all(axis=-1)
        rest = np.flatnonzero(ok & ~alone)
        if rest.size:
            data = self.at(stop[rest])
            ok[rest] = (links.clearance(data) > 0).all(axis=-1) & self.validator.covered(q[rest], stop[rest],
                                                                                          around[rest], data)
        ok[alone] = True
        return ok


def braking_reach(trajectory: Trajectory, joint: int | None) -> np.ndarray:
    """(K, n) rad: from each sample, where braking stops relative to it (signed, along the
    velocity), with `joint` locked (None: no joint locked, the box that holds every lock's)."""
    half = trajectory.qd ** 2 / (2.0 * np.asarray(trajectory.limits.acceleration, dtype=float))
    if joint is not None:
        half[:, joint] = 0.0
    return np.sign(trajectory.qd) * half


def _check(boxes: _BrakingBoxes, trajectory: Trajectory, joints: tuple[int, ...], around) -> BrakeCheck:
    q = trajectory.q
    # A sample whose box with no joint locked passes passes for every lock (their boxes lie in it).
    every = boxes.passes(q, around, braking_reach(trajectory, None))
    safe = np.repeat(every[:, None], len(joints), axis=1)
    rest = np.flatnonzero(~every)
    if rest.size:
        for i, joint in enumerate(joints):
            safe[rest, i] = boxes.passes(q[rest], around[rest], braking_reach(trajectory, joint)[rest])
    return BrakeCheck(times=np.asarray(trajectory.t, dtype=float), joints=joints, safe=safe)


def brake_check(scenario: Scenario, trajectory: Trajectory, joints=None) -> BrakeCheck:
    """The braking-box test (module docstring) at every sample of `trajectory`, for each of
    `joints` (0-based; default the scenario's failure-prone joints)."""
    boxes = _BrakingBoxes(scenario)
    joints = tuple(scenario.robot.failure_prone if joints is None else joints)
    return _check(boxes, trajectory, joints, boxes.at(trajectory.q))


def speed_caps(scenario: Scenario, q: np.ndarray, dq: np.ndarray, *, steps: int = 16,
               boxes: _BrakingBoxes | None = None) -> np.ndarray:
    """(M, n) velocity caps (rad/s) at configurations q (M, n) moving along tangents dq (M, n):
    with u the unit tangent, the largest path speed v (to 1/2^steps of the largest the joint
    limits allow) such that the braking box of the velocities v·u passes the test with no joint
    locked (a box that holds every failure-prone lock's box), as v·|u_k| per joint; 0 where even
    rest fails."""
    boxes = boxes or _BrakingBoxes(scenario)
    limits = scenario_limits(scenario)
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
    dq = np.atleast_2d(np.asarray(dq, dtype=float))
    u = np.abs(dq) / np.maximum(np.linalg.norm(dq, axis=1, keepdims=True), 1e-300)
    direction = np.sign(dq)
    around = boxes.at(q)
    vel, acc = np.asarray(limits.velocity), np.asarray(limits.acceleration)
    with np.errstate(divide="ignore"):
        top = np.min(np.where(u > 0, vel / u, np.inf), axis=1)  # the path speed the joint limits allow
    top = np.where(np.isfinite(top), top, 0.0)

    def passes(speed: np.ndarray) -> np.ndarray:
        return boxes.passes(q, around, direction * (speed[:, None] * u) ** 2 / (2.0 * acc))

    low = np.where(passes(top), top, 0.0)  # full speed where it passes, else bisect from rest
    high = top.copy()
    for _ in range(steps):
        mid = 0.5 * (low + high)
        passed = passes(mid)
        low, high = np.where(passed, mid, low), np.where(passed, high, mid)
    return low[:, None] * u


def brake_safe_trajectory(result, *, dt: float | None = None) -> tuple[Trajectory, BrakeCheck, float]:
    """The nominal path of a plan timed under the velocity and acceleration limits and, along
    the path, the braking caps of `speed_caps`; then slowed uniformly (a factor found by
    bisection) until every sample passes `brake_check`. Returns (trajectory, its check, the
    uniform factor applied, 1.0 when none was needed). If a sample fails even at rest speed
    (its clearance is not positive) the check says so and the trajectory is the capped one."""
    sc = result.scenario
    res = float(sc.planner.collision_resolution)
    boxes = _BrakingBoxes(sc)
    joints = tuple(sc.robot.failure_prone)
    floor = 1e-3 * np.asarray(scenario_limits(sc).velocity)  # 0 would stall TOPP-RA; the final check decides

    def cap(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return np.maximum(speed_caps(sc, q, dq, boxes=boxes), floor)

    free = make_validator(sc, conservative=False).check_polyline
    traj = parametrize_free(result.path, scenario_limits(sc), free, dt=dt or DEFAULT_DT, blend=0.5 * res,
                            speed_cap=cap)
    around = boxes.at(traj.q)  # a uniform slow-down keeps the samples' configurations
    check = _check(boxes, traj, joints, around)
    if check.brake_safe:
        return replace(traj, timing="brake_safe", brake=check.to_json()), check, 1.0
    low, high = 0.0, 1.0  # the largest uniform speed factor that passes, by bisection
    best = None
    for _ in range(14):
        mid = 0.5 * (low + high)
        slowed = replace(traj, t=traj.t / mid, qd=traj.qd * mid, qdd=traj.qdd * mid * mid)
        c = _check(boxes, slowed, joints, around)
        if c.brake_safe:
            low, best = mid, (slowed, c)
        else:
            high = mid
    if best is None:  # some sample fails even at rest speed: no brake-safe timing of this path
        return replace(traj, timing="brake_safe", brake=check.to_json()), check, 1.0
    return replace(best[0], timing="brake_safe", brake=best[1].to_json()), best[1], low


def time_optimal_trajectory(result) -> tuple[Trajectory, BrakeCheck]:
    """The time-optimal nominal trajectory (`plan_trajectory`) with its braking-box check."""
    traj = plan_trajectory(result)
    check = brake_check(result.scenario, traj)
    return replace(traj, timing="time_optimal", brake=check.to_json()), check
