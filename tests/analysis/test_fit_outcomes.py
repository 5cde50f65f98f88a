"""``stzgran fit --outcomes``: the probit fit of flow/arrest outcomes."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.fitting import ProbitLikelihood, check_outcomes, fit_outcomes
from stzgran.parameters import STZParameters
from stzgran.status import InputError
from stzgran.model import coulomb_angle, hstop_exact

TRUTH = STZParameters()  # the paper's (10.23, 0.98, 0.99)


def synthetic_outcomes(n, scatter, seed, params=TRUTH, span=(1.0, 8.0), spread=3.0):
    """n runs at angles Φ + U(span), H log-uniform within ±spread·scatter of H_stop, each
    flowing when ln H − ln H_stop + scatter·N(0, 1) > 0 (the probit model's truth)."""
    rng = np.random.default_rng(seed)
    phi = coulomb_angle(params)
    theta = np.round(rng.uniform(phi + span[0], phi + span[1], n), 1)
    hs = hstop_exact(theta, params)
    H = hs * np.exp(rng.uniform(-spread * scatter, spread * scatter, n))
    flows = np.log(H / hs) + scatter * rng.standard_normal(n) > 0
    return theta, H, flows


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_recovers_hstop_within_a_few_percent_over_the_data_range(seed):
    """400 outcomes, scatter 0.05 in ln H: H_stop(θ) recovered within 3 % over the data's
    angles (measured 1.1–1.2 % for these seeds) and s within 25 % (measured 3–14 %)."""
    theta, H, flows = synthetic_outcomes(400, 0.05, seed)
    fit = fit_outcomes(theta, H, flows)
    grid = np.linspace(theta.min(), theta.max(), 60)
    err = np.exp(fit.log_h(grid)) / hstop_exact(grid, TRUTH) - 1.0
    assert np.max(np.abs(err)) < 0.03
    assert fit.scatter == pytest.approx(0.05, rel=0.25)
    assert fit.ok and not fit.separable
    rep = fit.identifiable()
    assert set(rep) >= {"coulomb_angle_deg", "ell", "mu"}
    # Φ is within 3 standard errors of the truth.
    phi = coulomb_angle(TRUTH)
    assert abs(rep["coulomb_angle_deg"]["value"] - phi) < 3 * rep["coulomb_angle_deg"]["stderr"]


def test_gradient_of_the_likelihood_matches_finite_differences():
    theta, H, flows = synthetic_outcomes(60, 0.1, 4)
    lik = ProbitLikelihood(theta, H, flows, 0.4)
    x = np.array([math.radians(17.0), 0.1, math.log(0.12), 0.4])
    _, grad = lik(x)
    num = [(lik(x + e)[0] - lik(x - e)[0]) / 2e-6 for e in np.eye(4) * 1e-6]
    assert np.allclose(grad, num, rtol=1e-6, atol=1e-6)


def test_classification_counts_what_the_curve_says():
    theta, H, flows = synthetic_outcomes(120, 0.1, 5)
    fit = fit_outcomes(theta, H, flows)
    above = H > np.exp(fit.log_h(theta))
    assert np.array_equal(fit.correct, above == flows)
    assert 0 < int((~fit.correct).sum()) < 60


def test_separable_outcomes_are_flagged(tmp_path):
    """All flows above all stops at every angle is accepted; s then goes to its bound."""
    theta = np.array([20.0, 20.0, 22.0, 22.0, 24.0, 24.0])
    H = np.array([3.0, 6.0, 2.0, 4.0, 1.5, 3.0])
    flows = np.array([False, True, False, True, False, True])
    check_outcomes(theta, H, flows, "t")
    assert fit_outcomes(theta, H, flows).separable


def test_one_angle_in_reverse_order_among_ordered_ones_is_scatter(tmp_path):
    theta, H, flows = synthetic_outcomes(40, 0.1, 8)
    theta = np.append(theta, [30.0, 30.0])
    H = np.append(H, [1.0, 2.0])
    flows = np.append(flows, [True, False])
    path = _write(tmp_path, pd.DataFrame({"theta_deg": theta, "H": H,
                                          "outcome": np.where(flows, "flows", "stops")}))
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--outcomes", path, "--out", str(out)])
    assert res.exit_code == 0, res.output
    c = json.loads((out / "fit.json").read_text())["results"]["classification"]
    assert c["angles_in_reverse_order"] == [30.0] and "30°" in res.output


def _write(tmp_path, frame, name="runs.csv"):
    path = tmp_path / name
    frame.to_csv(path, index=False)
    return str(path)


def test_cli_outcomes_writes_the_identifiable_block_and_the_misclassified(tmp_path):
    theta, H, flows = synthetic_outcomes(80, 0.1, 6)
    path = _write(tmp_path, pd.DataFrame({"angle": theta, "h": H,
                                          "what": np.where(flows, "flows", " Stops")}))
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--outcomes", path, "--theta-col", "angle",
                                    "--H-col", "h", "--outcome-col", "what",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "fit.json").read_text())
    r = doc["results"]
    ident = r["identifiable"]
    assert set(ident["coulomb_angle_deg"]) >= {"value", "stderr"}
    assert set(ident["ell"]) >= {"value", "stderr"}
    assert set(ident["mu"]) >= {"value", "interval", "limit"}
    frame = pd.read_csv(out / "fit.csv")
    wrong = frame[~frame["correct"]]
    c = r["classification"]
    assert c["n_correct"] == int(frame["correct"].sum()) and c["n_total"] == 80
    assert [m["row"] for m in c["misclassified"]] == [i + 2 for i in wrong.index]
    assert f"classified right: {c['n_correct']} of 80" in res.output
    assert (frame["hstop_model_lo"] <= frame["hstop_model"]).all()
    assert (frame["hstop_model"] <= frame["hstop_model_hi"]).all()
    fig = doc["figures"][0]
    assert fig["file"] == "fit.png" and f"{c['n_correct']} of 80" in fig["caption"]
    assert (out / "fit.png").is_file()


