"""Every hstop method's rel_error_estimate covers its actual error, and its bracket holds
the exact threshold (the full sweep is benchmarks/hstop_coverage.py)."""

import math

import numpy as np
import pytest

from stzgran.solvers import thresholds as nt
from stzgran.solvers.thresholds import hstop_at
from stzgran.solvers.thresholds import USABLE_STATUSES
from stzgran.parameters import STZParameters
from stzgran.model import coulomb_angle

mpmath = pytest.importorskip("mpmath")

PAPER = STZParameters()
STEEP_SET = STZParameters(gamma=50.0, mu=0.2, ell=0.1)


def reference(theta, p):
    """The closed form in 40-digit arithmetic."""
    with mpmath.workdps(40):
        z = mpmath.tan(mpmath.mpf(theta) * mpmath.pi / 180)
        q = mpmath.sqrt(mpmath.mpf(p.gamma) * z * mpmath.tanh(mpmath.mpf(p.mu) * z) - 1)
        return float(2 * mpmath.mpf(p.ell) * mpmath.atan(1 / q) / q)


def check_covers(res, p):
    assert res.status in USABLE_STATUSES, res.message
    exact = reference(res.theta_deg, p)
    err = abs(res.hstop / exact - 1)
    assert err <= res.rel_error_estimate, (res.theta_deg, err, res.rel_error_estimate)
    assert res.bracket_lo <= exact <= res.bracket_hi
    return err


@pytest.mark.parametrize("p, theta", [(PAPER, 89.7), (STEEP_SET, 89.8)],
                         ids=["paper-89.7", "gamma50-89.8"])
def test_nonlinear_estimate_covers_its_error_on_the_steepest_slopes(p, theta):
    # The paper's μ = 0.98 reaches the rate limit μ tan θ ≤ MAX_MU_ZETA at 89.72°, so its
    # steepest usable case here is 89.7°; the γ = 50 set (μ = 0.2) runs at 89.8°.
    # Before the noise probe: errors 3.7e-8 (paper) and 1.1e-7 (γ = 50) against estimates
    # of 1.0e-8 and 2e-8, and the bracket excluded the exact value. The predicate's
    # rounding noise (6.7e-8 of H at N = 500, paper) is what the estimate now measures.
    res = hstop_at(theta, p, "nonlinear")
    err = check_covers(res, p)
    # Not a blanket: the estimate stays within 100× of the error's scale here (measured
    # 3.7e-7 for the paper's set, the noise itself being ~7e-8).
    assert res.rel_error_estimate < max(100 * err, 1e-6)


def test_noise_probe_finds_no_rounding_noise_at_a_steep_slope():
    # With the kernel residual summed as differences ℓ²Δψ/h (steady.py), the predicate's
    # rounding noise no longer grows like N²·ℓ/H: measured 6.9e-13 of H at 89.7° (and 89.8° before the rate limit) and
    # 9.2e-13 at 24° (paper, N = 500), where the old form gave 6.7e-8 at 89.8°; the rate
    # limit μ tan θ ≤ MAX_MU_ZETA stops the paper set at 89.72°.
    for theta in (89.7, 24.0):
        predicate = nt.NonlinearPredicate(theta, PAPER, 500)
        _, noise = predicate.probe(reference(theta, PAPER))
        assert noise < 1e-11, (theta, noise)


@pytest.mark.parametrize("p", [PAPER, STEEP_SET, PAPER.with_(mu=0.02), PAPER.with_(ell=1e3)],
                         ids=["paper", "gamma50", "mu0.02", "ell1000"])
def test_linear_and_nonlinear_cover_on_a_fast_grid(p):
    phi = coulomb_angle(p)
    thetas = [phi + 0.05, phi + 1.0, 0.5 * (phi + 89.9), 85.0, 89.0, 89.5, 89.9]
    for theta in thetas:
        check_covers(hstop_at(theta, p, "linear"), p)
        if p.mu * math.tan(math.radians(theta)) <= 300:   # the steady solver's range
            check_covers(hstop_at(theta, p, "nonlinear"), p)


def test_closed_form_rounding_estimate_covers_steep_angles():
    # The degree→radian conversion's one ulp is amplified by 1/(sinθ cosθ) near 90°:
    # measured error 3e-14 at 89.9° against the old estimate 2.2e-15.
    for theta in np.linspace(85.0, 89.9, 8):
        res = hstop_at(float(theta), PAPER, "exact")
        err = check_covers(res, PAPER)
        assert res.rel_error_estimate < 1e-11 and err < 1e-12
