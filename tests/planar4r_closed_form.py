"""Closed forms of the planar 4R point task (r = 2), the test bed of the r >= 2 self-motion sets:
the goal set through a grid of (q1, q2), and the post-failure set of a lock through a grid of
the first free joint, each finished by the two-link closed form."""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def _angle(v: np.ndarray) -> np.ndarray:
    return np.arctan2(v[..., 1], v[..., 0])


def _unit(a: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(a), np.sin(a)], axis=-1)


def two_link(links, p, known: np.ndarray, b: int, d: int) -> np.ndarray:
    """Every configuration (K, n) with the joints other than b < d as in `known` (M, n) whose tip
    is at p: the two unknown joints solve a two-link problem whose links are the rigid pieces
    b..d-1 and d..n-1 (both elbow branches)."""
    links = np.asarray(links, dtype=float)
    n = len(links)
    q = np.array(known, dtype=float)
    q[:, b] = 0.0
    q[:, d] = 0.0
    phi = np.cumsum(q, axis=1)  # with q_b = q_d = 0: the angles relative to the unknowns
    base = (links[:b] * _unit(phi[:, :b]).transpose(2, 0, 1)).sum(axis=2).T if b else np.zeros((len(q), 2))
    rel_u = phi[:, b:d] - phi[:, b - 1:b] if b else phi[:, b:d]
    u = (links[b:d][None, :, None] * _unit(rel_u)).sum(axis=1)  # rigid piece b..d-1 in joint b's frame
    rel_w = phi[:, d:] - phi[:, d:d + 1]
    w = (links[d:][None, :, None] * _unit(rel_w)).sum(axis=1)  # rigid piece d.. in joint d's frame
    between = phi[:, d - 1] - (phi[:, b - 1] if b else 0.0)  # the known joints strictly between b and d
    target = np.asarray(p, dtype=float) - base
    nu, nw, nd = np.linalg.norm(u, axis=1), np.linalg.norm(w, axis=1), np.linalg.norm(target, axis=1)
    c = (nd ** 2 - nu ** 2 - nw ** 2) / (2 * nu * nw)
    ok = np.abs(c) <= 1.0
    out = []
    for sign in (1.0, -1.0):
        psi = sign * np.arccos(np.clip(c, -1.0, 1.0)) + _angle(u) - _angle(w)  # angle of piece d against piece b
        elbow = u + (np.linalg.norm(w, axis=1)[:, None] * _unit(psi + _angle(w)))
        phi_b = _angle(target) - _angle(elbow)
        sol = q.copy()
        sol[:, b] = phi_b - (phi[:, b - 1] if b else 0.0)
        sol[:, d] = psi - between
        out.append(sol[ok])
    return np.vstack(out)


def goal_set(links, p, grid: int = 360) -> np.ndarray:
    """The 4R's configurations reaching p, through a grid of (q1, q2)."""
    a = np.linspace(0.0, TWO_PI, grid, endpoint=False)
    q1, q2 = np.meshgrid(a, a, indexing="ij")
    known = np.zeros((q1.size, 4))
    known[:, 0], known[:, 1] = q1.ravel(), q2.ravel()
    return two_link(links, p, known, 2, 3)


def post_failure_set(links, p, joint: int, value: float, grid: int = 1440) -> np.ndarray:
    """The 4R's configurations reaching p with q[joint] = value, through a grid of the first
    free joint."""
    free = [j for j in range(4) if j != joint]
    a, b, d = free
    known = np.zeros((grid, 4))
    known[:, joint] = value
    known[:, a] = np.linspace(0.0, TWO_PI, grid, endpoint=False)
    return two_link(links, p, known, b, d)
