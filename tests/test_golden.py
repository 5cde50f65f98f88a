"""Golden outputs: every command, on a small fixed input, writes the numbers it wrote before.

This test guards the behaviour through refactoring. Each command runs in-process on a small
fixed input; every CSV cell and every JSON value it writes (numbers to a relative 1e-12, text
exactly) is compared with the values stored in ``tests/golden/outputs.json``. Wall times,
dates, the machine description and the command line are left out: they change from run to
run without any change of behaviour.

Two tiers. On the floating-point platform that recorded the values (the same numpy and
scipy, CPU model and SIMD features: the file's ``_platform`` entry) the comparison is strict,
as above. On another platform the last bits of a sum or a BLAS kernel differ, and adaptive
solvers amplify them: a time step or a bisection step falls the other way (measured between
two machines: evolve's fields moved by 2e-7 and its log-slopes of ~1e-5 by 1e-4 relative, a
bench row at rtol 1e-12 took 11 bisection steps instead of 9, a spread at rounding level read
2.2e-16 instead of 1.1e-16). There the test compares numbers to a relative 1e-3 (absolute
1e-12), text with its numbers masked, and leaves out step counts. Set
``STZGRAN_GOLDEN_TIER=cross-platform`` to run that tier anywhere.

To record new golden values after an intended change of output, run
``STZGRAN_REGENERATE_GOLDEN=1 pytest tests/test_golden.py`` and say why in the commit.
"""

from __future__ import annotations

import csv
import functools
import json
import math
import os
import platform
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
#: The cross-platform tier (see the module docstring): adaptive solvers turn a last-bit
#: difference into one at their own tolerance (evolve's integrator runs at rtol 1e-6; its
#: derived log-slopes and Richardson estimates lose 2–3 more digits), and rounding-level
#: values (≲ 1e-14) carry no digits at all.
CROSS_PLATFORM_REL_TOL = 1e-3
CROSS_PLATFORM_ABS_TOL = 1e-12
#: Counts of solver steps, which a flipped decision changes by one or two.
CROSS_PLATFORM_COUNTS = re.compile(r"(^|/|\.json|\.csv)(iterations|evaluations|steps|nfev|njev|nlu)"
                                   r"(/|\[|$)")
#: A number inside a text (a message, a caption), masked by the cross-platform tier.
NUMBER_IN_TEXT = re.compile(r"[-+−]?(\d+\.?\d*|\.\d+)([eE][-+−]?\d+)?")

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


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _same(stored, now, strict: bool = True) -> bool:
    """Whether a stored value and the current one agree, in the strict or the cross-platform
    tier."""
    rel, abs_ = (REL_TOL, ABS_TOL) if strict else (CROSS_PLATFORM_REL_TOL,
                                                    CROSS_PLATFORM_ABS_TOL)
    if _is_number(stored) and _is_number(now):
        if math.isnan(stored) or math.isnan(now):
            return math.isnan(stored) and math.isnan(now)
        return math.isclose(stored, now, rel_tol=rel, abs_tol=abs_)
    if not strict and isinstance(stored, str) and isinstance(now, str):
        return NUMBER_IN_TEXT.sub("#", stored) == NUMBER_IN_TEXT.sub("#", now)
    return stored == now


@functools.cache   # one platform per run: read /proc/cpuinfo once, not per command
def platform_fingerprint() -> dict:
    """What decides the last bits of the outputs: library versions, CPU and SIMD kernels."""
    import numpy
    import scipy
    from numpy._core._multiarray_umath import __cpu_features__

    model = platform.processor()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        names = [line.split(":", 1)[1].strip() for line in
                 cpuinfo.read_text(errors="replace").splitlines()
                 if line.startswith("model name")]
        model = names[0] if names else model
    return {"numpy": numpy.__version__, "scipy": scipy.__version__,
            "machine": platform.machine(), "cpu": model,
            "simd": sorted(k for k, on in __cpu_features__.items() if on),
            "overrides": {k: os.environ[k] for k in ("OPENBLAS_CORETYPE",
                                                     "NPY_DISABLE_CPU_FEATURES")
                          if k in os.environ}}


def _strict_tier(golden: dict) -> bool:
    forced = os.environ.get("STZGRAN_GOLDEN_TIER")
    if forced:
        return forced != "cross-platform"
    return golden.get("_platform") == platform_fingerprint()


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
        stored_all["_platform"] = platform_fingerprint()
        GOLDEN.write_text(json.dumps(stored_all, indent=1, sort_keys=True, allow_nan=True))
        pytest.skip("golden values recorded")
    stored = golden[name]
    strict = _strict_tier(golden)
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
            if not strict and CROSS_PLATFORM_COUNTS.search(file + key):
                continue
            if key in current and not _same(value, current[key], strict):
                diffs.append(f"{file}{key}: stored {value!r}, now {current[key]!r}")
    tier = "strict" if strict else "cross-platform"
    assert not diffs, (f"{len(diffs)} differences ({tier} tier), first ones:\n"
                       + "\n".join(diffs[:40]))


def test_cross_platform_tier_masks_only_numbers_and_counts():
    assert _same("spread 1.1e-16, criterion ≤ 1e-08", "spread 2.2e-16, criterion ≤ 1e-08",
                 strict=False)
    assert not _same("spread 1.1e-16", "spread 1.1e-16 (jammed)", strict=False)
    assert not _same("spread 1.1e-16", "spread 2.2e-16")
    assert _same(0.2229955099, 0.22299551, strict=False) and not _same(0.2229955099, 0.22299551)
    assert not _same(1.0, 1.0011, strict=False)
    assert _same(2.9e-16, -4.4e-16, strict=False) and not _same(2.0e-12, 4.0e-12, strict=False)
    assert CROSS_PLATFORM_COUNTS.search("work_precision.csviterations[13]")
    assert not CROSS_PLATFORM_COUNTS.search("profile.csvu[3]")
