"""The continuity rule of a failure surface (docs/design.md §6 step 4; section 15).

Between neighbouring window samples the shape parameters are interpolated: `between_paths_ok`
checks the paths in between so that checked paths are at most the collision resolution apart
everywhere (the sampled certificate); `cells_certified` proves, in conservative (continuum)
mode, that every configuration of every surface cell between neighbouring checked paths is free,
with the per-link bounds of `ft_ompl.checking.continuum`, subdividing cells as needed.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ft_ompl.checking.monotonic import HERMITE_BASIS_MAX, Shapes
from ft_ompl.checking.validation import PathValidator
from ft_ompl.methods.surface.failure_surface import FailureSurface

__all__ = ["between_paths_ok", "cells_certified", "check_paths_in_batches", "STOPPED", "CHUNK", "TIME_LIMIT"]

STOPPED = -1  # what the checks below return when `should_stop` ended them (no verdict)
CHUNK = 12  # paths, or window intervals, per batch between two looks at the clock
TIME_LIMIT = "time limit reached"  # the reason the surface method gives when its budget stopped it


def _never() -> bool:
    return False


def check_paths_in_batches(validator: PathValidator, theta: np.ndarray, goals: np.ndarray, shapes: Shapes,
                           should_stop: Callable[[], bool], **kwargs) -> np.ndarray | None:
    """`validator.check_paths` of these paths, CHUNK at a time and sampled as one batch, with
    `should_stop` asked before each batch; None when it said stop."""
    ok = np.empty(len(goals), dtype=bool)
    count_u = validator.path_count(theta, goals, shapes)
    for start in range(0, len(goals), CHUNK):
        if should_stop():
            return None
        part = np.arange(start, min(start + CHUNK, len(goals)))
        ok[part] = validator.check_paths(theta, goals[part], shapes.take(part), count_u=count_u, **kwargs)
    return ok


def between_paths_ok(surface: FailureSurface, validator: PathValidator,
                     should_stop: Callable[[], bool] = _never) -> int | None:
    """Check the paths between neighbouring samples; the first failing pair's index, or None
    (STOPPED when `should_stop` said so between two batches)."""
    theta, goals = surface.theta_s, surface.samples
    res = validator.resolution
    j = surface.shape_joint
    delta = np.abs(goals - theta)
    rows_g, rows_s0, rows_s1, owner = [], [], [], []
    for k in range(len(goals) - 1):
        gap = np.abs(goals[k + 1] - goals[k]).max()
        if j >= 0:
            gap = max(gap, (abs(surface.s0[k + 1] - surface.s0[k]) + abs(surface.s1[k + 1] - surface.s1[k]))
                      * HERMITE_BASIS_MAX * max(delta[k, j], delta[k + 1, j]))
        between = int(math.ceil(gap / res - 1e-12)) - 1
        if between <= 0:
            continue
        lam = np.arange(1, between + 1) / (between + 1)
        rows_g.append(goals[k] + lam[:, None] * (goals[k + 1] - goals[k]))
        rows_s0.append(surface.s0[k] + lam * (surface.s0[k + 1] - surface.s0[k]))
        rows_s1.append(surface.s1[k] + lam * (surface.s1[k + 1] - surface.s1[k]))
        owner.append(np.full(between, k))
    if not rows_g:
        return cells_certified(surface, validator, should_stop) if validator.conservative else None
    g = np.vstack(rows_g)
    shapes = Shapes(joint=np.full(len(g), j), s0=np.concatenate(rows_s0), s1=np.concatenate(rows_s1))
    owners = np.concatenate(owner)
    # In conservative mode the cells below certify the continuum between the sample paths,
    # these paths included, so their samples are enough here (a quick rejection).
    ok = check_paths_in_batches(validator, theta, g, shapes, should_stop, kind="between", certify=False)
    if ok is None:
        return STOPPED
    if not ok.all():
        return int(owners[np.argmin(ok)])
    return cells_certified(surface, validator, should_stop) if validator.conservative else None


def cells_certified(surface: FailureSurface, validator: PathValidator,
                    should_stop: Callable[[], bool] = _never) -> int | None:
    """Conservative mode across v: every cell between neighbouring checked paths is certified by
    the per-link bounds (`PathValidator.cell_certified`). A cell the bounds do not cover is halved
    across its costlier direction (u or v), and only the failing halves are split further, up to
    2·`depth` times (`depth` halvings of each side): what still fails is a near-contact. Returns
    the index of the first window interval that cannot be certified (noting where in the
    validator's statistics), or None (STOPPED when `should_stop` said so between two batches)."""
    if not validator.checker.has_geometry:
        return None  # nothing to hit; the checked paths' samples are within the limits
    theta = surface.theta_s
    res = validator.resolution
    n = len(theta)
    j = surface.shape_joint

    def extra_of(va: np.ndarray, vb: np.ndarray) -> np.ndarray | None:
        """(C, n) the spread of the shaped joint beyond the corners' box (it is quadratic in v)."""
        if j < 0:
            return None
        ga, sa0, sa1 = surface._interp(va)
        gb, sb0, sb1 = surface._interp(vb)
        out = np.zeros((len(va), n))
        out[:, j] = (np.abs(sb0 - sa0) + np.abs(sb1 - sa1)) * HERMITE_BASIS_MAX * np.abs(gb[:, j] - ga[:, j]) / 4.0
        return out

    # One u grid for the whole surface, so every window sample's path is computed once and
    # shared by the two intervals it bounds.
    slopes = Shapes(joint=np.full(len(surface.v), j), s0=surface.s0, s1=surface.s1).slope_max()
    steps = (np.abs(surface.samples - theta).max(axis=1) * slopes).max()
    count = int(max(2, math.ceil(steps / res) + 1))
    u = np.linspace(0.0, 1.0, count)
    grid = surface.evaluate(np.tile(u, len(surface.v)), np.repeat(surface.v, count)).reshape(len(surface.v), count, n)
    parts = []
    for start in range(0, len(surface.v), CHUNK):
        if should_stop():
            return STOPPED
        parts.append(validator.group_clearance(grid[start : start + CHUNK].reshape(-1, n)))
    grid_clear = np.concatenate(parts).reshape(len(surface.v), count, -1)
    for k in range(len(surface.v) - 1):
        if k % CHUNK == 0 and should_stop():
            return STOPPED
        a, b = float(surface.v[k]), float(surface.v[k + 1])
        q, clear = grid[k : k + 2], grid_clear[k : k + 2]
        # Cells as (u0, u1, v0, v1) with their corner configurations and clearances, in the
        # order (u0, v0), (u1, v0), (u0, v1), (u1, v1).
        u0, u1 = u[:-1], u[1:]
        v0, v1 = np.full(count - 1, a), np.full(count - 1, b)
        corners = np.stack([q[0, :-1], q[0, 1:], q[1, :-1], q[1, 1:]], axis=1)
        cc = np.stack([clear[0, :-1], clear[0, 1:], clear[1, :-1], clear[1, 1:]], axis=1)
        weight = validator.links.levers.sum(axis=1)  # (n,) how much each joint's spread costs
        for level in range(2 * validator.depth + 1):
            hits = ~validator.links.free(cc).all(axis=1)
            if hits.any():
                hit = int(np.argmax(hits))
                validator.stats.between_contacts += 1
                validator.stats.continuum_failure = (
                    f"contact on the surface at v in [{v0[hit]:.6f}, {v1[hit]:.6f}], u in [{u0[hit]:.6f}, "
                    f"{u1[hit]:.6f}] (between window samples {k} and {k + 1})")
                return k
            good = validator.cell_certified(corners, cc, extra_of(v0, v1))
            keep = ~good
            if not keep.any():
                break
            if level == 2 * validator.depth:
                cell = int(np.argmax(keep))
                validator.stats.near_contacts += int(keep.sum())
                validator.stats.continuum_failure = (
                    f"near-contact on the surface cell v in [{v0[cell]:.6f}, {v1[cell]:.6f}], u in [{u0[cell]:.6f}, "
                    f"{u1[cell]:.6f}] (between window samples {k} and {k + 1})")
                return k
            u0, u1, v0, v1, corners, cc = u0[keep], u1[keep], v0[keep], v1[keep], corners[keep], cc[keep]
            # Halve each failing cell across its costlier direction (u or v, by the joint spread
            # along its edges weighted by the levers); two new points per cell.
            along_u = np.maximum(np.abs(corners[:, 1] - corners[:, 0]), np.abs(corners[:, 3] - corners[:, 2])) @ weight
            along_v = np.maximum(np.abs(corners[:, 2] - corners[:, 0]), np.abs(corners[:, 3] - corners[:, 1])) @ weight
            split_u = along_u >= along_v
            um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
            pu = np.where(split_u[:, None], np.stack([um, um], axis=1), np.stack([u0, u1], axis=1))
            pv = np.where(split_u[:, None], np.stack([v0, v1], axis=1), np.stack([vm, vm], axis=1))
            nq = surface.evaluate(pu.ravel(), pv.ravel()).reshape(-1, 2, n)
            nc = validator.group_clearance(nq.reshape(-1, n)).reshape(len(um), 2, -1)
            validator.stats.bisections += 2 * len(um)
            # Split in u: new points (um, v0), (um, v1); in v: (u0, vm), (u1, vm).
            su = split_u[:, None, None]
            first = np.where(su, np.stack([corners[:, 0], nq[:, 0], corners[:, 2], nq[:, 1]], axis=1),
                             np.stack([corners[:, 0], corners[:, 1], nq[:, 0], nq[:, 1]], axis=1))
            second = np.where(su, np.stack([nq[:, 0], corners[:, 1], nq[:, 1], corners[:, 3]], axis=1),
                              np.stack([nq[:, 0], nq[:, 1], corners[:, 2], corners[:, 3]], axis=1))
            cfirst = np.where(su, np.stack([cc[:, 0], nc[:, 0], cc[:, 2], nc[:, 1]], axis=1),
                              np.stack([cc[:, 0], cc[:, 1], nc[:, 0], nc[:, 1]], axis=1))
            csecond = np.where(su, np.stack([nc[:, 0], cc[:, 1], nc[:, 1], cc[:, 3]], axis=1),
                               np.stack([nc[:, 0], nc[:, 1], cc[:, 2], cc[:, 3]], axis=1))
            corners, cc = np.concatenate([first, second]), np.concatenate([cfirst, csecond])
            u0, u1 = np.concatenate([u0, np.where(split_u, um, u0)]), np.concatenate([np.where(split_u, um, u1), u1])
            v0, v1 = np.concatenate([v0, np.where(split_u, v0, vm)]), np.concatenate([np.where(split_u, v1, vm), v1])
    return None
