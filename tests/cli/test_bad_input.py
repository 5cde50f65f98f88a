"""Bad input never gets a traceback, a hang or a partial file: one regression test per
reproduced failure, and the output folder's checks."""

import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.status import InputError
from stzgran.io.output import OutputSet, check_out_dir

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def clean_tmp(tmp_path, monkeypatch):
    """A private TMPDIR, to see whether anything is left in it."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


def run(args):
    return CliRunner().invoke(main, args)


def test_profile_near_90_degrees_is_refused_with_the_usable_angle(tmp_path,
                                                                  assert_bad_input):
    line = assert_bad_input(run(["profile", "--theta", "89.99", "--H", "5",
                                 "--out", str(tmp_path / "o")]), "μ tan θ", tmp_path / "o",
                            also=["θ ≤ 89.71"])
    assert "200" in line


@pytest.mark.parametrize("args, words", [
    (["--N", "100000000"], ["--N", "at most 16384"]),
    (["--n-out", "100000000"], ["--n-out", "10000"]),
    (["--n-out", "5000", "--N", "1000"], ["rows"]),
    (["--mu", "1e-300"], ["mu", "1e-08"]),
    (["--gamma", "1e308"], ["gamma", "1e+08"]),
    (["--eps0", "1e-300"], ["eps0", "1e-08"]),
    (["--t-end", "1e308"], ["--t-end", "1e+12"]),
    # Found by the fuzz test: subnormal or tiny heights and horizons (a singular Jacobian,
    # a zero in the log-spaced output times, or an integration that never finished).
    (["--H", "1e-320"], ["H/ℓ", "1e-09"]),
    (["--H", "1e-30"], ["H/ℓ", "1e-09"]),
    (["--t-end", "5e-324"], ["--t-end", "1e-290"]),
    (["--rtol", "1e-300"], ["--rtol", "1e-12"]),
])
def test_evolve_sizes_and_extremes_are_refused_before_any_work(tmp_path, args, words,
                                                               assert_bad_input):
    start = time.perf_counter()
    assert_bad_input(run(["evolve", *args, "--out", str(tmp_path / "o")]), out=tmp_path / "o",
                     also=words)
    # Refused before the allocation or the integration (which took minutes or crashed).
    assert time.perf_counter() - start < 5.0


def test_tiny_angles_jam_or_are_refused_without_a_warning(tmp_path, assert_bad_input):
    """Found by the fuzz test: tan θ underflows (5e-324°) or the integrator's scales do."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a raw numpy warning would become an internal error
        result = run(["shear", "--theta", "5e-324", "--out", str(tmp_path / "a")])
        assert result.exit_code == 0 and "jammed" in result.stdout, result.output
        assert_bad_input(run(["evolve", "--theta", "1e-300", "--init", "jammed",
                              "--out", str(tmp_path / "b")]), "μ tan θ", also=["too small"])


def _read_only_folder(tmp_path):
    """A folder we cannot write in: a read-only tmpfs when root (root ignores permission
    bits), else a chmod'd folder; None if neither can be had."""
    ro = tmp_path / "RO"
    ro.mkdir()
    if os.geteuid() == 0:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(ro)],
                              capture_output=True)
        return ro if done.returncode == 0 else None
    ro.chmod(0o555)
    return ro


@pytest.mark.parametrize("case", ["dev-null", "file-parent", "proc", "sys", "read-only",
                                  "read-only-sub", "dir-in-the-way", "file-as-out"])
