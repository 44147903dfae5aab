"""Segment checks of the fixed-path method with per-link clearances (DESIGN.md sections 8, 15).

The method checks many short joint-space segments: a locked arm's step between two path points,
from a posture whose clearances are known. `PathValidator.segments_valid` first tries its
one-number shortcut (clearance(a) + clearance(b) > Σ_j R_j |Δq_j|, the whole robot's bound) and
checks the rest state by state. Per clearance group (each capsule against the obstacles, each
self-collision pair; `ft_ompl.continuum.LinkBounds`) the same rule is much sharper: group g stays
free along a -> b when k_g(a) + k_g(b) > D_g(a, b), D_g the bound over the box of a and b with
the levers at a (and b) (`LinkBounds.bound`), because k_g is 1-Lipschitz in the displacement D_g,
and D_g is additive along a straight segment (its levers hold over the whole box). `segments_valid` here certifies the segments every group covers that
way, with a margin, and hands the others to the validator, so its verdicts are the validator's:

- a segment it certifies is free along its whole continuum (both ends inside the limits, so the
  box between them is), and at every point m of it k_g(m) >= (k_g(a) + k_g(b) − D_g(a, b)) / 2
  > 0; every piece [u, v] of it has k_g(u) + k_g(v) > D_g(u, v) >= the piece's own bound (the
  levers at u or v are at most those of the box), so the validator's own check (states at the
  resolution, then the bound per piece) would pass too;
- group clearances at b may be lower bounds (k_g(s) − D_g(s, b) from a nearby sample s), which
  only makes the test stricter.

Units: the robot's length unit; radians.
"""

from __future__ import annotations

import numpy as np

from ft_ompl.validation import PathValidator

__all__ = ["MARGIN", "data_rows", "lower_groups", "segments_valid"]

MARGIN = 1e-9  # relative to the robot's scale: rounding never turns a doubtful segment into a certified one


def data_rows(validator: PathValidator, q: np.ndarray) -> np.ndarray:
    """(N, G + n·L) the validator's data rows of configurations q (N, n): group clearances
    (-inf outside the physical limits), then the levers at q (`PathValidator.group_clearance`)."""
    q = np.atleast_2d(q)
    if len(q) == 0:
        return np.zeros((0, validator.links.groups + validator.links.levers.size))
    return validator.group_clearance(q)


def lower_groups(validator: PathValidator, data: np.ndarray, q_known: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(S, G) lower bounds of the group clearances at q (S, n) from the data rows (S, G + n·L) at
    q_known (S, n)."""
    links = validator.links
    return links.clearance(data) - links.bound(q_known, q, data, data)


def segments_valid(validator: PathValidator, a: np.ndarray, b: np.ndarray, data_a: np.ndarray | None,
                   data_b: np.ndarray | None = None, *, groups_b: np.ndarray | None = None,
                   clear_a: np.ndarray | None = None, clear_b: np.ndarray | None = None) -> np.ndarray:
    """(S,) bool: `validator.segments_valid(a, b, clear_a=…, clear_b=…)`, with the segments that
    the group clearances at their ends cover decided at once (module docstring). data_a (S,
    G + n·L): the data rows at a (None: no shortcut); data_b: those at b, or groups_b (S, G):
    lower bounds of b's group clearances (then a's levers alone bound the box). Counted as
    motions either way."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    if data_a is None or (data_b is None and groups_b is None) or len(a) == 0 or not validator.checker.has_geometry:
        return validator.segments_valid(a, b, clear_a=clear_a, clear_b=clear_b)
    links = validator.links
    slack = MARGIN * validator.robot.scale
    ka = links.clearance(data_a)
    kb = links.clearance(data_b) if groups_b is None else groups_b
    bound = links.bound(a, b, data_a, data_a if data_b is None else data_b)
    sure = validator.within_limits(a) & validator.within_limits(b) & ((ka + kb - bound).min(axis=1) > slack)
    sure &= (ka.min(axis=1) > slack) & (kb.min(axis=1) > slack)
    ok = sure.copy()
    validator.stats.motions += int(sure.sum())
    rest = np.nonzero(~sure)[0]
    if rest.size:
        pick = lambda c: None if c is None else np.asarray(c)[rest]  # noqa: E731
        ok[rest] = validator.segments_valid(a[rest], b[rest], clear_a=pick(clear_a), clear_b=pick(clear_b))
    return ok
