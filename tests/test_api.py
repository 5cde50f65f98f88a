"""The top-level Python API (stzgran.api): its examples in docs/api.md, its lazy import,
its agreement with the machinery it wraps."""

import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "pandas", "matplotlib")


def _run(code):
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, env={"PYTHONPATH": str(ROOT), "PATH": ""})
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_every_api_name_has_a_tested_example_in_the_docs():
    """The API's examples live in docs/api.md, run by tests/test_docs.py."""
    import stzgran

    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    examples = [line for line in text.splitlines() if line.startswith(">>> ")]
    for name in stzgran.API_NAMES:
        assert any(f"{name}(" in line for line in examples), name


def test_import_stzgran_loads_nothing_heavy():
    loaded = _run("import stzgran, sys; "
                  f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    assert loaded == ""


def test_the_api_names_load_on_first_use():
    code = ("import stzgran, sys\n"
            "assert 'stzgran.api' not in sys.modules\n"
            "from stzgran import Parameters, coulomb_angle, hstop, profile, evolve, fit\n"
            "assert 'stzgran.api' in sys.modules\n"
            "print(round(hstop(24.0), 4), round(coulomb_angle(Parameters()), 4))\n")
    assert _run(code) == "1.7409 17.7945"


@pytest.mark.parametrize("first", ["import stzgran.solvers.thresholds", "import stzgran.api",
                                   "import stzgran.cli", "pass"])
def test_hstop_is_the_function_whatever_is_imported_first(first):
    """The function ``stzgran.hstop`` and the module of the methods
    (``stzgran.solvers.thresholds``)
    have different names, so no import order shadows one with the other."""
    code = (f"{first}\n"
            "from stzgran import hstop\n"
            "import stzgran.solvers.threshold_methods as registry\n"
            "from stzgran.solvers import thresholds as sweep\n"
            "print(round(hstop(24.0), 4), registry.DEFAULT_METHOD, sweep.__name__)\n")
    assert _run(code) == "1.7409 exact stzgran.solvers.thresholds"


def test_unknown_attribute_is_an_attribute_error():
    import stzgran

    with pytest.raises(AttributeError):
        stzgran.no_such_name  # noqa: B018


def test_hstop_methods_agree_with_the_sweep():
    import numpy as np

    from stzgran import Parameters, hstop
    from stzgran.solvers.thresholds import hstop_sweep
    from stzgran.model import hstop_exact

    p = Parameters(mu=2.0)
    thetas = np.array([20.0, 24.0, 40.0])
    assert np.array_equal(hstop(thetas, p), hstop_exact(thetas, p))
    rows = hstop(thetas, p, method="linear")
    assert [r.hstop for r in rows] == [r.hstop for r in hstop_sweep(thetas, p, "linear")]
    assert all(r.ok for r in rows)
    assert math.isinf(hstop(10.0))
    from stzgran.status import InputError

    with pytest.raises(InputError):
        hstop(24.0, method="exact", rtol=1e-3)
    with pytest.raises(InputError):
        hstop(95.0)


def test_profile_is_the_controlled_solver_of_the_command():
    from stzgran import profile
    from stzgran.parameters import PAPER_PARAMETERS
    from stzgran.solvers.steady import controlled_profile

    p = profile(30.0, 3.0, {"mu": 1.5}, rtol=1e-7)
    ref = controlled_profile(30.0, 3.0, PAPER_PARAMETERS.with_(mu=1.5), 1e-7).profile
    assert p.ok and p.status == "converged"
    assert p.u[-1] == ref.u[-1] and p.T[0] == ref.T[0]
    assert max(p.rel_error_estimate.values()) <= 1e-7
    assert profile(24.0, 1.0).status == "jammed"


def test_fit_takes_a_dataframe_a_name_or_nothing():
    import pandas as pd

    from stzgran import fit
    from stzgran.io.tables import bundled_table_path

    frame = pd.read_csv(bundled_table_path())
    by_frame = fit(frame).stz.report
    by_name = fit("forterre-pouliquen-2003").stz.report
    default = fit().stz.report
    assert by_frame.coulomb_angle_deg == by_name.coulomb_angle_deg == default.coulomb_angle_deg
    assert by_frame.ell == by_name.ell
    renamed = frame.rename(columns={"theta_deg": "angle", "hstop_d": "H"})
    assert fit(renamed, theta_col="angle", hstop_col="H").stz.report.ell == by_frame.ell
    from stzgran.status import InputError

    with pytest.raises(InputError):
        fit(renamed)


def test_evolve_jams_below_hstop():
    from stzgran import evolve

    run = evolve(24.0, 1.5, 1e4, N=64)
    assert run.verdict == "jammed"
    assert run.t[0] == 0.0 and run.t[-1] == pytest.approx(1e4)


def test_a_missed_tolerance_is_never_ok():
    """The result protocol: ``ok`` is ``status.ok``, false for tolerance-not-met."""
    from stzgran import profile
    from stzgran.status import Status

    p = profile(24.0, 5.0, rtol=1e-12, max_N=64, method="differences", N_start=16)
    assert p.status == Status.TOLERANCE_NOT_MET and not p.ok
    assert max(p.rel_error_estimate.values()) > 1e-12
    assert len(repr(p)) < 200
