"""A time-parametrised trajectory, as a plan carries it (`PlanResult.trajectory`) and plan files
store it: times, positions, velocities and accelerations at samples, and the limits and timing
it was made under. `ft_ompl.runtime.trajectory` makes them from checked joint paths.

Units: seconds, radians, rad/s, rad/s² (degrees only in files).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ft_ompl.robot.motion_limits import MotionLimits

__all__ = ["Trajectory", "TIMINGS"]


@dataclass(frozen=True, kw_only=True, eq=False)
class Trajectory:
    """A sampled trajectory: times t (K,) s from 0, positions q (K, n) rad, velocities qd
    (K, n) rad/s, accelerations qdd (K, n) rad/s², and the limits it was made under."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    limits: MotionLimits
    blend: float = 0.0
    # how it was timed: "time_optimal" (the limits alone) or "brake_safe" (also the braking caps
    # of `ft_ompl.runtime.brake_safety`); `brake` is that check's outcome (`BrakeCheck.to_json`)
    timing: str = "time_optimal"
    brake: dict | None = None

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) at a time in [0, duration]: cubic Hermite in q, linear in qd between samples."""
        time = float(np.clip(time, 0.0, self.duration))
        if len(self.t) == 1:
            return self.q[0].copy(), self.qd[0].copy()
        k = int(np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, len(self.t) - 2))
        h = self.t[k + 1] - self.t[k]
        x = (time - self.t[k]) / h if h > 0 else 0.0
        h00, h10, h01, h11 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x, -2 * x**3 + 3 * x**2, x**3 - x**2
        q = h00 * self.q[k] + h10 * h * self.qd[k] + h01 * self.q[k + 1] + h11 * h * self.qd[k + 1]
        qd = self.qd[k] + x * (self.qd[k + 1] - self.qd[k])
        constant = self.q[k] == self.q[k + 1]
        q[constant] = self.q[k][constant]  # a constant joint stays bit-for-bit constant
        qd[constant & (self.qd[k] == 0) & (self.qd[k + 1] == 0)] = 0.0
        return q, qd

    def then(self, other: Trajectory) -> Trajectory:
        """This trajectory followed by `other` (which starts where this one ends)."""
        if len(self.t) == 0:
            return other
        return Trajectory(t=np.concatenate([self.t, other.t[1:] + self.t[-1]]),
                          q=np.vstack([self.q, other.q[1:]]), qd=np.vstack([self.qd, other.qd[1:]]),
                          qdd=np.vstack([self.qdd, other.qdd[1:]]), limits=self.limits, blend=max(self.blend, other.blend))

    def to_json(self) -> dict:
        out = {"duration_s": self.duration, "t": self.t.tolist(), "q": self.q.tolist(), "qd": self.qd.tolist(),
               "qdd": self.qdd.tolist(), "limits": self.limits.to_json(), "blend_deg": math.degrees(self.blend),
               "timing": self.timing}
        if self.brake is not None:
            out["brake_check"] = self.brake
        return out

    @staticmethod
    def from_json(d: dict) -> Trajectory:
        timing = d.get("timing", "time_optimal")
        if timing not in TIMINGS:
            raise ValueError(f"timing {timing!r} is not one of {', '.join(TIMINGS)}")
        brake = d.get("brake_check")
        if brake is not None and not (isinstance(brake, dict) and isinstance(brake.get("brake_safe"), bool)):
            raise ValueError("brake_check must be an object with a boolean brake_safe")
        return Trajectory(t=np.array(d["t"], dtype=float), q=np.array(d["q"], dtype=float),
                          qd=np.array(d["qd"], dtype=float), qdd=np.array(d["qdd"], dtype=float),
                          limits=MotionLimits.from_json(d["limits"]), blend=math.radians(d.get("blend_deg", 0.0)),
                          timing=timing, brake=brake)


TIMINGS = ("time_optimal", "brake_safe")
