"""The kernel's threshold mode: the exact eigenfunction and the discrete eigenvalue κ_h.

At b = 0 the steady problem is the linear eigenproblem φ = G K_ℓ[φ]; its principal mode
is the start of Newton near H_stop (:mod:`stzgran.solvers.steady.starts`), and the
discrete principal eigenvalue κ_h moves the discrete threshold onto the exact one
(``match_threshold`` of :func:`stzgran.solvers.steady.system._system_for`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgttrf as _gttrf, dgttrs as _gttrs

from stzgran.discretisation.kernel import KernelOperator
from stzgran.model.stz import kernel_principal_eigenvalue


def _threshold_shape(y, H, ell, kappa):
    """The principal eigenfunction cos(k(y − H/2)) of K_ℓ on [0, H] (unnormalised).

    It is the exact shape at b = 0 (H = H_stop); κ1 = 1/(1 + k²ℓ²) is the principal
    eigenvalue (:func:`stzgran.model.stz.kernel_principal_eigenvalue`).
    """
    k = math.sqrt(1.0 / kappa - 1.0) / ell
    return np.cos(k * (y - H / 2.0))



#: Shift-invert iterations for the discrete principal eigenvectors (the shift, the exact
#: eigenvalue, is O(h²) from the discrete one, so each iteration gains ~ a factor h²).
_EIGEN_ITER = 2


def discrete_threshold_eigenvalue(op: KernelOperator, free) -> float:
    """κ_h: the largest eigenvalue of A⁻¹ M D, the discrete kernel at b = 0.

    At b = 0 the discrete equations are φ_i = (γs/c) ψ_i on the free nodes, φ = 0 where
    σ = 0 (D = diag(free)), and A ψ = ζ M φ: the layer is at its discrete threshold when
    the gain G = γζ s/c equals 1/κ_h. The right (A ψ = λ M D ψ) and left
    (A v = λ D M v) eigenvectors come from shift-invert iteration with the exact eigenvalue
    1/κ1 as shift and the exact eigenfunction as start, O(N) per iteration; λ = 1/κ_h is
    their two-sided quotient vᵀAψ / vᵀMDψ, stationary in both vectors, with vᵀAψ summed as
    ℓ² Σ (Δv Δψ)/h + vᵀMψ + ℓ(v₀ψ₀ + v_Nψ_N): every term is positive-definite in form, so
    the quotient does not suffer the cancellation of entries ~ℓ²/h_N (which near H_stop,
    amplified by 1/(H/H_stop − 1), would dominate the error of u(H) at large N).

    Parameters
    ----------
    op : KernelOperator
        Kernel on the mesh, N + 1 nodes.
    free : ndarray of bool, shape (N + 1,)
        Nodes with σ > 0.
    """
    mesh = op.mesh
    kappa = kernel_principal_eigenvalue(mesh.H, op.ell)
    shift = 1.0 / kappa
    d = np.asarray(free, dtype=float)
    a_off, a_diag, _ = op.helmholtz
    m_off, m_diag, _ = op.mass
    # (A − shift·M D): column j of M D is column j of M times d_j.
    diag = a_diag - shift * m_diag * d
    lower = a_off - shift * m_off * d[:-1]  # entry (i + 1, i)
    upper = a_off - shift * m_off * d[1:]   # entry (i, i + 1)
    dl, dd, du, du2, ipiv, info = _gttrf(lower, diag, upper)
    if info != 0:
        return kappa  # singular shift: the discrete eigenvalue is the exact one
    psi = _threshold_shape(mesh.y, mesh.H, op.ell, kappa)
    v = psi.copy()
    for _ in range(_EIGEN_ITER):
        psi, info_r = _gttrs(dl, dd, du, du2, ipiv, op.mass_product(d * psi))
        v, info_l = _gttrs(dl, dd, du, du2, ipiv, d * op.mass_product(v), trans="T")
        if info_r != 0 or info_l != 0 or not (np.all(np.isfinite(psi))
                                               and np.all(np.isfinite(v))):
            return kappa
        psi /= float(np.max(np.abs(psi)))
        v /= float(np.max(np.abs(v)))
    ell = op.ell
    form = (ell * ell * float(np.sum(np.diff(v) * np.diff(psi) / mesh.h))
            + float(v @ op.mass_product(psi)) + ell * (v[0] * psi[0] + v[-1] * psi[-1]))
    return float(v @ op.mass_product(d * psi)) / form

