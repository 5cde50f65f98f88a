"""Closed forms of the paper (scenes 1, 2 and the exact threshold) against their definitions."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import newton

from stzgran.solvers.dynamics import integrate_shear_cell, late_slope
from stzgran.parameters import PAPER_PARAMETERS, STZParameters
from stzgran.status import InputError
from stzgran.model import (
    MAX_MU_ZETA,
    bagnold_coefficient,
    coulomb_angle,
    empirical_hstop,
    exponential_hstop,
    hstop_exact,
    kernel_principal_eigenvalue,
    linear_gain,
    local_profile,
    ngf_hstop,
    shear_cell,
    shear_stress,
    stress_ratio,
)

P = PAPER_PARAMETERS


def steady_residuals(Delta, T, rate, omega, sigma, zeta, params: STZParameters):
    """Residuals (ε̇ − E0 √T (s − Δ c), ε̇ − γ ω Δ, σ ε̇ − α T^{3/2}) of the steady state, Λ = 1,
    written out here from the paper's equations."""
    mz = params.mu * zeta
    r_rate = rate - params.E0 * np.sqrt(np.maximum(T, 0.0)) * (np.sinh(mz) - Delta * np.cosh(mz))
    r_bias = rate - params.gamma * omega * Delta
    r_temp = sigma * rate - params.alpha * np.maximum(T, 0.0) ** 1.5
    return r_rate, r_bias, r_temp
positive = st.floats(min_value=0.05, max_value=50.0, allow_nan=False)


def test_coulomb_angle_of_the_paper():
    phi = coulomb_angle(P)
    # Independent root: Newton on the paper's form tanh(μt) − 1/(γt), from another start.
    t = newton(lambda t: math.tanh(P.mu * t) - 1.0 / (P.gamma * t), 0.5, tol=1e-15,
               maxiter=100)
    assert phi == pytest.approx(math.degrees(math.atan(t)), abs=1e-10)
    assert phi == pytest.approx(17.79, abs=0.01)
    tan_phi = math.tan(math.radians(phi))
    assert math.tanh(P.mu * tan_phi) - 1.0 / (P.gamma * tan_phi) == pytest.approx(0, abs=1e-14)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(gamma=positive, mu=positive)
def test_coulomb_angle_solves_its_equation(gamma, mu):
    params = STZParameters(gamma=gamma, mu=mu)
    t = math.tan(math.radians(coulomb_angle(params)))
    assert gamma * t * math.tanh(mu * t) == pytest.approx(1.0, rel=1e-12)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(gamma=positive, mu=positive, theta=st.floats(min_value=0.5, max_value=89.5))
def test_shear_cell_flows_iff_above_coulomb_angle(gamma, mu, theta):
    params = STZParameters(gamma=gamma, mu=mu)
    phi = coulomb_angle(params)
    if abs(theta - phi) < 1e-9:
        return
    try:
        state = shear_cell(theta, params)
    except InputError as exc:  # rates overflow double precision: refused, tested below
        assert "overflow" in str(exc)
        assert mu * math.tan(math.radians(theta)) > MAX_MU_ZETA
        return
    assert state.flows == (theta > phi)
    assert (bagnold_coefficient(state.zeta, params) > 0) == state.flows


def test_shear_cell_flowing_branch_solves_the_steady_equations():
    theta = 24.0
    state = shear_cell(theta, P)
    zeta = state.zeta
    for sigma in (0.1, 1.0, 7.5):
        T = state.temperature_per_stress * sigma
        rate = state.strain_rate_per_sqrt_stress * math.sqrt(sigma)
        omega = zeta * rate  # uniform: ω = ω0 = σ ε̇ / P
        residuals = steady_residuals(state.Delta, T, rate, omega, sigma, zeta, P)
        assert np.max(np.abs(residuals)) < 1e-14 * max(1.0, sigma)
    # Stable flowing branch: Δ < tanh(μζ).
    assert state.Delta < math.tanh(P.mu * zeta)


def test_bagnold_scaling_in_the_local_profile():
    prof = local_profile(26.0, 30.0, np.linspace(0, 29.0, 50), P)
    sigma = shear_stress(prof.y, 30.0, 26.0)
    ratio_T = prof.T / sigma
    ratio_rate = prof.strain_rate / np.sqrt(sigma)
    assert np.ptp(ratio_T) < 1e-14 * ratio_T.mean()
    assert np.ptp(ratio_rate) < 1e-14 * ratio_rate.mean()
    # T linear in depth.
    assert np.max(np.abs(np.diff(prof.T, 2))) < 1e-12


