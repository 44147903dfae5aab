"""Compiled (numba) kernels for serial revolute chains: task error and Jacobian, and the
predictor–corrector continuation along a self-motion manifold (the damped least-squares
tracking of arms with one joint locked, the fixed-path baseline's, is `ft_ompl.methods.pk.kernels`).

Tracing is sequential — every sample depends on the previous one — so it cannot be batched
with numpy; each step costs a handful of 6×7 linear-algebra calls, where interpreter overhead
would dominate. Compiled, a step takes microseconds. The chain itself is walked by the one
forward-kinematics kernel (`ft_ompl.kernels.fk.chain_frames`, tested against pinocchio); the
arguments are the arrays of `Robot.kernel_data` (`KernelData.chain`). The planar 3R closed
form lives in `ft_ompl.robot.planar3r`.

Task kinds: 0 planar (x, y), 1 position, 2 pose (position + cross-product orientation error),
3 axis (position + the tool axis' tilt: target_r's columns are the basis b1, b2 orthogonal to the
target axis and the tool axis t in the tip frame; `ft_ompl.robot.kinematics.TaskPoint.kernel_target`).
Errors are unitless: positions divided by `scale` (the arm's reach).

Compile cost: the kernels use no numba np.linalg (LAPACK), `@` / np.dot (BLAS),
np.cross or array slice assignment (whose shape-mismatch error formats strings): each of those
is seconds of compiling on an empty cache. Their small-matrix replacements are in
`ft_ompl.kernels.small_linalg`; vectors are copied and combined by loops (into work arrays allocated once
per call), not array expressions, which compile a broadcasting loop each — and a kernel's
compilation re-optimises the code of every kernel it calls, so the cost of the inner kernels
is paid again at each level. Helpers with one caller (`_advance`, `_null_vector`) are inlined
into it by numba (`inline="always"`): compiled once, as part of their caller; helpers with
several callers are not (numba would type and compile their code once per caller). Every kernel is called with one set of
argument types per robot kind, so it compiles once (flags such as `_tangent`'s has_previous
are numpy bool globals, typed as a plain bool; literal True and False would be two types).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ft_ompl.angles import wrap_angle
from ft_ompl.kernels.fk import AXES, chain_frames, mul33
from ft_ompl.kernels.small_linalg import dist2, dot, lu_det, lu_factor, lu_solve, null_basis

__all__ = ["error_and_jacobian", "error_and_jacobian_into", "initial_tangent", "trace_run", "limit_crossing", "near_polyline",
           "REASON_CLOSED", "REASON_LIMIT", "REASON_SINGULAR", "REASON_MAX", "IK_TOL"]

REASON_CLOSED, REASON_LIMIT, REASON_SINGULAR, REASON_MAX = 0, 1, 2, 3
IK_TOL = 1e-12
# `_tangent`'s has_previous, as its callers pass it (one specialisation, see the module docstring).
_PREVIOUS, _NO_PREVIOUS = np.True_, np.False_

@njit(cache=True)
def error_and_jacobian(q, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r):
    """Unitless task error e = target - f(q) and the matrix A with A dq ≈ e for small dq
    (rows: positions / scale, then L·J_ω for pose tasks, with L the rate matrix of the
    cross-product orientation error)."""
    n = q.shape[0]
    m = 2 if kind == 0 else (3 if kind == 1 else (5 if kind == 3 else 6))
    err, jac = np.empty(m), np.empty((m, n))
    error_and_jacobian_into(q, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r, np.empty((n, 3)),
                            np.empty((n, 3)), np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty((3, 3)), err, jac)
    return err, jac


@njit(cache=True)
def error_and_jacobian_into(q, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r, origins, zs, rot, tip,
                            frame, lmat, err, jac):
    """`error_and_jacobian` into preallocated outputs err (m,), jac (m, n) and work arrays
    origins, zs (n, 3), rot, frame, lmat (3, 3), tip (3,): for loops that call it per step."""
    n = q.shape[0]
    chain_frames(q, rp, tp, axes, tip_p, origins, zs, rot, tip, AXES)
    k_pos = 2 if kind == 0 else 3
    for i in range(k_pos):
        err[i] = (target_p[i] - tip[i]) / scale
    for j in range(n):
        lx, ly, lz = tip[0] - origins[j, 0], tip[1] - origins[j, 1], tip[2] - origins[j, 2]
        zx, zy, zz = zs[j, 0], zs[j, 1], zs[j, 2]
        jac[0, j] = (zy * lz - zz * ly) / scale
        jac[1, j] = (zz * lx - zx * lz) / scale
        if k_pos == 3:
            jac[2, j] = (zx * ly - zy * lx) / scale
    if kind == 2:
        mul33(rot, tip_r, frame)
        for i in range(3):
            for j in range(3):
                lmat[i, j] = 0.0
        for a in range(3):
            r0, r1, r2 = frame[0, a], frame[1, a], frame[2, a]
            d0, d1, d2 = target_r[0, a], target_r[1, a], target_r[2, a]
            err[3] = (err[3] if a else 0.0) + 0.5 * (r1 * d2 - r2 * d1)
            err[4] = (err[4] if a else 0.0) + 0.5 * (r2 * d0 - r0 * d2)
            err[5] = (err[5] if a else 0.0) + 0.5 * (r0 * d1 - r1 * d0)
            # -½ S(d) S(r) = -½ (r dᵀ - (d·r) I)
            dr = d0 * r0 + d1 * r1 + d2 * r2
            rr = (r0, r1, r2)
            dd = (d0, d1, d2)
            for i in range(3):
                for j in range(3):
                    lmat[i, j] -= 0.5 * (rr[i] * dd[j] - (dr if i == j else 0.0))
        for j in range(n):
            for i in range(3):
                jac[3 + i, j] = lmat[i, 0] * zs[j, 0] + lmat[i, 1] * zs[j, 1] + lmat[i, 2] * zs[j, 2]
    elif kind == 3:
        # The tool axis in the world, t = R_tip t_tip; error -(b_k·t), Jacobian rows (t × b_k)·z_j.
        mul33(rot, tip_r, frame)
        t0 = frame[0, 0] * target_r[0, 2] + frame[0, 1] * target_r[1, 2] + frame[0, 2] * target_r[2, 2]
        t1 = frame[1, 0] * target_r[0, 2] + frame[1, 1] * target_r[1, 2] + frame[1, 2] * target_r[2, 2]
        t2 = frame[2, 0] * target_r[0, 2] + frame[2, 1] * target_r[1, 2] + frame[2, 2] * target_r[2, 2]
        for k in range(2):
            b0, b1, b2 = target_r[0, k], target_r[1, k], target_r[2, k]
            err[3 + k] = -(b0 * t0 + b1 * t1 + b2 * t2)
            c0, c1, c2 = t1 * b2 - t2 * b1, t2 * b0 - t0 * b2, t0 * b1 - t1 * b0
            for j in range(n):
                jac[3 + k, j] = c0 * zs[j, 0] + c1 * zs[j, 1] + c2 * zs[j, 2]


@njit(cache=True, inline="always")
def _null_vector(jac):
    """Signed maximal minors of an (n-1, n) matrix: a null vector (zero at singularities),
    v_i = (-1)^i det(jac without column i); for n = 3 the cross product of the two rows. The
    minors are LU determinants (`small_linalg`)."""
    m, n = jac.shape
    v = np.empty(n)
    if n == 3:
        v[0] = jac[0, 1] * jac[1, 2] - jac[0, 2] * jac[1, 1]
        v[1] = jac[0, 2] * jac[1, 0] - jac[0, 0] * jac[1, 2]
        v[2] = jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]
        return v
    sub = np.empty((m, n - 1))
    piv = np.empty(m, dtype=np.int64)
    for i in range(n):
        for r in range(m):
            c = 0
            for j in range(n):
                if j != i:
                    sub[r, c] = jac[r, j]
                    c += 1
        v[i] = lu_det(sub, lu_factor(sub, piv)) * (1.0 if i % 2 == 0 else -1.0)
    return v


@njit(cache=True)
def _tangent(jac, previous, has_previous):
    """Unit tangent oriented like `previous`; at singular points the projection of the previous
    tangent onto the (larger) null space (singular values at most 1e-8 s_max; without a
    previous tangent, the basis' first vector). Returns (tangent, ok).

    has_previous: pass `_PREVIOUS` or `_NO_PREVIOUS` (one specialisation)."""
    v = _null_vector(jac)
    norm = np.sqrt(dot(v, v))
    if norm < 1e-6:
        basis = null_basis(jac)
        k, n = basis.shape
        if k == 0:
            return v, False
        if not has_previous:
            for i in range(n):
                v[i] = basis[0, i]
        else:  # the projection Bᵀ B previous onto the null space (B: the basis rows)
            for i in range(n):
                v[i] = 0.0
            for r in range(k):
                c = dot(basis[r], previous)
                for i in range(n):
                    v[i] += c * basis[r, i]
        norm = np.sqrt(dot(v, v))
        if norm < 1e-9:
            return v, False
    for i in range(v.shape[0]):
        v[i] = v[i] / norm
    if has_previous and dot(v, previous) < 0:
        for i in range(v.shape[0]):
            v[i] = -v[i]
    return v, True


@njit(cache=True)
def _correct(q_pred, normal, step, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r):
    """Newton on f(q) = x within the hyperplane through q_pred orthogonal to `normal`.
    Returns (q, jacobian at q, converged).

    The Newton system [J; normalᵀ] dq = [e; -normal·(q - q_pred)] is square (m = n - 1 task
    rows: redundancy 1); solved by LU (`small_linalg`), given up when its determinant is below
    1e-300 in magnitude. At most 12 steps; the error is evaluated before each and after the
    last (one call site of the kinematics: each would be compiled in)."""
    q = q_pred.copy()
    n = q.shape[0]
    m = n - 1
    err, jac = np.empty(m), np.empty((m, n))
    origins, zs, rot, tip = np.empty((n, 3)), np.empty((n, 3)), np.empty((3, 3)), np.empty(3)
    frame, lmat = np.empty((3, 3)), np.empty((3, 3))
    a = np.empty((n, n))
    b = np.empty(n)
    dq = np.empty(n)
    piv = np.empty(n, dtype=np.int64)
    for it in range(13):
        error_and_jacobian_into(q, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r, origins, zs, rot,
                                tip, frame, lmat, err, jac)
        if np.sqrt(dot(err, err)) < IK_TOL:
            return q, jac, True
        if it == 12:
            break
        for i in range(m):
            for j in range(n):
                a[i, j] = jac[i, j]
            b[i] = err[i]
        off = 0.0
        for j in range(n):
            a[m, j] = normal[j]
            off += normal[j] * (q[j] - q_pred[j])
        b[m] = -off
        if abs(lu_det(a, lu_factor(a, piv))) < 1e-300:
            return q, jac, False
        lu_solve(a, piv, b, dq)
        size = np.sqrt(dot(dq, dq))
        if not np.isfinite(size) or size > 0.5 * step + 1e-3:
            return q, jac, False
        for j in range(n):
            q[j] += dq[j]
    return q, jac, False


@njit(cache=True, inline="always")
def _advance(q, t, step, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r):
    """Next sample about `step` from q along t: (q, jacobian, ok)."""
    n = q.shape[0]
    pred = np.empty(n)  # the predictor q + h t (`_correct` copies it)
    h = step
    for _ in range(8):
        for i in range(n):
            pred[i] = q[i] + h * t[i]
        q_new, jac, ok = _correct(pred, t, step, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r)
        if ok:
            d = np.sqrt(dist2(q_new, q))
            if (0.8 * step <= d <= 1.2 * step) or h < step / 16:
                return q_new, jac, True
            # The chord came out longer or shorter than wanted (curvature): rescale once.
            h2 = h * step / max(d, 1e-12)
            for i in range(n):
                pred[i] = q[i] + h2 * t[i]
            q2, jac2, ok2 = _correct(pred, t, step, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r)
            if ok2:
                return q2, jac2, True
            return q_new, jac, True
        h *= 0.5
    return q, np.zeros((1, n)), False


@njit(cache=True)
def _out_of_limits(q, lo, hi):
    for i in range(q.shape[0]):
        if q[i] < lo[i] or q[i] > hi[i]:
            return True
    return False


@njit(cache=True)
def limit_crossing(q_in, q_out, lo, hi, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r):
    """The manifold point where the curve leaves the limits between q_in (inside) and q_out:
    bisection on the chord, each trial projected onto the manifold orthogonally to the chord."""
    n = q_in.shape[0]
    chord = np.empty(n)
    normal = np.empty(n)
    trial = np.empty(n)  # q_in + mid · chord (`_correct` copies it)
    for i in range(n):
        chord[i] = q_out[i] - q_in[i]
    length = np.sqrt(dot(chord, chord))
    for i in range(n):
        normal[i] = chord[i] / max(length, 1e-300)
    lo_t, hi_t = 0.0, 1.0
    best = q_in.copy()
    for _ in range(48):
        mid = 0.5 * (lo_t + hi_t)
        for i in range(n):
            trial[i] = q_in[i] + mid * chord[i]
        q, jac, ok = _correct(trial, normal, max(4.0 * length, 1e-3), rp, tp, axes, tip_r, tip_p, kind,
                              scale, target_p, target_r)
        if not ok:
            break
        if _out_of_limits(q, lo, hi):
            hi_t = mid
        else:
            lo_t = mid
            best = q
    return best


@njit(cache=True)
def trace_run(q0, t0, step, max_samples, wraps, lo, hi, rp, tp, axes, tip_r, tip_p, kind, scale,
              target_p, target_r, out):
    """Continuation from q0 along t0. Writes samples into out (max_samples, n), q0 first.
    Returns (count, reason): closed (the curve came back to q0 on the torus), limit (the last
    sample is the exact exit point on a limit), singular (cannot continue), max (budget)."""
    n = q0.shape[0]
    for i in range(n):
        out[0, i] = q0[i]
    count = 1
    q = q0.copy()
    t = t0.copy()
    ref = np.empty(n)
    while count < max_samples:
        q_new, jac, ok = _advance(q, t, step, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r)
        if not ok:
            return count, REASON_SINGULAR
        if _out_of_limits(q_new, lo, hi):
            crossing = limit_crossing(q, q_new, lo, hi, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r)
            if np.sqrt(dist2(crossing, q)) > 1e-9:
                for i in range(n):
                    out[count, i] = crossing[i]
                count += 1
            return count, REASON_LIMIT
        if count >= 3:
            # Back at the start? q0's representative nearest q_new, against the last chord.
            # ref: that representative; s: its parameter on the chord ab = q_new - q.
            num, den = 0.0, 0.0
            for i in range(n):
                diff = q0[i] - q_new[i]
                ref[i] = q_new[i] + (wrap_angle(diff) if wraps[i] else diff)
                ab = q_new[i] - q[i]
                num += (ref[i] - q[i]) * ab
                den += ab * ab
            s = num / max(den, 1e-300)
            s = min(1.0, max(0.0, s))
            gap2 = 0.0
            for i in range(n):
                g = q[i] + s * (q_new[i] - q[i]) - ref[i]
                gap2 += g * g
            if np.sqrt(gap2) < 0.25 * step:
                return count, REASON_CLOSED
        t_new, ok = _tangent(jac, t, _PREVIOUS)
        for i in range(n):
            out[count, i] = q_new[i]
        count += 1
        if not ok:
            return count, REASON_SINGULAR
        q = q_new
        t = t_new
    return count, REASON_MAX


@njit(cache=True)
def initial_tangent(q, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r):
    """(tangent, ok) at q, with the sign of the cofactor null vector."""
    n = q.shape[0]
    m = n - 1
    err, jac = np.empty(m), np.empty((m, n))
    error_and_jacobian_into(q, rp, tp, axes, tip_r, tip_p, kind, scale, target_p, target_r, np.empty((n, 3)),
                            np.empty((n, 3)), np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty((3, 3)), err, jac)
    return _tangent(jac, np.zeros(n), _NO_PREVIOUS)


@njit(cache=True)
def near_polyline(points, polyline, wraps, tol):
    """(K,) bool: which points (K, n) lie within `tol` of the polyline (S, n), comparing
    wrapping joints modulo 2π. Stops scanning a point at its first close segment."""
    k_count, n = points.shape
    out = np.zeros(k_count, dtype=np.bool_)
    p = np.empty(n)
    tol2 = tol * tol
    for k in range(k_count):
        if polyline.shape[0] == 1:
            d2 = 0.0
            for i in range(n):
                diff = points[k, i] - polyline[0, i]
                if wraps[i]:
                    diff = wrap_angle(diff)
                d2 += diff * diff
            out[k] = d2 < tol2
            continue
        for s in range(polyline.shape[0] - 1):
            ab2 = 0.0
            dot = 0.0
            for i in range(n):
                diff = points[k, i] - polyline[s, i]
                if wraps[i]:
                    diff = wrap_angle(diff)
                p[i] = diff
                ab = polyline[s + 1, i] - polyline[s, i]
                ab2 += ab * ab
                dot += diff * ab
            t = 0.0 if ab2 <= 0.0 else min(1.0, max(0.0, dot / ab2))
            d2 = 0.0
            for i in range(n):
                g = p[i] - t * (polyline[s + 1, i] - polyline[s, i])
                d2 += g * g
            if d2 < tol2:
                out[k] = True
                break
    return out
