"""rtol is a tolerance on the whole error estimate: a result whose rel_error_estimate
exceeds rtol is ``tolerance-not-met``, its numbers kept and marked, never ok (docs/hstop.md,
"How accurate, and when rtol is missed")."""

import json
import math

import pandas as pd
import pytest
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.model import coulomb_angle, hstop_exact
from stzgran.parameters import STZParameters
from stzgran.solvers import thresholds
from stzgran.solvers.thresholds import (
    USABLE_STATUSES, ErrorPart, RootResult, from_root, hstop_at, hstop_sweep, tolerance_message,
)
from stzgran.status import Status

PAPER = STZParameters()


def _root(lo, hi):
    """A converged root finder's outcome on [lo, hi] (its root the midpoint)."""
    mid = 0.5 * (lo + hi)
    return RootResult(mid, lo, hi, hi / mid - 1, 10, 8, Status.CONVERGED, "bracket met rtol")


# ------------------------------------------------------------------ from_root's rule

def test_from_root_marks_an_estimate_above_rtol_and_keeps_the_numbers():
    root = _root(1.0, 1.0 + 2e-9)     # bracket bound 1e-9 about the midpoint
    parts = (ErrorPart("discretisation (Richardson table)", 3e-9, falls_with_N=True),
             ErrorPart("rounding of A(θ)", 1e-15))
    met = from_root(24.0, "linear", root, rtol=1e-8, parts=parts)
    assert met.status == Status.CONVERGED and met.message == "bracket met rtol"
    missed = from_root(24.0, "linear", root, rtol=2e-9, parts=parts)
    assert missed.status == Status.TOLERANCE_NOT_MET and missed.status in USABLE_STATUSES
    assert met.ok and not missed.ok
    # Same value, bracket and estimate either way: only the verdict differs.
    for field in ("hstop", "bracket_lo", "bracket_hi", "rel_error_estimate"):
        assert getattr(missed, field) == getattr(met, field)
    assert missed.rel_error_estimate == pytest.approx(4e-9 + 1e-15, rel=1e-6)
    assert missed.message.startswith("estimated relative error 4e-09 > rtol 2e-09")
    assert "raise N" in missed.message and missed.message.endswith("bracket met rtol")


def test_the_advice_follows_the_numbers():
    # Raising N can help only if the parts that fall with N exceed the excess over rtol.
    noise = ErrorPart("rounding noise of b (6 sigma)", 8e-9)
    rich = ErrorPart("discretisation (Richardson table)", 1e-9, falls_with_N=True)
    floor = tolerance_message(1.2e-8, 1e-8, 3e-9, (rich, noise))
    assert "largest: rounding noise of b (6 sigma)" in floor
    assert "raising N cannot meet rtol" in floor and floor.endswith("loosen rtol")
    reducible = tolerance_message(1.2e-8, 1.15e-8, 3e-9, (rich, noise))   # excess 5e-10
    assert "raise N" in reducible and "cannot" not in reducible
    # No mesh (exact-bisection): only rtol can move.
    unmeshed = tolerance_message(4e-14, 1e-14, 0.0, (ErrorPart("rounding of A(θ)", 4e-14),))
    assert unmeshed.endswith(": loosen rtol") and "N" not in unmeshed


# ------------------------------------------------------------------ the methods

def test_linear_at_24_misses_1e_10_and_meets_1e_8():
    exact = float(hstop_exact(24.0, PAPER))
    tight = hstop_at(24.0, PAPER, "linear", rtol=1e-10)
    # The Richardson table at N = 200 is about 1.2e-10 here (the bracket 1e-12 adds
    # little): above 1e-10, and far below 1e-8.
    assert tight.status == Status.TOLERANCE_NOT_MET and not tight.ok
    assert 1e-10 < tight.rel_error_estimate < 2e-10
    assert math.isfinite(tight.hstop) and tight.bracket_lo <= tight.hstop <= tight.bracket_hi
    assert abs(tight.hstop / exact - 1) <= tight.rel_error_estimate   # still honest
    assert f"{tight.rel_error_estimate:.3g} > rtol 1e-10" in tight.message
    assert "largest: discretisation (Richardson table)" in tight.message
    assert "raise N" in tight.message
    # The advice works: at N = 400 the table falls (like N⁻⁴: ≈ 8e-12) and rtol is met.
    finer = hstop_at(24.0, PAPER, "linear", rtol=1e-10, N=400)
    assert finer.status == Status.CONVERGED and finer.rel_error_estimate <= 1e-10
    loose = hstop_at(24.0, PAPER, "linear", rtol=1e-8)
    assert loose.status == Status.CONVERGED and loose.ok
    assert loose.rel_error_estimate <= 1e-8


