"""What a partial plan tolerates (docs/design.md §20).

A best-effort plan is certified for a subset T of the failure-prone joints F the user asked for:
its scenario's failure-prone set is T, so its certificate, `verify` and run-time recovery are
about T exactly as for any certified plan. `Tolerance` keeps the rest: the set F that was asked
for and, for each joint of F outside T, one line saying why it is not tolerated and its coverage,
the share of checked states along the nominal path at which a lock of that joint was still
recovered (by a reduced-space replan, no guarantee: a sample).

Joint indices are 0-based here, 1-based in files and printed text.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Untolerated", "Tolerance", "coverage_fractions", "BEST_EFFORT_METHODS"]

# Methods whose plans can be asked for a subset of the failure-prone joints (and so be partial).
BEST_EFFORT_METHODS = ("surface", "lazy", "pk")


def coverage_fractions(states: int) -> np.ndarray:
    """The path fractions (0 start, 1 goal; by length) where a joint left out is checked: the
    midpoints of `states` equal parts of the path, so the share recovered estimates the share of
    the path's length where a lock is recovered (the midpoint rule), as uniformly random locks
    (`verify`) measure it; the ends, where a lock is trivially recovered at the goal, would bias it."""
    return (np.arange(states) + 0.5) / max(states, 1)


@dataclass(frozen=True, kw_only=True)
class Untolerated:
    """A failure-prone joint the plan does not tolerate: why, and the share `coverage` (0-1) of
    the `checked` states along the nominal path (`coverage_fractions`) where its lock was
    recovered anyway; `recovered_at` are those states' path fractions (0 start, 1 goal)."""

    joint: int
    reason: str
    coverage: float
    checked: int
    recovered_at: tuple[float, ...] = ()

    def to_json(self) -> dict:
        return {"joint": self.joint + 1, "reason": self.reason, "coverage": self.coverage, "checked_states": self.checked,
                "recovered_at": list(self.recovered_at)}


@dataclass(frozen=True, kw_only=True)
class Tolerance:
    """The failure-prone joints asked for (`requested`, 0-based) and those of them the plan does
    not tolerate (`untolerated`); the tolerated ones are the scenario's failure-prone set."""

    requested: tuple[int, ...]
    untolerated: tuple[Untolerated, ...]

    def tolerated(self) -> tuple[int, ...]:
        out = {u.joint for u in self.untolerated}
        return tuple(j for j in self.requested if j not in out)

    def to_json(self) -> dict:
        return {"requested": [j + 1 for j in self.requested], "untolerated": [u.to_json() for u in self.untolerated]}

    @classmethod
    def from_json(cls, data, *, n: int, tolerated: tuple[int, ...], fail) -> Tolerance:
        """Validate a plan file's `tolerance` object against the arm (n joints) and the plan's
        tolerated joints (the scenario's failure-prone set); `fail(key, what)` raises."""
        if not isinstance(data, dict):
            fail("tolerance", "expected an object {requested, untolerated}")
        requested = data.get("requested")
        if not isinstance(requested, list) or not all(isinstance(j, int) and not isinstance(j, bool) for j in requested):
            fail("tolerance.requested", "expected a list of joint numbers")
        if any(not 1 <= j <= n for j in requested) or len(set(requested)) != len(requested):
            fail("tolerance.requested", f"joint numbers must be distinct and in 1..{n}")
        rows = data.get("untolerated")
        if not isinstance(rows, list) or not rows:
            fail("tolerance.untolerated", "expected a non-empty list (a partial plan leaves some joint out)")
        out = []
        for k, row in enumerate(rows):
            key = f"tolerance.untolerated[{k}]"
            if not isinstance(row, dict):
                fail(key, "expected an object {joint, reason, coverage, checked_states}")
            joint, reason, coverage, checked = (row.get(x) for x in ("joint", "reason", "coverage", "checked_states"))
            if not isinstance(joint, int) or isinstance(joint, bool) or joint not in requested:
                fail(f"{key}.joint", "must be one of the requested joints")
            if joint - 1 in tolerated:
                fail(f"{key}.joint", f"joint {joint} is tolerated (in the scenario's failure_prone)")
            if not isinstance(reason, str) or not reason:
                fail(f"{key}.reason", "expected a non-empty string")
            if not isinstance(checked, int) or isinstance(checked, bool) or checked < 0:
                fail(f"{key}.checked_states", "expected a count >= 0")
            if isinstance(coverage, bool) or not isinstance(coverage, (int, float)) or not 0.0 <= coverage <= 1.0:
                fail(f"{key}.coverage", "expected a share in [0, 1]")
            at = row.get("recovered_at", [])
            if not isinstance(at, list) or len(at) > checked or not all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) and 0.0 <= x <= 1.0 for x in at):
                fail(f"{key}.recovered_at", "expected at most checked_states path fractions in [0, 1]")
            if checked and abs(coverage - len(at) / checked) > 1e-9:
                fail(f"{key}.coverage", f"{coverage:g} is not recovered_at's share of the {checked} states checked")
            out.append(Untolerated(joint=joint - 1, reason=reason, coverage=float(coverage), checked=checked,
                                   recovered_at=tuple(float(x) for x in at)))
        if sorted([u.joint for u in out] + list(tolerated)) != sorted(j - 1 for j in requested):
            fail("tolerance", "the tolerated and untolerated joints must make up the requested ones, once each")
        return cls(requested=tuple(j - 1 for j in requested), untolerated=tuple(out))