def _table(tmp_path, rows):
    return _write(tmp_path, pd.DataFrame(rows, columns=["theta_deg", "H", "outcome"]))


BAD = [
    ([(22, 3, "flows"), (22, 2, "stops"), (24, 2, "flows")], "3 outcomes; at least 4"),
    ([(22, 3, "flows"), (22, 2, "flows"), (24, 2, "flows"), (24, 1, "flows")],
     "every outcome is 'flows'"),
    ([(22, 3, "flows"), (22, 2, "stopped"), (24, 2, "flows"), (24, 1, "stops")],
     "outcome 'stopped' is not one of flows, stops"),
    ([(22, 3, "stops"), (22, 2, "flows"), (24, 1, "flows"), (24, 2, "stops"),
      (26, 1, "stops")], "inconsistent outcomes: at every angle with both kinds (22°, 24°)"),
    ([(22, 3, "flows"), (22, "nan", "stops"), (24, 2, "flows"), (24, 1, "stops")],
     "row 3: 'nan' is not a finite number"),
    ([(22, 3, "flows"), (22, -2, "stops"), (24, 2, "flows"), (24, 1, "stops")],
     "H -2 must be positive"),
]


@pytest.mark.parametrize("rows,message", BAD)
def test_cli_bad_outcomes_one_line_exit_2(tmp_path, assert_bad_input, rows, message):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--outcomes", _table(tmp_path, rows),
                                    "--out", str(out)])
    assert_bad_input(res, message, out)


def test_cli_outcome_column_named_twice(tmp_path, assert_bad_input):
    rows = [(22, 3, "flows"), (22, 2, "stops"), (24, 2, "flows"), (24, 1, "stops")]
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--outcomes", _table(tmp_path, rows),
                                    "--H-col", "theta_deg", "--out", str(out)])
    assert_bad_input(res, "column 'theta_deg' is named by both", out)


