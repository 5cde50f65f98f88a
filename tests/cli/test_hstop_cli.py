"""``stzgran hstop``: outputs, options and bad input (one line, exit 2, no file)."""

import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.solvers.threshold_methods import MAX_ANGLES
from stzgran.solvers.thresholds import theta_grid
from stzgran.parameters import STZParameters
from stzgran.model import coulomb_angle, hstop_exact
from stzgran.status import Status

PAPER = STZParameters()
OUTPUTS = ("hstop.csv", "hstop.png", "hstop.json")


def run(args, tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["hstop", *args, "--out", str(out)])
    return result, out


def test_default_sweep_writes_three_files(tmp_path):
    result, out = run([], tmp_path)
    assert result.exit_code == 0, result.output
    for name in OUTPUTS:
        assert (out / name).stat().st_size > 0
    frame = pd.read_csv(out / "hstop.csv")
    assert list(frame.columns[:4]) == ["theta_deg", "hstop", "status", "method"]
    assert {"bracket_lo", "bracket_hi", "rel_error_estimate", "evaluations"} <= set(frame)
    assert len(frame) == 29
    assert frame["theta_deg"].iloc[0] == 18.0 and frame["theta_deg"].iloc[-1] == 32.0
    assert set(frame["method"]) == {"exact"}
    np.testing.assert_allclose(frame["hstop"], hstop_exact(frame["theta_deg"], PAPER),
                               rtol=1e-13)
    assert np.all(np.diff(frame["hstop"]) < 0)
    side = json.loads((out / "hstop.json").read_text())
    # Every float survives the round trip: the CSV holds the JSON's numbers, all digits.
    for column in ("hstop", "bracket_lo", "bracket_hi", "rel_error_estimate"):
        assert list(frame[column]) == [row[column] for row in side["results"]["angles"]]
    assert side["command"] == "hstop" and side["method"] == "exact"
    assert side["settings"]["rtol"] == 1e-8
    assert side["parameters"]["gamma"] == PAPER.gamma
    assert len(side["results"]["angles"]) == 29
    assert side["results"]["coulomb_angle_deg"] == pytest.approx(coulomb_angle(PAPER))
    assert side["settings"]["reference_table_bundled"] is True
    png = (out / "hstop.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_linear_method_agrees_with_exact(tmp_path):
    result, out = run(["--theta-range", "18:30:3", "--method", "linear", "--no-data"],
                      tmp_path)
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out / "hstop.csv")
    assert set(frame["method"]) == {"linear"} and set(frame["status"]) == {"converged"}
    np.testing.assert_allclose(frame["hstop"], hstop_exact(frame["theta_deg"], PAPER),
                               rtol=1e-9)
    assert np.all(frame["bracket_lo"] <= frame["hstop"])
    assert np.all(frame["hstop"] <= frame["bracket_hi"])
    side = json.loads((out / "hstop.json").read_text())
    assert side["settings"]["N"] == 200
    assert len(side["results"]["angles"]) == 5
    assert side["settings"]["reference_table"] is None


def test_single_angles_and_below_coulomb_angle(tmp_path):
    result, out = run(["--theta", "24", "--theta", "10", "--theta", "15"], tmp_path)
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out / "hstop.csv")
    assert list(frame["theta_deg"]) == [10.0, 15.0, 24.0]
    assert math.isinf(frame["hstop"][0]) and math.isinf(frame["hstop"][1])
    assert list(frame["status"][:2]) == [Status.JAMS_AT_ANY_HEIGHT] * 2
    # Said once on the terminal, not as an error.
    assert result.output.count("no layer flows at any height") == 1
    assert "Error" not in result.output


def test_range_and_single_angles_combine(tmp_path):
    result, out = run(["--theta-range", "20:21:0.5", "--theta", "30"], tmp_path)
    assert result.exit_code == 0, result.output
    assert list(pd.read_csv(out / "hstop.csv")["theta_deg"]) == [20.0, 20.5, 21.0, 30.0]


def test_other_reference_table(tmp_path):
    data = tmp_path / "mine.csv"
    data.write_text("theta_deg,hstop_d\n22,10\n25,3\n")
    result, out = run(["--data", str(data), "--theta", "24"], tmp_path)
    assert result.exit_code == 0, result.output
    side = json.loads((out / "hstop.json").read_text())
    assert side["settings"]["reference_table"] == str(data)
    assert side["settings"]["reference_table_bundled"] is False


def test_parameter_overrides_reach_the_solver(tmp_path):
    result, out = run(["--theta", "30", "--ell", "2.5", "--gamma", "5"], tmp_path)
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out / "hstop.csv")
    assert frame["hstop"][0] == pytest.approx(
        hstop_exact(30.0, PAPER.with_(ell=2.5, gamma=5.0)), rel=1e-11)


