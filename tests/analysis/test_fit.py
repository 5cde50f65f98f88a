"""Tests of ``stzgran fit``: the least-squares fits, their error report, the peer models
and the command line (structure and every bad-input path)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from stzgran import model as peers
from stzgran.cli import main
from stzgran.status import InputError
from stzgran.io.tables import bundled_table_path, load_hstop_table
from stzgran.fitting import LAWS, fit_empirical_law, fit_identifiable, fit_law
from stzgran.parameters import STZParameters
from stzgran.model import coulomb_angle, hstop_exact

#: The laws the bundled tables were sampled from (stzgran/data/README.md), lengths in d = 0.5 mm.
FORTERRE_POULIQUEN_2003 = {"L": 0.825 / 0.5, "theta1_deg": 20.9, "theta2_deg": 32.76}

def threshold_by_roots(theta_deg, gamma, mu, ell):
    """H_stop as the root of A κ1(H) = 1, with κ1 = 1/(1 + k²ℓ²) from the kernel's
    eigen-condition x tan x = H/2ℓ (x = kH/2), both solved by brentq: a route
    independent of the closed form (2ℓ/q) arctan(1/q)."""
    from scipy.optimize import brentq

    z = math.tan(math.radians(theta_deg))
    gain = gamma * z * math.tanh(mu * z)

    def kappa(H):
        x = brentq(lambda x: x * math.sin(x) - H / (2 * ell) * math.cos(x), 0.0,
                   math.pi / 2, xtol=1e-300, rtol=1e-15)
        return 1 / (1 + (2 * x * ell / H) ** 2)

    return math.exp(brentq(lambda ln_h: gain * kappa(math.exp(ln_h)) - 1,
                           math.log(1e-3 * ell), math.log(1e6 * ell), xtol=1e-15, rtol=1e-15))


def synthetic_table(gamma, mu, ell, n=15, first=0.7, span=12.0):
    """n angles from Φ + first to Φ + span (degrees) and the exact H_stop there."""
    p = STZParameters(gamma=gamma, mu=mu, ell=ell)
    phi = coulomb_angle(p)
    theta = np.linspace(phi + first, phi + span, n)
    return theta, hstop_exact(theta, p)


def max_relative_error(values, truth):
    return max(abs(values[k] / truth[k] - 1.0) for k in truth)


# ----------------------------------------------------------------------------- peer models


@pytest.mark.parametrize("key,values", [
    ("empirical_law", (1.65, 20.9, 32.76)), ("exponential_law", (0.7, 20.5, 33.0)),
    ("ngf", (0.7, 0.38))])
def test_law_jacobians_match_central_differences(key, values):
    """∂ln H/∂(ln p₀, p₁, …) against central differences in the same coordinates."""
    law, theta = LAWS[key], np.linspace(22.0, 30.0, 9)
    x = np.array([math.log(values[0]), *values[1:]])

    def log_h(x):
        return np.log(law.hstop(theta, math.exp(x[0]), *x[1:]))

    h = 1e-5
    numeric = np.column_stack([(log_h(x + h * e) - log_h(x - h * e)) / (2 * h)
                               for e in np.eye(x.size)])
    exact = law.dlog(theta, *values)
    assert np.max(np.abs(exact - numeric)) < 1e-7 * np.max(np.abs(exact))


def test_fit_needs_as_many_points_as_free_parameters():
    with pytest.raises(InputError, match="2 data points for 3 free parameters"):
        fit_identifiable([22.0, 24.0], [10.0, 5.0])
    with pytest.raises(InputError, match="at least 3 distinct angles .*estimate the errors"):
        fit_identifiable([22.0, 24.0], [10.0, 5.0], fixed={"mu": 1.0})
    fit = fit_identifiable([22.0, 24.0], [10.0, 5.0], fixed={"mu": 1.0}, sigma=[0.5, 0.25])
    assert fit.ok and fit.dof == 0  # with σ known, the errors need no residual


@pytest.mark.parametrize("name,law", [
    ("hstop_forterre_pouliquen_2003.csv", FORTERRE_POULIQUEN_2003),
    ("hstop_pouliquen_forterre_2002.csv", {"L": 0.65 / 0.5, "theta1_deg": 21.0,
                                           "theta2_deg": 30.7})])
def test_empirical_law_reproduces_the_bundled_tables_to_their_rounding(name, law):
    """Independent check: the tables were generated outside this package (stzgran/data/README.md)."""
    frame = pd.read_csv(bundled_table_path(name))
    d_mm = 0.5
    h_mm = d_mm * peers.empirical_hstop(frame["theta_deg"].to_numpy(), **law)
    # hstop_mm is printed with 4 decimals: rounding error ≤ 5e-5 mm.
    assert np.max(np.abs(h_mm - frame["hstop_mm"])) <= 5.0001e-5


def test_empirical_law_by_hand_and_limits():
    t = math.tan(math.radians(24.0))
    t1, t2 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76))
    assert peers.empirical_hstop(24.0, 1.65, 20.9, 32.76) == pytest.approx(
        1.65 * (t2 - t) / (t - t1), rel=1e-14)
    assert peers.empirical_hstop(20.0, 1.65, 20.9, 32.76) == math.inf
    assert peers.empirical_hstop(33.0, 1.65, 20.9, 32.76) == 0.0


def test_empirical_law_fit_recovers_the_law_the_table_was_sampled_from():
    table = load_hstop_table()
    result = fit_empirical_law(table.theta_deg, table.hstop)
    law = FORTERRE_POULIQUEN_2003
    assert max_relative_error(result.values, law) < 1e-4  # measured 2e-5 (rounding)
    assert result.rms < 1e-5  # measured 4.3e-6: the table's rounding


def _ngf_growth_rate(theta_deg, A_d, mu_s, H, n):
    """Largest eigenvalue of A_d² g'' + (tanθ − μs) g, g(0) = 0, g'(H) = 0 (finite
    differences on n intervals, ghost node for the Neumann end)."""
    h = H / n
    main_diag = np.full(n, -2.0)
    off = np.ones(n - 1)
    lap = np.diag(main_diag) + np.diag(off, 1) + np.diag(off, -1)
    lap[-1, -2] = 2.0  # g'(H) = 0: ghost g_{n+1} = g_{n-1}
    op = A_d ** 2 * lap / h ** 2 + (math.tan(math.radians(theta_deg)) - mu_s) * np.eye(n)
    return float(np.max(np.linalg.eigvals(op).real))


def test_ngf_formula_is_the_neutral_stability_height_of_the_linear_operator():
    """At H = H_stop the least stable mode neither grows nor decays; the discrete growth
    rate goes to 0 at second order (measured ratios ≈ 4 per halving)."""
    theta, A_d, mu_s = 24.0, 0.67, 0.393
    H = peers.ngf_hstop(theta, A_d, mu_s)
    rates = [_ngf_growth_rate(theta, A_d, mu_s, H, n) for n in (50, 100, 200)]
    assert abs(rates[-1]) < 1e-4 * (math.tan(math.radians(theta)) - mu_s)
    orders = [math.log2(rates[i] / rates[i + 1]) for i in range(2)]
    assert all(1.9 < o < 2.1 for o in orders), orders
    # Thicker layers flow (positive rate), thinner ones jam.
    assert _ngf_growth_rate(theta, A_d, mu_s, 1.1 * H, 200) > 0
    assert _ngf_growth_rate(theta, A_d, mu_s, 0.9 * H, 200) < 0


def test_ngf_jams_below_its_yield_angle_and_fit_recovers_its_parameters():
    assert peers.ngf_hstop(20.0, 0.5, math.tan(math.radians(21.0))) == math.inf
    theta = np.linspace(22.0, 30.0, 12)
    h = peers.ngf_hstop(theta, 0.48, 0.3819)
    result = fit_law("ngf", theta, h)
    assert max_relative_error(result.values, {"A_d": 0.48, "mu_s": 0.3819}) < 1e-6


# ----------------------------------------------------------------------------- CLI


def test_cli_default_run_writes_the_three_outputs(tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["fit", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["fit.csv", "fit.json", "fit.png"]
    frame = pd.read_csv(out / "fit.csv")
    assert list(frame.columns[:6]) == ["theta_deg", "hstop_data", "hstop_model", "residual",
                                       "hstop_model_lo", "hstop_model_hi"]
    assert np.allclose(frame["residual"], np.log(frame["hstop_model"] / frame["hstop_data"]))
    assert np.all(frame["hstop_model_lo"] < frame["hstop_model"])
    assert np.all(frame["hstop_model"] < frame["hstop_model_hi"])
    doc = json.loads((out / "fit.json").read_text())
    # The model columns against an independent route to the threshold (root of A κ1 = 1,
    # κ1 from the eigen-condition), not the closed form the command uses; the CSV holds
    # 10 significant digits.
    # The bundled table prefers the μ → 0 limit, where the gain is γμ tan²θ: the limit
    # is reached here as γ = γμ·1e8, μ = 1e-8 (tanh's relative error there ~1e-17).
    gamma_mu = doc["results"]["identifiable"]["gamma_mu"]
    ell = doc["results"]["identifiable"]["ell"]["value"]
    ref = np.array([threshold_by_roots(t, gamma_mu * 1e8, 1e-8, ell) for t in frame["theta_deg"]])
    np.testing.assert_allclose(frame["hstop_model"], ref, rtol=1e-9)
    np.testing.assert_allclose(frame["residual"], np.log(ref / frame["hstop_data"]),
                               rtol=0, atol=1e-9)
    paper_ref = np.array([threshold_by_roots(t, 10.23, 0.98, 0.99) for t in frame["theta_deg"]])
    np.testing.assert_allclose(frame["hstop_paper"], paper_ref, rtol=1e-9)
    paper_rms = math.sqrt(np.mean(np.log(paper_ref / frame["hstop_data"]) ** 2))
    r = doc["results"]
    assert r["data"]["file"].endswith("hstop_forterre_pouliquen_2003.csv")
    assert r["data"]["hstop_column"] == "hstop_d" and r["data"]["n_points"] == 12
    assert "ln(H_model/H_data)" in r["residual_measure"]
    ident = r["identifiable"]
    # Every fitted parameter: value, interval, level, method, beside its standard error.
    for name in ("coulomb_angle_deg", "ell", "mu"):
        assert {"value", "interval", "level", "interval_method", "stderr"} <= set(ident[name])
        lo, hi = ident[name]["interval"]
        assert ident[name]["level"] == 0.95
        assert float(lo) <= float(ident[name]["value"]) <= float(hi)
    # The bundled table prefers the μ → 0 limit: named, and its value is the limit's 0.
    assert ident["mu"]["limit"] == "mu->0" and ident["mu"]["value"] == 0.0
    assert ident["mu"]["interval"][0] == 0.0
    # Measured Φ = 21.414 ± 0.045°, ℓ = 1.181 ± 0.098, γμ = 6.5017.
    assert ident["coulomb_angle_deg"]["value"] == pytest.approx(21.414, abs=1e-3)
    assert ident["ell"]["value"] == pytest.approx(1.1814, abs=1e-3)
    assert ident["gamma_mu"] == pytest.approx(6.5017, abs=1e-3)
    names = [e["name"] for e in r["model_comparison"]]
    assert len(names) == 6
    for e in r["model_comparison"]:
        assert {"name", "n_params", "rms_log", "aic", "bic", "loo_rms_log"} <= set(e)
    by_key = {e["key"]: e for e in r["model_comparison"]}
    assert by_key["empirical_law"]["rms_log"] < 1e-5 < by_key["stz"]["rms_log"]
    assert "to its rounding" in by_key["empirical_law"]["note"]
    # Measured: the paper's values miss the bundled table by a factor e^1.31 ≈ 3.7 RMS.
    assert by_key["stz_paper"]["rms_log"] == pytest.approx(paper_rms, rel=1e-9)
    assert by_key["stz"]["rms_log"] == pytest.approx(
        math.sqrt(np.mean(np.log(ref / frame["hstop_data"]) ** 2)), rel=1e-9)
    assert by_key["ngf_published"]["parameters"]["A"] == 0.48
    assert doc["parameters"]["mu"] == 0.0 and doc["parameters"]["gamma"] == "inf"
    # The status words come from what ran: every fit converged, so the run is ok.
    assert doc["status"] == "ok" and r["stz_fit"]["status"] == "converged"
    assert all(m["status"] == "converged" for m in r["comparison_models"].values())
    (fig,) = doc["figures"]
    assert fig["file"] == "fit.png" and "μ → 0 limit" in fig["caption"]
    lines = res.stdout.splitlines()
    assert lines[1].startswith("STZ fit: Φ = 21.414°")
    assert "the data prefer the μ → 0 limit, A = (tan θ/tan Φ)²" in lines[2]
    assert "model comparison" in res.stdout and "fits the table to its rounding" in res.stdout


def test_cli_fix_and_bounds_reach_the_fit(tmp_path):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--fix", "mu=0.98", "--bounds", "ell=0.5:5",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = json.loads((out / "fit.json").read_text())["results"]
    assert r["identifiable"]["fixed"] == {"mu": 0.98}
    assert r["stz_fit"]["bounds"]["ell"] == [0.5, 5.0]
    assert r["stz_fit"]["coordinates"] == ["phi", "ln_ell"]
    assert "μ held fixed at 0.98" in res.stdout


def test_cli_user_data_file_and_columns(tmp_path):
    theta, h = synthetic_table(4.0, 3.0, 1.0)
    path = tmp_path / "mine.csv"
    pd.DataFrame({"angle": theta, "H": h}).to_csv(path, index=False)
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--data", str(path), "--theta-col", "angle",
                                    "--hstop-col", "H", "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = json.loads((out / "fit.json").read_text())["results"]
    assert r["data"]["bundled"] is False and r["data"]["theta_column"] == "angle"
    assert r["identifiable"]["mu"]["value"] == pytest.approx(3.0, rel=1e-6)
    # Units unknown (no hstop_d column, no --d): nothing is predicted in bead diameters.
    assert {e["key"] for e in r["model_comparison"]} == {
        "stz", "ngf", "empirical_law", "exponential_law"}


def test_cli_sigma_col_gives_a_weighted_fit_with_chi2(tmp_path):
    theta, h = synthetic_table(4.0, 3.0, 1.0, n=20)
    rng = np.random.default_rng(2)
    sigma = 0.02 * h
    path = tmp_path / "s.csv"
    pd.DataFrame({"theta_deg": theta, "H": h + sigma * rng.standard_normal(h.size),
                  "err": sigma}).to_csv(path, index=False)
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--data", str(path), "--hstop-col", "H",
                                    "--sigma-col", "err", "--d", "0.5", "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = json.loads((out / "fit.json").read_text())["results"]
    g = r["stz_fit"]
    assert g["dof"] == 17 and 0.3 < g["chi2_per_dof"] < 2.5 and 0 < g["chi2_pvalue"] < 1
    assert "χ²/dof" in res.stdout and "p = " in res.stdout
    bead = r["bead_diameter"]
    assert bead["ell_over_d"] == pytest.approx(r["identifiable"]["ell"]["value"] / 0.5)
    by_key = {e["key"]: e for e in r["model_comparison"]}
    assert bead["ngf_A_per_grain"] == pytest.approx(
        r["comparison_models"]["ngf"]["parameters"]["A_d"]["value"] / 0.5)
    assert by_key["ngf_published"]["parameters"]["A_d"] == pytest.approx(0.24)
    assert "sigma_data" in pd.read_csv(out / "fit.csv").columns


def test_cli_swapped_columns_get_no_rounding_note(tmp_path):
    res = CliRunner().invoke(main, ["fit", "--theta-col", "hstop_d", "--hstop-col",
                                    "theta_deg", "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    assert "rounding" not in res.stdout and "sampled from this law" not in res.stdout


@pytest.mark.parametrize("rows,warning", [
    ("0.38,10\n0.40,7\n0.42,5\n0.44,4\n", "are they in radians?"),
    ("22,1e6\n23,8\n24,5\n25,1e-2\n", "decades"),
    ("22,10\n22,30\n23,8\n24,5\n25,4\n", "inconsistent duplicates"),
])
def test_cli_data_sanity_warnings_are_one_line_and_the_fit_goes_on(tmp_path, rows, warning):
    path = _write(tmp_path, "theta_deg,hstop_d\n" + rows)
    res = CliRunner().invoke(main, ["fit", "--data", path, "--out", str(tmp_path / "o")])
    warnings = [ln for ln in res.stderr.splitlines() if ln.startswith("Warning:")]
    assert len(warnings) == 1 and warning in warnings[0], res.stderr
    assert res.exit_code in (0, 1) and "Traceback" not in res.output


def test_cli_refuses_a_table_over_the_size_limit_naming_it(tmp_path, assert_bad_input):
    from stzgran.io.tables import MAX_TABLE_BYTES

    path = tmp_path / "big.csv"
    row = "22.5,10.0\n"
    path.write_text("theta_deg,hstop_d\n" + row * (MAX_TABLE_BYTES // len(row) + 10))
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--data", str(path), "--out", str(out)])
    assert_bad_input(res, "big.csv", out)


def test_cli_bundled_table_given_by_path_is_captioned_as_sampled(tmp_path):
    out = tmp_path / "o"
    path = bundled_table_path("hstop_pouliquen_forterre_2002.csv")
    res = CliRunner().invoke(main, ["fit", "--data", str(path), "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = json.loads((out / "fit.json").read_text())["results"]
    assert r["data"]["bundled"] is True and "not raw measurements" in r["data"]["note"]
    assert "sampled from an empirical fit law" in res.output
    assert r["data"]["n_points"] == 9


def _write(tmp_path, text, name="t.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


BAD_INPUTS = [
    (lambda d: ["--data", str(d / "missing.csv")], "not found"),
    (lambda d: ["--hstop-col", "hstop_x"], "no column 'hstop_x'"),
    (lambda d: ["--theta-col", "angle"], "no column 'angle'"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d\n22,10\n23,abc\n24,5\n")],
     "'abc' is not a finite number"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d\n22,10\n23,nan\n24,5\n")],
     "row 3: 'nan' is not a finite number"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d\n22,10\n23,\n24,5\n")],
     "row 3: is empty"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d\n22,10\n23,inf\n24,5\n")],
     "'inf' is not a finite number"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d\n22,10\n23,8\n")],
     "2 data points for 3 free parameters"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d\n22,10\n95,8\n24,5\n")],
     "outside (0°, 90°)"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d\n0,10\n23,8\n24,5\n")],
     "outside (0°, 90°)"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d\n22,10\n23,-1\n24,5\n")],
     "must be positive"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d\n22,10\n23,0\n24,5\n")],
     "must be positive"),
    (lambda d: ["--fix", "E0=1"], "do not enter H_stop"),
    (lambda d: ["--fix", "mu=abc"], "'mu=abc': expected NAME=VALUE"),
    (lambda d: ["--fix", "mu=-1"], "must be ≥ 0"),
    (lambda d: ["--start", "ell=-1"], "finite and positive"),
    (lambda d: ["--start", "mu"], "expected NAME=VALUE"),
    (lambda d: ["--bounds", "mu=1"], "expected NAME=LO:HI"),
    (lambda d: ["--bounds", "mu=5:1"], "need 0 ≤ LO < HI"),
    (lambda d: ["--fix", "mu=1", "--fix", "mu=2"], "mu given twice"),
    (lambda d: ["--fix", "phi=20", "--fix", "mu=1", "--fix", "ell=1"], "nothing to fit"),
    (lambda d: ["--start", "phi=30"], "at or above the smallest data angle"),
    (lambda d: ["--fix", "gamma=5"], "γ is not a coordinate"),
    (lambda d: ["--bounds", "gamma=1e308:inf"], "γ is not a coordinate"),
    (lambda d: ["--bounds", "mu=1e308:inf"], "empty in double precision"),
    (lambda d: ["--fix", "ell=1e308"], "usable range"),
    (lambda d: ["--fix", "mu=0", "--bounds", "mu=1:2"], "a fixed parameter is not fitted"),
    (lambda d: ["--outcomes", _write(d, "theta_deg,H,outcome,s\n22,10,flows,1\n"),
                "--sigma-col", "s"], "--sigma-col does not apply to --outcomes"),
    (lambda d: ["--data", "forterre-pouliquen-2003", "--data", "pouliquen-1999-exponential",
                "--posterior"], "--posterior samples one H_stop table"),
    (lambda d: ["--d", "0"], "--d must be finite and positive"),
    (lambda d: ["--d", "-1"], "--d must be finite and positive"),
    (lambda d: ["--d", "0.5"], "already in bead diameters"),
    (lambda d: ["--hstop-col", "theta_deg"], "named by both --theta-col and --hstop-col"),
    (lambda d: ["--sigma-col", "hstop_d"], "named by both --hstop-col and --sigma-col"),
    (lambda d: ["--sigma-col", "sig"], "no column 'sig'"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d,s\n22,10,1\n23,8,0\n24,5,1\n"),
                "--sigma-col", "s"], "must be positive"),
    (lambda d: ["--data", _write(d, "theta_deg,hstop_d,s\n22,10,1\n23,8,-2\n24,5,1\n"),
                "--sigma-col", "s"], "must be positive"),
]


@pytest.mark.parametrize("make_args,message", BAD_INPUTS)
def test_cli_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, make_args, message,
                                                           assert_bad_input):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["fit", *make_args(tmp_path), "--out", str(out)])
    assert_bad_input(res, message, out)


def test_importing_the_cli_stays_light():
    code = ("import sys, stzgran.cli; "
            "print([m for m in ('numpy', 'pandas', 'matplotlib', 'scipy') if m in sys.modules])")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[2], check=True)
    assert res.stdout.strip() == "[]"


def test_package_data_lists_every_bundled_file():
    """Fast guard of the wheel's contents (the slow test below builds one): every file
    the package reads from stzgran/data matches a package-data pattern of pyproject.toml,
    and so is installed with the package."""
    import fnmatch

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    root = Path(__file__).resolve().parents[2]
    config = tomllib.loads((root / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["stzgran"]
    files = sorted(p.relative_to(root / "stzgran").as_posix()
                   for p in (root / "stzgran" / "data").iterdir() if p.is_file())
    assert {"data/hstop_forterre_pouliquen_2003.csv", "data/hstop_pouliquen_forterre_2002.csv",
            "data/README.md"} <= set(files)
    for f in files:
        assert any(fnmatch.fnmatch(f, pat) for pat in patterns), f
    assert config["tool"]["setuptools"]["packages"]["find"]["include"] == ["stzgran*"]


@pytest.mark.slow
def test_non_editable_install_finds_the_bundled_data(tmp_path):
    """Build a wheel, unpack it outside the source tree and run ``fit`` from it."""
    import shutil

    # Build from a copy: an in-tree build would leave build/ and *.egg-info behind.
    root = Path(__file__).resolve().parents[2]
    src = tmp_path / "src"
    shutil.copytree(root, src, symlinks=True, ignore=shutil.ignore_patterns(
        ".git", "build", "*.egg-info", "__pycache__", "results", ".pytest_cache"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q",
                    "-w", str(tmp_path / "w")], check=True, cwd=tmp_path)
    wheel = next((tmp_path / "w").glob("stzgran-*.whl"))
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "zipfile", "-e", str(wheel), str(site)], check=True)
    env = {"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"}
    res = subprocess.run([sys.executable, "-m", "stzgran", "fit", "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, cwd=tmp_path, env=env)
    assert res.returncode == 0, res.stderr
    doc = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert doc["results"]["data"]["file"].startswith(str(site))
    # Every bundled table by name, and their list, from the wheel too.
    from stzgran.io.tables import BUNDLED_TABLES

    res = subprocess.run([sys.executable, "-m", "stzgran", "fit", "--list-data"],
                         capture_output=True, text=True, cwd=tmp_path, env=env)
    assert res.returncode == 0 and all(e.name in res.stdout for e in BUNDLED_TABLES)
    for entry in BUNDLED_TABLES:
        res = subprocess.run([sys.executable, "-m", "stzgran", "fit", "--data", entry.name,
                              "--out", str(tmp_path / entry.name)],
                             capture_output=True, text=True, cwd=tmp_path, env=env)
        assert res.returncode == 0, res.stderr


def _random_truths(n):
    """The first n random (γ, μ, ℓ), log-uniform in [2, 50] × [0.05, 20] × [0.3, 3]
    (seed 7), each with its 15 angles from Φ + 0.5° to Φ + 12°; sets with Φ > 60° are
    skipped (they count towards n)."""
    rng = np.random.default_rng(7)
    for _ in range(n):
        truth = {"gamma": math.exp(rng.uniform(math.log(2), math.log(50))),
                 "mu": math.exp(rng.uniform(math.log(0.05), math.log(20))),
                 "ell": math.exp(rng.uniform(math.log(0.3), math.log(3)))}
        phi = coulomb_angle(STZParameters(**truth))
        if phi <= 60:
            yield truth, np.linspace(phi + 0.5, min(phi + 12, 89), 15)


#: Relative recovery error of Φ and ℓ (μ: RANDOM_MU_TOL) asserted over random exact tables.
RANDOM_RECOVERY_TOL = 1e-10
RANDOM_MU_TOL = 1e-6


def _check_random_recovery(n):
    tried = 0
    for truth, theta in _random_truths(n):
        p = STZParameters(**truth)
        rep = fit_identifiable(theta, hstop_exact(theta, p)).report
        assert rep.coulomb_angle_deg == pytest.approx(coulomb_angle(p),
                                                      rel=RANDOM_RECOVERY_TOL), truth
        assert rep.ell == pytest.approx(truth["ell"], rel=RANDOM_RECOVERY_TOL), truth
        assert rep.mu_value == pytest.approx(truth["mu"], rel=RANDOM_MU_TOL), truth
        tried += 1
    return tried


def test_recovery_over_the_first_random_truths():
    """The slow study's first 12 truths (fast guard of the same claim)."""
    assert _check_random_recovery(12) >= 10