def test_out_problems_are_refused_before_the_work_and_leave_nothing(tmp_path, clean_tmp,
                                                                    case, assert_bad_input):
    command = ["hstop", "--theta", "24"]
    words = []
    if case == "dev-null":
        out, words = "/dev/null", ["device"]
    elif case == "file-parent":
        (tmp_path / "FILE").write_text("x")
        out, words = str(tmp_path / "FILE" / "sub"), ["is a file", "FILE"]
    elif case == "proc":
        out = "/proc/x"
    elif case == "sys":
        command, out = ["shear", "--theta", "24"], "/sys/x"
    elif case.startswith("read-only"):
        ro = _read_only_folder(tmp_path)
        if ro is None:
            pytest.skip("no read-only folder can be made here")
        out = str(ro if case == "read-only" else ro / "sub")
        words = ["cannot"]
        if case == "read-only-sub":
            command = ["fit"]
    elif case == "dir-in-the-way":
        (tmp_path / "D" / "hstop.csv").mkdir(parents=True)
        out, words = str(tmp_path / "D"), ["hstop.csv", "in the way"]
    else:
        (tmp_path / "FILE").write_text("x")
        out, words = str(tmp_path / "FILE"), ["is a file"]
    try:
        assert_bad_input(run([*command, "--out", out]), "--out", also=words)
    finally:
        if case.startswith("read-only") and os.path.ismount(tmp_path / "RO"):
            subprocess.run(["umount", str(tmp_path / "RO")], capture_output=True)
    assert list(clean_tmp.iterdir()) == []
    if case == "dir-in-the-way":
        assert [p.name for p in (tmp_path / "D").iterdir()] == ["hstop.csv"]


def test_paper_out_is_checked_before_the_paper_runs(clean_tmp, assert_bad_input):
    start = time.perf_counter()
    assert_bad_input(run(["paper", "--quick", "--out", "/dev/null"]), "device")
    assert time.perf_counter() - start < 5.0  # the quick paper itself takes longer
    assert list(clean_tmp.iterdir()) == []


def test_an_empty_out_is_refused_not_the_current_folder(tmp_path, monkeypatch,
                                                        assert_bad_input):
    monkeypatch.chdir(tmp_path)
    assert_bad_input(run(["shear", "--out", ""]), "--out is empty")
    assert list(tmp_path.iterdir()) == []


def test_check_out_dir_creates_nothing(tmp_path):
    check_out_dir(tmp_path / "a" / "b", stem="hstop")
    assert list(tmp_path.iterdir()) == []


def test_staging_is_removed_on_interrupt_and_the_folder_it_created_too(tmp_path):
    out = tmp_path / "new" / "deeper"
    with pytest.raises(KeyboardInterrupt):
        with OutputSet(out) as stage:
            stage.write_text("a.txt", "partial")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_a_folder_in_the_way_at_commit_publishes_nothing(tmp_path):
    (tmp_path / "b.txt").mkdir()
    with pytest.raises(InputError, match="in the way"):
        with OutputSet(tmp_path) as stage:
            stage.write_text("a.txt", "new")
            stage.write_text("b.txt", "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.txt"]


@pytest.mark.parametrize("args, words", [
    (["--theta-range", "18:32:1e-320"], ["angles", "larger step"]),
    (["--theta-range", ""], ["--theta-range ''", "does not parse"]),
    (["--N", "100000000", "--method", "linear", "--theta", "24"], ["N must be an integer in [8, 100000]"]),
    (["--gamma", "1e308", "--method", "linear", "--theta", "24"], ["gamma", "usable range"]),
])
def test_hstop_bad_sweeps_and_sizes_are_refused(tmp_path, args, words, assert_bad_input):
    assert_bad_input(run(["hstop", *args, "--out", str(tmp_path / "o")]), out=tmp_path / "o",
                     also=words)


def test_profile_far_outside_the_range_is_refused_without_a_raw_warning(tmp_path,
                                                                        assert_bad_input):
    result = run(["profile", "--gamma", "1e308", "--out", str(tmp_path)])
    assert "RuntimeWarning" not in result.output
    assert_bad_input(result, "gamma", also=["1e-08 … 1e+08"])


