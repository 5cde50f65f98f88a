"""``stzgran fit --velocity``: the velocity scale E0^{3/2}/√α and the flow-rule β."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.solvers.mesh import trapezoid_weights
from stzgran.model import hstop_exact
from stzgran.parameters import STZParameters
from stzgran.studies.paper import flow_rule_fit

#: (θ, heights) of the profile runs the velocity table is built from.
RUNS = ((24.0, "5,10,20,40"), (26.0, "4,8,16"))


@pytest.fixture(scope="module")
def profile_table(tmp_path_factory):
    """Surface and depth-averaged velocities from ``stzgran profile --E0 2 --alpha 0.5``."""
    base = tmp_path_factory.mktemp("profiles")
    rows = []
    for k, (theta, heights) in enumerate(RUNS):
        out = base / f"p{k}"
        res = CliRunner().invoke(main, ["profile", "--E0", "2", "--alpha", "0.5", "--theta",
                                        str(theta), "--H", heights, "--out", str(out)])
        assert res.exit_code == 0, res.output
        frame = pd.read_csv(out / "profile.csv")
        for H, g in frame.groupby("H"):
            g = g.sort_values("y")
            y, u = g["y"].to_numpy(), g["u"].to_numpy()
            rows.append({"theta_deg": theta, "H": H, "u_surface": u[-1],
                         "ubar": float(np.sum(trapezoid_weights(y) * u) / H)})
    frame = pd.DataFrame(rows)
    path = base / "velocities.csv"
    frame[["theta_deg", "H", "u_surface"]].to_csv(path, index=False)
    return path, frame


def test_velocities_of_profile_e0_2_alpha_half_give_scale_4(profile_table, tmp_path):
    """2^{3/2}/√0.5 = 4 within 1e-3 as claimed; measured 7e-9 with a stderr of 1e-8 (the
    profile command's values carry its rtol 1e-6 estimate, u₁ is computed to 1e-8): the
    test asks that the stderr cover the deviation and stay below 1e-7."""
    path, frame = profile_table
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--velocity", str(path), "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "fit.json").read_text())
    scale = doc["results"]["velocity_scale"]
    assert abs(scale["value"] - 4.0) <= scale["stderr"] < 1e-7
    # β against the paper study's flow-rule fit of the profile command's own ū (trapezoid
    # of its u(y)), at the model's exact H_stop.
    hs = hstop_exact(frame["theta_deg"].to_numpy(), STZParameters())
    ref = flow_rule_fit(frame["theta_deg"], frame["H"], frame["ubar"], hs)
    beta = doc["results"]["velocity"]["flow_rule_beta"]
    # The reference ū is the trapezoid rule on the profile command's reported nodes (the
    # coarsest level of its extrapolation window, N = 256): measured 4.4e-6 apart.
    assert beta["value"] == pytest.approx(ref.beta, rel=2e-5)
    assert beta["relative_scatter"] == pytest.approx(ref.relative_scatter, rel=2e-5)
    assert [f["file"] for f in doc["figures"]] == ["velocity.png"]
    assert "4" in doc["figures"][0]["title"] and (out / "velocity.png").is_file()
    rows = pd.read_csv(out / "velocity.csv")
    assert np.allclose(rows["u_model"], rows["u_data"], rtol=1e-8)


def test_velocities_scale_as_e0_to_three_halves_over_root_alpha(profile_table, tmp_path):
    """Doubling every velocity doubles the scale, and β with it."""
    path, frame = profile_table
    doubled = tmp_path / "v2.csv"
    pd.read_csv(path).assign(u_surface=lambda f: 2 * f["u_surface"]).to_csv(doubled,
                                                                           index=False)
    vals = []
    for p in (path, doubled):
        out = tmp_path / p.stem
        res = CliRunner().invoke(main, ["fit", "--velocity", str(p), "--out", str(out)])
        assert res.exit_code == 0, res.output
        vals.append(json.loads((out / "fit.json").read_text())["results"])
    assert vals[1]["velocity_scale"]["value"] / vals[0]["velocity_scale"]["value"] == \
        pytest.approx(2.0, rel=1e-12)
    assert vals[1]["velocity"]["flow_rule_beta"]["value"] / \
        vals[0]["velocity"]["flow_rule_beta"]["value"] == pytest.approx(2.0, rel=1e-12)


def test_whole_model_in_one_command_uses_the_fitted_parameters(profile_table, tmp_path):
    path, _ = profile_table
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--data", "pouliquen-1999-exponential",
                                    "--fix", "mu=0.98", "--velocity", str(path),
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = json.loads((out / "fit.json").read_text())["results"]
    used = r["velocity"]["parameters_used"]
    fitted = json.loads((out / "fit.json").read_text())["parameters"]
    assert used == pytest.approx({k: fitted[k] for k in used}, rel=1e-12)
    assert "fitted to pouliquen-1999-exponential" in r["velocity"]["parameter_source"]
    assert math.isfinite(r["velocity_scale"]["value"]) and r["velocity_scale"]["stderr"] > 0
    assert "velocity scale" in res.output
    assert {p.name for p in out.iterdir()} == {"fit.csv", "fit.png", "fit.json",
                                               "velocity.csv", "velocity.png"}


def _vel(tmp_path, text):
    path = tmp_path / "v.csv"
    path.write_text(text)
    return str(path)


BAD = [
    ("theta_deg,H,u_surface\n24,10,8.6\n24,20,0\n", "surface velocity u 0 must be positive"),
    ("theta_deg,H,u_surface\n24,10,8.6\n24,20,-1\n", "surface velocity u -1 must be positive"),
    ("theta_deg,H,u_surface\n24,10,8.6\n24,20,nan\n", "row 3: 'nan' is not a finite number"),
    ("theta_deg,H,u_surface,u_surface\n24,10,8.6,1\n", "names column 'u_surface' twice"),
    ("theta_deg,H,u_surface\n24,10,8.6\n24,1,0.1\n", "row 3: H = 1 ≤ H_stop"),
    ("theta_deg,H,u_surface\n24,10,8.6\n17,10,0.1\n", "row 3: H = 10 ≤ H_stop(θ = 17°) = inf"),
]


@pytest.mark.parametrize("text,message", BAD)
def test_bad_velocity_tables_one_line_exit_2(tmp_path, assert_bad_input, text, message):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--velocity", _vel(tmp_path, text),
                                    "--out", str(out)])
    assert_bad_input(res, message, out)


def test_velocity_column_given_to_two_roles(tmp_path, assert_bad_input):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--velocity",
                                    _vel(tmp_path, "theta_deg,H,u_surface\n24,10,8.6\n"),
                                    "--u-col", "H", "--out", str(out)])
    assert_bad_input(res, "column 'H' is named by both", out)


def test_velocity_with_two_tables_refused(tmp_path, assert_bad_input):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--velocity",
                                    _vel(tmp_path, "theta_deg,H,u_surface\n24,10,8.6\n"),
                                    "--data", "pouliquen-forterre-2002", "--data",
                                    "pouliquen-1999-exponential", "--out", str(out)])
    assert_bad_input(res, "several --data tables", out)


def _outcomes_run(profile_table, tmp_path, seed):
    from tests.analysis.test_fit_outcomes import synthetic_outcomes

    theta, H, flows = synthetic_outcomes(200, 0.05, seed)
    runs = tmp_path / "runs.csv"
    pd.DataFrame({"theta_deg": theta, "H": H,
                  "outcome": np.where(flows, "flows", "stops")}).to_csv(runs, index=False)
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--outcomes", str(runs), "--velocity",
                                    str(profile_table[0]), "--out", str(out)])
    return res, out


def test_outcomes_and_velocities_in_one_command(profile_table, tmp_path):
    res, out = _outcomes_run(profile_table, tmp_path, seed=2)  # μ fitted finite (1.44)
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "fit.json").read_text())
    r, p = doc["results"], doc["parameters"]
    used = r["velocity"]["parameters_used"]
    assert used == pytest.approx({k: p[k] for k in ("gamma", "mu", "ell")}, rel=1e-12)
    # The scale is the least-squares one in ln u at those parameters: mean residual 0.
    rows = pd.read_csv(out / "velocity.csv")
    assert abs(rows["residual"].mean()) < 1e-12
    assert r["velocity_scale"]["value"] > 0 and math.isfinite(r["velocity_scale"]["stderr"])


def test_velocities_refused_when_the_outcomes_prefer_a_mu_limit(profile_table, tmp_path,
                                                                 assert_bad_input):
    res, out = _outcomes_run(profile_table, tmp_path, seed=1)  # the μ → 0 limit
    assert_bad_input(res, "prefers the mu->0 limit", out)


def test_depth_averaged_velocities_give_back_the_scale():
    """ū from an independent quadrature (Simpson's rule on the profile's own nodes) of
    profiles at E0 = 2, α = 0.5: the mean-velocity fit gives c = 4 within its error."""
    from scipy.integrate import simpson

    from stzgran.fitting import fit_velocity_scale
    from stzgran.solvers.steady import controlled_profile

    p = STZParameters(E0=2.0, alpha=0.5)
    theta, H = np.array([24.0, 26.0, 24.0]), np.array([10.0, 8.0, 30.0])
    ubar = []
    for t, h in zip(theta, H):
        prof = controlled_profile(t, h, p, 1e-10).profile
        y, first = np.unique(prof.y, return_index=True)
        ubar.append(simpson(prof.u[first], x=y) / h)
    fit = fit_velocity_scale(theta, H, np.array(ubar), STZParameters(), kind="mean")
    assert fit.ok and fit.kind == "mean"
    assert abs(fit.scale - 4.0) <= max(3 * fit.stderr, 1e-9) and fit.stderr < 1e-3
    lo, hi = fit.to_dict()["velocity_scale"]["interval"]
    assert lo <= 4.0 <= hi
    # Surface velocities read as means would be ~1.7× off: the kinds differ.
    surface = fit_velocity_scale(theta, H, fit.scale * fit.u_unit, STZParameters(),
                                 kind="mean")
    assert 1.5 < surface.scale / 4.0 < 2.0