@pytest.mark.slow
def test_recovery_over_random_truths():
    """200 random truths (196 with Φ < 60°, ~10 s), all recovered."""
    assert _check_random_recovery(200) > 150


def test_posterior_without_emcee_is_one_error_line_naming_the_install(tmp_path, monkeypatch,
                                                                     assert_bad_input):
    """A missing optional extra: one ``Error:`` line saying how to install it, no files."""
    monkeypatch.setitem(sys.modules, "emcee", None)  # import emcee raises ImportError
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["fit", "--posterior", "--out", str(out)])
    assert_bad_input(res, "pip install 'stzgran[bayes]'", out)
    from stzgran import fit

    with pytest.raises(InputError, match="needs the emcee package"):
        fit(posterior=True)


def test_cli_velocity_kind_mean_gives_back_a_known_scale(tmp_path):
    """Depth-averaged speeds of the model at E0 = 2, α = 0.5 (scale 2^{3/2}/√0.5 = 4), read
    from a u_mean column by --velocity-kind mean."""
    from stzgran import profile
    from stzgran.solvers.mesh import trapezoid_weights

    rows = ["theta_deg,H,u_mean"]
    for theta, H in ((24.0, 4.0), (24.0, 8.0), (26.0, 5.0)):
        p = profile(theta, H, {"E0": 2.0, "alpha": 0.5}, rtol=1e-9)
        ubar = float(np.sum(trapezoid_weights(p.y) * p.u) / p.H)
        rows.append(f"{theta},{H},{ubar!r}")
    path = _write(tmp_path, "\n".join(rows) + "\n", "u.csv")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["fit", "--velocity", path, "--velocity-kind", "mean",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    v = json.loads((out / "fit.json").read_text())["results"]
    # Both ū are trapezoid means on the solver meshes: ~1e-6 apart, within the stderr.
    assert v["velocity_scale"]["value"] == pytest.approx(4.0, rel=1e-5)
    lo, hi = v["velocity_scale"]["interval"]
    assert lo <= 4.0 <= hi and v["velocity_scale"]["interval_method"]
    assert "velocity (mean)" in res.stdout