def test_cli_outcomes_and_data_together_refused(tmp_path, assert_bad_input):
    rows = [(22, 3, "flows"), (22, 2, "stops"), (24, 2, "flows"), (24, 1, "stops")]
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--outcomes", _table(tmp_path, rows), "--data",
                                    "pouliquen-forterre-2002", "--out", str(out)])
    assert_bad_input(res, "--data does not apply to --outcomes", out)


def test_fix_mu_holds_it_and_other_fit_options_are_refused(tmp_path, assert_bad_input):
    theta, H, flows = synthetic_outcomes(100, 0.08, 9)
    path = _write(tmp_path, pd.DataFrame({"theta_deg": theta, "H": H,
                                          "outcome": np.where(flows, "flows", "stops")}))
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--outcomes", path, "--fix", "mu=0.98",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    ident = json.loads((out / "fit.json").read_text())["results"]["identifiable"]
    assert ident["mu"]["value"] == pytest.approx(0.98, rel=1e-12)
    assert ident["mu"]["interval"] == pytest.approx([0.98, 0.98], rel=1e-9)
    assert ident["fixed"] == {"mu": 0.98} and "held fixed" in ident["statement"]
    for extra, message in ((["--fix", "phi=17"], "--fix phi does not apply"),
                           (["--start", "mu=2"], "--start does not apply"),
                           (["--bounds", "mu=1:2"], "--bounds does not apply")):
        out = tmp_path / "bad"
        res = CliRunner().invoke(main, ["fit", "--outcomes", path, *extra, "--out", str(out)])
        assert_bad_input(res, message, out)


def test_separable_outcomes_get_the_finite_range_consistent_with_every_outcome():
    theta = np.array([20.0, 20.0, 22.0, 22.0, 24.0, 24.0])
    H = np.array([3.0, 6.0, 2.0, 4.0, 1.5, 3.0])
    flows = np.array([False, True, False, True, False, True])
    fit = fit_outcomes(theta, H, flows, mu_fixed=1.0)
    assert fit.separable
    iv = fit.parameter_intervals()
    rep = fit.report
    assert math.isfinite(rep.coulomb_angle_stderr_deg) and math.isfinite(rep.ell_stderr)
    phi_lo, phi_hi = iv["coulomb_angle_deg"]["interval"]
    ell_lo, ell_hi = iv["ell"]["interval"]
    assert phi_lo < rep.coulomb_angle_deg < phi_hi < 20.0 and 0 < ell_lo < rep.ell < ell_hi
    # Every curve inside the range classifies right; just outside Φ's end, none does.
    from stzgran.fitting import log_hstop_model
    for phi in (phi_lo + 1e-3 * (phi_hi - phi_lo), phi_hi - 1e-3 * (phi_hi - phi_lo),
                phi_hi + 1e-2):
        d = np.log(H) - log_hstop_model(np.radians(theta), math.radians(phi), 1.0, 1.0)
        ok = d[~flows].max() < d[flows].min()
        assert ok == (phi < phi_hi)


def test_outcomes_at_one_angle_are_refused_saying_what_they_cannot_determine():
    with pytest.raises(InputError, match="single angle"):
        check_outcomes([22.0] * 4, [1.0, 2.0, 3.0, 4.0], [False, False, True, True], "t")


def test_separable_outcomes_whose_mu_lies_near_its_zero_limit_are_fitted():
    """m within a difference step of 0 (μ ≈ 1e-5): the Hessian's steps stay in [0, 1]."""
    theta = np.array([22.0, 22.0, 23.0, 23.0, 24.0, 24.0, 26.0, 26.0, 28.0])
    hs = hstop_exact(theta, TRUTH)
    H = hs * np.array([1.3, 0.7, 1.2, 0.8, 1.25, 0.75, 1.4, 0.6, 1.5])
    fit = fit_outcomes(theta, H, H > hs)
    assert fit.separable and fit.ok
    assert all(math.isfinite(x) for v in fit.parameter_intervals().values()
               for x in v["interval"][:1])
