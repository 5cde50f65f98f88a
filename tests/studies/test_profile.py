"""``stzgran profile``: outputs, their columns and sidecar, jammed layers, bad input."""

import math
import json
import re

import numpy as np
import pandas as pd
import pytest

from click.testing import CliRunner

from stzgran.cli import main
from stzgran.io.output import PROFILE_COLUMNS as CSV_COLUMNS
from stzgran.solvers import steady
from stzgran.solvers.steady import steady_profile
from stzgran.parameters import STZParameters
from stzgran.model import hstop_exact
from stzgran.status import Status, Verdict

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
    meta = json.loads((tmp_path / "profile.json").read_text())
    assert meta["command"] == "profile" and meta["status"] == "ok"
    assert meta["settings"]["rtol"] == 1e-6 and meta["settings"]["model"] == "auto"
    rows = meta["results"]["profiles"]
    assert [r["H"] for r in rows] == [5.0, 10.0, 20.0, 40.0]
    for r, (H, part) in zip(rows, frame.groupby("H")):
        assert r["status"] == Status.CONVERGED and r["model"] == "nonlocal" and r["rtol"] == 1e-6
        assert set(r["rel_error_estimate"]) == {"u_surface", "T_base", "Delta_base", "profiles"}
        assert all(0 < v <= 1e-6 for v in r["rel_error_estimate"].values())
        levels = r["grid"]["levels"]
        # The default heights are spectral: the last two degrees (rising); the profile
        # is reported on the composite output mesh, interpolated.
        assert r["grid"]["scheme"] == "spectral" and r["mesh"] == "spectral"
        assert len(levels) == 2 and levels[0] < levels[1] <= 1.5 * levels[0]
        assert r["N"] == levels[-1] and r["grid"]["intervals_solved"] >= sum(levels)
        assert len(part) == r["grid"]["nodes_reported"] == steady.OUTPUT_INTERVALS + 1
        assert part["y"].iloc[0] == 0 and part["y"].iloc[-1] == H
        np.testing.assert_allclose(part["y_over_H"], part["y"] / H)
        assert part["u"].iloc[0] == 0 and np.all(np.diff(part["u"]) >= 0)
        assert (part["model"] == "nonlocal").all() and (part["status"] == Status.CONVERGED).all()
        # The CSV holds the library's numbers (10 significant digits).
        assert part["u"].iloc[-1] == pytest.approx(r["u_surface"], rel=1e-9)
        # Within rtol of the plain fine solve (which is itself ~1e-7 off at N = 4000).
        prof = steady_profile(24.0, H, P, 4000)
        assert r["u_surface"] == pytest.approx(prof.u[-1], rel=1e-6)
        assert r["residual"] < 1e-3 * r["rtol"]        # Newton resolved far below rtol
    assert meta["results"]["hstop"] == pytest.approx(hstop_exact(24.0, P), rel=1e-12)
    assert "u(H) = " in result.output


