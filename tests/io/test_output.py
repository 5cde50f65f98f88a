"""Atomic output: all files or none."""

import json
import math
import os
import platform
import signal
from datetime import datetime, timezone

import numpy
import pytest
import scipy

import stzgran
from stzgran.io.output import OutputSet, csv_text, sidecar
from stzgran.parameters import PAPER_PARAMETERS
from stzgran.status import Status


def test_commit_writes_all_files(tmp_path):
    out = tmp_path / "new"
    with OutputSet(out) as stage:
        stage.write_text("a.txt", "hello")
        stage.write_json("b.json", {"x": math.inf, "y": [1.0, math.nan]})
        # Staged in a hidden folder inside the destination: nothing visible yet.
        assert [p.name for p in out.iterdir() if not p.name.startswith(".")] == []
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "b.json"]
    assert json.loads((out / "b.json").read_text()) == {"x": "inf", "y": [1.0, "nan"]}
    assert stage.written == [out / "a.txt", out / "b.json"]
    mask = os.umask(0)
    os.umask(mask)
    assert (out / "a.txt").stat().st_mode & 0o777 == 0o666 & ~mask


def test_failure_leaves_nothing(tmp_path):
    out = tmp_path / "new"
    with pytest.raises(RuntimeError):
        with OutputSet(out) as stage:
            stage.write_text("a.txt", "partial")
            raise RuntimeError("boom")
    assert not out.exists()


def test_failure_keeps_existing_files_untouched(tmp_path):
    (tmp_path / "a.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with OutputSet(tmp_path) as stage:
            stage.write_text("a.txt", "new")
            raise RuntimeError("boom")
    assert (tmp_path / "a.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_sidecar_carries_its_metadata():
    meta = sidecar("shear", PAPER_PARAMETERS, method="closed-form", settings={"N": 3},
                   wall_time_s=0.1, argv=["stzgran", "shear"])
    assert meta["stzgran_version"] == stzgran.__version__
    assert meta["command"] == "shear" and meta["command_line"] == ["stzgran", "shear"]
    assert meta["parameters"] == PAPER_PARAMETERS.to_dict()
    assert meta["method"] == "closed-form" and meta["settings"] == {"N": 3}
    assert meta["status"] == "ok" and meta["wall_time_s"] == 0.1
    assert meta["environment"] == {"python": platform.python_version(),
                                   "numpy": numpy.__version__, "scipy": scipy.__version__,
                                   "platform": platform.platform()}
    created = datetime.strptime(meta["created_utc"], "%Y-%m-%dT%H:%M:%SZ")
    age = datetime.now(timezone.utc).replace(tzinfo=None) - created
    assert 0 <= age.total_seconds() < 60
    assert meta["results"] == {}


def test_sidecar_records_versions_without_importing_the_libraries():
    import subprocess
    import sys
    from pathlib import Path

    code = ("import sys; from stzgran.io.output import sidecar; "
            "from stzgran.parameters import PAPER_PARAMETERS; "
            "env = sidecar('hstop', PAPER_PARAMETERS)['environment']; "
            "print('scipy' in sys.modules, env['scipy'])")
    out = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).parents[2],
                         capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", scipy.__version__]


def _ctrl_c():
    """Send this process a Ctrl-C (SIGINT)."""
    os.kill(os.getpid(), signal.SIGINT)


def test_an_interrupt_deferred_while_staging_discards_the_whole_set(tmp_path):
    """While a set stages its files an interrupt waits (it is pending); the check before
    publishing raises it, and nothing is published."""
    from stzgran import budget
    from stzgran.io import output

    out_dir = tmp_path / "out"
    with budget.interrupts():
        with pytest.raises(budget.Interrupted):
            with output.OutputSet(out_dir):
                _ctrl_c()
                assert budget.pending() is budget.Interrupted
    assert budget.pending() is None and not out_dir.exists()


def test_a_deferred_interrupt_stops_the_set_at_the_end_of_the_file_being_written(tmp_path):
    """Each staged file ends with the check: an interrupt deferred while one file was
    written stops the set there, and nothing is published."""
    from stzgran import budget
    from stzgran.io import output

    out_dir = tmp_path / "out"
    written = []
    with budget.interrupts():
        with pytest.raises(budget.Interrupted):
            with output.OutputSet(out_dir) as out:
                out.write_text("a.txt", "first")
                written.append("a.txt")
                _ctrl_c()                          # arrives while b.txt is written
                out.write_text("b.txt", "second")
                written.append("b.txt")           # not reached
    assert written == ["a.txt"] and not out_dir.exists()


def test_csv_text_is_what_pandas_wrote():
    pd = pytest.importorskip("pandas")
    import io

    columns = ("theta_deg", "hstop", "status", "method", "n")
    rows = [
        {"theta_deg": 18.0, "hstop": math.inf, "status": Status.JAMS_AT_ANY_HEIGHT,
         "method": "exact", "n": 0},
        {"theta_deg": 24.5, "hstop": 1.6161075071234567, "status": Status.CONVERGED,
         "method": "a, \"quoted\" word", "n": 12},
        {"theta_deg": 0.1, "hstop": math.nan, "status": "no-bracket", "method": "linear",
         "n": 3},
        {"theta_deg": 1e-300, "hstop": -math.inf, "status": "x", "method": "", "n": 7},
    ]
    buffer = io.StringIO()
    frame = pd.DataFrame([{k: str(v) if isinstance(v, Status) else v for k, v in r.items()}
                          for r in rows])[list(columns)]
    frame.to_csv(buffer, index=False)
    assert csv_text(rows, columns) == buffer.getvalue()
