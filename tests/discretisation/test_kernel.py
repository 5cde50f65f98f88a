"""The O(N) kernel against closed forms: constants, the exact eigenpair, the dense baseline."""

import numpy as np
import pytest

from stzgran.solvers.mesh import KernelOperator, graded_mesh, make_mesh, uniform_mesh
from stzgran.model import kernel_principal_eigenvalue

ELL = 0.99


def kernel_of_one(y, H, ell):
    """K_ℓ[1](y) = 1 − (exp(−y/ℓ) + exp(−(H − y)/ℓ))/2, exactly."""
    return 1.0 - 0.5 * (np.exp(-y / ell) + np.exp(-(H - y) / ell))


def measured_order(errors, Ns):
    return np.polyfit(np.log(Ns), np.log(errors), 1)[0]


@pytest.mark.parametrize("kind", ["uniform", "graded"])
@pytest.mark.parametrize("H", [0.5, 5.0, 40.0])
def test_kernel_of_constant_converges_at_second_order(kind, H):
    Ns = np.array([100, 200, 400, 800])
    errors = []
    mesh = None
    for N in Ns:
        mesh = make_mesh(kind, H, N)
        omega = KernelOperator(mesh, ELL).apply(np.ones(N + 1))
        errors.append(np.max(np.abs(omega - kernel_of_one(mesh.y, H, ELL))))
    assert measured_order(errors, Ns) == pytest.approx(-2.0, abs=0.1)
    # Nodal error of P1 elements: C (h/ℓ)², with C measured ≈ 0.01 on these cases.
    assert errors[-1] < 0.02 * (mesh.h.max() / ELL) ** 2


def test_principal_eigenpair_matches_closed_form():
    H = 3.0
    mesh = graded_mesh(H, 400)
    op = KernelOperator(mesh, ELL)
    kappa = kernel_principal_eigenvalue(H, ELL)
    # The exact eigenfunction cos(k (y − H/2)), with κ = 1/(1 + k²ℓ²).
    k = np.sqrt(1.0 / kappa - 1.0) / ELL
    phi = np.cos(k * (mesh.y - H / 2))
    assert np.max(np.abs(op.apply(phi) - kappa * phi)) < 1e-5
    eig = np.max(np.linalg.eigvals(op.apply(np.eye(mesh.y.size))).real)
    assert eig == pytest.approx(kappa, rel=1e-5)
    # The closed form satisfies its defining equation x tan x = H / 2ℓ.
    x = k * H / 2
    assert x * np.tan(x) == pytest.approx(H / (2 * ELL), rel=1e-12)


def test_principal_eigenvalue_limits():
    assert kernel_principal_eigenvalue(1e-6, 1.0) < 1e-5
    assert kernel_principal_eigenvalue(1e4, 1.0) > 0.9999
    values = [kernel_principal_eigenvalue(H, 1.0) for H in (0.1, 1, 10, 100)]
    assert np.all(np.diff(values) > 0)


def test_dense_quadrature_baseline_is_exact_for_linear_sources(dense_quadrature_matrix):
    # Product integration of the exact kernel is exact for piecewise-linear f.
    H = 4.0
    mesh = uniform_mesh(H, 64)
    W = dense_quadrature_matrix(mesh, ELL)
    assert np.max(np.abs(W @ np.ones(65) - kernel_of_one(mesh.y, H, ELL))) < 1e-13


def test_dense_and_fast_kernels_agree_to_discretisation_error(dense_quadrature_matrix):
    H = 5.0
    mesh = graded_mesh(H, 400)
    op = KernelOperator(mesh, ELL)
    f = np.sqrt(H - mesh.y)
    diff = np.max(np.abs(op.apply(f) - dense_quadrature_matrix(mesh, ELL) @ f))
    assert diff < 1e-4


def test_apply_accepts_several_columns():
    mesh = graded_mesh(2.0, 50)
    op = KernelOperator(mesh, ELL)
    F = np.random.default_rng(0).random((51, 3))
    np.testing.assert_allclose(op.apply(F)[:, 1], op.apply(F[:, 1]), rtol=1e-14)
