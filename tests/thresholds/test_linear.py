"""The linear method: principal eigenvalue of the discretised kernel, and its threshold."""

import math

import mpmath
import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import brentq

from stzgran.status import InputError
from stzgran.solvers.mesh import KernelOperator, graded_mesh, uniform_mesh
from stzgran.solvers.thresholds import (
    LINEAR_N, LinearPredicate, default_intervals, discrete_nu, find_threshold, hstop_at,
    hstop_sweep, principal_eigenpair, robin_pencil,
)
from stzgran.parameters import STZParameters
from stzgran.model import coulomb_angle, hstop_exact

ELL = 0.99
PAPER = STZParameters()
OTHERS = [
    STZParameters(gamma=5.0, mu=2.0, ell=1.5),
    STZParameters(gamma=2.0, mu=1.0, ell=0.3),
    STZParameters(gamma=20.0, mu=0.5, ell=5.0),
]


def exact_nu(H, ell):
    """ν = (kℓ)² with x = kH/2 the root in (0, π/2) of x tan x = H/(2ℓ), computed here
    without forming 1/κ − 1 (which cancels for H ≫ ℓ)."""
    beta = H / (2 * ell)
    x = brentq(lambda x: x * math.sin(x) - beta * math.cos(x), 0.0, math.pi / 2,
               xtol=1e-300, rtol=1e-15, maxiter=500)
    return (2 * x * ell / H) ** 2


def test_pencil_is_the_kernel_operators_discretisation():
    for mesh in (uniform_mesh(3.0, 37), graded_mesh(7.0, 50)):
        op = KernelOperator(mesh, ELL)
        (s_off, s_diag), (m_off, m_diag) = robin_pencil(mesh, ELL)
        np.testing.assert_allclose(m_diag + s_diag, op.helmholtz[1], rtol=1e-15)
        np.testing.assert_allclose(m_off + s_off, op.helmholtz[0], rtol=1e-14)
        np.testing.assert_allclose(m_diag, op.mass[1], rtol=1e-15)
        np.testing.assert_allclose(m_off, op.mass[0], rtol=1e-15)


@pytest.mark.parametrize("kind", ["uniform", "graded"])
@pytest.mark.parametrize("H", [0.05, 1.7, 25.0])
def test_principal_eigenvalue_equals_dense_eigenvalue_of_K_h(kind, H):
    mesh = uniform_mesh(H, 60) if kind == "uniform" else graded_mesh(H, 60)
    K = KernelOperator(mesh, ELL).apply(np.eye(mesh.y.size))
    kappa_dense = np.max(np.linalg.eigvals(K).real)
    nu, vector = principal_eigenpair(mesh, ELL)
    kappa = 1.0 / (1.0 + nu)
    assert kappa == pytest.approx(kappa_dense, rel=1e-12)
    # Eigenvector of K_h too, positive (Perron), M-normalised.
    np.testing.assert_allclose(K @ vector, kappa * vector, rtol=1e-10, atol=1e-12)
    assert np.all(vector > 0)
    (_, _), (m_off, m_diag) = robin_pencil(mesh, ELL)
    mass = np.diag(m_diag) + np.diag(m_off, 1) + np.diag(m_off, -1)
    assert vector @ mass @ vector == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("H", [1e-4, 0.3, 1.74, 18.4, 1e3, 1e5])
def test_second_order_and_richardson_fourth_order(H):
    nu = exact_nu(H, ELL)
    Ns = np.array([25, 50, 100, 200])
    raw = np.array([discrete_nu(H, ELL, N) / nu - 1 for N in Ns])
    # Uniform P1: ν_h = ν (1 + (kh)²/12 + …); kh ≤ π/N whatever H/ℓ.
    orders = np.log2(raw[:-1] / raw[1:])
    np.testing.assert_allclose(orders, 2.0, atol=0.01)
    assert np.all(raw > 0) and raw[-1] < (math.pi / Ns[-1]) ** 2 / 12 * 1.01
    # LinearPredicate's Richardson step, (4 ν_2N − ν_N)/3
    rich = np.array([(4 * discrete_nu(H, ELL, 2 * N) - discrete_nu(H, ELL, N)) / 3 / nu - 1
                     for N in Ns])
    # The remainder is ν (2kh)⁴/1440 ≤ (2π/N)⁴/1440 (derived from the uniform-mesh P1
    # dispersion relation); measured 3.9e-11 at N = 200, H = 18.4.
    assert np.all(np.abs(rich) <= (2 * math.pi / Ns) ** 4 / 1440 * 1.05 + 4e-15)
    big = np.abs(rich) > 1e-13  # above rounding: check the order
    if big.sum() >= 2:
        assert np.all(np.log2(np.abs(rich[big][:-1] / rich[big][1:])) > 3.8)


def test_eigenvector_is_the_closed_form_cosine():
    H = 4.0
    mesh = uniform_mesh(H, 400)
    _, vector = principal_eigenpair(mesh, ELL)
    k = math.sqrt(exact_nu(H, ELL)) / ELL
    phi = np.cos(k * (mesh.y - H / 2))
    phi *= vector[200] / phi[200]
    # Nodal error O(h²) = O((kh)²): (π/400)² = 6e-6.
    assert np.max(np.abs(vector - phi)) / np.max(phi) < 5e-6


