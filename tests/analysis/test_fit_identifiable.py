"""Tests of the STZ fit in (Φ, ℓ, μ): the model and its limits, the Jacobian, recovery in
every μ regime, weights, the μ profile interval, the band, leave-one-out and the model
comparison's numerics."""

import math

import numpy as np
import pytest
from scipy import stats
from scipy.optimize import least_squares

from stzgran import model as peers, fitting
from stzgran.status import InputError
from stzgran.io.tables import load_hstop_table
from stzgran.fitting import (CHI2_1_95, compare_models, fit_identifiable, log_hstop_model,
                             m_to_mu, mu_to_m, rounding_level)
from stzgran.parameters import STZParameters
from stzgran.model import coulomb_angle, hstop_exact


def limit_hstop(theta_deg, phi_deg, ell, power):
    """H_stop with the gain A = (tanθ/tanΦ)^power, written out independently."""
    a = (np.tan(np.radians(theta_deg)) / math.tan(math.radians(phi_deg))) ** power
    q = np.sqrt(a - 1.0)
    return 2.0 * ell * np.arctan(1.0 / q) / q


def table(phi_deg, ell, mu, n=15, first=0.7, span=12.0):
    """n angles from Φ + first to Φ + span and the exact H_stop (μ may be 0 or inf)."""
    theta = np.linspace(phi_deg + first, phi_deg + span, n)
    return theta, np.exp(log_hstop_model(np.radians(theta), math.radians(phi_deg), ell, mu))


REGIMES = [  # (γ, μ, ℓ): μ tanθ from ~0.01 (near μ → 0) to ~4 (near μ → ∞)
    (500.0, 0.02, 1.0), (10.23, 0.98, 0.99), (4.0, 3.0, 1.0), (2.5, 8.0, 1.0)]


# ----------------------------------------------------------------------------- model


@pytest.mark.parametrize("gamma,mu,ell", REGIMES)
def test_model_equals_the_closed_form_in_gamma_mu(gamma, mu, ell):
    p = STZParameters(gamma=gamma, mu=mu, ell=ell)
    phi = coulomb_angle(p)
    theta = np.linspace(phi + 0.2, phi + 15, 30)
    got = log_hstop_model(np.radians(theta), math.radians(phi), ell, mu)
    # Measured ≤ 6e-15: the same function of different variables.
    assert np.max(np.abs(got - np.log(hstop_exact(theta, p)))) < 1e-12


@pytest.mark.parametrize("mu,power,near", [(0.0, 2, 1e-7), (math.inf, 1, 1e7)])
def test_both_mu_limits_are_the_stated_laws(mu, power, near):
    theta = np.linspace(21.2, 30.0, 12)
    exact = np.log(limit_hstop(theta, 21.0, 1.3, power))
    assert np.max(np.abs(log_hstop_model(np.radians(theta), math.radians(21.0), 1.3, mu)
                         - exact)) < 1e-13
    # …and μ close to the limit approaches it continuously (A differs by O(μ²) / O(e^-2μ)).
    close = log_hstop_model(np.radians(theta), math.radians(21.0), 1.3, near)
    assert np.max(np.abs(close - exact)) < 1e-9


def test_model_jams_at_and_below_the_coulomb_angle():
    lh = log_hstop_model(np.radians([20.0, 21.0, 22.0]), math.radians(21.0), 1.0, 1.0)
    assert lh[0] == math.inf and lh[1] == math.inf and math.isfinite(lh[2])