def test_nonlinear_is_tolerance_not_met_iff_its_estimate_exceeds_rtol():
    # At N = 500 the Richardson table grows with θ: about 8e-9 at 25°, 1.2e-8 at 88°.
    statuses = set()
    for theta in (25.0, 88.0):
        res = hstop_at(theta, PAPER, "nonlinear")
        missed = res.rel_error_estimate > 1e-8
        assert res.status == (Status.TOLERANCE_NOT_MET if missed else Status.CONVERGED)
        assert res.ok is not missed
        assert res.bracket_lo <= res.hstop <= res.bracket_hi
        assert abs(res.hstop / float(hstop_exact(theta, PAPER)) - 1) <= res.rel_error_estimate
        statuses.add(res.status)
    assert statuses == {Status.CONVERGED, Status.TOLERANCE_NOT_MET}


def test_nonlinear_steep_miss_is_the_richardson_table_and_a_finer_mesh_meets_it():
    res = hstop_at(88.0, PAPER, "nonlinear")
    assert res.status == Status.TOLERANCE_NOT_MET
    assert "largest: discretisation (Richardson table)" in res.message
    assert "raise N" in res.message
    finer = hstop_at(88.0, PAPER, "nonlinear", N=1000)
    assert finer.status == Status.CONVERGED and finer.rel_error_estimate < 2e-9


def test_dynamic_bracket_coarser_than_rtol_is_tolerance_not_met(monkeypatch):
    # No undecided height, bisected to DYNAMIC_MIN_RTOL: half the relative width 4e-4.
    def found(theta_deg, params, **_kw):
        est = 1.0004
        return thresholds.DynamicThreshold(theta_deg, 1.0, 1.0008, [], est, 0.0008 / est,
                                        Status.CONVERGED, [{}] * 9, 3)

    monkeypatch.setattr(thresholds, "dynamic_threshold", found)
    tight = thresholds.dynamic_hstop(24.0, PAPER, rtol=1e-8, N=64, start=1.0, t_end=None)
    assert tight.status == Status.TOLERANCE_NOT_MET and tight.hstop == 1.0004
    assert tight.rel_error_estimate == pytest.approx(0.5 * 0.0008 / 1.0004, rel=1e-12)
    assert tight.message.startswith("estimated relative error 0.0004 > rtol 1e-08")
    assert not tight.ok
    loose = thresholds.dynamic_hstop(24.0, PAPER, rtol=1e-3, N=64, start=1.0, t_end=None)
    assert loose.status == Status.CONVERGED


# ------------------------------------------------------------------ the command

def run(args, tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["hstop", *args, "--out", str(out)])
    return result, out


def test_a_sweep_marks_only_the_angles_that_miss():
    results = hstop_sweep([24.0, 30.0], PAPER, "linear", rtol=1e-10)
    assert [r.status for r in results] == [Status.TOLERANCE_NOT_MET, Status.CONVERGED]
    assert results[0].rel_error_estimate > 1e-10 >= results[1].rel_error_estimate
    assert "> rtol 1e-10" in results[0].message
    assert [r.ok for r in results] == [False, True]


def test_cli_met_rtol_exits_0(tmp_path):
    result, out = run(["--method", "linear", "--theta-range", "24:30:6", "--rtol", "1e-8",
                       "--quiet"], tmp_path)
    assert result.exit_code == 0, result.output
    assert "Warning" not in result.output and "tolerance-not-met" not in result.output
    assert set(pd.read_csv(out / "hstop.csv")["status"]) == {"converged"}
    side = json.loads((out / "hstop.json").read_text())
    assert side["status"] == "ok"
    assert "tolerance-not-met" not in side["figures"][0]["caption"]


def test_closed_form_rounding_above_rtol_is_tolerance_not_met():
    # Near Φ the cancellation in A − 1 makes the rounding estimate ≈ 2ε/(A − 1): at
    # Φ + 1e-7° it is ~1e-8, above rtol 1e-12 (and below 1e-6).
    theta = coulomb_angle(PAPER) + 1e-7
    tight = hstop_at(theta, PAPER, "exact", rtol=1e-12)
    assert tight.status == Status.TOLERANCE_NOT_MET and not tight.ok
    assert tight.rel_error_estimate > 1e-12 and "> rtol 1e-12" in tight.message
    loose = hstop_at(theta, PAPER, "exact", rtol=1e-6)
    assert loose.status == Status.CLOSED_FORM and loose.ok
    assert loose.hstop == tight.hstop


def test_dynamic_band_narrower_than_rtol_is_converged(monkeypatch):
    def found(theta_deg, params, **_kw):
        return thresholds.DynamicThreshold(theta_deg, 1.0, 1.02, [1.01], 1.01, 0.02 / 1.01,
                                           Status.HORIZON_LIMITED, [{}] * 9, 3)

    monkeypatch.setattr(thresholds, "dynamic_threshold", found)
    wide = thresholds.dynamic_hstop(24.0, PAPER, rtol=1e-3, N=64, start=1.0, t_end=None)
    assert wide.status == Status.HORIZON_LIMITED and not wide.ok
    narrow = thresholds.dynamic_hstop(24.0, PAPER, rtol=0.05, N=64, start=1.0, t_end=None)
    assert narrow.status == Status.CONVERGED and narrow.ok