def test_profile_mu_400_is_inside_the_rate_limit_and_computed_finite(tmp_path,
                                                                      assert_bad_input):
    """μ tan 24° = 178 < MAX_MU_ZETA: the rates are huge but finite, no warning."""
    result = run(["profile", "--mu", "400", "--H", "5", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "Warning" not in result.stderr and "inf" not in result.stdout
    result = run(["profile", "--mu", "500", "--H", "5", "--out", str(tmp_path / "x")])
    assert_bad_input(result, "μ tan θ = 222.6")


@pytest.mark.parametrize("args, words", [
    (["profile", "--ell", "1e-300", "--H", "5"], ["ell"]),
    (["profile", "--ell", "1e300", "--H", "5"], ["ell"]),
    (["profile", "--ell", "1e-8", "--H", "1e3"], ["H/ℓ", "H = 1000"]),
    (["paper", "--quick", "--ell", "1e-300"], ["ell"]),
    (["bench", "--quick", "--mu", "1e-300"], ["mu"]),
    (["bench", "--quick", "--mu", "1e-8"], ["Coulomb angle Φ = 89.98"]),
    (["paper", "--gamma", "1e8"], ["Coulomb angle"]),
])
def test_messages_name_the_real_cause(tmp_path, args, words, assert_bad_input):
    line = assert_bad_input(run([*args, "--out", str(tmp_path / "o")]), also=words)
    assert "N = " not in line and "smaller N" not in line
    assert "90.2" not in line and "angle 9" not in line


def test_a_layer_far_below_hstop_is_jammed_not_a_mesh_error(tmp_path):
    result = run(["profile", "--H", "1e-300", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "H = 1e-300: jammed" in result.stdout


@pytest.mark.parametrize("args", [
    ["shear", "--gamma", "x"], ["profile", "--N", "3.5"], ["profile", "--model", "foo"],
    ["shear", "--config", "."], ["shear", "--nope"], ["nope"],
])
def test_click_usage_errors_are_one_line(args, assert_bad_input):
    line = assert_bad_input(run(args))
    assert "--help" in line  # where to look, on the same line


def test_a_directory_as_fit_data_is_refused_in_one_line(assert_bad_input):
    # --data takes a bundled table's name or a path, so the fit's loader (not click) answers.
    line = assert_bad_input(run(["fit", "--data", "."]))
    assert "'.'" in line and "a folder" in line


def test_full_width_digits_are_numbers_on_purpose(tmp_path):
    """Python's float() reads any Unicode decimal digit; --H '５' is H = 5 (docs/conventions.md)."""
    wide = run(["profile", "--H", "５", "--out", str(tmp_path / "a")])
    ascii_ = run(["profile", "--H", "5", "--out", str(tmp_path / "b")])
    assert wide.exit_code == 0 and wide.stdout.splitlines()[1:] == ascii_.stdout.splitlines()[1:]


def test_time_limit_stops_cleanly_with_what_was_reached(tmp_path):
    out = tmp_path / "o"
    start = time.perf_counter()
    result = run(["evolve", "--lambda-init", "0", "--max-seconds", "4", "--out", str(out)])
    assert time.perf_counter() - start < 10.0  # the run itself takes ~50 s
    assert result.exit_code == 1, result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "status time-budget" in lines[0]
    # What was reached (on a loaded machine the budget may run out before the integration).
    assert re.search(r"integrated to t = [0-9.e+-]+ of t_end = 10000|initial state|starting",
                     lines[0]), lines[0]
    assert "no files written" in lines[0]
    assert not out.exists()


def test_max_seconds_must_be_positive_and_finite(assert_bad_input):
    assert_bad_input(run(["evolve", "--max-seconds", "0"]), "--max-seconds")
    assert_bad_input(run(["paper", "--max-seconds", "inf"]), "--max-seconds")


@pytest.mark.parametrize("number, words", [(signal.SIGINT, "(Ctrl-C)"),
                                           (signal.SIGTERM, "by SIGTERM")])
def test_a_stop_signal_exits_128_plus_n_promptly_and_leaves_nothing(tmp_path, number, words):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp), PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "stzgran", "evolve", "--lambda-init", "0", "--out",
         str(tmp_path / "o")], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(3.0)  # inside the integration (which takes ~50 s)
    sent = time.perf_counter()
    proc.send_signal(number)
    _, err = proc.communicate(timeout=30)
    # Promptly: within the integrator's next step, with room for a loaded one-CPU machine.
    assert time.perf_counter() - sent < 5.0
    assert proc.returncode == 128 + number, err
    assert err.strip().splitlines() == [f"Error: interrupted {words}; no files written"]
    assert list(tmp.iterdir()) == [] and not (tmp_path / "o").exists()