@pytest.mark.parametrize("mu", [0.0, 1e-4, 0.3, 3.0, 40.0, math.inf])
def test_jacobian_matches_central_differences_at_second_order(mu):
    theta = np.radians(np.linspace(21.5, 32.0, 12))
    phi, ell, tau = math.radians(21.0), 1.2, 0.4
    _, jac = log_hstop_model(theta, phi, ell, mu, jacobian=True, tan_ref=tau)
    m = mu_to_m(mu, tau)

    def at(dphi=0.0, dl=0.0, dm=0.0):
        return log_hstop_model(theta, phi + dphi, ell * math.exp(dl), m_to_mu(m + dm, tau))

    errs = []
    for h in (1e-4, 1e-5):
        cols = [(at(dphi=h) - at(dphi=-h)) / (2 * h), (at(dl=h) - at(dl=-h)) / (2 * h)]
        # One-sided in m at the ends of [0, 1] (second order: 3-point formula).
        if m < 2 * h:
            cols.append((-3 * at() + 4 * at(dm=h) - at(dm=2 * h)) / (2 * h))
        elif m > 1 - 2 * h:
            cols.append((3 * at() - 4 * at(dm=-h) + at(dm=-2 * h)) / (2 * h))
        else:
            cols.append((at(dm=h) - at(dm=-h)) / (2 * h))
        errs.append(np.max(np.abs(np.column_stack(cols) - jac)) / np.max(np.abs(jac)))
    # Measured 3.8e-5 → 3.8e-7 (μ = 0) and alike: the differences' h² error (large here,
    # the first angle is 0.5° above Φ), falling 100× per h/10, so the Jacobian is exact
    # to far better than 1e-7; at both limits ∂/∂m vanishes and so do its differences.
    assert errs[1] < 1e-6, errs
    assert 80 < errs[0] / errs[1] < 120, errs


# ----------------------------------------------------------------------------- recovery


@pytest.mark.parametrize("gamma,mu,ell", REGIMES)
def test_recovers_phi_ell_mu_from_an_exact_table(gamma, mu, ell):
    p = STZParameters(gamma=gamma, mu=mu, ell=ell)
    phi = coulomb_angle(p)
    theta = np.linspace(phi + 0.7, phi + 12, 15)
    fit = fit_identifiable(theta, hstop_exact(theta, p))
    rep = fit.report
    assert fit.ok and rep.limit is None
    # Measured ≤ 4e-15 relative for Φ and ℓ, ≤ 4e-11 for μ.
    assert rep.coulomb_angle_deg == pytest.approx(phi, rel=1e-12)
    assert rep.ell == pytest.approx(ell, rel=1e-12)
    assert rep.mu == pytest.approx(mu, rel=1e-8)
    assert rep.gamma == pytest.approx(gamma, rel=1e-8)
    lo, hi = rep.mu_interval
    # An exact table pins μ: the interval is a point, to its tolerance, around the estimate.
    assert lo <= rep.mu * (1 + 1e-12) and rep.mu <= hi * (1 + 1e-12) and hi / lo < 1 + 1e-6


@pytest.mark.parametrize("mu,limit,law", [(0.0, "mu->0", "A = (tan θ/tan Φ)²"),
                                          (math.inf, "mu->inf", "A = tan θ/tan Φ")])
def test_recovers_phi_ell_and_names_the_limit_from_a_limit_table(mu, limit, law):
    theta, h = table(21.0, 1.2, mu)
    fit = fit_identifiable(theta, h)
    rep = fit.report
    assert rep.limit == limit and rep.mu == {"mu->0": 0.0, "mu->inf": math.inf}[limit]
    assert rep.coulomb_angle_deg == pytest.approx(21.0, rel=1e-12)  # measured 0
    assert rep.ell == pytest.approx(1.2, rel=1e-12)  # measured 6e-16
    assert f"the data prefer the {'μ → 0' if mu == 0 else 'μ → ∞'} limit, {law}" \
        in rep.statement()
    d = fit.identifiable()
    assert d["mu"]["limit"] == limit and d["mu"]["value"] == mu


def test_fixed_mu_limit_and_fixed_phi():
    theta, h = table(21.0, 1.2, 0.0)
    fit = fit_identifiable(theta, h, fixed={"mu": 0.0})
    assert fit.report.limit == "mu->0" and fit.coordinates == ("phi", "ln_ell")
    assert fit.report.ell == pytest.approx(1.2, rel=1e-12)
    fit = fit_identifiable(theta, h, fixed={"phi": 21.0, "mu": 0.0})
    assert fit.report.ell == pytest.approx(1.2, rel=1e-12)


