"""The exact threshold H_stop = (2ℓ/q) arctan(1/q), checked independently of its derivation.

The closed form rests on the kernel's eigenfunctions cos(k(y − H/2)) with κ = 1/(1 + k²ℓ²)
and tan(kH/2) = 1/(kℓ). Here it is checked (i) by applying the integral operator itself,
by adaptive quadrature, to the claimed eigenfunction; (ii) against the dense discretised
integral operator (product integration of the exact kernel, no Green's function), whose
principal eigenvalue at H = H_stop must give A κ → 1 at second order in h; and (iii) by its
limits: the divergence πℓ/√(A'(Φ)(θ − Φ)) − 2ℓ as θ → Φ⁺ and 2ℓ/(A − 1) as A → ∞.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from stzgran.solvers.thresholds import hstop_at, hstop_sweep
from stzgran.solvers.mesh import uniform_mesh
from stzgran.parameters import STZParameters
from stzgran.model import coulomb_angle, hstop_exact, linear_gain
from stzgran.status import Status


PAPER = STZParameters()
#: Other parameter sets (Φ = 18.72°, 37.66°, 17.62°), spanning γ (2–20), μ (0.5–2) and
#: ℓ (0.3–5).
OTHERS = [
    STZParameters(gamma=5.0, mu=2.0, ell=1.5),
    STZParameters(gamma=2.0, mu=1.0, ell=0.3),
    STZParameters(gamma=20.0, mu=0.5, ell=5.0),
]
ALL_PARAMS = [PAPER] + OTHERS


def gain(theta, p):
    return float(linear_gain(math.tan(math.radians(theta)), p))


def gain_slope_per_degree(theta, p):
    """A'(θ) = γ (tanh(μζ) + μζ sech²(μζ)) sec²θ · π/180, ζ = tan θ (per degree)."""
    z = math.tan(math.radians(theta))
    dA_dz = p.gamma * (math.tanh(p.mu * z) + p.mu * z / math.cosh(p.mu * z) ** 2)
    return dA_dz / math.cos(math.radians(theta)) ** 2 * math.pi / 180.0


def test_gain_slope_formula_matches_finite_difference():
    for p in ALL_PARAMS:
        phi = coulomb_angle(p)
        d = 1e-5
        fd = (gain(phi + d, p) - gain(phi - d, p)) / (2 * d)
        assert gain_slope_per_degree(phi, p) == pytest.approx(fd, rel=1e-8)


@pytest.mark.parametrize("p", ALL_PARAMS)
@pytest.mark.parametrize("offset", [0.5, 5.0, 30.0])
def test_closed_form_eigenfunction_solves_the_integral_equation(p, offset):
    # At H = H_stop, φ = cos(k(y − H/2)) with kℓ = q must satisfy A K_ℓ[φ] = φ. The kernel
    # is applied by adaptive quadrature (split at the kink y' = y), not via the ODE.
    theta = coulomb_angle(p) + offset
    A = gain(theta, p)
    H = hstop_exact(theta, p)
    k = math.sqrt(A - 1.0) / p.ell

    def phi(y):
        return math.cos(k * (y - H / 2))

    assert k * H / 2 < math.pi / 2  # one arch: φ > 0 on [0, H], so it is the Perron mode
    for y in np.linspace(0.0, H, 7):
        def integrand(s):
            return math.exp(-abs(y - s) / p.ell) * phi(s) / (2 * p.ell)
        value = sum(quad(integrand, a, b, epsabs=1e-14, epsrel=1e-13)[0]
                    for a, b in ((0.0, y), (y, H)) if b > a)
        assert A * value == pytest.approx(phi(y), rel=1e-10, abs=1e-12)


def principal_dense(H, ell, N, dense_quadrature_matrix):
    W = dense_quadrature_matrix(uniform_mesh(H, N), ell)
    return float(np.max(np.linalg.eigvals(W).real))


@pytest.mark.parametrize("theta", [18.5, 24.0, 45.0])
def test_dense_integral_operator_is_critical_at_the_closed_form(theta,
                                                                dense_quadrature_matrix):
    # Dense product-integration matrix of the exact kernel (the straightforward baseline,
    # built without the Green's-function identity): A κ_h(H_stop) − 1 → 0 like h².
    A = gain(theta, PAPER)
    H = hstop_exact(theta, PAPER)
    Ns = np.array([50, 100, 200])
    defects = np.array([A * principal_dense(H, PAPER.ell, N, dense_quadrature_matrix) - 1.0
                        for N in Ns])
    order = -np.polyfit(np.log(Ns), np.log(np.abs(defects)), 1)[0]
    assert order == pytest.approx(2.0, abs=0.1)
    # Richardson on the two finest meshes: measured |defect| = 2.1e-9, 2.8e-11, 7e-13 at
    # 18.5°, 24°, 45° (raw defects at N = 200: 1.4e-5, 5.6e-6, 1.1e-6).
    extrapolated = (4 * defects[-1] - defects[-2]) / 3
    assert abs(extrapolated) < 2e-8
    # And the sign change brackets the closed form: 1 % either side jams / flows.
    assert A * principal_dense(0.99 * H, PAPER.ell, 200, dense_quadrature_matrix) < 1.0
    assert A * principal_dense(1.01 * H, PAPER.ell, 200, dense_quadrature_matrix) > 1.0


