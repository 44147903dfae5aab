"""Compiled locked-arm tracking for the fixed-path method on spatial arms (DESIGN.md section 8).

`track_locked_pose` takes the steps of `chain_kernels.track_locked_batch` — damped least squares
dq = Jᵀ (J Jᵀ + λ I)⁻¹ e with the locked joint's column of J zeroed, λ = damping · min(1, |e|),
capped at max_step — without a temporary array per iteration: the task error and Jacobian are
written into buffers allocated once per call, and the small symmetric positive definite system
is solved by a Cholesky factorisation in place of a general LU solve.

No warm start: starting a posture's iteration from its manifold neighbour's step (tried for
issue 15) makes Newton land on another root of the locked arm for ~9 % of the locks on
pa10_down, where the locked arm's steps reach 0.3 rad near its singularities, and turned that
scenario from certified to intolerant; the method's alternate trajectory is the continuation
from the posture itself, so the iteration starts there.

`box_bound` is `LinkBounds.bound(a, b, data_a, data_b)` (ft_ompl.continuum) row by row, without
the (S, n, L) temporaries of its numpy form.

Same contract as `track_locked_batch` (tested against it): configurations (B, n) and a
converged flag (B,) (unitless task error below `tol`). Units: radians; errors unitless
(positions over the reach).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ft_ompl.chain_kernels import error_and_jacobian_into

__all__ = ["track_locked_pose", "box_bound"]


@njit(cache=True)
def _error_jacobian(x, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r, origins, zs, rot, tip, frame,
                    lmat, err, jac):
    """`chain_kernels.error_and_jacobian_into`; returns |e|."""
    error_and_jacobian_into(x, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r, origins, zs, rot, tip,
                            frame, lmat, err, jac)
    e = 0.0
    for i in range(err.shape[0]):
        e += err[i] * err[i]
    return np.sqrt(e)


@njit(cache=True)
def _solve_spd(a, rhs, out):
    """out = a⁻¹ rhs for a symmetric positive definite (m, m) `a` (overwritten by its Cholesky
    factor). Returns False if the factorisation breaks down (a not numerically positive)."""
    m = a.shape[0]
    for j in range(m):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        a[j, j] = d
        for i in range(j + 1, m):
            t = a[i, j]
            for k in range(j):
                t -= a[i, k] * a[j, k]
            a[i, j] = t / d
    for i in range(m):
        t = rhs[i]
        for k in range(i):
            t -= a[i, k] * out[k]
        out[i] = t / a[i, i]
    for i in range(m - 1, -1, -1):
        t = out[i]
        for k in range(i + 1, m):
            t -= a[k, i] * out[k]
        out[i] = t / a[i, i]
    return True


@njit(cache=True)
def track_locked_pose(q, locked, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r, tol, iterations,
                      max_step, damping):
    """Locked-arm tracking of rows q (B, n) to one target, joint locked[b] (-1: none) held.
    Returns (configurations (B, n), converged (B,)). See the module docstring."""
    count, n = q.shape
    m = 2 if kind == 0 else (3 if kind == 1 else 6)
    out = q.copy()
    ok = np.zeros(count, dtype=np.bool_)
    origins = np.empty((n, 3))
    zs = np.empty((n, 3))
    rot = np.empty((3, 3))
    tip = np.empty(3)
    frame = np.empty((3, 3))
    lmat = np.zeros((3, 3))
    err = np.zeros(m)
    jac = np.zeros((m, n))
    a = np.empty((m, m))
    w = np.empty(m)
    dq = np.empty(n)
    for b in range(count):
        x = out[b]
        j_lock = locked[b]
        for _ in range(iterations + 1):
            e = _error_jacobian(x, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r, origins, zs, rot, tip,
                                frame, lmat, err, jac)
            if e < tol:
                ok[b] = True
                break
            if j_lock >= 0:
                for i in range(m):
                    jac[i, j_lock] = 0.0
            lam = damping * min(1.0, e)
            for i in range(m):
                for k in range(i + 1):
                    s = 0.0
                    for c in range(n):
                        s += jac[i, c] * jac[k, c]
                    a[i, k] = s
                    a[k, i] = s
                a[i, i] += lam
            if not _solve_spd(a, err, w):
                break
            size = 0.0
            for c in range(n):
                s = 0.0
                for i in range(m):
                    s += jac[i, c] * w[i]
                dq[c] = s
                size += s * s
            size = np.sqrt(size)
            f = max_step / size if size > max_step else 1.0
            for c in range(n):
                x[c] += f * dq[c]
    return out, ok


@njit(cache=True)
def box_bound(a, b, data_a, data_b, levers, member, groups):
    """(S, G) each clearance group's displacement bound between a[s] and b[s] (S, n) over their
    box, with the levers min(those of data_a[s], data_b[s]) (rows (S, G + n·L)) tightened as
    `LinkBounds.bound` does: ρ_jk = min(levers_jk, lever_jk(x) + Σ_{i>j} levers_ik spread_i)."""
    count, n = a.shape
    links = levers.shape[1]
    out = np.zeros((count, member.shape[1]))
    spread = np.empty(n)
    disp = np.empty(links)
    for s in range(count):
        for j in range(n):
            spread[j] = abs(b[s, j] - a[s, j])
        for k in range(links):
            tail = 0.0
            d = 0.0
            for j in range(n - 1, -1, -1):
                at = min(data_a[s, groups + j * links + k], data_b[s, groups + j * links + k])
                d += spread[j] * min(levers[j, k], at + tail)
                tail += spread[j] * levers[j, k]
            disp[k] = d
        for g in range(member.shape[1]):
            t = 0.0
            for k in range(links):
                t += disp[k] * member[k, g]
            out[s, g] = t
    return out
