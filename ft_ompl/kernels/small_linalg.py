"""Hand-written linear algebra for the tracer's tiny matrices (numba kernels, no LAPACK/BLAS).

The self-motion tracer (`ft_ompl.kernels.chain`) works on task Jacobians of at most 6 rows and
7 columns. numba implements `np.linalg.det`, `solve` and `svd` as wrappers of LAPACK (copies to
Fortran order, finiteness checks, error handling with formatted messages) and `@` / `np.dot` as
wrappers of BLAS; each of them is seconds of compiling on an empty kernel cache, while the
arithmetic on a 7×7 matrix is a few hundred flops. The loops here compile in a fraction of that
and run at least as fast on such sizes (a cold `plan` of pa10_down spent ~26 s
compiling, most of it in these wrappers).

- `dot`, `dist2`: the inner product of two vectors, the squared distance of two points.
- `lu_factor` / `lu_solve` / `lu_det`: LU with partial pivoting (as LAPACK's getrf: the first
  row of largest magnitude is the pivot), the solve of A x = b and det A from the factors.
- `det_into`: det A of a square matrix, factoring a work copy.
- `null_basis`: an orthonormal basis of the right null space of a (m, n) matrix, by one-sided
  (Hestenes) Jacobi SVD; rank as `np.linalg.svd` callers count it: singular values above
  1e-8 · s_max.
- `null_spaces`: bases of the null spaces of a batch of Jacobians of known nullity r, by
  Householder QR with column pivoting (the self-motion set sampler's, for r >= 2).

Results agree with numpy.linalg to rounding (the order of the floating-point operations differs
from LAPACK's, so not bit for bit); tested in tests/test_small_linalg.py.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["dot", "dist2", "lu_factor", "lu_solve", "lu_det", "det_into", "null_basis", "null_spaces", "RANK_RTOL"]

RANK_RTOL = 1e-8  # singular values at most RANK_RTOL · s_max count as zero (null_basis)
_JACOBI_TOL = 1e-15  # columns are orthogonal when |a_p · a_q| <= tol · |a_p| |a_q|
_JACOBI_SWEEPS = 60


@njit(cache=True)
def dot(a, b):
    """a · b for two vectors of the same length (a loop: numba's `@` calls BLAS)."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@njit(cache=True)
def dist2(a, b):
    """|a - b|² for two vectors of the same length, without a temporary."""
    s = 0.0
    for i in range(a.shape[0]):
        d = a[i] - b[i]
        s += d * d
    return s


@njit(cache=True)
def lu_factor(a, piv):
    """Factor the square matrix a (k, k) in place as P A = L U with partial pivoting: U on and
    above the diagonal, L (unit diagonal) below; piv[i] (k,) is the row swapped with row i at
    step i. A zero pivot column is skipped (U then has a zero on its diagonal: A is singular).
    Returns the permutation's sign (+1.0 or -1.0)."""
    k = a.shape[0]
    sign = 1.0
    for j in range(k):
        p = j
        big = abs(a[j, j])
        for i in range(j + 1, k):
            if abs(a[i, j]) > big:
                big = abs(a[i, j])
                p = i
        piv[j] = p
        if p != j:
            sign = -sign
            for c in range(k):
                tmp = a[j, c]
                a[j, c] = a[p, c]
                a[p, c] = tmp
        d = a[j, j]
        if d == 0.0:
            continue
        for i in range(j + 1, k):
            f = a[i, j] / d
            a[i, j] = f
            if f != 0.0:
                for c in range(j + 1, k):
                    a[i, c] -= f * a[j, c]
    return sign


@njit(cache=True)
def lu_det(lu, sign):
    """det A from `lu_factor`'s factors and sign."""
    d = sign
    for i in range(lu.shape[0]):
        d *= lu[i, i]
    return d


@njit(cache=True)
def lu_solve(lu, piv, b, out):
    """x with A x = b into out (k,), from `lu_factor`'s factors of A (which must be regular)."""
    k = lu.shape[0]
    for i in range(k):
        out[i] = b[i]
    for i in range(k):
        p = piv[i]
        if p != i:
            tmp = out[i]
            out[i] = out[p]
            out[p] = tmp
    for i in range(k):
        s = out[i]
        for c in range(i):
            s -= lu[i, c] * out[c]
        out[i] = s
    for i in range(k - 1, -1, -1):
        s = out[i]
        for c in range(i + 1, k):
            s -= lu[i, c] * out[c]
        out[i] = s / lu[i, i]


@njit(cache=True)
def det_into(a, work, piv):
    """det a of a square matrix (k, k), factoring it in the work arrays work (k, k), piv (k,)."""
    k = a.shape[0]
    for i in range(k):
        for j in range(k):
            work[i, j] = a[i, j]
    return lu_det(work, lu_factor(work, piv))


@njit(cache=True, inline="always")
def null_basis(a):
    """(Inlined into its one caller, `chain_kernels._tangent`: compiled once, as part of it.)

    An orthonormal basis (rows, (k, n)) of the right null space of a (m, n): the right
    singular vectors whose singular values are at most RANK_RTOL · s_max (s_max floored at
    1e-300), and the n - m directions a (m < n) has no singular value for, like the rows
    vt[rank:] of `np.linalg.svd(a)`. Rows are ordered by decreasing singular value (the first
    row is the least null direction; within a null space of dimension > 1 the rows are an
    arbitrary basis, as LAPACK's are).

    One-sided Jacobi (Hestenes): rotate pairs of columns of a copy of a until all are mutually
    orthogonal, accumulating the rotations in V; then a V = U Σ column by column, the singular
    values are the column norms and V's columns the right singular vectors. Accurate for small
    singular values (absolute error ~1e-16 · s_max), which squaring into aᵀa would not be."""
    m, n = a.shape
    w = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            w[i, j] = a[i, j]
    v = np.zeros((n, n))
    for i in range(n):
        v[i, i] = 1.0
    for _ in range(_JACOBI_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha, beta, gamma = 0.0, 0.0, 0.0
                for i in range(m):
                    alpha += w[i, p] * w[i, p]
                    beta += w[i, q] * w[i, q]
                    gamma += w[i, p] * w[i, q]
                if gamma == 0.0 or abs(gamma) <= _JACOBI_TOL * np.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = c * t
                for i in range(m):
                    wp, wq = w[i, p], w[i, q]
                    w[i, p] = c * wp - s * wq
                    w[i, q] = s * wp + c * wq
                for i in range(n):
                    vp, vq = v[i, p], v[i, q]
                    v[i, p] = c * vp - s * vq
                    v[i, q] = s * vp + c * vq
        if not rotated:
            break
    sv = np.empty(n)
    s_max = 0.0
    for j in range(n):
        s2 = 0.0
        for i in range(m):
            s2 += w[i, j] * w[i, j]
        sv[j] = np.sqrt(s2)
        s_max = max(s_max, sv[j])
    tol = RANK_RTOL * max(s_max, 1e-300)
    order = np.empty(n, dtype=np.int64)  # by decreasing singular value (insertion sort, stable)
    for j in range(n):
        i = j
        while i > 0 and sv[order[i - 1]] < sv[j]:
            order[i] = order[i - 1]
            i -= 1
        order[i] = j
    k = 0
    for j in range(n):
        if not sv[j] > tol:
            k += 1
    basis = np.empty((k, n))
    r = 0
    for j in order:
        if not sv[j] > tol:
            for i in range(n):
                basis[r, i] = v[i, j]
            r += 1
    return basis


@njit(cache=True)
def null_spaces(jac, r):
    """(N, n, r): for each matrix of `jac` (N, k, n) whose rows span at most n − r dimensions,
    an orthonormal basis (columns) of its right null space — the span of the last r right
    singular vectors of `np.linalg.svd`, in another basis. The self-motion set sampler
    (`ft_ompl.selfmotion.sets`) steps along these for thousands of Jacobians each round.

    Householder QR with column pivoting of Jᵀ (n, k), n − r steps: each step takes the column
    with the longest part below the rows done, so the first n − r columns of Q span the rows of
    J (k may exceed n − r when rows are dependent, as the axis task's six rows of rank five), and
    Q's last r columns, orthonormal by construction, are orthogonal to them. A step whose columns
    are all done (zero below) reflects nothing. About 1,000 flops for a 6 × 7 Jacobian, against
    a full SVD's U and V."""
    count, k, n = jac.shape
    m = n - r
    steps = min(m, k)
    out = np.empty((count, n, r))
    a = np.empty((n, k))
    hv = np.empty((max(steps, 1), n))
    beta = np.zeros(max(steps, 1))
    e = np.empty(n)
    for s in range(count):
        for i in range(n):
            for j in range(k):
                a[i, j] = jac[s, j, i]
        for j in range(steps):
            best, best_norm = j, -1.0
            for c in range(j, k):
                t = 0.0
                for i in range(j, n):
                    t += a[i, c] * a[i, c]
                if t > best_norm:
                    best, best_norm = c, t
            if best != j:
                for i in range(n):
                    a[i, j], a[i, best] = a[i, best], a[i, j]
            beta[j] = 0.0
            if best_norm <= 0.0:
                continue
            x0 = a[j, j]
            v0 = x0 + (np.sqrt(best_norm) if x0 >= 0.0 else -np.sqrt(best_norm))
            hv[j, j] = v0  # rows below j only: every use of hv[j] reads i >= j
            for i in range(j + 1, n):
                hv[j, i] = a[i, j]
            beta[j] = 2.0 / (v0 * v0 + best_norm - x0 * x0)
            for c in range(j, k):
                d = 0.0
                for i in range(j, n):
                    d += hv[j, i] * a[i, c]
                d *= beta[j]
                for i in range(j, n):
                    a[i, c] -= d * hv[j, i]
        for col in range(r):  # Q e_(m + col) = H_0 (H_1 (... H_(steps-1) e_(m + col)))
            for i in range(n):
                e[i] = 0.0
            e[m + col] = 1.0
            for j in range(steps - 1, -1, -1):
                if beta[j] == 0.0:
                    continue
                d = 0.0
                for i in range(j, n):
                    d += hv[j, i] * e[i]
                d *= beta[j]
                for i in range(j, n):
                    e[i] -= d * hv[j, i]
            for i in range(n):
                out[s, i, col] = e[i]
    return out
