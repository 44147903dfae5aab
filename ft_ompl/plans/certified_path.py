"""What a method's run-time hook speaks (docs/design.md §19): `CertifiedPath`, the certified
recovery from a measured configuration, and the helpers every hook uses — the lock point of a
polyline nearest a measured configuration (`lock_point`), and the path from the measured
configuration through that lock point into the certificate's recovery (`from_measured`).

A hook (a method record's `runtime_hook`) is called as hook(context, q, joint, tolerance):
`context` is a `HookContext`, the plan's `RecoveryContext` (its validator, kinematics, scenario,
certificate, and a memo for what the hook prepares once per plan), q
the measured configuration (rad), joint 0-based, tolerance rad (max-norm). It returns None when
q is not within the tolerance of the certificate, else a `CertifiedPath` (valid or not, with
the reason).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Protocol

import numpy as np

from ft_ompl.angles import nearest_representative, torus_difference

if TYPE_CHECKING:  # annotations only
    from ft_ompl.checking.validation import PathValidator
    from ft_ompl.plans.certificate import Certificate
    from ft_ompl.robot.kinematics import Kinematics
    from ft_ompl.robot.model import Robot
    from ft_ompl.scenario.definition import Scenario

__all__ = ["CertifiedPath", "CertificateHook", "HookContext", "lock_point", "from_measured"]


class HookContext(Protocol):
    """What a run-time hook reads of the plan it recovers (`ft_ompl.runtime.recovery.RecoveryContext`
    is one; the hooks name this protocol, so that the methods need not import the recovery that
    dispatches to them)."""

    scenario: Scenario
    robot: Robot
    certificate: Certificate | None
    memo: dict  # what a hook prepares once per plan

    @property
    def validator(self) -> PathValidator: ...

    @property
    def kinematics(self) -> Kinematics: ...


@dataclass(frozen=True, kw_only=True, eq=False)
class CertifiedPath:
    """What a certificate hook returns: the certified joint path from the measured
    configuration (J constant, ending on the goal), where it came from, and how far the measured
    configuration was from the certificate's lock point (rad, max-norm)."""

    path: np.ndarray
    source: str
    distance: float
    valid: bool
    reason: str = ""


# hook(context, q, joint, tolerance) -> CertifiedPath (valid or not) or None (not on the certificate)
CertificateHook = Callable[[HookContext, np.ndarray, int, float], "CertifiedPath | None"]


# --- lock points on polylines ----------------------------------------------------------------------


def lock_point(path: np.ndarray, joint: int, value: float, q: np.ndarray,
               wraps: np.ndarray) -> tuple[float, np.ndarray, float] | None:
    """The point of the polyline `path` (M, n) with coordinate `joint` exactly `value` nearest
    to q (max-norm, torus difference in wrapping joints): (fraction of the path's joint-space
    length, the point, its distance), or None if the path never takes that value."""
    if wraps[joint]:  # the representative of the locked value nearest the path's range
        mid = 0.5 * (path[:, joint].min() + path[:, joint].max())
        value = mid + float(torus_difference(value, mid, np.array(True)))
    x = path[:, joint] - value
    if len(path) == 1:
        return (0.0, path[0].copy(), float(np.abs(torus_difference(q, path[0], wraps)).max())) if x[0] == 0 else None
    a, b = x[:-1], x[1:]
    seg = np.nonzero((a * b <= 0.0))[0]
    if seg.size == 0:
        return None
    pa, pb = path[seg], path[seg + 1]
    da, db = a[seg], b[seg]
    flat = da == db  # the joint is constant (= value) along the segment: nearest point by projection
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(flat, 0.0, da / (da - db))
    if flat.any():
        ab = pb[flat] - pa[flat]
        rel = torus_difference(q, pa[flat], wraps)
        lam[flat] = np.clip((rel * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-300), 0.0, 1.0)
    pts = pa + lam[:, None] * (pb - pa)
    pts[:, joint] = value
    dist = np.abs(torus_difference(q, pts, wraps)).max(axis=1)
    best = int(np.argmin(dist))
    seg_len = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = cum[-1]
    k = int(seg[best])
    frac = (cum[k] + lam[best] * seg_len[k]) / total if total > 0 else 0.0
    return float(np.clip(frac, 0.0, 1.0)), pts[best], float(dist[best])


def from_measured(ctx: HookContext, q: np.ndarray, joint: int, point: np.ndarray, rec_path: np.ndarray,
                   rec_valid: bool, rec_reason: str, source: str, distance: float) -> CertifiedPath:
    """The certified path from the measured q: q -> lock point -> the certificate's recovery,
    shifted to q's representative in wrapping joints, the locked joint exactly q[joint]."""
    shift = q - nearest_representative(q, point, ctx.robot.wraps)  # multiples of 2π
    path = np.vstack([q[None], rec_path + shift])
    path[:, joint] = q[joint]
    connection_ok = ctx.validator.check_polyline(path[:2]) if distance > 0 else True
    valid = rec_valid and connection_ok
    reason = rec_reason if not rec_valid else ("" if connection_ok else "the connection to the certificate collides")
    return CertifiedPath(path=path, source=source, distance=distance, valid=valid, reason=reason)