def test_bundled_table_prefers_the_mu_to_0_limit_with_the_two_parameter_optimum():
    """Independent check: the μ → 0 limit fitted by scipy alone, in (γμ, ℓ)."""
    t = load_hstop_table()
    rep = fit_identifiable(t.theta_deg, t.hstop).report
    assert rep.limit == "mu->0" and rep.mu_interval[0] == 0.0
    zeta = np.tan(np.radians(t.theta_deg))

    def limit(x):
        c, ell = np.exp(x)
        with np.errstate(invalid="ignore"):
            q = np.sqrt(c * zeta ** 2 - 1)
        return np.log(2 * ell * np.arctan(1 / q) / q / t.hstop)

    sol = least_squares(limit, np.log([10.0, 1.0]), xtol=1e-14, ftol=1e-14)
    c, ell = np.exp(sol.x)
    assert math.degrees(math.atan(1 / math.sqrt(c))) == pytest.approx(
        rep.coulomb_angle_deg, rel=1e-7)
    assert rep.ell == pytest.approx(ell, rel=1e-6)


def test_an_outlier_with_a_huge_sigma_does_not_move_the_fit():
    theta, h = table(21.0, 1.2, 2.0)
    bad = h.copy()
    bad[6] *= 3.0
    sigma = 0.01 * h
    sigma[6] = 1e8 * h[6]
    fit = fit_identifiable(theta, bad, sigma=sigma)
    rep = fit.report
    # Measured 1e-15-ish; the outlier's weight is 1e-8 of the others'.
    assert rep.coulomb_angle_deg == pytest.approx(21.0, rel=1e-9)
    assert rep.ell == pytest.approx(1.2, rel=1e-8)
    assert rep.mu == pytest.approx(2.0, rel=1e-6)
    # Without σ the same outlier moves the fit (so the test can fail).
    moved = fit_identifiable(theta, bad).report
    assert abs(moved.ell / 1.2 - 1) > 1e-3


def test_weighted_fit_reports_chi2_and_its_p_value():
    theta, h = table(21.0, 1.2, 2.0, n=20)
    rng = np.random.default_rng(3)
    sigma = 0.02 * h
    noisy = h + sigma * rng.standard_normal(h.size)
    fit = fit_identifiable(theta, noisy, sigma=sigma)
    assert fit.weighted and fit.dof == 17
    assert fit.chi2_pvalue == pytest.approx(stats.chi2.sf(fit.cost, 17), rel=1e-12)
    assert 0.3 < fit.cost / fit.dof < 2.5  # measured ≈ 1: the noise is what σ says


def test_profile_interval_ends_sit_at_the_likelihood_ratio_threshold():
    theta, h = table(21.0, 1.2, 2.0, n=20)
    noisy = h * np.exp(0.02 * np.random.default_rng(5).standard_normal(h.size))
    fit = fit_identifiable(theta, noisy)
    lo, hi = fit.report.mu_interval
    assert 0 < lo < fit.report.mu < hi < math.inf
    f95 = stats.f.ppf(0.95, 1, fit.dof)
    for mu in (lo, hi):
        at = fit_identifiable(theta, noisy, fixed={"mu": mu})
        # RSS(μ)/RSS_min − 1 = F(1, dof)/dof at both ends (interval tolerance 1e-5 in m).
        assert at.cost / fit.cost - 1 == pytest.approx(f95 / fit.dof, rel=2e-3)
    weighted = fit_identifiable(theta, noisy, sigma=0.02 * noisy)
    lo, hi = weighted.report.mu_interval
    at = fit_identifiable(theta, noisy, sigma=0.02 * noisy, fixed={"mu": hi})
    assert at.cost - weighted.cost == pytest.approx(CHI2_1_95, rel=2e-3)


def test_band_is_the_delta_method_on_ln_h():
    theta, h = table(21.0, 1.2, 2.0, n=20)
    noisy = h * np.exp(0.02 * np.random.default_rng(5).standard_normal(h.size))
    fit = fit_identifiable(theta, noisy)
    lo, hi = fit.band(theta)
    mid = np.exp(fit.log_h(theta))
    assert np.all(lo < mid) and np.all(mid < hi)
    # Symmetric in ln H: ln hi − ln H = ln H − ln lo.
    assert np.allclose(np.log(hi / mid), np.log(mid / lo), rtol=1e-12)


