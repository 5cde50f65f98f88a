"""The table readers: comments, bad cells named by their line, bundled H_stop tables by
name, ``fit --list-data`` and several ``--data`` tables."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.io.tables import (BUNDLED_TABLES, bundled_table_path, load_hstop_table,
                               load_outcomes_table, load_sigma, load_velocity_table)
from stzgran.status import InputError

ROOT = Path(__file__).resolve().parents[2]


def test_the_1999_table_is_the_exponential_law_to_its_rounding():
    """Independent of the package: the law written out here, θ1 = 20.7°, θ2 = 32.8°,
    A = 1.96, d = 0.5 mm, H = A d ln((tanθ2 − tanθ1)/(tanθ − tanθ1))."""
    frame = pd.read_csv(bundled_table_path("hstop_pouliquen_1999_exponential.csv"))
    t = np.tan(np.radians(frame["theta_deg"].to_numpy()))
    t1, t2 = math.tan(math.radians(20.7)), math.tan(math.radians(32.8))
    d = 0.5
    h_mm = 1.96 * d * np.log((t2 - t1) / (t - t1))
    # Printed with 4 decimals: rounding error ≤ 5e-5 (mm and d).
    assert np.max(np.abs(h_mm - frame["hstop_mm"])) <= 5.0001e-5
    assert np.max(np.abs(h_mm / d - frame["hstop_d"])) <= 5.0001e-5
    # Every 0.25°, kept where 1.5 d ≤ H_stop ≤ 35 d, and no row of that range left out.
    assert np.allclose(np.diff(frame["theta_deg"]), 0.25)
    assert frame["hstop_d"].between(1.5, 35).all()
    for edge in (frame["theta_deg"].min() - 0.25, frame["theta_deg"].max() + 0.25):
        te = math.tan(math.radians(edge))
        h = 1.96 * math.log((t2 - t1) / (te - t1)) if te > t1 else math.inf
        assert not 1.5 <= h <= 35


def test_every_registered_table_is_package_data_and_loads_by_name():
    for entry in BUNDLED_TABLES:
        table = load_hstop_table(entry.name)
        assert table.source == str(bundled_table_path(entry.file))
        assert table.bundled and table.bundled_entry == entry
    # The wheel ships them: package-data covers every registered file.
    text = (ROOT / "pyproject.toml").read_text()
    assert 'stzgran = ["data/*.csv", "data/*.md"]' in text
    assert all(e.file.endswith(".csv") for e in BUNDLED_TABLES)


def test_list_data_names_every_table_with_its_provenance():
    res = CliRunner().invoke(main, ["fit", "--list-data"])
    assert res.exit_code == 0, res.output
    for entry in BUNDLED_TABLES:
        assert entry.name in res.output and entry.provenance in res.output
    assert "second-hand" in res.output and "not raw measurements" in res.output


def test_data_by_name_from_another_folder(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, "-m", "stzgran", "fit", "--data",
                          "pouliquen-1999-exponential", "--out", "o"],
                         capture_output=True, text=True, cwd=tmp_path, env=env)
    assert res.returncode == 0, res.stderr
    doc = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert doc["results"]["data"]["n_points"] == 24
    assert doc["results"]["data"]["bundled"] is True
    # The exponential table is not said to fit the rational law to its rounding.
    assert "(the table was sampled from this law" not in res.stdout


def test_unknown_name_is_one_line_naming_the_choices(tmp_path, assert_bad_input):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--data", "pouliquen-2099", "--out", str(out)])
    assert_bad_input(res, "not found", out)
    assert "pouliquen-forterre-2002" in res.output and "a header row" in res.output


def test_data_help_says_what_the_file_must_look_like():
    res = CliRunner().invoke(main, ["fit", "--help"])
    text = " ".join(res.output.split())
    assert "header row" in text and "degrees" in text and "one H_stop column" in text


def test_two_tables_one_figure_one_block_each(tmp_path):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--data", "pouliquen-forterre-2002", "--data",
                                    "pouliquen-1999-exponential", "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "fit.json").read_text())
    tables = doc["results"]["tables"]
    assert [t["name"] for t in tables] == ["pouliquen-forterre-2002",
                                           "pouliquen-1999-exponential"]
    # Each block is that table's own fit: the same as fitting it alone.
    alone = tmp_path / "alone"
    CliRunner().invoke(main, ["fit", "--data", "pouliquen-forterre-2002", "--out", str(alone)])
    single = json.loads((alone / "fit.json").read_text())["results"]
    assert tables[0]["model_comparison"][0]["rms_log"] == pytest.approx(
        single["model_comparison"][0]["rms_log"], rel=1e-9)
    assert tables[1]["data"]["n_points"] == 24
    frame = pd.read_csv(out / "fit.csv")
    assert frame.groupby("table").size().to_dict() == {"pouliquen-forterre-2002": 9,
                                                       "pouliquen-1999-exponential": 24}
    assert [f["file"] for f in doc["figures"]] == ["fit.png"]
    assert "2 tables" in doc["figures"][0]["title"]
    assert res.output.count("── table ") == 2


def test_a_header_naming_a_column_twice_is_refused(tmp_path, assert_bad_input):
    path = tmp_path / "t.csv"
    path.write_text("theta_deg,hstop_d,hstop_d\n22,10,1\n23,8,1\n24,5,1\n")
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--data", str(path), "--out", str(out)])
    assert_bad_input(res, "names column 'hstop_d' twice", out)


def test_one_column_for_two_roles_is_refused(tmp_path, assert_bad_input):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["fit", "--hstop-col", "theta_deg", "--out", str(out)])
    assert_bad_input(res, "column 'theta_deg' is named by both", out)


COMMENTED = "# measured 2026\ntheta_deg,H,hstop_d,outcome,u_surface,s\n\n# first angle\n" \
            "22,3,10,flows,8.5,1\n  # indented comment\n24,2,5,stops,4.25,0.5\n"


def test_every_reader_skips_comment_and_blank_lines(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(COMMENTED)
    table = load_hstop_table(path)
    np.testing.assert_array_equal(table.theta_deg, [22.0, 24.0])
    np.testing.assert_array_equal(table.hstop, [10.0, 5.0])
    outcomes = load_outcomes_table(path, "theta_deg", "H", "outcome")
    assert outcomes.flows.tolist() == [True, False] and outcomes.H.tolist() == [3.0, 2.0]
    velocity = load_velocity_table(path, "theta_deg", "H", "u_surface")
    assert velocity.u.tolist() == [8.5, 4.25]
    assert load_sigma(path, "s", 2).tolist() == [1.0, 0.5]


@pytest.mark.parametrize("text, message", [
    ("# a\ntheta_deg,hstop_d\n# b\n22,10\n23,abc\n",
     "column 'hstop_d', row 5: 'abc' is not a finite number"),
    ("theta_deg,hstop_d\n22,10\n23,\n", "row 3: is empty"),
    ("theta_deg,hstop_d\n22,10\n23\n", "row 3: is empty"),
    ("theta_deg,hstop_d\n22,nan\n", "row 2: 'nan' is not a finite number"),
    ("theta_deg,hstop_d\n22,inf\n", "row 2: 'inf' is not a finite number"),
    ("theta_deg,hstop_d\n22,10,3\n", "line 2 has 3 cells, the header 2"),
    ("theta_deg,hstop_d\n95,10\n", "row 2: angle 95° is outside (0°, 90°)"),
    ("theta_deg,hstop_d\n22,-1\n", "H_stop -1 must be positive"),
    ("# only a comment\n", "is empty"),
    ("theta_deg,hstop_d\n", "has 0 data rows"),
    ("theta,hstop_d\n22,10\n", "no column 'theta_deg' (columns: theta, hstop_d)"),
])
def test_a_bad_table_is_one_message_naming_the_line(tmp_path, text, message):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(InputError) as caught:
        load_hstop_table(path)
    assert message in str(caught.value) and "\n" not in str(caught.value)
