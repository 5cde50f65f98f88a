"""Golden outputs: every command, on a small fixed input, writes the numbers it wrote before.

This test guards the behaviour through refactoring. Each command runs in-process on a small
fixed input; every CSV cell and every JSON value it writes (numbers to a relative 1e-12, text
exactly) is compared with the values stored in ``tests/golden/outputs.json``. Wall times,
dates, the machine description and the command line are left out: they change from run to
run without any change of behaviour.

To record new golden values after an intended change of output, run
``STZGRAN_REGENERATE_GOLDEN=1 pytest tests/test_golden.py`` and say why in the commit.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from stzgran.cli import main

GOLDEN = Path(__file__).parent / "golden" / "outputs.json"
#: The checkout's root: outputs that name a bundled file carry its absolute path, which
#: differs between clones; it is compared as this placeholder.
REPOSITORY = str(Path(__file__).resolve().parents[1])
REPOSITORY_MARK = "<repository>"

#: Relative tolerance of a number; the absolute floor covers values that are zero up to
#: rounding (a residual, a surface Δ).
REL_TOL = 1e-12
ABS_TOL = 1e-13

#: Command name → its arguments (each run writes into its own ``--out`` folder).
RUNS = {
    "shear": ["shear", "--theta", "22", "--theta", "30"],
    "profile": ["profile", "--theta", "24", "--H", "5,20", "--quiet"],
    "profile_local": ["profile", "--theta", "24", "--H", "200", "--model", "local", "--quiet"],
    "hstop": ["hstop", "--theta-range", "20:30:5", "--quiet"],
    "hstop_linear": ["hstop", "--theta", "24", "--method", "linear", "--quiet"],
    "hstop_nonlinear": ["hstop", "--theta", "24", "--method", "nonlinear", "--quiet"],
    "hstop_dynamic": ["hstop", "--theta", "24", "--method", "dynamic", "--rtol", "1e-3",
                      "--quiet"],
    "hstop_failed": ["hstop", "--theta", "24", "--method", "dynamic", "--t-end", "200",
                     "--quiet"],
    "fit": ["fit"],
    "evolve": ["evolve", "--theta", "24", "--H", "10", "--t-end", "20"],
    "bench": ["bench", "--quick", "--methods", "exact,linear,fixed-point", "--quiet"],
    "paper": ["paper", "--quick", "--quiet"],
}

#: Path fragments whose values vary between identical runs: timing, dates, the machine, and
#: bench's equal-accuracy comparison (it picks each method's fastest configuration).
VOLATILE = re.compile(
    r"(^|/|\.json)(created_utc|environment|machine|command_line|\w*time_s|\w*times_s|\w*cpu_s"
    r"|\w*seconds|load_average\w*)(/|\[|$)"
    r"|/equal_accuracy\[|cost_exponents/.+/exponent"
    r"|^bench\.json/figures\[\d+\]/caption"
)
#: Rows kept of a long CSV: about this many, evenly spaced, plus the last one (the golden
#: file stays small; a change anywhere in a smooth profile shows in the rows kept).
KEPT_ROWS = 48
#: CSV columns that hold times, or counts of timing repeats.
VOLATILE_COLUMNS = re.compile(r"(^|_)(time|cpu|seconds)(_s)?$|wall|^repeats$")


def _flatten(value, path=""):
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _flatten(item, f"{path}/{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _flatten(item, f"{path}[{i}]")
    else:
        yield path, value


def _read_csv(path: Path) -> dict:
    with path.open(newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], rows[1:]
    cells = {}
    for j, name in enumerate(header):
        if VOLATILE_COLUMNS.search(name):
            continue
        step = max(1, len(body) // KEPT_ROWS)
        for i, row in enumerate(body):
            if i % step and i != len(body) - 1:
                continue
            cells[f"{name}[{i}]"] = _portable(_number_or_text(row[j])) if j < len(row) else None
    return cells


def _number_or_text(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def _snapshot(folder: Path) -> dict:
    """Every comparable value of every CSV and JSON file under ``folder``."""
    snap = {}
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder).as_posix()
        if path.suffix == ".csv":
            snap[rel] = _read_csv(path)
        elif path.suffix == ".json":
            data = json.loads(path.read_text(encoding="utf-8"))
            snap[rel] = {k: _portable(v) for k, v in _flatten(data)
                         if not VOLATILE.search(rel + k)}
        elif path.suffix in {".png", ".md"}:
            snap[rel] = "present"
    return snap


def _portable(value):
    return value.replace(REPOSITORY, REPOSITORY_MARK) if isinstance(value, str) else value


def _same(stored, now) -> bool:
    if isinstance(stored, float) and isinstance(now, (int, float)) and not isinstance(now, bool):
        if math.isnan(stored) or math.isnan(now):
            return math.isnan(stored) and math.isnan(now)
        return math.isclose(stored, now, rel_tol=REL_TOL, abs_tol=ABS_TOL)
    if isinstance(stored, int) and isinstance(now, float) and not isinstance(stored, bool):
        return math.isclose(stored, now, rel_tol=REL_TOL, abs_tol=ABS_TOL)
    return stored == now


def _run(name: str, tmp: Path) -> dict:
    out = tmp / name
    result = CliRunner().invoke(main, [*RUNS[name], "--out", str(out)])
    snap = {"exit_code": result.exit_code}
    if out.exists():
        snap["files"] = _snapshot(out)
    return snap


@pytest.fixture(scope="module")
def golden():
    if os.environ.get("STZGRAN_REGENERATE_GOLDEN"):
        return None
    return json.loads(GOLDEN.read_text(encoding="utf-8"))


_RECORDED: dict = {}


@pytest.mark.parametrize("name", list(RUNS))
def test_command_writes_its_golden_output(name, golden, tmp_path):
    now = _run(name, tmp_path)
    if golden is None:
        _RECORDED[name] = now
        stored_all = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
        stored_all[name] = now
        GOLDEN.write_text(json.dumps(stored_all, indent=1, sort_keys=True, allow_nan=True))
        pytest.skip("golden values recorded")
    stored = golden[name]
    assert now["exit_code"] == stored["exit_code"]
    assert sorted(now.get("files", {})) == sorted(stored.get("files", {})), "file list changed"
    diffs = []
    for file, values in stored.get("files", {}).items():
        current = now["files"][file]
        if values == "present":
            continue
        missing = sorted(set(values) ^ set(current))
        if missing:
            diffs.append(f"{file}: keys differ: {missing[:5]}")
        for key, value in values.items():
            if key in current and not _same(value, current[key]):
                diffs.append(f"{file}{key}: stored {value!r}, now {current[key]!r}")
    assert not diffs, f"{len(diffs)} differences, first ones:\n" + "\n".join(diffs[:40])