@pytest.mark.slow
def test_band_covers_the_truth_at_the_stated_rate():
    """300 noisy copies (2 % in ln H) of a 15-point interior table: the pointwise band
    holds the true H_stop at the 15 angles 95 % of the time (measured 95.5 % with this
    seed, 96.3 % with seed 2, standard error of the mean 0.7 %)."""
    theta, h = table(21.0, 1.2, 2.0)
    rng = np.random.default_rng(1)
    per_trial = []
    for _ in range(300):
        noisy = h * np.exp(0.02 * rng.standard_normal(h.size))
        lo, hi = fit_identifiable(theta, noisy).band(theta)
        per_trial.append(np.mean((lo <= h) & (h <= hi)))
    per_trial = np.array(per_trial)
    # The 15 indicators of one trial are correlated: the spread of the trials' means
    # gives the standard error honestly.
    se = per_trial.std() / math.sqrt(per_trial.size)
    assert abs(per_trial.mean() - 0.95) < 3 * se, (per_trial.mean(), se)


@pytest.mark.slow
def test_mu_interval_covers_the_truth_at_the_stated_rate():
    """300 noisy copies (2 %) of an interior table: μ's 95 % profile interval holds the
    truth at about 95 % (measured 95.0 % with this seed, 94.0 % with seed 2)."""
    theta, h = table(21.0, 1.2, 2.0)
    rng = np.random.default_rng(1)
    hits = 0
    trials = 300
    for _ in range(trials):
        noisy = h * np.exp(0.02 * rng.standard_normal(h.size))
        lo, hi = fit_identifiable(theta, noisy).report.mu_interval
        hits += lo <= 2.0 <= hi
    sd = math.sqrt(0.95 * 0.05 / trials)
    assert abs(hits / trials - 0.95) < 3 * sd, hits / trials


# ----------------------------------------------------------------------------- bad requests


@pytest.mark.parametrize("kwargs,message", [
    ({"fixed": {"gamma": 1.0}}, "γ is not a coordinate"),
    ({"fixed": {"E0": 1.0}}, "do not enter H_stop"),
    ({"fixed": {"phi": 25.0}}, "at or above the smallest data angle"),
    ({"start": {"phi": 30.0}}, "at or above the smallest data angle"),
    ({"fixed": {"phi": 20.0, "ell": 1.0, "mu": 1.0}}, "nothing to fit"),
    ({"bounds": {"mu": (1e308, math.inf)}}, "empty in double precision"),
    ({"bounds": {"phi": (30.0, 40.0)}}, "at or above the smallest data angle"),
    ({"fixed": {"ell": 1e300}}, "usable range"),
    ({"fixed": {"mu": 1.0}, "start": {"mu": 2.0}}, "with --start mu: a fixed parameter"),
])
def test_bad_requests_are_input_errors(kwargs, message):
    theta, h = table(21.0, 1.2, 2.0)
    with pytest.raises(InputError, match=message):
        fit_identifiable(theta, h, **kwargs)


# ----------------------------------------------------------------------------- LOO, comparison


def test_leave_one_out_predictions_equal_fresh_fits_without_the_point():
    theta, h = table(21.0, 1.2, 2.0, n=12)
    noisy = h * np.exp(0.02 * np.random.default_rng(8).standard_normal(h.size))
    fit = fit_identifiable(theta, noisy)
    entries, _ = compare_models(theta, noisy, fit)
    loo = next(e for e in entries if e.key == "stz").loo_residuals + np.log(noisy)
    for i in (0, 5, 11):
        keep = np.arange(theta.size) != i
        fresh = fit_identifiable(theta[keep], noisy[keep])
        # Measured ≤ 1e-7: both converge to 1e-12 in cost along a shallow μ valley.
        assert loo[i] == pytest.approx(float(fresh.log_h(theta[i:i + 1])[0]), abs=1e-5)


