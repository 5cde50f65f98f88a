"""Chebyshev collocation on [0, 1]: nodes, differentiation, quadrature, interpolation.

The spectral steady solver (:mod:`stzgran.solvers.steady.spectral`) collocates its
equations at the Chebyshev–Gauss–Lobatto points of a variable s ∈ [0, 1]. This module
holds the discretisation only: the points, the differentiation matrix (Trefethen,
*Spectral Methods in MATLAB*, SIAM 2000, ch. 6, with the negative-sum trick for the
diagonal), Clenshaw–Curtis weights, the cumulative-integral matrix, and barycentric
interpolation (Berrut & Trefethen, SIAM Rev. 46, 501, 2004), all exact for polynomials of
degree n and all O(n²) or O(n³) dense operations on n + 1 ≤ :data:`MAX_DEGREE` + 1 points.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from stzgran.errors import InputError

#: Highest polynomial degree accepted: the differentiation matrix's entries grow as n²
#: and its rounding as eps n² (eps n⁴ for second derivatives), so beyond a few hundred
#: points a dense collocation loses more digits to rounding than it gains.
MAX_DEGREE = 512


def _check_degree(n: int) -> int:
    n = int(n)
    if not 2 <= n <= MAX_DEGREE:
        raise InputError(f"Chebyshev degree must be in 2 … {MAX_DEGREE}, got {n}")
    return n


@lru_cache(maxsize=64)
def _basis(n: int):
    """Points s_j = (1 − cos(πj/n))/2, j = 0 … n (ascending), and barycentric weights."""
    j = np.arange(n + 1)
    # sin² form of (1 − cos(πj/n))/2: exact 0 and 1 at the ends, and s_j + s_{n−j} = 1
    # to 2 ulp inside (the cos form loses the small points to cancellation).
    s = np.sin(0.5 * np.pi * j / n) ** 2
    weights = (-1.0) ** j
    weights[0] *= 0.5
    weights[-1] *= 0.5
    return s, weights


def points(n: int) -> np.ndarray:
    """The n + 1 Chebyshev–Gauss–Lobatto points on [0, 1], ascending; shape (n + 1,)."""
    s, _ = _basis(_check_degree(n))
    return s.copy()


@lru_cache(maxsize=64)
def _differentiation(n: int) -> np.ndarray:
    s, w = _basis(n)
    diff = s[:, None] - s[None, :]
    np.fill_diagonal(diff, 1.0)
    D = (w[None, :] / w[:, None]) / diff
    np.fill_diagonal(D, 0.0)
    # Negative-sum trick: each diagonal entry is minus its row's off-diagonal sum, so D
    # annihilates constants up to the rounding of that sum (~eps max|D|), which keeps
    # the diagonal's error at eps n² instead of the eps n⁴ of the closed-form entries.
    np.fill_diagonal(D, -D.sum(axis=1))
    D.setflags(write=False)
    return D


def differentiation_matrix(n: int) -> np.ndarray:
    """d/ds on the points of :func:`points`; shape (n + 1, n + 1), read-only."""
    return _differentiation(_check_degree(n))


@lru_cache(maxsize=64)
def _cumulative(n: int) -> np.ndarray:
    s, _ = _basis(n)
    x = 2.0 * s - 1.0
    cheb = np.polynomial.chebyshev
    V = cheb.chebvander(x, n + 1)                       # T_0 … T_{n+1} at the points
    # ∫_{-1}^x T_k = T_{k+1}/(2(k+1)) − T_{k−1}/(2(k−1)) + const (k ≥ 2); T_0 → T_1 + 1,
    # T_1 → (T_2 − 1)/4; the constants make every integral vanish at x = −1.
    k = np.arange(n + 1)
    integral = np.empty((n + 1, n + 1))
    integral[:, 0] = V[:, 1] + 1.0
    integral[:, 1] = 0.25 * (V[:, 2] - 1.0)
    kk = k[2:]
    at_minus_one = (-1.0) ** (kk + 1) / (2 * (kk + 1)) - (-1.0) ** (kk - 1) / (2 * (kk - 1))
    integral[:, 2:] = (V[:, kk + 1] / (2 * (kk + 1)) - V[:, kk - 1] / (2 * (kk - 1))
                       - at_minus_one)
    # ds = dx/2; coefficients from values by solving with the degree-n Vandermonde.
    Q = 0.5 * np.linalg.solve(V[:, :n + 1].T, integral.T).T
    Q[0] = 0.0          # ∫_0^0: exactly, not the ~1e-15 the solve leaves
    Q.setflags(write=False)
    return Q


def cumulative_integral_matrix(n: int) -> np.ndarray:
    """Q with (Q f)_j = ∫_0^{s_j} f ds for the interpolant of f; shape (n + 1, n + 1)."""
    return _cumulative(_check_degree(n))


def clenshaw_curtis_weights(n: int) -> np.ndarray:
    """Weights with Σ w_j f_j = ∫_0^1 f ds for the interpolant of f; shape (n + 1,)."""
    return cumulative_integral_matrix(n)[-1].copy()


def interpolate(n: int, values, targets) -> np.ndarray:
    """The degree-n interpolant of ``values`` (shape (n + 1, …)) at ``targets`` in [0, 1].

    Barycentric formula of the second kind: stable for any target, exact at the nodes.
    Returns shape (len(targets), …).
    """
    s, w = _basis(_check_degree(n))
    values = np.asarray(values, dtype=float)
    targets = np.atleast_1d(np.asarray(targets, dtype=float))
    diff = targets[:, None] - s[None, :]
    exact = diff == 0.0
    diff[exact] = 1.0
    terms = w[None, :] / diff
    flat = values.reshape(n + 1, -1)
    out = (terms @ flat) / terms.sum(axis=1)[:, None]
    rows, cols = np.nonzero(exact)
    out[rows] = flat[cols]
    return out.reshape((targets.size,) + values.shape[1:])


@lru_cache(maxsize=128)
def _resample(n_from: int, n_to: int) -> np.ndarray:
    eye = np.eye(n_from + 1)
    M = interpolate(n_from, eye, points(n_to))
    M.setflags(write=False)
    return M


def resample_matrix(n_from: int, n_to: int) -> np.ndarray:
    """Values at the degree-n_from points → the interpolant at the degree-n_to points;
    shape (n_to + 1, n_from + 1), read-only (cached: levels reuse it)."""
    return _resample(_check_degree(n_from), _check_degree(n_to))
