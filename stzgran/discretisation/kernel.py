"""The nonlocal creation kernel, applied in O(N).

ω(y) = (1/2ℓ) ∫_0^H ω0(y') exp(−|y − y'|/ℓ) dy' is the solution of

    ω − ℓ² ω'' = ω0   on (0, H),   ω'(0) = ω(0)/ℓ,   ω'(H) = −ω(H)/ℓ,

because the truncated exponential is that problem's Green's function. Discretising the
boundary-value problem with piecewise-linear finite elements gives tridiagonal matrices,

    (M + ℓ² S + ℓ B) ω = M ω0,

M the mass matrix, S the stiffness matrix and B = diag(1, 0, …, 0, 1) from the Robin
conditions. Applying the kernel is then one tridiagonal product and one tridiagonal solve,
O(N), instead of a dense O(N²) product; the nodal error is O(h²) for smooth ω0.

:meth:`KernelOperator.dense_quadrature_matrix` builds the straightforward baseline, a dense
matrix of the exact kernel integrated against the same piecewise-linear interpolant.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from stzgran.errors import SolverError
from stzgran.discretisation.mesh import Mesh


def tridiagonal_product(off, diag, f: np.ndarray) -> np.ndarray:
    """T f for the symmetric tridiagonal T with diagonal ``diag`` (shape (n,)) and
    off-diagonal ``off`` (shape (n − 1,)); f of shape (n,) or (n, k)."""
    f = np.asarray(f, dtype=float)
    out = diag.reshape((-1,) + (1,) * (f.ndim - 1)) * f
    off = np.reshape(off, (-1,) + (1,) * (f.ndim - 1))
    out[:-1] += off * f[1:]
    out[1:] += off * f[:-1]
    return out


def mass_matrix(mesh: Mesh):
    """P1 mass matrix M on a mesh as (off-diagonal, diagonal), shapes (N,) and (N + 1,)."""
    h = mesh.h
    diag = np.zeros(mesh.y.size)
    diag[:-1] += h / 3.0
    diag[1:] += h / 3.0
    return h / 6.0, diag


class KernelOperator:
    """The truncated exponential kernel K_ℓ on a mesh, as banded matrices.

    Parameters
    ----------
    mesh : Mesh
        Nodes of the layer, shape (N + 1,).
    ell : float
        Kernel range ℓ (> 0), same length unit as the mesh.

    Attributes
    ----------
    mass : tuple of ndarray
        (lower, diagonal, upper) of M, shapes (N,), (N + 1,), (N,).
    helmholtz : tuple of ndarray
        (lower, diagonal, upper) of A = M + ℓ² S + ℓ B.
    """

    def __init__(self, mesh: Mesh, ell: float):
        self.mesh = mesh
        self.ell = float(ell)
        h = mesh.h
        n = mesh.y.size
        m_off, m_diag = mass_matrix(mesh)
        s_diag = np.zeros(n)
        s_diag[:-1] += 1.0 / h
        s_diag[1:] += 1.0 / h
        s_off = -1.0 / h
        a_diag = m_diag + self.ell ** 2 * s_diag
        a_diag[0] += self.ell
        a_diag[-1] += self.ell
        a_off = m_off + self.ell ** 2 * s_off
        self.mass = (m_off, m_diag, m_off)
        self.helmholtz = (a_off, a_diag, a_off)
        dl, d, du, du2, ipiv, info = lapack.dgttrf(a_off, a_diag, a_off)
        if info != 0:
            raise SolverError("kernel matrix factorisation failed", status="singular")
        self._lu = (dl, d, du, du2, ipiv)

    @property
    def size(self) -> int:
        """Number of nodes, N + 1."""
        return self.mesh.y.size

    def mass_product(self, f: np.ndarray) -> np.ndarray:
        """M f for f of shape (N + 1,) or (N + 1, k)."""
        off, diag, _ = self.mass
        return tridiagonal_product(off, diag, f)

    def helmholtz_product(self, f: np.ndarray) -> np.ndarray:
        """A f for f of shape (N + 1,) or (N + 1, k)."""
        off, diag, _ = self.helmholtz
        return tridiagonal_product(off, diag, f)

    def solve_helmholtz(self, rhs: np.ndarray) -> np.ndarray:
        """A⁻¹ rhs, the tridiagonal solve (rhs of shape (N + 1,) or (N + 1, k))."""
        dl, d, du, du2, ipiv = self._lu
        x, info = lapack.dgttrs(dl, d, du, du2, ipiv, np.asarray(rhs, dtype=float))
        if info != 0:
            raise SolverError("kernel solve failed", status="lapack-error")
        return x

    def apply(self, f: np.ndarray) -> np.ndarray:
        """ω = K_ℓ[f] at the nodes, O(N): A⁻¹ M f.

        Parameters
        ----------
        f : ndarray, shape (N + 1,) or (N + 1, k)
            Nodal values of the source ω0.
        """
        return self.solve_helmholtz(self.mass_product(f))

    def dense_matrix(self) -> np.ndarray:
        """The discrete operator A⁻¹ M as a dense (N + 1, N + 1) array (tests only)."""
        return self.apply(np.eye(self.size))

    def dense_quadrature_matrix(self) -> np.ndarray:
        """Baseline: the exact kernel integrated against piecewise-linear f, dense O(N²).

        Row i holds the weights W_ij with ω_i = Σ_j W_ij f_j, where f is interpolated
        linearly between nodes and (1/2ℓ) exp(−|y_i − y'|/ℓ) is integrated exactly on each
        interval. This is the straightforward discretisation of the integral operator.
        """
        y = self.mesh.y
        ell = self.ell
        n = y.size
        W = np.zeros((n, n))
        left, right = y[:-1], y[1:]
        h = right - left
        for i, yi in enumerate(y):
            # On each interval, d = distance from yi to the near end, r = h/ℓ; the weights
            # of the two end values follow from ∫ (linear hat) · exp(−|yi − y'|/ℓ) dy'.
            near_left = left >= yi  # interval lies above yi: nearest end is its left end
            d = np.where(near_left, left - yi, yi - right) / ell
            r = h / ell
            em = np.exp(-d)
            one_minus = -np.expm1(-r)
            # Weight of the near-end value and of the far-end value, both × (1/2ℓ) · ℓ.
            g = one_minus / r
            w_near = em * (1.0 - g)
            w_far = em * (g - np.exp(-r))
            w_near *= 0.5
            w_far *= 0.5
            idx_left = np.arange(n - 1)
            idx_right = idx_left + 1
            near_idx = np.where(near_left, idx_left, idx_right)
            far_idx = np.where(near_left, idx_right, idx_left)
            np.add.at(W[i], near_idx, w_near)
            np.add.at(W[i], far_idx, w_far)
        return W
