"""The nonlinear method (root of b(H) from the profile solver) and agreement of all methods."""

import math

import numpy as np
import pytest
from click.testing import CliRunner

import stzgran.solvers.thresholds as nt
from stzgran.cli import main
from stzgran.solvers.thresholds import hstop_at, hstop_sweep
from stzgran.solvers.thresholds import USABLE_STATUSES
from stzgran.parameters import STZParameters
from stzgran.model import coulomb_angle, hstop_exact
from stzgran.status import Status

PAPER = STZParameters()
OTHERS = [
    STZParameters(gamma=5.0, mu=2.0, ell=1.5),
    STZParameters(gamma=2.0, mu=1.0, ell=0.3),
    STZParameters(gamma=20.0, mu=0.5, ell=5.0),
]


@pytest.mark.parametrize("p", [PAPER] + OTHERS)
def test_nonlinear_within_goal_of_exact_from_phi_plus_02_to_60(p):
    phi = coulomb_angle(p)
    thetas = np.concatenate([[phi + 0.2], np.linspace(phi + 1.0, 60.0, 6)])
    for res in hstop_sweep(thetas, p, "nonlinear"):
        assert res.status in USABLE_STATUSES, res.message
        err = abs(res.hstop / hstop_exact(res.theta_deg, p) - 1)
        # Goal 1e-6. Measured ≤ 6.2e-9 over Φ + 0.2° … 60° (benchmarks/hstop_speed.py):
        # Richardson (500, 1000) leaves ~1e-9, plus the 1e-8 bracket.
        assert err < 2e-8
        # The estimate (bracket + Richardson table + probed noise) covers it.
        assert err <= res.rel_error_estimate < 5e-8


def test_discrete_threshold_converges_at_second_order():
    # Without Richardson: the root of b_N(H) → H_stop like N⁻² on the composite mesh
    # (measured orders 1.996–2.000, error 1.3e-6 at N = 1000 and 24°).
    theta = 24.0
    exact = hstop_exact(theta, PAPER)
    errors = []
    for N in (125, 250, 500):
        pred = nt.NonlinearPredicate(theta, PAPER, N)
        root = nt.find_threshold(lambda H: pred.b(H, N), exact, 1e-12, factor=1.01)
        errors.append(root.hstop / exact - 1)
    errors = np.array(errors)
    assert np.all(errors > 0)
    np.testing.assert_allclose(np.log2(errors[:-1] / errors[1:]), 2.0, atol=0.02)


def test_predicate_b_is_signed_with_a_simple_root():
    theta = 21.0
    exact = hstop_exact(theta, PAPER)
    pred = nt.NonlinearPredicate(theta, PAPER, 250)
    Hs = exact * np.linspace(0.99, 1.01, 9)
    b = np.array([pred(H) for H in Hs])
    assert np.all(np.diff(b) > 0) and b[0] < 0 < b[-1]
    # b is linear through the root (a transcritical crossing, not a |H − H*|^{3/2} touch
    # as the amplitude a = b^{3/2} would be): the slope is O(b/H) and a line fits.
    slope, icpt = np.polyfit(Hs / exact - 1, b, 1)
    resid = b - (slope * (Hs / exact - 1) + icpt)
    assert np.max(np.abs(resid)) < 0.05 * np.max(np.abs(b))
    assert abs(icpt / slope) < 1e-4


def test_independent_of_E0_and_alpha_and_proportional_to_ell():
    thetas = [18.5, 24.0, 40.0]
    base = np.array([r.hstop for r in hstop_sweep(thetas, PAPER, "nonlinear")])
    other = np.array([r.hstop for r in hstop_sweep(
        thetas, PAPER.with_(E0=3.7, alpha=0.05, eps0=9.0), "nonlinear")])
    # E0 and α scale b by E0 α^(−1/3) only; root-finder iterates are scale-invariant,
    # Newton's stopping point is not exactly: measured equal to ≤ 3e-12.
    np.testing.assert_allclose(other, base, rtol=1e-9)
    scaled = np.array([r.hstop for r in hstop_sweep(
        thetas, PAPER.with_(ell=3 * PAPER.ell), "nonlinear")])
    np.testing.assert_allclose(scaled / 3, base, rtol=1e-9)


def test_all_methods_agree():
    # Agreement with the closed form at the accuracy each method claims at rtol 1e-8:
    # exact-bisection its root finder's 1e-10, linear and nonlinear the default rtol.
    digits = {"exact-bisection": 1e-10, "linear": 1e-8, "nonlinear": 1e-8}
    thetas = [coulomb_angle(PAPER) + 0.2, 19.0, 22.0, 26.0, 32.0, 45.0, 60.0]
    exact = hstop_exact(np.array(thetas), PAPER)
    for method, tol in digits.items():
        H = np.array([r.hstop for r in hstop_sweep(thetas, PAPER, method)])
        np.testing.assert_allclose(H, exact, rtol=tol, err_msg=method)


def test_below_coulomb_angle_needs_no_solve():
    res = hstop_at(15.0, PAPER, "nonlinear")
    assert res.hstop == math.inf and res.ok and res.evaluations == 0


def test_solver_failure_is_reported_not_a_number(monkeypatch, tmp_path):
    # A real failure: steady solves capped at one Newton iteration do not converge.
    from stzgran.solvers import steady

    monkeypatch.setattr(steady, "MAX_NEWTON_ITER", 1)
    predicate = nt.NonlinearPredicate(24.0, PAPER, 100)
    assert math.isnan(predicate(1.8)) and predicate.last_failure_status == Status.MAX_ITERATIONS
    res = hstop_at(24.0, PAPER, "nonlinear")
    assert not res.ok and math.isnan(res.hstop)
    assert res.status == Status.PREDICATE_FAILED
    assert "steady solver (N = 500) failed" in res.message
    assert "max-iterations after 1 iterations" in res.message
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["hstop", "--theta", "24", "--method", "nonlinear",
                                       "--out", str(out)])
    assert result.exit_code == 1
    assert result.output.count("Error") == 1 and "predicate-failed" in result.output
    assert "max-iterations" in result.output and "Traceback" not in result.output
    assert not out.exists()


def test_nonlinear_at_steep_angles():
    # Outside the goal range, still converged and accurate: measured ≤ 8.2e-9 at 75°–89°
    # on four parameter sets (steeper: tests/thresholds/test_coverage.py).
    for theta in (75.0, 85.0):
        res = hstop_at(theta, PAPER, "nonlinear")
        assert res.status in USABLE_STATUSES, res.message
        err = abs(res.hstop / hstop_exact(theta, PAPER) - 1)
        assert err < 3e-8 and err <= res.rel_error_estimate


def test_a_newton_tolerance_fallback_is_recorded(monkeypatch):
    # No steady solve can meet a tolerance of 1e-300: every one falls back to the
    # solver's default, and the result says so (and stays honest).
    plain = hstop_at(24.0, PAPER, "nonlinear")
    assert ", 0 at the solver's default" in plain.message
    monkeypatch.setattr(nt, "NEWTON_TOL_TIGHT", 1e-300)
    res = hstop_at(24.0, PAPER, "nonlinear")
    assert res.status in USABLE_STATUSES, res.message
    solves = int(res.message.split(" solves, ")[0].split()[-1])
    assert f", {solves} at the solver's default" in res.message
    assert abs(res.hstop / hstop_exact(24.0, PAPER) - 1) <= res.rel_error_estimate
