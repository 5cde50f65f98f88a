"""Chebyshev collocation on [0, 1] against closed forms and independent references.

Guards the claims of :mod:`stzgran.solvers.mesh`: the Gauss–Lobatto points
(ascending, exact ends, symmetric); the differentiation matrix (exact for degree ≤ n,
annihilates constants, geometric convergence for analytic functions, read-only); the
cumulative-integral matrix and Clenshaw–Curtis weights (exact for degree ≤ n, the weights
equal to the classical cosine-sum formula); barycentric interpolation (exact at the nodes,
exact for degree ≤ n, vector values); the resampling matrix (equal to interpolation,
read-only).
"""

import numpy as np
import pytest
from numpy.polynomial import Chebyshev

from stzgran.solvers import mesh as cheb
from stzgran.solvers.mesh import chebyshev_interpolate

DEGREES = [2, 3, 8, 17, 32]


def random_polynomial(n, seed):
    """A random degree-n polynomial on [0, 1], coefficients O(1) in the Chebyshev basis."""
    rng = np.random.default_rng(seed)
    return Chebyshev(rng.standard_normal(n + 1), domain=[0.0, 1.0])


def relative_error(approx, exact):
    return np.max(np.abs(approx - exact)) / np.max(np.abs(exact))


def classical_clenshaw_curtis(n):
    """CC weights on [0, 1] from the cosine sum on [−1, 1] (Waldvogel, BIT 46, 2006):
    w_j = (c_j/n)(1 − Σ_{k=1}^{⌊n/2⌋} b_k cos(2kθ_j)/(4k² − 1)), θ_j = jπ/n, c_j = 1 at the
    ends and 2 inside, b_k = 1 for k = n/2 and 2 otherwise; nodes x_j = cos θ_j map to
    s_j = (1 − x_j)/2 (same order), weights halve."""
    theta = np.pi * np.arange(n + 1) / n
    total = np.ones(n + 1)
    for k in range(1, n // 2 + 1):
        b = 1.0 if 2 * k == n else 2.0
        total -= b * np.cos(2 * k * theta) / (4 * k * k - 1)
    c = np.full(n + 1, 2.0)
    c[0] = c[-1] = 1.0
    return 0.5 * c * total / n


@pytest.mark.parametrize("n", DEGREES + [512])
def test_points_are_ascending_symmetric_gauss_lobatto(n):
    s = cheb.chebyshev(n)[0]
    assert s.shape == (n + 1,)
    assert s[0] == 0.0 and s[-1] == 1.0
    assert np.all(np.diff(s) > 0.0)
    np.testing.assert_allclose(s, 0.5 * (1.0 - np.cos(np.pi * np.arange(n + 1) / n)),
                               rtol=0.0, atol=2.3e-16)             # 1 ulp near 1
    # Symmetric to 2 ulp of 1 (not bitwise: sin² + cos² rounds; at even n the middle
    # point is 0.5000000000000001).
    np.testing.assert_allclose(s + s[::-1], 1.0, rtol=0.0, atol=4.5e-16)


@pytest.mark.parametrize("n", DEGREES)
def test_differentiation_is_exact_for_degree_n(n):
    p = random_polynomial(n, seed=n)
    s = cheb.chebyshev(n)[0]
    D = cheb.chebyshev(n)[2]
    assert D.shape == (n + 1, n + 1)
    assert relative_error(D @ p(s), p.deriv()(s)) < 1e-12


@pytest.mark.parametrize("n", DEGREES)
def test_differentiation_annihilates_constants(n):
    # To rounding of the entries, eps max|D| ~ eps n² (the negative-sum diagonal sums in
    # another order than a matrix-vector product): ≤ 7e-16 for n = 2, ≤ 6e-13 for n = 32.
    D = cheb.chebyshev(n)[2]
    eps = np.finfo(float).eps
    assert np.max(np.abs(D @ np.full(n + 1, 3.0))) < 4.0 * eps * np.max(np.abs(D)) * 3.0


def test_differentiation_converges_geometrically_for_analytic_function():
    errors = {}
    for n in (16, 32):
        s = cheb.chebyshev(n)[0]
        f = np.exp(np.sin(3.0 * s))
        exact = 3.0 * np.cos(3.0 * s) * f
        errors[n] = np.max(np.abs(cheb.chebyshev(n)[2] @ f - exact))
    assert errors[32] < 1e-10
    assert errors[16] > 1e-8          # not converged at 16: the comparison means something
    assert errors[32] < 1e-3 * errors[16]


def test_differentiation_matrix_is_read_only():
    D = cheb.chebyshev(8)[2]
    with pytest.raises(ValueError):
        D[0, 0] = 1.0


@pytest.mark.parametrize("n", DEGREES)
def test_cumulative_integral_is_exact_for_degree_n(n):
    p = random_polynomial(n, seed=100 + n)
    s = cheb.chebyshev(n)[0]
    Q = cheb.chebyshev(n)[3]
    assert Q.shape == (n + 1, n + 1)
    assert np.all(Q[0] == 0.0)
    exact = p.integ(lbnd=0.0)(s)
    assert np.max(np.abs(Q @ p(s) - exact)) < 1e-13 * np.max(np.abs(p(s)))


@pytest.mark.parametrize("n", DEGREES)
def test_clenshaw_curtis_weights_match_the_classical_formula(n):
    w = cheb.chebyshev(n)[3][-1]
    assert w.shape == (n + 1,)
    assert np.all(w > 0.0)
    assert abs(w.sum() - 1.0) < 1e-14
    # Absolute: the end weights ~ 1/(2n²) carry an absolute rounding ~ 4e-16 (measured).
    np.testing.assert_allclose(w, classical_clenshaw_curtis(n), rtol=0.0, atol=1e-15)
    # Exact for degree n (and n + 1 for even n, by symmetry; not claimed, not tested).
    p = random_polynomial(n, seed=200 + n)
    P = p.integ(lbnd=0.0)
    values = p(cheb.chebyshev(n)[0])
    assert abs(w @ values - P(1.0)) < 1e-13 * np.max(np.abs(values))


@pytest.mark.parametrize("n", DEGREES)
def test_interpolate_is_exact_at_nodes_and_for_degree_n(n):
    s = cheb.chebyshev(n)[0]
    p = random_polynomial(n, seed=300 + n)
    values = p(s)
    assert np.array_equal(chebyshev_interpolate(n, values, s), values)
    targets = np.random.default_rng(n).uniform(0.0, 1.0, 50)
    out = chebyshev_interpolate(n, values, targets)
    assert out.shape == (50,)
    assert relative_error(out, p(targets)) < 1e-13


def test_interpolate_vector_values():
    n, k = 12, 3
    s = cheb.chebyshev(n)[0]
    polys = [random_polynomial(n, seed=400 + i) for i in range(k)]
    values = np.stack([p(s) for p in polys], axis=1)
    assert values.shape == (n + 1, k)
    targets = np.concatenate([np.linspace(0.0, 1.0, 7), s[3:5]])   # includes nodes
    out = chebyshev_interpolate(n, values, targets)
    assert out.shape == (targets.size, k)
    for i, p in enumerate(polys):
        assert relative_error(out[:, i], p(targets)) < 1e-13
        np.testing.assert_allclose(out[:, i], chebyshev_interpolate(n, values[:, i], targets),
                                   rtol=0.0, atol=1e-15 * np.max(np.abs(values)))


@pytest.mark.parametrize("n_from, n_to", [(8, 16), (16, 8), (10, 10), (5, 32)])
def test_resample_matrix_equals_interpolation(n_from, n_to):
    M = cheb.resample_matrix(n_from, n_to)
    assert M.shape == (n_to + 1, n_from + 1)
    f = np.cos(2.0 * cheb.chebyshev(n_from)[0]) + cheb.chebyshev(n_from)[0] ** 3
    np.testing.assert_allclose(M @ f, chebyshev_interpolate(n_from, f, cheb.chebyshev(n_to)[0]),
                               rtol=0.0, atol=1e-14)
    if n_from == n_to:
        np.testing.assert_array_equal(M, np.eye(n_from + 1))
    with pytest.raises(ValueError):
        M[0, 0] = 2.0