def test_local_profile_solves_the_steady_equations_and_du_dy():
    H, theta = 12.0, 25.0
    y = np.linspace(0, H, 2001)
    prof = local_profile(theta, H, y, P)
    zeta = float(stress_ratio(theta))
    res = steady_residuals(prof.Delta, prof.T, prof.strain_rate, prof.omega,
                           shear_stress(y, H, theta), zeta, P)
    assert max(np.max(np.abs(r)) for r in res) < 1e-13
    assert prof.u[0] == 0.0
    # du/dy = 2 ε̇: compare a centred difference away from the surface singularity.
    du = np.gradient(prof.u, y)[100:1800]
    np.testing.assert_allclose(du, 2 * prof.strain_rate[100:1800], rtol=1e-4)


def test_surface_velocity_scales_as_H_to_three_halves():
    Hs = np.array([5.0, 10.0, 20.0, 80.0])
    uH = np.array([local_profile(24.0, H, [H], P).u[0] for H in Hs])
    slope = np.polyfit(np.log(Hs), np.log(uH), 1)[0]
    assert slope == pytest.approx(1.5, abs=1e-12)
    # Shape u(y) ∝ H^{3/2} − (H − y)^{3/2}.
    y = np.linspace(0, 10.0, 11)
    u = local_profile(24.0, 10.0, y, P).u
    shape = 10.0 ** 1.5 - (10.0 - y) ** 1.5
    np.testing.assert_allclose(u[1:] / shape[1:], u[-1] / shape[-1], rtol=1e-13)


def test_jammed_below_coulomb_angle():
    prof = local_profile(15.0, 10.0, np.linspace(0, 10, 5), P)
    assert not prof.flows
    assert np.all(prof.strain_rate == 0) and np.all(prof.T == 0) and np.all(prof.u == 0)


def test_force_rescaling_invariance():
    # The paper: forces F → F/F0 with t → t √F0 leave trajectories unchanged, so T ∝ σ,
    # ε̇ ∝ √σ and Δ is unchanged when all stresses are scaled (here via ρg → λ ρg,
    # equivalent to scaling σ and P by λ at fixed y).
    theta, H = 27.0, 8.0
    y = np.linspace(0, H, 9)
    base = local_profile(theta, H, y, P)
    lam = 3.7
    zeta = float(stress_ratio(theta))
    sigma = lam * shear_stress(y, H, theta)
    T = lam * base.T
    rate = math.sqrt(lam) * base.strain_rate
    res = steady_residuals(base.Delta, T, rate, zeta * rate, sigma, zeta, P)
    assert max(np.max(np.abs(r)) for r in res) < 1e-13


def test_E0_and_alpha_set_only_the_velocity_and_temperature_scales():
    theta, H = 24.0, 10.0
    y = np.linspace(0, H, 11)
    base = local_profile(theta, H, y, P)
    other = local_profile(theta, H, y, P.with_(E0=2.5, alpha=0.3))
    np.testing.assert_allclose(other.u, base.u * 2.5 ** 1.5 / math.sqrt(0.3), rtol=1e-13)
    np.testing.assert_allclose(other.T, base.T * 2.5 / 0.3, rtol=1e-13)
    np.testing.assert_allclose(other.Delta, base.Delta, rtol=1e-15)


@pytest.mark.parametrize("E0, alpha", [(1.0, 1.0), (2.5, 0.3), (0.2, 5.0)])
def test_integrated_shear_cell_yields_at_the_same_angle_for_any_E0_alpha(E0, alpha):
    # The shear-cell ODEs read E0 and α (rates ∝ E0^{3/2}/√α); the yield angle must not.
    # 0.1° on either side of Φ: flowing branch Δ = 1/(γζ) above (measured to 6e-14),
    # algebraic arrest T ~ t^-2 below (slopes −1.94 … −2.00 at t = 1e6 … 1e7).
    p = P.with_(E0=E0, alpha=alpha)
    phi = coulomb_angle(P)
    above = integrate_shear_cell(phi + 0.1, 1.0, p, 1e6, n_out=40)
    exact = shear_cell(phi + 0.1, p)
    assert above.Delta[-1] == pytest.approx(exact.Delta, rel=1e-11)
    assert above.T[-1] == pytest.approx(exact.temperature_per_stress, rel=1e-10)
    below = integrate_shear_cell(phi - 0.1, 1.0, p, 1e7, n_out=40)
    assert below.strain_rate[-1] < 1e-10 * below.strain_rate.max()
    assert late_slope(below.t, below.T, 1e6) == pytest.approx(-2.0, abs=0.1)


