"""Issue 24's general robustness: special files, full disks and stdout, closed pipes, the
environment, stop signals, API misuse, overflowing numbers, and issue 21's CSV digits.

Each kind has a fast case here; ``benchmarks/bad_inputs.py`` runs many more in fresh
processes.
"""

import csv
import errno
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stzgran import budget
from stzgran.cli import main
from stzgran.io.output import OutputSet
from stzgran.status import InputError

ROOT = Path(__file__).resolve().parents[2]
CHEAP = ["shear", "--theta", "24"]


def run(args):
    return CliRunner().invoke(main, args)


def _spawn(args, tmp_path, stdout=subprocess.PIPE, encoding="utf-8", **env):
    environ = dict(os.environ, PYTHONPATH=str(ROOT), TMPDIR=str(tmp_path), **env)
    return subprocess.run([sys.executable, "-m", "stzgran", *args], cwd=tmp_path, env=environ,
                          stdout=stdout, stderr=subprocess.PIPE, encoding=encoding,
                          timeout=60)


# --- input files that are not regular files, or not usable ---------------------------------

def _fifo(folder):
    path = folder / "fifo"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("make, words", [
    (_fifo, "a pipe or socket"),
    (lambda folder: Path("/dev/zero"), "a device"),
    (lambda folder: folder, "a folder"),
    (lambda folder: "", "an empty path"),
])
@pytest.mark.parametrize("option", ["--config", "--data"])
def test_a_special_file_is_refused_before_it_is_read(tmp_path, make, words, option,
                                                     assert_bad_input):
    source = make(tmp_path)
    if option == "--config" and source == tmp_path:
        words = "directory"  # click's own check of --config
    if option == "--data" and source == "":
        words = "not found"  # nor a bundled table's name
    args = [*CHEAP, "--config", str(source)] if option == "--config" else [
        "fit", "--data", str(source)]
    # a FIFO with no writer would block open() for ever: the refusal comes first
    assert_bad_input(run([*args, "--out", str(tmp_path / "o")]), words, out=tmp_path / "o")


def test_a_config_is_size_capped_and_may_start_with_a_bom(tmp_path, assert_bad_input):
    huge = tmp_path / "huge.toml"
    huge.write_text("[parameters]\n" + "#" * 100_000 + "\n")
    assert_bad_input(run([*CHEAP, "--config", str(huge), "--out", str(tmp_path / "o")]),
                     "KiB", out=tmp_path / "o")
    bom = tmp_path / "bom.toml"
    bom.write_bytes("\ufeff[parameters]\ngamma = 5.0\n".encode())
    result = run([*CHEAP, "--config", str(bom), "--out", str(tmp_path / "b"), "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "b" / "shear.json").read_text())["parameters"]["gamma"] == 5


@pytest.mark.parametrize("text", ["gamma = 1" + "0" * 400, "mu = 1e400", "ell = 1e-400"])
def test_a_config_number_that_overflows_is_refused(tmp_path, text, assert_bad_input):
    config = tmp_path / "c.toml"
    config.write_text(f"[parameters]\n{text}\n")
    assert_bad_input(run([*CHEAP, "--config", str(config), "--out", str(tmp_path / "o")]),
                     "parameter", out=tmp_path / "o")


@pytest.mark.parametrize("cell", ["1e300", "1e-300", "5e-324"])
def test_a_data_cell_out_of_range_is_refused(tmp_path, cell, assert_bad_input):
    data = tmp_path / "d.csv"
    data.write_text(f"# a comment line\ntheta_deg,hstop_d\n20,{cell}\n25,2\n30,1\n")
    line = assert_bad_input(run(["fit", "--data", str(data), "--out", str(tmp_path / "o")]),
                            "row 3", out=tmp_path / "o")
    assert "out of range" in line or "positive" in line


# --- full disks and full or closed stdout ---------------------------------------------------

def test_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, monkeypatch):
    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full)
    out = tmp_path / "o"
    result = run([*CHEAP, "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert result.stderr.strip().splitlines() == [
        f"Error: no space left on device writing {out / 'shear.csv'}"]
    assert not out.exists()


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full")
def test_a_full_stdout_is_one_line_and_publishes_nothing(tmp_path):
    with open("/dev/full", "w") as full:
        done = _spawn([*CHEAP, "--out", "o"], tmp_path, stdout=full)
    assert done.returncode == 1, done.stderr
    assert done.stderr.strip().splitlines()[-1] == (
        "Error: no space left on device writing stdout; no files written")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args", [["fit", "--list-data"], ["--help"], [],
                                  ["hstop", "--no-data", "--out", "o"]])
def test_a_closed_stdout_ends_quietly(tmp_path, args):
    read, write = os.pipe()
    os.close(read)  # the reader is gone, as after `| head -1`
    try:
        done = _spawn(args, tmp_path, stdout=write)
    finally:
        os.close(write)
    assert done.returncode in (0, 141)
    assert done.stderr == ""
    if "hstop" in args:  # the files are still published, whole
        assert (tmp_path / "o" / "hstop.json").is_file()
        assert not [p for p in (tmp_path / "o").iterdir() if p.name.startswith(".")]


# --- the environment --------------------------------------------------------------------------

def test_an_odd_environment_changes_nothing(tmp_path):
    done = _spawn(["hstop", "--theta", "24", "--no-data", "--out", "o"], tmp_path,
                  MPLBACKEND="nonsense", PYTHONIOENCODING="latin-1", MPLCONFIGDIR="/proc",
                  encoding="latin-1")
    assert done.returncode == 0, done.stderr
    assert [ln for ln in done.stderr.splitlines() if not ln.startswith("wrote ")] == []
    assert "?" in done.stdout  # Φ, which latin-1 cannot encode, was replaced
    assert (tmp_path / "o" / "hstop.png").is_file()