def test_rounding_level_and_the_computed_note():
    assert rounding_level([1.25, 2.5]) == pytest.approx(
        math.sqrt(((0.005 / 1.25) ** 2 + (0.05 / 2.5) ** 2) / 2))
    t = load_hstop_table()
    fit = fit_identifiable(t.theta_deg, t.hstop)
    entries, _ = compare_models(t.theta_deg, t.hstop, fit, unit=1.0,
                                paper_params=STZParameters(gamma=10.23, mu=0.98, ell=0.99))
    notes = {e.key: e.note for e in entries}
    assert "to its rounding" in notes["empirical_law"]
    assert all(notes[k] is None for k in ("stz", "ngf", "exponential_law"))
    # Swapped columns: nothing fits "to rounding".
    swapped, _ = compare_models(t.hstop, t.theta_deg,
                                fit_identifiable(t.hstop, t.theta_deg))
    assert all(e.note is None for e in swapped)
    by = {e.key: e for e in entries}
    # AIC = n ln(RSS/n) + 2p by hand for the STZ entry.
    n = t.theta_deg.size
    assert by["stz"].aic == pytest.approx(n * math.log(np.mean(fit.residuals ** 2)) + 6)
    assert by["ngf_published"].n_params == 0 and by["stz_paper"].n_params == 0
    assert by["stz_paper"].rms_log == pytest.approx(1.3109, abs=1e-3)


def test_exponential_law_inverts_pouliquens_stopping_angle():
    """tan θ_stop(H) = tan θ1 + (tan θ2 − tan θ1) exp(−H/(A d)) at H = H_stop(θ) gives θ."""
    theta = np.linspace(21.0, 29.0, 9)
    h = peers.exponential_hstop(theta, 0.8, 20.5, 31.0)
    t1, t2 = math.tan(math.radians(20.5)), math.tan(math.radians(31.0))
    back = np.degrees(np.arctan(t1 + (t2 - t1) * np.exp(-h / 0.8)))
    assert np.max(np.abs(back - theta)) < 1e-12
    res = fitting.fit_law("exponential_law", theta, h)
    assert res.values["A_d"] == pytest.approx(0.8, rel=1e-6)


def _growth_rate(theta_deg, a_d, mu_s, height, n, dirichlet_top):
    """Largest eigenvalue of a_d² g'' + (tanθ − μs) g, g(0) = 0 and g(H) = 0 or g'(H) = 0."""
    dx = height / n
    size = n - 1 if dirichlet_top else n
    lap = np.diag(np.full(size, -2.0)) + np.diag(np.ones(size - 1), 1) \
        + np.diag(np.ones(size - 1), -1)
    if not dirichlet_top:
        lap[-1, -2] = 2.0
    op = a_d ** 2 * lap / dx ** 2 + (math.tan(math.radians(theta_deg)) - mu_s) * np.eye(size)
    return float(np.max(np.linalg.eigvalsh(op) if dirichlet_top else
                        np.linalg.eigvals(op).real))


def test_ngf_factor_is_pi_over_2_with_a_free_surface_and_pi_with_two_walls():
    theta, a_d, mu_s = 24.0, 0.48, 0.3819
    h = peers.ngf_hstop(theta, a_d, mu_s)
    assert abs(_growth_rate(theta, a_d, mu_s, h, 400, False)) < 1e-4
    # g = 0 at both walls: neutral at twice that height (factor π).
    assert abs(_growth_rate(theta, a_d, mu_s, 2 * h, 400, True)) < 1e-4
    assert _growth_rate(theta, a_d, mu_s, h, 400, True) < -0.1


def test_a_fit_out_of_evaluations_is_not_ok(monkeypatch):
    """least_squares stopping at its evaluation cap is a status, never ok."""
    from stzgran.status import Status

    theta, h = table(21.0, 1.2, 2.0)
    noisy = h * np.exp(0.02 * np.random.default_rng(3).standard_normal(h.size))
    monkeypatch.setattr(fitting, "MAX_NFEV", 1)
    fit = fit_identifiable(theta, noisy)
    assert fit.status == Status.MAX_EVALUATIONS and not fit.ok
    law = fitting.fit_law("ngf", theta, noisy)
    assert law.status == Status.MAX_EVALUATIONS and not law.ok