def test_jammed_layers_warn_and_exit_zero(tmp_path):
    hs = hstop_exact(24.0, P)
    result = run(["--H", f"1,{0.999 * hs},{1.01 * hs},10", "--N", "200", "--rtol", "1e-4",
                  "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.output.splitlines() if line.startswith("Warning")]
    assert len(warnings) == 1 and "jammed" in warnings[0] and "1.74088" in warnings[0]
    frame = pd.read_csv(tmp_path / "profile.csv")
    statuses = frame.groupby("H")["status"].first()
    assert list(statuses) == [Verdict.JAMMED, Verdict.JAMMED, Status.CONVERGED, Status.CONVERGED]
    jammed = frame[frame["status"] == Verdict.JAMMED]
    assert (jammed["strain_rate"] == 0).all() and (jammed["T"] == 0).all()
    assert jammed["Delta"].isna().all()  # any Δ is a jammed steady state
    flowing = frame[np.isclose(frame["H"], 1.01 * hs, rtol=1e-9)]
    meta = json.loads((tmp_path / "profile.json").read_text())
    entry = meta["results"]["profiles"][2]
    assert len(flowing) == entry["grid"]["nodes_reported"] > 32
    assert flowing["strain_rate"].max() > 0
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


def test_auto_keeps_the_nonlocal_solver_where_the_base_layer_misses_rtol(tmp_path):
    # At H = 5000 the depth-averaged deviation is ~1e-4 but T(0) and Δ(0) are ~25-70 % off.
    result = run(["--H", "5000", "--rtol", "1e-3", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    row = json.loads((tmp_path / "profile.json").read_text())["results"]["profiles"][0]
    assert row["model"] == "nonlocal" and row["local_deviation_estimate"] > 0.2


def test_tolerance_not_met_is_written_marked_and_exits_1(tmp_path):
    hs = hstop_exact(24.0, P)
    result = run(["--H", f"{(1 + 1e-7) * hs},10", "--N", "32", "--max-N", "256", "--rtol", "1e-4",
                  "--out", str(tmp_path)])
    assert result.exit_code == 1
    warnings = [line for line in result.output.splitlines() if line.startswith("Warning")]
    assert len(warnings) == 1 and "tolerance-not-met" in warnings[0]
    meta = json.loads((tmp_path / "profile.json").read_text())
    assert meta["status"] == Status.TOLERANCE_NOT_MET
    rows = meta["results"]["profiles"]
    assert rows[0]["status"] == Status.TOLERANCE_NOT_MET and rows[1]["status"] == Status.CONVERGED
    assert max(rows[0]["rel_error_estimate"].values()) > 1e-4
    frame = pd.read_csv(tmp_path / "profile.csv")
    assert list(frame.groupby("H")["status"].first()) == [Status.TOLERANCE_NOT_MET, Status.CONVERGED]
    # The figure says so in its title, naming the height and the estimate against rtol.
    title = next(f["title"] for f in meta["figures"] if f["file"] == "profile.png")
    assert "tolerance not met" in title and f"{(1 + 1e-7) * hs:g}" in title
    assert "> rtol 0.0001" in title


def test_the_surface_row_is_at_y_equal_h_exactly():
    from stzgran.api import profile

    # H with more digits than any format: the reported heights end at H itself, whichever
    # discretisation ran (spectral; differences near H_stop).
    for H, method in ((7.123456789012345, "spectral"), (446.26647584684514, "spectral"),
                      (7.123456789012345, "differences")):
        p = profile(24.0, H, method=method)
        assert p.ok and p.y[-1] == H and p.y[0] == 0.0


def test_a_miss_by_a_few_percent_reads_as_a_miss(tmp_path):
    # Measured: at H = 1.7408837 (1 + 3.3e-6 H_stop), --rtol 1e-8 ends at --max-N 16384
    # with an estimate of 1.03e-8; two significant digits printed it as
    # "1e-08 > rtol 1e-08".
    result = run(["--H", "1.7408837", "--rtol", "1e-8", "--out", str(tmp_path)])
    assert result.exit_code == 1
    row = json.loads((tmp_path / "profile.json").read_text())["results"]["profiles"][0]
    worst = max(row["rel_error_estimate"].values())
    assert row["status"] == Status.TOLERANCE_NOT_MET and 1e-8 < worst < 1.1e-8
    assert row["rel_error_estimate"]["u_surface"] > 1e-8
    shown = [re.search(pattern, text).group(1) for pattern, text in (
        (r"estimated error (\S+);", result.output),          # the stdout line
        (r"up to (\S+) > rtol", result.output),               # the warning
        (r"u_surface (\S+),", row["message"]))]              # the sidecar's message
    assert all(float(x) > 1e-8 for x in shown), shown

@pytest.mark.parametrize("args,message", [
    (["--H", "5,abc"], "does not parse"),
    (["--H", "5,,10"], "comma-separated list"),
    (["--H", "0"], "must be finite and positive"),
    (["--H", "-3,5"], "must be finite and positive"),
    (["--N", "2"], "--N 2"),
    (["--N", "10000000"], "--N 10000000"),
    (["--max-N", "100000"], "--max-N 100000"),
    (["--rtol", "0"], "--rtol"),
    (["--rtol", "-1e-6"], "--rtol"),
    (["--rtol", "nan"], "--rtol"),
    (["--rtol", "1e-13"], "--rtol"),
    (["--theta", "95"], "outside (0°, 90°)"),
    (["--theta", "0"], "outside (0°, 90°)"),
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
    result = run(["--H", "10", "--N", "50", "--max-iter", "1", "--method", "differences",
                  "--out", str(out), "--quiet"])
    assert result.exit_code == 1
    assert result.output.count("Error") == 1
    assert "H = 10: level N = 50: Newton failed" in result.output
    assert "status=max-iterations" in result.output and "Traceback" not in result.output
    assert not out.exists()


def test_newton_cap_is_recorded_and_validated(tmp_path, assert_bad_input):
    result = run(["--H", "10", "--N", "50", "--max-iter", "7", "--method", "differences",
                  "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    meta = json.loads((tmp_path / "profile.json").read_text())
    assert meta["settings"]["max_newton_iterations"] == 7
    # The cap holds per mesh level: levels N0·2^k, k < n, solve N0·(2^n − 1) intervals.
    entry = meta["results"]["profiles"][0]
    levels = math.log2(entry["grid"]["intervals_solved"] / 50 + 1)
    assert levels == int(levels) and entry["iterations"] <= 7 * levels
    # The spectral levels obey the same cap (and fail honestly when it is too small).
    spectral = run(["--H", "10", "--max-iter", "7", "--method", "spectral",
                    "--out", str(tmp_path / "s"), "--quiet"])
    assert spectral.exit_code == 0, spectral.output
    entry = json.loads((tmp_path / "s" / "profile.json").read_text())["results"]["profiles"][0]
    assert 0 < entry["iterations"] <= 7 * len(steady.DEGREES)
    # One step is too few at rtol 1e-10 (step tolerance 1e-6); at the default rtol one
    # step from the finite-difference start (~1e-4) is already converged.
    starved = run(["--H", "10", "--max-iter", "1", "--method", "spectral", "--rtol", "1e-10",
                   "--out", str(tmp_path / "f"), "--quiet"])
    assert starved.exit_code == 1 and "Traceback" not in starved.output
    out = tmp_path / "bad"
    bad = run(["--max-iter", "0", "--out", str(out)])
    assert_bad_input(bad, "--max-iter 0", out)


def test_the_repr_is_one_short_line_naming_the_scheme_that_ran():
    from stzgran.api import profile

    for p, scheme in ((profile(24.0, 5.0), "spectral"),
                      (profile(24.0, 5.0, method="differences"), None)):
        text = repr(p)
        assert "\n" not in text and len(text) < 200
        assert f"scheme={p.scheme!r}" in text and f"status={p.status}" in text
        assert p.scheme == scheme if scheme else p.scheme.startswith("N^-")