def test_bare_stzgran_prints_its_help(tmp_path):
    result = run([])
    assert result.exit_code in (0, 2)
    assert result.output.startswith("Usage:") and len(result.output.splitlines()) > 5
    assert "Error" not in result.output


# --- stop signals -------------------------------------------------------------------------

@pytest.mark.parametrize("number", [signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_while_a_file_is_written_leaves_nothing_staged(tmp_path, number):
    out = tmp_path / "o"
    with pytest.raises(budget.Interrupted), budget.interrupts():
        with OutputSet(out) as files:
            files.write_text("a.txt", "complete\n")
            os.kill(os.getpid(), number)  # handled at once: no file is being written
            files.write_text("b.txt", "never\n")
    assert budget.signal_number() == number
    assert not out.exists()


def test_sighup_ignored_under_nohup_stays_ignored():
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with budget.interrupts():
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, previous)


# --- the API refuses what the CLI refuses ---------------------------------------------------

@pytest.mark.parametrize("value", [True, "24", None, object()])
def test_an_angle_must_be_a_number(value):
    import stzgran

    with pytest.raises(InputError, match="must be a number"):
        stzgran.hstop(value)


@pytest.mark.parametrize("value", [True, "10", None])
def test_a_parameter_must_be_a_number(value):
    import stzgran

    with pytest.raises(InputError, match=r"gamma must be a number \(a float\)"):
        stzgran.Parameters(gamma=value)


def test_a_table_of_the_wrong_type_names_what_is_expected():
    import numpy as np

    from stzgran.io.tables import as_hstop_table

    with pytest.raises(InputError, match="must be a DataFrame, a CSV path") as caught:
        as_hstop_table(np.array([[20.0, 2.0], [25.0, 1.0]]))
    assert "\n" not in str(caught.value)


# --- issue 21: every float in a CSV reads back exactly ----------------------------------------

def _floats(path):
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    return rows


def test_csv_floats_round_trip_against_the_json(tmp_path):
    out = tmp_path / "o"
    result = run(["hstop", "--theta", "24.123456789", "--theta", "31.7", "--no-data",
                  "--out", str(out)])
    assert result.exit_code == 0, result.output
    angles = json.loads((out / "hstop.json").read_text())["results"]["angles"]
    rows = _floats(out / "hstop.csv")
    assert len(rows) == len(angles) == 2
    for row, angle in zip(rows, angles):
        for key in ("theta_deg", "hstop", "bracket_lo", "bracket_hi", "rel_error_estimate"):
            assert float(row[key]) == angle[key], (key, row[key], angle[key])


@settings(max_examples=40, deadline=None, database=None, derandomize=True)
@given(st.lists(st.floats(allow_nan=False), min_size=1, max_size=5))
def test_csv_text_keeps_every_digit(values):
    from stzgran.io.output import csv_text

    rows = [{"x": v, "word": "w"} for v in values]
    lines = csv_text(rows, ("x", "word")).splitlines()[1:]
    assert [float(line.split(",")[0]) for line in lines] == values


# --- fuzz: config and data files of any bytes -------------------------------------------------

CONFIG_BYTES = st.one_of(
    st.binary(max_size=64),
    st.text(max_size=40).map(lambda t: f"[parameters]\n{t}\n".encode("utf-8", "replace")),
    st.tuples(st.sampled_from(["gamma", "mu", "ell", "E0", "x"]),
              st.one_of(st.integers(min_value=-10**400, max_value=10**400).map(str),
                        st.sampled_from(["1e400", "-1e400", "nan", "inf", "true", "'3'",
                                         "1e-400", "0x10", "[1, 2]", "{a = 1}"])),
              st.sampled_from(["", "\ufeff"])).map(
        lambda t: f"{t[2]}[parameters]\n{t[0]} = {t[1]}\n".encode()),
)
DATA_BYTES = st.one_of(
    st.binary(max_size=64),
    st.lists(st.tuples(st.sampled_from(["20", "25", "30", "1e300", "-3", "nan", "x", ""]),
                       st.sampled_from(["1", "2.5", "1e300", "1e-300", "0", "inf", "é", ""])),
             max_size=4).map(lambda rows: ("theta_deg,hstop_d\n" + "".join(
                 f"{a},{b}\n" for a, b in rows)).encode()),
    st.sampled_from(["utf-16", "latin-1", "utf-8-sig"]).map(
        lambda enc: "theta_deg,hstop_d\n20,3\n25,1.5\n30,1\n# é\n".encode(enc)),
)


def _check_file_run(tmp_path_factory, args, name, content):
    folder = tmp_path_factory.mktemp("fuzz")
    path = folder / name
    path.write_bytes(content)
    result = run([*args(path), "--out", str(folder / "o")])
    assert result.exit_code in (0, 1, 2), result.output
    assert "Traceback" not in result.output and "internal error" not in result.output
    if result.exit_code == 2:
        lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("Error: "), result.output
        assert not (folder / "o").exists()


@settings(max_examples=25, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(content=CONFIG_BYTES)
def test_fuzz_config_files(tmp_path_factory, content):
    _check_file_run(tmp_path_factory, lambda p: [*CHEAP, "--config", str(p)], "c.toml", content)


@settings(max_examples=12, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(content=DATA_BYTES)
def test_fuzz_data_files(tmp_path_factory, content):
    _check_file_run(tmp_path_factory, lambda p: ["fit", "--data", str(p), "--max-seconds", "20"],
                    "d.csv", content)
