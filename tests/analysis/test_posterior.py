"""The posterior of the STZ fit (stzgran.posterior, emcee): checked against the exact
posterior of a near-linear problem, on separable outcomes, and through ``fit --posterior``.
Small chains, fixed seeds; tolerances from each chain's own Monte-Carlo error."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.stats import t as student

pytest.importorskip("emcee")

from stzgran import posterior  # noqa: E402
from stzgran.cli import main  # noqa: E402
from stzgran.fitting import fit_identifiable, fit_outcomes, log_hstop_model  # noqa: E402
from stzgran.model import coulomb_angle, hstop_exact  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402

TRUTH = STZParameters(gamma=8.0, mu=0.7, ell=1.3)


def noisy_table(noise, n=15, seed=3):
    phi = coulomb_angle(TRUTH)
    theta = np.linspace(phi + 0.8, phi + 12.0, n)
    rng = np.random.default_rng(seed)
    return theta, hstop_exact(theta, TRUTH) * np.exp(noise * rng.standard_normal(n))


def quantile_mcse(q, density, ess):
    """Monte-Carlo standard error of the q quantile of a chain: √(q(1−q)/ESS)/f(x_q)."""
    return math.sqrt(q * (1.0 - q) / ess) / density


def test_credible_interval_of_a_near_linear_fit_is_the_t_interval(monkeypatch):
    """μ held: ln H is linear in ln ℓ and nearly so in Φ at 1 % noise. Under flat priors in
    (Φ, ln ℓ) and ln s, the exact marginal posterior is Student t with n − 2 dof about the
    least-squares optimum, scale its standard error: the credible ends are MLE ± t·SE."""
    theta, h = noisy_table(0.01)
    fit = fit_identifiable(theta, h, fixed={"mu": 0.7})
    monkeypatch.setattr(posterior, "MAX_STEPS", 6000)
    post = posterior.sample_table(fit, h, seed=2)
    assert post.ok, post.message
    assert 0.15 < post.acceptance_fraction < 0.9
    rep, dof = fit.report, fit.dof
    tq = float(student.ppf(0.975, dof))
    ends = post.parameter_intervals()
    for name, mid, se, coord in (
            ("coulomb_angle_deg", rep.coulomb_angle_deg, rep.coulomb_angle_stderr_deg,
             "phi_deg"),
            ("ell", math.log(rep.ell), rep.ell_stderr / rep.ell, "ln_ell")):
        lo, hi = ends[name]["interval"]
        if name == "ell":
            lo, hi = math.log(lo), math.log(hi)
        mcse = quantile_mcse(0.025, float(student.pdf(tq, dof)) / se, post.ess[coord])
        # 4 Monte-Carlo errors, plus 3 % of the half-width for the residual nonlinearity.
        tol = 4.0 * mcse + 0.03 * tq * se
        assert lo == pytest.approx(mid - tq * se, abs=tol)
        assert hi == pytest.approx(mid + tq * se, abs=tol)
    # μ held: its samples are the fixed value.
    assert ends["mu"]["interval"] == pytest.approx([0.7, 0.7], rel=1e-12)


def test_mu_interval_reaches_the_limit_the_draws_pile_against():
    """Data from the μ → ∞ law: the likelihood is flat in m towards m = 1, so the
    highest-density interval in m reaches it (an equal-tailed one never can)."""
    theta = np.linspace(25.7, 37.0, 15)
    rng = np.random.default_rng(2)
    log_h = log_hstop_model(np.radians(theta), math.radians(25.0), 0.7, math.inf)
    h = np.exp(log_h + 0.01 * rng.standard_normal(theta.size))
    post = posterior.sample_table(fit_identifiable(theta, h), h, seed=1)
    assert post.ok, post.message
    v = post.parameter_intervals()["mu"]
    assert 0.0 < v["interval"][0] < v["median"] and math.isinf(v["interval"][1])
    assert v["interval_method"].startswith("highest posterior density")


def test_separable_outcomes_get_finite_intervals_that_keep_every_outcome(monkeypatch):
    """Outcomes no curve misclassifies: the likelihood has no optimum in the scatter, but the
    posterior bounds Φ and ℓ to the curves that fit between the flows and the stops."""
    rows = []
    for theta in (23.0, 25.0, 27.0, 30.0):
        hs = float(hstop_exact(theta, STZParameters()))
        rows += [(theta, hs * f, f > 1) for f in (0.6, 0.85, 1.2, 1.6)]
    theta, H, flows = (np.array(c) for c in zip(*rows))
    fit = fit_outcomes(theta, H, flows)
    assert fit.separable
    monkeypatch.setattr(posterior, "MAX_STEPS", 4000)
    post = posterior.sample_outcomes(fit, theta, H, flows, seed=4)
    ends = post.parameter_intervals()
    for name in ("coulomb_angle_deg", "ell", "scatter"):
        lo, hi = ends[name]["interval"]
        assert math.isfinite(lo) and math.isfinite(hi) and lo < hi
    assert 0.5 <= ends["coulomb_angle_deg"]["interval"][0]
    assert ends["coulomb_angle_deg"]["interval"][1] < 23.0
    # Most draws put the threshold between every flow and every stop.
    rng = np.random.default_rng(0)
    draws = post.samples[rng.choice(len(post.samples), 300)]
    from stzgran.fitting import m_to_mu

    right = [np.all((np.log(H) > log_hstop_model(np.radians(theta), math.radians(x[0]),
                                                 math.exp(x[1]), m_to_mu(x[2], post.tan_ref)))
                    == flows) for x in draws]
    assert np.mean(right) > 0.8


def test_predictive_band_is_inf_below_the_coulomb_angle_and_ordered_above(monkeypatch):
    theta, h = noisy_table(0.03)
    fit = fit_identifiable(theta, h)
    monkeypatch.setattr(posterior, "MAX_STEPS", 1000)
    post = posterior.sample_table(fit, h, seed=1)
    lo, hi = post.log_band([5.0, theta[0], theta[-1]])
    assert lo[0] == hi[0] == math.inf
    assert np.all(lo[1:] < np.log(h[[0, -1]]) + 1.0) and np.all(lo[1:] < hi[1:])
    # The predictive band includes the scatter: wider than ± 1.96 s of the data.
    s = ends = post.parameter_intervals()["scatter"]["median"]
    assert np.all(hi[1:] - lo[1:] > 2 * 1.5 * s), ends


def test_cli_posterior_writes_the_block_the_corner_figure_and_warns_a_short_chain(
        tmp_path, monkeypatch):
    """A chain capped below 50 τ: warned, exit 1, every file still written and marked."""
    monkeypatch.setattr(posterior, "ROUND", 200)
    monkeypatch.setattr(posterior, "MAX_STEPS", 400)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["fit", "--posterior", "--out", str(out)])
    assert res.exit_code == 1, res.output
    assert "shorter than the 50 τ" in res.stderr
    assert {"fit.png", "fit_posterior.png", "fit.json", "fit.csv"} <= {
        p.name for p in out.iterdir()}
    doc = json.loads((out / "fit.json").read_text())
    block = doc["results"]["posterior"]
    assert set(block["parameters"]) == {"coulomb_angle_deg", "ell", "mu", "scatter"}
    for v in block["parameters"].values():
        assert {"median", "interval", "level", "interval_method"} <= set(v)
    assert {"acceptance_fraction", "autocorr_time", "ess"} <= set(block["diagnostics"])
    assert set(block["priors"]) == {"phi_deg", "ln_ell", "m", "ln_s"}
    assert doc["status"] != "ok" and any("posterior" in w for w in doc["results"]["warnings"])
    assert "posterior (MCMC):" in res.stdout and "priors:" in res.stdout
    files = [f["file"] for f in doc["figures"]]
    assert files == ["fit.png", "fit_posterior.png"]
