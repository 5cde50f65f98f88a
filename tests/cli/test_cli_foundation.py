"""The command line's contract: version, help, light imports, shear outputs, error paths."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import stzgran
from stzgran.cli import main

ROOT = Path(__file__).resolve().parents[2]


def run(args):
    return CliRunner().invoke(main, args)


def test_version_and_help():
    result = run(["--version"])
    assert result.exit_code == 0 and stzgran.__version__ in result.output
    result = run(["--help"])
    assert result.exit_code == 0 and "shear" in result.output


def test_python_dash_m_entry_point():
    out = subprocess.run([sys.executable, "-m", "stzgran", "--version"], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    assert stzgran.__version__ in out.stdout


def test_cli_import_is_light():
    # `stzgran --help` must not pay for numpy, scipy, pandas or matplotlib.
    code = ("import sys, stzgran.cli; "
            "print(sorted(m for m in ('numpy','scipy','pandas','matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_command_has_help():
    for name in main.commands:
        result = run([name, "--help"])
        assert result.exit_code == 0, name
        assert "Usage" in result.output


def test_shear_outputs(tmp_path):
    result = run(["shear", "--theta", "24", "--theta", "15", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "Φ = 17.79" in result.output
    assert "flows" in result.output and "jammed" in result.output
    meta = json.loads((tmp_path / "shear.json").read_text())
    assert meta["command"] == "shear" and meta["parameters"]["gamma"] == 10.23
    assert meta["stzgran_version"] == stzgran.__version__
    assert meta["method"] == "closed-form" and meta["status"] == "ok"
    states = meta["results"]["states"]
    assert [s["flows"] for s in states] == [True, False]
    csv = (tmp_path / "shear.csv").read_text().splitlines()
    assert csv[0].startswith("theta_deg,zeta,coulomb_angle_deg,flows,Delta")
    assert len(csv) == 3


def test_shear_json_on_stdout(tmp_path):
    result = CliRunner().invoke(main, ["shear", "--json", "--theta", "30", "--out",
                                       str(tmp_path)])
    assert result.exit_code == 0
    data = json.loads(result.stdout)
    assert data["coulomb_angle_deg"] == pytest.approx(17.7945, abs=1e-4)
    assert data["states"][0]["Delta"] == pytest.approx(1 / (10.23 * 0.5773502691896257))


def test_shear_overrides_change_the_angle(tmp_path):
    result = run(["shear", "--gamma", "20", "--mu", "0.5", "--out", str(tmp_path)])
    assert result.exit_code == 0
    meta = json.loads((tmp_path / "shear.json").read_text())
    assert meta["parameters"]["gamma"] == 20.0 and meta["parameters"]["mu"] == 0.5
    assert meta["results"]["coulomb_angle_deg"] != pytest.approx(17.7945, abs=1e-3)


@pytest.mark.parametrize("args, message", [
    (["--theta", "95"], "outside (0°, 90°)"),
    (["--theta", "0"], "outside (0°, 90°)"),
    (["--theta", "nan"], "outside (0°, 90°)"),
    (["--theta", "abc"], "is not a valid float"),
    (["--gamma", "-1"], "must be finite and positive"),
    (["--mu", "0"], "must be finite and positive"),
    (["--ell", "inf"], "must be finite and positive"),
    (["--config", "MISSING.toml"], "not found"),
    (["--config", "BADKEY"], "unknown parameter 'gama'"),
])
def test_shear_bad_input(tmp_path, args, message, assert_bad_input):
    bad = tmp_path / "bad.toml"
    bad.write_text("[parameters]\ngama = 2\n")
    args = [str(bad) if a == "BADKEY" else str(tmp_path / a) if a == "MISSING.toml" else a
            for a in args]
    out = tmp_path / "out"
    result = run(["shear", *args, "--out", str(out)])
    assert message in result.output
    assert_bad_input(result, message, out)


def test_readme_shear_example_is_what_the_command_prints(tmp_path):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    result = CliRunner().invoke(main, ["shear", "--theta", "20", "--theta", "24",
                                       "--out", str(tmp_path)])
    assert result.exit_code == 0
    for line in result.stdout.strip().splitlines():
        assert line in readme, f"README's shear example is out of date: {line!r}"


@pytest.mark.parametrize("command", ["shear", "profile", "evolve"])
def test_a_command_loads_no_heavy_library_for_its_help(command):
    code = ("import sys; from click.testing import CliRunner; from stzgran.cli import main; "
            f"assert CliRunner().invoke(main, ['{command}', '--help']).exit_code == 0; "
            "print(sorted(m for m in ('numpy','scipy','pandas','matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_study_result_is_frozen(tmp_path):
    import dataclasses

    from stzgran.parameters import STZParameters
    from stzgran.studies.shear import run_shear, write_shear

    result = run_shear([24.0], STZParameters())
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.coulomb_angle_deg = 0.0
    assert result.summary[0].startswith("Coulomb angle Φ = 17.79")
    assert sorted(p.name for p in write_shear(result, tmp_path)) == ["shear.csv",
                                                                      "shear.json"]


@pytest.mark.parametrize("interrupt, expected", [
    ("TimeLimitReached", "Error: time limit of --max-seconds 100 reached"),
    ("Interrupted", "Error: interrupted (Ctrl-C); no files written")])
def test_an_error_raised_while_an_interrupt_unwinds_reports_the_interrupt(
        tmp_path, monkeypatch, interrupt, expected):
    """An interrupt that lands inside library code can surface as a secondary error (a
    ValueError from matplotlib's layout, as the fuzz test once found): the command reports
    the interrupt, not an internal error, and writes nothing."""
    from stzgran import budget
    from stzgran.studies import paper

    def interrupted_then_broken(*args, **kwargs):
        try:
            raise getattr(budget, interrupt)()
        finally:
            raise ValueError("Invalid bounding box")

    monkeypatch.setattr(paper, "run_paper", interrupted_then_broken)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["paper", "--quick", "--max-seconds", "100",
                                       "--out", str(out)])
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(expected), result.output
    assert "internal error" not in result.output and not out.exists()


def test_a_time_limit_while_the_outputs_are_written_waits_then_writes_nothing(
        tmp_path, monkeypatch):
    """The budget running out while a PNG is being saved does not interrupt the library
    writing it (which could leave a handle open or raise an unrelated error): it takes
    effect before the files are published, and none are."""
    import time

    from stzgran.studies import paper

    def write_while_the_budget_runs_out(report, out, argv):
        out.write_text("a.md", "the first file")
        time.sleep(1.2)  # the budget (1 s) runs out while the set is open
        out.write_text("summary.md", "half of the outputs")

    monkeypatch.setattr(paper, "run_paper", lambda *args, **kwargs: None)
    monkeypatch.setattr(paper, "write_paper", write_while_the_budget_runs_out)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["paper", "--quick", "--max-seconds", "1",
                                       "--out", str(out)])
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(
        "Error: time limit of --max-seconds 1 reached (status time-budget)"), result.output
    assert not out.exists()


def test_literal_choices_of_the_light_help_match_their_owners():
    """``stzgran profile`` spells its choice lists out so that --help loads no numerics;
    each must equal the list of the module that acts on it."""
    from stzgran.solvers.steady import METHODS, MODELS

    options = {p.name: p for p in main.commands["profile"].params}
    assert tuple(options["method"].type.choices) == METHODS
    assert tuple(options["model"].type.choices) == MODELS


def test_budgets_nest_and_the_outer_one_wins(monkeypatch):
    """A block's OverBudget inside a command's budget; once the command's runs out it
    is raised (a BaseException: the inner ``except OverBudget`` does not take it)."""
    import time

    from stzgran import budget

    with pytest.raises(budget.OverBudget):
        with budget.time_budget(5.0, error=budget.TimeLimitReached):
            with budget.time_budget(0.2):
                time.sleep(2.0)
    with pytest.raises(budget.TimeLimitReached):
        with budget.time_budget(0.3, error=budget.TimeLimitReached):
            for _ in range(20):
                try:
                    with budget.time_budget(5.0):
                        time.sleep(0.1)
                except budget.OverBudget:
                    pass
    import signal

    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # no alarm left behind


@pytest.mark.parametrize("late, code", [("TimeLimitReached", 0), ("Interrupted", 130)])
def test_a_stop_during_the_final_renames_is_reported_for_what_it_is(monkeypatch, tmp_path,
                                                                     late, code):
    """The outputs are complete once renamed: a budget spent then stopped nothing (exit 0,
    no error line); a Ctrl-C then is still reported as the user's stop (exit 130)."""
    from stzgran import budget

    monkeypatch.setattr(budget, "pending", lambda: getattr(budget, late))
    result = CliRunner().invoke(main, ["shear", "--theta", "24", "--out", str(tmp_path)])
    assert result.exit_code == code, result.output
    assert (tmp_path / "shear.csv").is_file()
    assert ("interrupted while the outputs were renamed" in result.stderr) == (code == 130)