def test_exact_hstop_is_the_threshold_of_the_linear_problem():
    for theta in (18.5, 21.0, 24.0, 30.0, 45.0):
        h = hstop_exact(theta, P)
        gain = float(linear_gain(stress_ratio(theta), P))
        assert gain * kernel_principal_eigenvalue(h, P.ell) == pytest.approx(1.0, rel=1e-12)


def test_exact_hstop_scales_with_ell_and_decreases_in_theta():
    # (E0 and α do not enter the closed form at all; the solvers that read them are
    # checked in solvers/test_steady.py and thresholds/test_nonlinear.py.)
    thetas = np.linspace(18.0, 40.0, 23)
    base = hstop_exact(thetas, P)
    np.testing.assert_allclose(hstop_exact(thetas, P.with_(ell=2.5)), 2.5 / P.ell * base,
                               rtol=1e-14)
    finite = np.isfinite(base)
    assert np.all(np.diff(base[finite]) < 0)
    assert np.all(np.isinf(base[thetas <= coulomb_angle(P)]))


@pytest.mark.parametrize("gamma, mu, theta", [(10.23, 20.0, 89.5), (1.0, 17.0, 88.0)])
def test_shear_cell_refuses_overflowing_rates(gamma, mu, theta):
    with pytest.raises(InputError, match="overflow"):
        shear_cell(theta, STZParameters(gamma=gamma, mu=mu))


def test_the_rate_limit_is_one_number_and_names_the_usable_angle():
    p = STZParameters(mu=0.98)
    steepest = math.degrees(math.atan(MAX_MU_ZETA / 0.98))
    shear_cell(steepest - 1e-9, p)  # just inside: computed
    with pytest.raises(InputError, match=f"θ ≤ {steepest:.6g}°"):
        shear_cell(steepest + 1e-6, p)


def _nystrom_top_eigenvalue(H, ell, n):
    """Top eigenvalue of (1/2ℓ) exp(−|y − y'|/ℓ) on [0, H], Gauss–Legendre Nyström with n
    nodes (symmetrised); the kernel's kink on the diagonal makes its error O(n⁻²)."""
    x, w = np.polynomial.legendre.leggauss(n)
    y, w = H * (x + 1) / 2, np.sqrt(H * w / 2)
    kernel = np.exp(-np.abs(y[:, None] - y[None, :]) / ell) / (2 * ell)
    return np.linalg.eigvalsh(w[:, None] * kernel * w[None, :])[-1]


@pytest.mark.parametrize("H, ell", [(0.3, 1.0), (2.0, 0.99), (40.0, 1.0)])
def test_kernel_eigenvalue_is_the_top_eigenvalue_of_the_discretised_kernel(H, ell):
    # Independent: Nyström at 300 and 600 nodes, Richardson-extrapolated for its O(n⁻²).
    coarse, fine = (_nystrom_top_eigenvalue(H, ell, n) for n in (300, 600))
    assert kernel_principal_eigenvalue(H, ell) == pytest.approx((4 * fine - coarse) / 3,
                                                               rel=1e-6)


def test_the_comparison_laws_by_hand_and_at_their_yield_angles():
    t, t1, t2 = (math.tan(math.radians(a)) for a in (24.0, 20.9, 32.76))
    assert empirical_hstop(24.0, 1.65, 20.9, 32.76) == pytest.approx(
        1.65 * (t2 - t) / (t - t1), rel=1e-14)
    assert exponential_hstop(24.0, 0.98, 20.9, 32.76) == pytest.approx(
        0.98 * math.log((t2 - t1) / (t - t1)), rel=1e-14)
    assert ngf_hstop(24.0, 0.48, 0.3819) == pytest.approx(
        math.pi / 2 * 0.48 / math.sqrt(t - 0.3819), rel=1e-14)
    np.testing.assert_array_equal(empirical_hstop([20.0, 33.0], 1.65, 20.9, 32.76),
                                  [math.inf, 0.0])
    np.testing.assert_array_equal(exponential_hstop([20.0, 33.0], 0.98, 20.9, 32.76),
                                  [math.inf, 0.0])
    assert ngf_hstop(20.0, 0.48, 0.3819) == math.inf
