"""ft_ompl.kernels.small_linalg (the tracer's LAPACK-free linear algebra) against numpy.linalg, and the
tracer's null vector / tangent built on it (ft_ompl.kernels.chain._null_vector, _tangent)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ft_ompl.kernels import chain as chain_kernels, small_linalg

SIZES = st.integers(min_value=1, max_value=7)
SEEDS = st.integers(min_value=0, max_value=2**32 - 1)


def _well_conditioned(rng, k):
    """A random (k, k) matrix with singular values in [0.5, 2] (condition number <= 4)."""
    u, _ = np.linalg.qr(rng.standard_normal((k, k)))
    v, _ = np.linalg.qr(rng.standard_normal((k, k)))
    return u @ np.diag(rng.uniform(0.5, 2.0, k)) @ v


def _with_rank(rng, m, n, rank, scale=1.0):
    """A random (m, n) matrix of exactly `rank` singular values in [0.5, 2] · scale, the others 0."""
    u, _ = np.linalg.qr(rng.standard_normal((m, m)))
    v, _ = np.linalg.qr(rng.standard_normal((n, n)))
    s = np.zeros((m, n))
    for i in range(rank):
        s[i, i] = scale * rng.uniform(0.5, 2.0)
    return u @ s @ v.T


def _lu(a):
    lu = a.copy()
    piv = np.empty(len(a), dtype=np.int64)
    sign = small_linalg.lu_factor(lu, piv)
    return lu, piv, sign


@settings(max_examples=60, deadline=None)
@given(SIZES, SEEDS)
def test_det_and_solve_match_numpy(k, seed):
    rng = np.random.default_rng(seed)
    a = _well_conditioned(rng, k) * rng.uniform(0.1, 10.0)
    b = rng.standard_normal(k)
    lu, piv, sign = _lu(a)
    assert small_linalg.lu_det(lu, sign) == pytest.approx(np.linalg.det(a), rel=1e-12)
    x = np.empty(k)
    small_linalg.lu_solve(lu, piv, b, x)
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=0, atol=1e-12 * np.abs(x).max() + 1e-300)
    np.testing.assert_allclose(a @ x, b, rtol=0, atol=1e-12)
    work, piv2 = np.empty((k, k)), np.empty(k, dtype=np.int64)
    assert small_linalg.det_into(a, work, piv2) == small_linalg.lu_det(lu, sign)


def test_lu_pivots_like_lapack():
    """Partial pivoting picks the largest |entry| of the column (the sign of det follows)."""
    a = np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0], [6.0, 7.0, 9.0]])
    lu, piv, sign = _lu(a)
    assert piv.tolist()[0] == 2
    assert small_linalg.lu_det(lu, sign) == pytest.approx(np.linalg.det(a), rel=1e-14)
    perm = np.array([[0.0, 1.0], [1.0, 0.0]])
    lu, piv, sign = _lu(perm)
    assert sign == -1.0 and small_linalg.lu_det(lu, sign) == -1.0


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=2, max_value=7), SEEDS)
def test_singular_det_is_zero(k, seed):
    rng = np.random.default_rng(seed)
    a = _with_rank(rng, k, k, k - 1)
    lu, _, sign = _lu(a)
    assert abs(small_linalg.lu_det(lu, sign)) < 1e-12
    exact = np.zeros((k, k))
    exact[:, 1:] = rng.standard_normal((k, k - 1))  # a zero column: an exactly zero pivot
    lu, _, sign = _lu(exact)
    assert small_linalg.lu_det(lu, sign) == 0.0


def test_dot():
    a, b = np.arange(7.0), np.linspace(-1.0, 2.0, 7)
    assert small_linalg.dot(a, b) == pytest.approx(a @ b, rel=1e-15)


def _projector(rows):
    return rows.T @ rows


def _numpy_null(a):
    _, s, vt = np.linalg.svd(a)
    rank = int(np.sum(s > 1e-8 * max(s[0], 1e-300)))
    return vt[rank:]


@settings(max_examples=80, deadline=None)
@given(st.integers(min_value=1, max_value=6), st.integers(min_value=0, max_value=2), st.data())
def test_null_basis_matches_svd(m, extra, data):
    """Orthonormal rows spanning the same null space as numpy's svd (same rank decision) on
    full-rank and rank-deficient (m, n) matrices, n = m + extra."""
    n = m + extra
    rank = data.draw(st.integers(min_value=0, max_value=min(m, n)))
    rng = np.random.default_rng(data.draw(SEEDS))
    a = _with_rank(rng, m, n, rank, scale=rng.uniform(1e-3, 1e3))
    basis = small_linalg.null_basis(a)
    expected = _numpy_null(a)
    assert basis.shape == expected.shape == (n - rank, n)
    np.testing.assert_allclose(basis @ basis.T, np.eye(n - rank), atol=1e-12)
    np.testing.assert_allclose(a @ basis.T, 0.0, atol=1e-12 * max(1.0, np.abs(a).max()))
    np.testing.assert_allclose(_projector(basis), _projector(expected), atol=1e-10)


def test_null_basis_rank_threshold():
    """Singular values at most 1e-8 s_max count as zero, above it they do not."""
    u, _ = np.linalg.qr(np.random.default_rng(1).standard_normal((3, 3)))
    v, _ = np.linalg.qr(np.random.default_rng(2).standard_normal((4, 4)))
    for small, null_dim in ((1e-9, 2), (1e-7, 1)):
        s = np.zeros((3, 4))
        s[0, 0], s[1, 1], s[2, 2] = 2.0, 1.0, 2.0 * small
        a = u @ s @ v.T
        basis = small_linalg.null_basis(a)
        assert basis.shape[0] == null_dim == _numpy_null(a).shape[0]
        # rows by decreasing singular value: the first row is the small singular value's vector
        if null_dim == 2:
            assert abs(basis[0] @ v[:, 2]) == pytest.approx(1.0, abs=1e-9)
    assert small_linalg.null_basis(np.zeros((2, 3))).shape == (3, 3)


@settings(max_examples=80, deadline=None)
@given(st.integers(min_value=1, max_value=7), st.integers(min_value=1, max_value=4), st.data())
def test_null_spaces_span_the_svd_null_space(n, r, data):
    """A batch of (k, n) matrices of rank n − r, with k rows from n − r (independent) to n − r + 2
    (zero or repeated rows anywhere, like the axis task's six rows of rank five) and any scale:
    each basis is r
    orthonormal columns that the matrix maps to zero and that span numpy's last r right singular
    vectors. At lower rank (a singular configuration) the columns still lie in the null space."""
    from ft_ompl.kernels.entries import null_spaces

    m = n - r
    if m < 0:
        return
    extra = data.draw(st.integers(min_value=0 if m else 1, max_value=2))
    rank = data.draw(st.sampled_from([m, max(m - 1, 0)]))
    rng = np.random.default_rng(data.draw(SEEDS))

    def dependent_rows() -> np.ndarray:
        # m rows of the rank, and `extra` rows that add nothing (zero, or a multiple of a row),
        # anywhere: a tool axis along a base axis zeroes one of the axis task's tilt rows
        rows = list(_with_rank(rng, max(m, 1), n, rank, scale=rng.uniform(1e-3, 1e3)))
        for _ in range(extra):
            rows.insert(int(rng.integers(0, len(rows) + 1)),
                        rng.uniform(-2, 2) * rows[int(rng.integers(0, len(rows)))] * rng.integers(0, 2))
        return np.array(rows)

    a = np.stack([dependent_rows() for _ in range(5)])
    basis = null_spaces(a, r)
    assert basis.shape == (5, n, r)
    for jac, b in zip(a, basis):
        np.testing.assert_allclose(b.T @ b, np.eye(r), atol=1e-12)
        np.testing.assert_allclose(jac @ b, 0.0, atol=1e-12 * max(1.0, np.abs(jac).max()))
        if rank == m:
            expected = np.linalg.svd(jac, full_matrices=True)[2][m:]
            np.testing.assert_allclose(_projector(b.T), _projector(expected), atol=1e-10)


def _cofactor_vector(jac):
    n = jac.shape[1]
    return np.array([(-1) ** i * np.linalg.det(np.delete(jac, i, axis=1)) for i in range(n)])


@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=3, max_value=7), SEEDS)
def test_null_vector_is_the_signed_cofactor_vector(n, seed):
    """_null_vector: v_i = (-1)^i det(jac without column i) — sign convention included —
    orthogonal to the rows; det([v; jac]) = |v|² > 0 fixes the orientation."""
    rng = np.random.default_rng(seed)
    jac = rng.standard_normal((n - 1, n))
    v = chain_kernels._null_vector(jac)
    expected = _cofactor_vector(jac)
    np.testing.assert_allclose(v, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_allclose(jac @ v, 0.0, atol=1e-12 * np.abs(v).max())
    assert np.linalg.det(np.vstack([v, jac])) == pytest.approx(v @ v, rel=1e-10)


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=4, max_value=7), SEEDS)
def test_tangent_at_singular_points(n, seed):
    """At a rank-deficient Jacobian (null space of dimension 2) the cofactor vector vanishes and
    _tangent returns the unit projection of the previous tangent onto the null space, oriented
    like it; without a previous tangent a unit null vector."""
    rng = np.random.default_rng(seed)
    jac = _with_rank(rng, n - 1, n, n - 2)
    previous = rng.standard_normal(n)
    previous /= np.linalg.norm(previous)
    t, ok = chain_kernels._tangent(jac, previous, chain_kernels._PREVIOUS)
    null = _numpy_null(jac)
    assert ok and null.shape[0] == 2
    expected = null.T @ (null @ previous)
    expected /= np.linalg.norm(expected)
    np.testing.assert_allclose(t, expected, atol=1e-10)
    t0, ok0 = chain_kernels._tangent(jac, np.zeros(n), chain_kernels._NO_PREVIOUS)
    assert ok0 and np.linalg.norm(t0) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(_projector(null) @ t0, t0, atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(st.integers(min_value=3, max_value=7), SEEDS)
def test_tangent_at_regular_points(n, seed):
    """At a regular point: the normalised cofactor vector, flipped to agree with `previous`."""
    rng = np.random.default_rng(seed)
    jac = rng.standard_normal((n - 1, n))
    v = _cofactor_vector(jac)
    v /= np.linalg.norm(v)
    t, ok = chain_kernels._tangent(jac, np.zeros(n), chain_kernels._NO_PREVIOUS)
    assert ok
    np.testing.assert_allclose(t, v, atol=1e-12)
    t, ok = chain_kernels._tangent(jac, -v, chain_kernels._PREVIOUS)
    assert ok
    np.testing.assert_allclose(t, -v, atol=1e-12)