# ----------------------------------------------------------------------------- F2 contract


@pytest.mark.parametrize("mu", [0.0, math.inf, 2.0])
def test_stz_parameters_reproduce_the_fit_at_a_limit_too(mu):
    theta, h = table(21.0, 1.3, mu, first=0.05, span=25.0)
    fit = fit_identifiable(theta, h)
    p = fit.stz_parameters()
    assert all(1e-8 <= getattr(p, k) <= 1e8 for k in ("gamma", "mu", "ell"))
    # The closed form in (γ, μ, ℓ), an independent route, gives back the fitted H_stop.
    assert np.max(np.abs(hstop_exact(theta, p) / np.exp(fit.log_h(theta)) - 1.0)) < 1e-9
    assert abs(coulomb_angle(p) - fit.report.coulomb_angle_deg) < 1e-9


def test_parameter_intervals_name_every_parameter_and_hold_the_value():
    rng = np.random.default_rng(3)
    theta, h = table(25.0, 0.7, 3.0)
    fit = fit_identifiable(theta, h * np.exp(0.03 * rng.standard_normal(theta.size)))
    out = fit.parameter_intervals()
    assert set(out) == {"coulomb_angle_deg", "ell", "mu"}
    for entry in out.values():
        assert set(entry) == {"value", "interval", "level", "interval_method", "stderr"}
        lo, hi = entry["interval"]
        assert lo <= entry["value"] <= hi and entry["level"] == 0.95
    lo, hi = out["ell"]["interval"]
    assert lo > 0 and math.isfinite(hi)
    assert fit.parameter_intervals(0.68)["ell"]["interval"][1] < hi


# ----------------------------------------------------------------------------- misfit test


def weinhart_like_table(seed=0):
    """A DEM-like table: Weinhart et al. (2012)'s rational law, H_stop → 0 at θ2 = 32.257°."""
    theta = np.linspace(18.5, 31.5, 14)
    h = peers.empirical_hstop(theta, 3.836, 17.561, 32.257)
    return theta, h * np.exp(0.03 * np.random.default_rng(seed).standard_normal(theta.size))


@pytest.mark.parametrize("seed", [0, 1])
def test_misfit_warning_names_the_finite_theta2_the_model_lacks(seed):
    fit = fit_identifiable(*weinhart_like_table(seed))
    (line,) = fit.warnings
    assert line.startswith("misfit:") and "no finite θ2" in line
    theta2 = float(line.split("θ2 = ")[1].split("°")[0])
    assert abs(theta2 - 32.257) < 0.5


def test_no_misfit_warning_on_tables_the_model_fits():
    rng = np.random.default_rng(11)
    for mu in (0.0, 0.5, 3.0, math.inf):
        theta, h = table(21.0, 1.3, mu)
        assert fit_identifiable(theta, h).warnings == ()
        assert fit_identifiable(theta, np.round(h, 3)).warnings == ()
        for _ in range(3):
            noisy = h * np.exp(0.03 * rng.standard_normal(h.size))
            assert fit_identifiable(theta, noisy).warnings == ()
            assert fit_identifiable(theta, noisy, sigma=0.03 * noisy).warnings == ()


def test_bundled_table_is_flagged_for_the_finite_theta2_it_was_sampled_with():
    # Sampled from Pouliquen & Forterre's rational law (θ2 = 32.76°): STZ cannot follow it.
    t = load_hstop_table(None, "theta_deg", "hstop_d")
    (line,) = fit_identifiable(t.theta_deg, t.hstop).warnings
    assert "θ2 = 32.76°" in line


# ----------------------------------------------------------------------------- degenerate tables