def test_predicate_is_signed_smooth_and_monotone():
    theta = 24.0
    A_minus_1 = float(np.tan(np.radians(theta)) * PAPER.gamma
                      * np.tanh(PAPER.mu * np.tan(np.radians(theta)))) - 1
    f = LinearPredicate(A_minus_1, PAPER.ell)
    H0 = hstop_exact(theta, PAPER)
    Hs = H0 * np.linspace(0.99, 1.01, 21)
    values = np.array([f(H) for H in Hs])
    assert np.all(np.diff(values) > 0)
    assert values[0] < 0 < values[-1]
    # Simple root: H f'(H) at H_stop is O(1) (measured 0.58), the curvature mild, so a
    # linear fit through ±1 % of samples hits H_stop to O(1e-4) (measured 3e-5).
    slope, icpt = np.polyfit(Hs - H0, values, 1)
    assert slope * H0 > 0.1
    assert abs(-icpt / slope) / H0 < 2e-4


@pytest.mark.parametrize("p", [PAPER] + OTHERS)
def test_linear_threshold_within_1e6_of_exact_from_phi_plus_02_to_60(p):
    phi = coulomb_angle(p)
    thetas = np.concatenate([[phi + 0.2, phi + 0.5], np.linspace(phi + 1.0, 60.0, 10)])
    for res in hstop_sweep(thetas, p, "linear"):
        exact = hstop_exact(res.theta_deg, p)
        err = abs(res.hstop / exact - 1)
        # Goal 1e-6; Richardson at N = 200 leaves ≤ (2π/200)⁴/1440 ≈ 7e-10.
        assert err < 1e-9
        # The reported estimate covers the actual error.
        assert err <= res.rel_error_estimate
        assert res.rel_error_estimate < 2e-8


def test_linear_meets_its_tolerance_with_a_fine_mesh():
    # At loose rtol the root finder's bound dominates; the root is still within rtol.
    for rtol in (1e-3, 1e-6):
        res = hstop_at(21.0, PAPER, "linear", rtol=rtol)
        assert res.bracket_hi / res.bracket_lo - 1 <= rtol
        assert abs(res.hstop / hstop_exact(21.0, PAPER) - 1) < rtol
    # Without Richardson on a coarse mesh the discretisation error shows (≈ (kh)²/12 at
    # N = 20), and the root is the discrete threshold: the same P1 pencil assembled here
    # and solved by a dense generalised eigen-solver agrees with it.
    excess = gain_minus_one_mp(20.0, PAPER)
    raw = find_threshold(lambda H: excess - discrete_nu(H, PAPER.ell, 20), 1.0, 1e-12).hstop
    dense = brentq(lambda H: excess - dense_p1_nu(H, PAPER.ell, 20), 1.0, 20.0,
                   xtol=1e-14, rtol=1e-15)
    assert raw == pytest.approx(dense, rel=1e-11)
    assert 1e-4 < abs(raw / hstop_exact(20.0, PAPER) - 1) < 2e-3


def gain_minus_one_mp(theta_deg, p):
    """A(θ) − 1 = γ tanθ tanh(μ tanθ) − 1 in 30-digit arithmetic (not linear_gain)."""
    with mpmath.workdps(30):
        z = mpmath.tan(mpmath.mpf(theta_deg) * mpmath.pi / 180)
        return float(mpmath.mpf(p.gamma) * z * mpmath.tanh(mpmath.mpf(p.mu) * z) - 1)


def dense_p1_nu(H, ell, N):
    """Smallest ν of (ℓ²S + ℓB) w = ν M w on N uniform P1 elements of [0, H], assembled
    element by element and solved densely (scipy.linalg.eigh)."""
    h, n = H / N, N + 1
    M, K = np.zeros((n, n)), np.zeros((n, n))
    for e in range(N):
        idx = np.ix_([e, e + 1], [e, e + 1])
        M[idx] += h / 6 * np.array([[2.0, 1.0], [1.0, 2.0]])
        K[idx] += ell ** 2 / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
    K[0, 0] += ell
    K[-1, -1] += ell
    return scipy.linalg.eigh(K, M, eigvals_only=True, subset_by_index=[0, 0])[0]


def test_linear_at_extreme_heights():
    # Just above Φ (H ~ 1e4 ℓ) and near 90° (H ~ 1e-4 ℓ): still within 1e-9.
    phi = coulomb_angle(PAPER)
    for theta in (phi + 1e-5, 89.9):
        res = hstop_at(theta, PAPER, "linear")
        assert res.ok
        assert res.hstop == pytest.approx(hstop_exact(theta, PAPER), rel=1e-9)


def test_bad_N():
    with pytest.raises(InputError, match="N must be an integer"):
        hstop_at(24.0, PAPER, "linear", N=3)
    with pytest.raises(InputError, match="N must be an integer"):
        hstop_at(24.0, PAPER, "linear", N=10.5)


def test_default_mesh_is_documented_value():
    import importlib

    cli_hstop = importlib.import_module("stzgran.studies.hstop")
    assert cli_hstop.DEFAULT_N["linear"] == LINEAR_N == default_intervals("linear")
    assert cli_hstop.DEFAULT_N["nonlinear"] == default_intervals("nonlinear")
