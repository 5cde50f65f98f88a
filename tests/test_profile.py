"""``stzgran profile``: outputs, their columns and sidecar, jammed layers, bad input."""

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.cli.profile import CSV_COLUMNS
from stzgran.numerics.steady import steady_profile
from stzgran.parameters import STZParameters
from stzgran.physics import hstop_exact

P = STZParameters()


def run(args):
    return CliRunner().invoke(main, ["profile", *args])


def test_default_command_writes_the_three_outputs(tmp_path):
    result = run(["--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "profile.csv", "profile.json", "profile.png"]
    frame = pd.read_csv(tmp_path / "profile.csv")
    assert tuple(frame.columns) == CSV_COLUMNS
    assert sorted(frame["H"].unique()) == [5.0, 10.0, 20.0, 40.0]
    assert np.all(frame["theta_deg"] == 24.0)
    for H, part in frame.groupby("H"):
        assert len(part) == 1001  # default N = 1000 intervals
        assert part["y"].iloc[0] == 0 and part["y"].iloc[-1] == H
        np.testing.assert_allclose(part["y_over_H"], part["y"] / H)
        assert part["u"].iloc[0] == 0 and np.all(np.diff(part["u"]) >= 0)
        assert (part["model"] == "nonlocal").all() and (part["status"] == "converged").all()
        # The CSV holds the library's numbers (10 significant digits).
        prof = steady_profile(24.0, H, P, 1000)
        np.testing.assert_allclose(part["u"], prof.u, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(part["Delta"], prof.Delta, rtol=1e-9)
    meta = json.loads((tmp_path / "profile.json").read_text())
    assert meta["command"] == "profile" and meta["status"] == "ok"
    assert meta["settings"]["N"] == 1000 and meta["settings"]["model"] == "auto"
    rows = meta["results"]["profiles"]
    assert [r["H"] for r in rows] == [5.0, 10.0, 20.0, 40.0]
    for r in rows:
        assert r["status"] == "converged" and r["model"] == "nonlocal" and r["N"] == 1000
        assert 0 < r["iterations"] <= 10 and r["residual"] < 1e-10
    assert meta["results"]["hstop"] == pytest.approx(hstop_exact(24.0, P), rel=1e-12)
    assert "u(H) = " in result.output


def test_jammed_layers_warn_and_exit_zero(tmp_path):
    hs = hstop_exact(24.0, P)
    result = run(["--H", f"1,{0.999 * hs},{1.001 * hs},10", "--N", "200",
                  "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.output.splitlines() if line.startswith("Warning")]
    assert len(warnings) == 1 and "jammed" in warnings[0] and "1.74088" in warnings[0]
    frame = pd.read_csv(tmp_path / "profile.csv")
    statuses = frame.groupby("H")["status"].first()
    assert list(statuses) == ["jammed", "jammed", "converged", "converged"]
    jammed = frame[frame["status"] == "jammed"]
    assert (jammed["strain_rate"] == 0).all() and (jammed["T"] == 0).all()
    assert jammed["Delta"].isna().all()  # any Δ is a jammed steady state
    flowing = frame[np.isclose(frame["H"], 1.001 * hs, rtol=1e-9)]
    assert len(flowing) == 201 and flowing["strain_rate"].max() > 0
    meta = json.loads((tmp_path / "profile.json").read_text())
    assert meta["status"] == "some-jammed"


@pytest.mark.parametrize("model", ["local", "nonlocal"])
def test_model_choice_is_recorded(tmp_path, model):
    result = run(["--H", "20", "--N", "100", "--model", model, "--out", str(tmp_path),
                  "--quiet"])
    assert result.exit_code == 0, result.output
    meta = json.loads((tmp_path / "profile.json").read_text())
    assert meta["settings"]["model"] == model
    assert meta["results"]["profiles"][0]["model"] == model
    assert (pd.read_csv(tmp_path / "profile.csv")["model"] == model).all()


def test_auto_switches_to_the_closed_form_for_thick_layers(tmp_path):
    result = run(["--H", "20,5000", "--N", "200", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    rows = json.loads((tmp_path / "profile.json").read_text())["results"]["profiles"]
    assert [r["model"] for r in rows] == ["nonlocal", "local"]
    assert rows[1]["local_deviation_estimate"] <= 1e-3 < rows[0]["local_deviation_estimate"]


@pytest.mark.parametrize("args,message", [
    (["--H", "5,abc"], "'abc' is not a number"),
    (["--H", "5,,10"], "comma-separated list"),
    (["--H", "0"], "must be finite and positive"),
    (["--H", "-3,5"], "must be finite and positive"),
    (["--N", "2"], "--N 2"),
    (["--N", "10000000"], "--N 10000000"),
    (["--theta", "95"], "outside (0°, 90°)"),
    (["--theta", "0"], "outside (0°, 90°)"),
    (["--tol", "0"], "--tol"),
    (["--model", "magic"], "magic"),
])
def test_bad_input_one_line_exit_2_no_file(tmp_path, args, message, assert_bad_input):
    out = tmp_path / "out"
    result = run([*args, "--out", str(out)])
    assert message in result.output
    assert_bad_input(result, message, out)


def test_solver_failure_exits_1_without_files(tmp_path):
    # A real failure: one Newton iteration leaves a residual of ~1e-3 at H = 10.
    out = tmp_path / "out"
    result = run(["--H", "10", "--N", "50", "--max-iter", "1", "--out", str(out), "--quiet"])
    assert result.exit_code == 1
    assert result.output.count("Error") == 1
    assert "H = 10: Newton failed" in result.output
    assert "status=max-iterations" in result.output and "Traceback" not in result.output
    assert not out.exists()


def test_newton_cap_is_recorded_and_validated(tmp_path, assert_bad_input):
    result = run(["--H", "10", "--N", "50", "--max-iter", "7", "--out", str(tmp_path),
                  "--quiet"])
    assert result.exit_code == 0, result.output
    meta = json.loads((tmp_path / "profile.json").read_text())
    assert meta["settings"]["max_newton_iterations"] == 7
    assert meta["results"]["profiles"][0]["iterations"] <= 7
    out = tmp_path / "bad"
    bad = run(["--max-iter", "0", "--out", str(out)])
    assert_bad_input(bad, "--max-iter 0", out)