def test_one_angle_is_refused_saying_how_many_distinct_angles_are_needed():
    with pytest.raises(InputError, match="1 distinct angle.*at least 4 distinct angles"):
        fit_identifiable([24.0] * 6, [3.0, 3.1, 2.9, 3.0, 3.2, 2.8])
    with pytest.raises(InputError, match="at least 3 distinct angles"):
        fit_identifiable([24.0] * 3, [3.0, 3.1, 2.9], fixed={"mu": 0.0})
    with pytest.raises(InputError, match="at least 3 distinct angles"):
        fit_identifiable([24.0, 24.0, 26.0], [3.0, 3.1, 2.9], sigma=[0.1] * 3)


def test_as_many_angles_as_parameters_is_refused_without_sigma():
    # Three points, three free parameters: no residual left to estimate the errors from.
    with pytest.raises(InputError, match="3 distinct angle.*at least 4 .*estimate the errors"):
        fit_identifiable([20.0, 25.0, 30.0], [3.0, 1.5, 1.0])


def test_no_law_is_named_the_source_unless_it_alone_fits_to_rounding():
    # Three points: every three-parameter law interpolates them, none is "the source".
    theta, h = np.array([22.0, 25.0, 28.0]), np.array([12.345, 4.012, 2.071])
    entries, _ = compare_models(theta, h, fit_identifiable(theta, h, fixed={"mu": 1.0}))
    assert all(e.note is None for e in entries)


@pytest.mark.parametrize("d", [0.0, -1.0, math.nan, True])
def test_bead_diameter_must_be_a_finite_positive_number(d):
    from stzgran.api import fit

    theta, h = table(21.0, 1.3, 1.0)
    with pytest.raises(InputError, match="^d must be"):
        fit(theta, h, d=d)


def test_no_numpy_warning_escapes_on_a_dem_like_table():
    import warnings

    theta, h = weinhart_like_table(5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for sigma in (None, 0.03 * h):
            fit = fit_identifiable(theta, h, sigma=sigma)
            compare_models(theta, h, fit, weights=None if sigma is None else h / sigma, unit=1.0)
            fit.parameter_intervals()
            fit.band(np.linspace(5.0, 60.0, 12))


def test_phi_and_ell_interval_ends_sit_at_the_likelihood_ratio_threshold():
    """Each end, refitted with that parameter fixed (an independent global fit), gives
    RSS/RSS_min − 1 = F(1, dof)/dof; ℓ's interval is asymmetric, as ln ℓ's profile is."""
    theta, h = table(25.0, 0.7, 3.0)
    noisy = h * np.exp(0.03 * np.random.default_rng(7).standard_normal(h.size))
    fit = fit_identifiable(theta, noisy)
    iv = fit.parameter_intervals()
    f95 = stats.f.ppf(0.95, 1, fit.dof) / fit.dof
    for name, key in (("coulomb_angle_deg", "phi"), ("ell", "ell")):
        for end in iv[name]["interval"]:
            at = fit_identifiable(theta, noisy, fixed={key: end})
            assert at.cost / fit.cost - 1 == pytest.approx(f95, rel=1e-2), (name, end)
    lo, hi = iv["ell"]["interval"]
    assert abs(math.log(hi / fit.ell) / math.log(fit.ell / lo) - 1) > 0.05


@pytest.mark.slow
def test_profile_intervals_cover_at_the_mu_to_0_limit():
    """200 noisy copies (3 %) of a μ → 0 table: the 95 % profile intervals of Φ, ℓ and μ hold
    the truth at 95 % within 3 binomial standard errors (benchmarks/fit_coverage.py: more)."""
    theta, h = table(21.0, 1.3, 0.0)
    rng = np.random.default_rng(4)
    hits, trials = np.zeros(3), 200
    for _ in range(trials):
        fit = fit_identifiable(theta, h * np.exp(0.03 * rng.standard_normal(h.size)))
        iv = fit.parameter_intervals()
        lo, hi = iv["coulomb_angle_deg"]["interval"]
        hits[0] += lo <= 21.0 <= hi
        lo, hi = iv["ell"]["interval"]
        hits[1] += lo <= 1.3 <= hi
        hits[2] += iv["mu"]["interval"][0] == 0.0
    sd = math.sqrt(0.95 * 0.05 / trials)
    assert np.all(np.abs(hits / trials - 0.95) < 3 * sd), hits / trials