@pytest.mark.parametrize("p", ALL_PARAMS)
def test_divergence_at_the_coulomb_angle_has_the_derived_rate(p):
    # q → 0: arctan(1/q) = π/2 − q + O(q³), so H = πℓ/q − 2ℓ + O(q), and
    # q² = A − 1 = A'(Φ) δ + O(δ²), δ = θ − Φ: H = πℓ/√(A'(Φ) δ) − 2ℓ + O(√δ).
    phi = coulomb_angle(p)
    slope = gain_slope_per_degree(phi, p)
    deltas = np.array([1e-3, 1e-4, 1e-5, 1e-6])
    H = np.array([hstop_exact(phi + d, p) for d in deltas])
    # Measured: exponents −0.5007 … −0.5010 (the −2ℓ term bends the log-log line);
    # prefactor off by ≤ 2.3e-4 at δ = 1e-6 and shrinking like √δ.
    exponent = np.polyfit(np.log(deltas), np.log(H), 1)[0]
    assert exponent == pytest.approx(-0.5, abs=2e-3)
    prefactor = H * np.sqrt(deltas)
    assert prefactor[-1] == pytest.approx(math.pi * p.ell / math.sqrt(slope), rel=1e-3)
    correction = H - math.pi * p.ell / np.sqrt(slope * deltas)
    # The remainder after the leading term tends to −2ℓ, its error shrinking like √δ:
    # measured ≤ 1.6e-4 ℓ at δ = 1e-6, ratios 2.8–3.2 per decade of δ (√10 = 3.16).
    errors = np.abs(correction / p.ell + 2.0)
    assert errors[-1] < 1e-3
    ratios = errors[:-1] / errors[1:]
    assert np.all((ratios > 2.5) & (ratios < 3.7))


@pytest.mark.parametrize("p", ALL_PARAMS)
def test_steep_limit(p):
    # q → ∞: arctan(1/q) = 1/q − 1/(3q³), so H (A − 1)/(2ℓ) = 1 − 1/(3(A − 1)) + …
    for theta in (80.0, 89.0, 89.9):
        A = gain(theta, p)
        ratio = hstop_exact(theta, p) * (A - 1) / (2 * p.ell)
        assert ratio == pytest.approx(1 - 1 / (3 * (A - 1)), abs=2 / (A - 1) ** 2)


@pytest.mark.parametrize("p", ALL_PARAMS)
def test_decreasing_in_theta(p):
    phi = coulomb_angle(p)
    thetas = np.concatenate([phi + np.logspace(-6, 0, 50), np.linspace(phi + 1.01, 89.9, 400)])
    H = hstop_exact(thetas, p)
    assert np.all(np.isfinite(H)) and np.all(H > 0)
    assert np.all(np.diff(H) < 0)


@pytest.mark.parametrize("method", ["exact", "exact-bisection", "linear"])
def test_proportional_to_ell(method):
    # H_stop/ℓ depends on γ, μ, θ only. The root finders work on log H from the guess ℓ,
    # so scaling ℓ scales every iterate: equality to rounding, not just to rtol.
    thetas = [18.2, 24.0, 40.0]
    base = np.array([r.hstop for r in hstop_sweep(thetas, PAPER, method)])
    for factor in (0.1, 3.0, 250.0):
        scaled = PAPER.with_(ell=PAPER.ell * factor)
        H = np.array([r.hstop for r in hstop_sweep(thetas, scaled, method)])
        np.testing.assert_allclose(H / factor, base, rtol=1e-12)


@pytest.mark.parametrize("method", ["exact", "exact-bisection", "linear"])
def test_at_and_below_coulomb_angle_no_layer_flows(method):
    for p in ALL_PARAMS:
        phi = coulomb_angle(p)
        for theta in (phi - 5.0, phi - 1e-9):
            res = hstop_at(theta, p, method)
            assert res.hstop == math.inf
            assert res.status == Status.JAMS_AT_ANY_HEIGHT and res.ok
    # A just above 1 is finite: the boundary is the gain, not a rounded angle.
    res = hstop_at(coulomb_angle(PAPER) + 1e-7, PAPER, "exact")
    assert math.isfinite(res.hstop) and res.hstop > 1e4


def test_exact_bisection_matches_closed_form_to_rounding():
    # Brent's method on A κ1(H) − 1 with the exact κ1, asked for 1e-10 (ROOT_SHARE of the
    # default rtol): the closed form lies within that bound and inside the bracket.
    for p in ALL_PARAMS:
        phi = coulomb_angle(p)
        thetas = np.concatenate([[phi + 0.2], np.linspace(phi + 0.5, 60.0, 12)])
        for res in hstop_sweep(thetas, p, "exact-bisection"):
            exact = hstop_exact(res.theta_deg, p)
            assert res.bracket_lo <= exact * (1 + 1e-14) and exact <= res.bracket_hi * (1 + 1e-14)
            assert res.bracket_hi / res.bracket_lo - 1 <= 1e-8
            assert abs(res.hstop / exact - 1) <= res.rel_error_estimate <= 1e-8


@pytest.mark.parametrize("p", ALL_PARAMS)
def test_closed_form_rounding_against_40_digit_arithmetic(p):
    # The default method must be within 1e-8; its own rounding, measured against the same
    # formula in 40-digit arithmetic, is ≤ 1e-14 from Φ + 0.2° to 60° (worst 9.3e-15) and
    # within the result's own error estimate.
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    phi = coulomb_angle(p)
    thetas = np.concatenate([[phi + 0.2], np.linspace(phi + 0.5, 60.0, 15)])
    for res in hstop_sweep(thetas, p, "exact"):
        z = mpmath.tan(mpmath.mpf(res.theta_deg) * mpmath.pi / 180)
        q = mpmath.sqrt(mpmath.mpf(p.gamma) * z * mpmath.tanh(mpmath.mpf(p.mu) * z) - 1)
        ref = float(2 * mpmath.mpf(p.ell) * mpmath.atan(1 / q) / q)
        err = abs(res.hstop / ref - 1)
        assert err < 2e-14
        assert err <= res.rel_error_estimate