BAD = [
    (["--theta-range", "abc"], "does not parse"),
    (["--theta-range", "18:32"], "does not parse"),
    (["--theta-range", "18:32:0.5:1"], "does not parse"),
    (["--theta-range", "a:b:c"], "does not parse"),
    (["--theta-range", "18:32:0"], "STEP > 0"),
    (["--theta-range", "18:32:-0.5"], "STEP > 0"),
    (["--theta-range", "32:18:0.5"], "STOP ≥ START"),
    (["--theta-range", "0:10:1"], "outside (0°, 90°)"),
    (["--theta-range", "80:95:5"], "outside (0°, 90°)"),
    (["--theta-range", "-5:10:1"], "outside (0°, 90°)"),
    (["--theta-range", "nan:10:1"], "finite"),
    (["--theta", "90"], "outside (0°, 90°)"),
    (["--theta", "0"], "outside (0°, 90°)"),
    (["--theta", "-3"], "outside (0°, 90°)"),
    (["--theta", "24", "--theta", "120"], "outside (0°, 90°)"),
    (["--theta-range", "1:89:0.0001"], "more than the limit of 100000"),
    (["--theta-range", "0.001:89.999:1e-9"], "more than the limit of 100000"),
    (["--rtol", "0"], "outside [1e-12, 0.1]"),
    (["--rtol", "-1e-8"], "outside [1e-12, 0.1]"),
    (["--rtol", "0.5"], "outside [1e-12, 0.1]"),
    (["--rtol", "nan"], "outside [1e-12, 0.1]"),
    (["--N", "3", "--method", "linear"], "N must be an integer"),
    (["--method", "magic"], "Invalid value for '--method'"),
    (["--data", "missing.csv"], "not found"),
    (["--no-data", "--data", "x.csv"], "contradict"),
    (["--gamma", "-1"], "must be finite and positive"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_one_line_exit_2_no_file(tmp_path, args, message, assert_bad_input):
    result, out = run(args, tmp_path)
    assert_bad_input(result, message, out)


def test_limit_is_inclusive():
    # Exactly MAX_ANGLES angles is accepted (the count is computed, not the grid built).
    grid = theta_grid(1.0, 1.0 + (MAX_ANGLES - 1) * 1e-4, 1e-4)
    assert grid.size == MAX_ANGLES


@pytest.mark.parametrize("spec, expected", [
    ((18, 32, 0.5), 29),
    ((18, 19, 0.3), 4),            # 19 is not on the grid: last is 18.9
    ((18, 18.3, 0.1), 4),          # 18.3 is on the grid despite 0.1 not being exact
    ((20, 20, 1), 1),
])
def test_grid_includes_stop_when_on_grid(spec, expected):
    grid = theta_grid(*spec)
    assert grid.size == expected
    start, stop, step = spec
    assert grid[0] == start and grid[-1] <= stop
    if (stop - start) / step == round((stop - start) / step):
        assert grid[-1] == stop


def test_a_tolerance_finer_than_double_precision_is_refused(tmp_path, assert_bad_input):
    result, out = run(["--theta", "24", "--method", "linear", "--rtol", "1e-17"], tmp_path)
    assert_bad_input(result, "--rtol", out, also=["1e-12"])


def test_cli_module_import_is_light():
    code = ("import sys, stzgran.cli; "
            "print(any(m in sys.modules for m in ('numpy', 'pandas', 'matplotlib')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_a_dynamic_angle_out_of_time_is_written_marked_and_exits_1(tmp_path, monkeypatch):
    from stzgran.solvers import thresholds

    monkeypatch.setattr(thresholds, "DYNAMIC_SECONDS", 0.3)
    result, out = run(["--theta", "24", "--theta", "30", "--method", "dynamic", "--no-data"],
                      tmp_path)
    assert result.exit_code == 1, result.output
    assert "Warning: θ = 24°, 30°: time-budget" in result.output
    frame = pd.read_csv(out / "hstop.csv")
    assert list(frame["status"]) == ["time-budget"] * 2
    side = json.loads((out / "hstop.json").read_text())
    assert side["status"] == "time-budget" and "time-budget" in side["figures"][0]["caption"]


def test_a_figure_with_a_missed_angle_says_so(tmp_path, monkeypatch):
    from stzgran.solvers import thresholds

    monkeypatch.setattr(thresholds, "MAX_REFINE", 1)    # the cost cap at the first mesh
    result, out = run(["--theta", "24", "--theta", "30", "--method", "linear",
                       "--rtol", "2e-11", "--no-data"], tmp_path)
    assert result.exit_code == 1, result.output
    figure = json.loads((out / "hstop.json").read_text())["figures"][0]
    assert "1 angle(s) missed rtol 2e-11" in figure["title"]
    assert "tolerance-not-met" in figure["caption"] and "black crosses" in figure["caption"]
