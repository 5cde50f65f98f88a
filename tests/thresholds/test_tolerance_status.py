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
    ErrorPart, HstopResult, from_root, hstop_at, hstop_sweep, tolerance_message,
)
from stzgran.status import Status
from stzgran.solvers.thresholds import USABLE_STATUSES

PAPER = STZParameters()


def _root(lo, hi):
    """A converged root finder's outcome on [lo, hi] (its root the midpoint)."""
    mid = 0.5 * (lo + hi)
    return HstopResult(math.nan, mid, Status.CONVERGED, "brentq", lo, hi, hi / mid - 1, 10, 8,
                       "bracket met rtol")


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

def test_linear_raises_N_until_its_estimate_meets_rtol():
    exact = float(hstop_exact(24.0, PAPER))
    tight = hstop_at(24.0, PAPER, "linear", rtol=1e-11)
    # At N = 200 the finer extrapolation's bound is about 4e-11 > 1e-11: N is doubled.
    assert tight.status == Status.CONVERGED and tight.rel_error_estimate <= 1e-11
    assert tight.message.startswith("N = 400, from 200") or "N = 800" in tight.message
    assert abs(tight.hstop / exact - 1) <= tight.rel_error_estimate
    loose = hstop_at(24.0, PAPER, "linear", rtol=1e-8)
    assert loose.status == Status.CONVERGED and loose.message.startswith("N = 200, from 200")


def test_past_the_cost_cap_rtol_is_missed_and_said(monkeypatch):
    monkeypatch.setattr(thresholds, "MAX_REFINE", 1)    # no doubling allowed
    exact = float(hstop_exact(24.0, PAPER))
    tight = hstop_at(24.0, PAPER, "linear", rtol=1e-11)
    assert tight.status == Status.TOLERANCE_NOT_MET and not tight.ok
    assert 1e-11 < tight.rel_error_estimate < 1e-10
    assert math.isfinite(tight.hstop) and tight.bracket_lo <= tight.hstop <= tight.bracket_hi
    assert abs(tight.hstop / exact - 1) <= tight.rel_error_estimate   # still honest
    assert f"{tight.rel_error_estimate:.3g} > rtol 1e-11" in tight.message
    assert "largest: discretisation (Richardson table)" in tight.message
    assert "raise N" in tight.message and "(the cost cap)" in tight.message
    res = hstop_at(88.0, PAPER, "nonlinear", rtol=2e-9)
    assert res.status == Status.TOLERANCE_NOT_MET and "raise N" in res.message
    assert abs(res.hstop / float(hstop_exact(88.0, PAPER)) - 1) <= res.rel_error_estimate


def test_nonlinear_meets_the_default_rtol_at_its_default_mesh():
    # The bound on the finer extrapolation is ≈ 3.5e-9 at N = 500 (the error ≈ 1.5e-9).
    for theta in (25.0, 88.0):
        res = hstop_at(theta, PAPER, "nonlinear")
        assert res.status == Status.CONVERGED and res.ok
        assert res.message.startswith("N = 500, from 500")
        assert res.bracket_lo <= res.hstop <= res.bracket_hi
        assert abs(res.hstop / float(hstop_exact(theta, PAPER)) - 1) <= res.rel_error_estimate
        assert res.rel_error_estimate <= 1e-8


def test_dynamic_bracket_coarser_than_rtol_is_tolerance_not_met(monkeypatch):
    # No undecided height, bisected to DYNAMIC_MIN_RTOL: half the relative width 4e-4.
    def found(theta_deg, params, **_kw):
        return thresholds.bracket_result(theta_deg, 1e4, 1.0, 1.0008, [], Status.CONVERGED, 9, 3)

    monkeypatch.setattr(thresholds, "dynamic_threshold", found)
    tight = thresholds.dynamic_hstop(24.0, PAPER, rtol=1e-8, N=64, start=1.0, t_end=None)
    assert tight.status == Status.TOLERANCE_NOT_MET and tight.hstop == 1.0004
    assert tight.rel_error_estimate == pytest.approx(0.5 * 0.0008 / 1.0, rel=1e-12)
    assert "the estimate 0.0004 > rtol 1e-08" in tight.message
    assert not tight.ok
    loose = thresholds.dynamic_hstop(24.0, PAPER, rtol=1e-3, N=64, start=1.0, t_end=None)
    assert loose.status == Status.CONVERGED


# ------------------------------------------------------------------ the command

def run(args, tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["hstop", *args, "--out", str(out)])
    return result, out


def test_a_sweep_marks_only_the_angles_that_miss(monkeypatch):
    monkeypatch.setattr(thresholds, "MAX_REFINE", 1)
    results = hstop_sweep([24.0, 30.0], PAPER, "linear", rtol=2e-11)
    assert [r.status for r in results] == [Status.TOLERANCE_NOT_MET, Status.CONVERGED]
    assert results[0].rel_error_estimate > 2e-11 >= results[1].rel_error_estimate
    assert "> rtol 2e-11" in results[0].message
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
        return thresholds.bracket_result(theta_deg, 1e4, 1.0, 1.02, [1.01],
                                         Status.HORIZON_LIMITED, 9, 3)

    monkeypatch.setattr(thresholds, "dynamic_threshold", found)
    wide = thresholds.dynamic_hstop(24.0, PAPER, rtol=1e-3, N=64, start=1.0, t_end=None)
    assert wide.status == Status.HORIZON_LIMITED and not wide.ok
    narrow = thresholds.dynamic_hstop(24.0, PAPER, rtol=0.05, N=64, start=1.0, t_end=None)
    assert narrow.status == Status.CONVERGED and narrow.ok


def test_a_wide_undecided_band_is_an_estimate_above_1_and_never_ok(monkeypatch):
    # γ = 50, μ = 0.2, ℓ = 0.1 at Φ + 0.1° (measured): 22 undecided heights over three decades.
    def found(theta_deg, params, **_kw):
        band = [1.0, 30.0, 900.0]
        return thresholds.bracket_result(theta_deg, 1e4, 0.8566, 2645.8, band,
                                         Status.HORIZON_LIMITED, 9, 3)

    monkeypatch.setattr(thresholds, "dynamic_threshold", found)
    res = thresholds.dynamic_hstop(17.76, PAPER, rtol=1e-3, N=64, start=1.0, t_end=None)
    assert res.status == Status.HORIZON_LIMITED and not res.ok
    # Covers the midpoint's error wherever the threshold lies in the bracket (here ≈ 1544).
    worst = max(res.hstop / res.bracket_lo - 1, 1 - res.hstop / res.bracket_hi)
    assert res.rel_error_estimate >= worst > 1
    assert "band from H = 1 to 900" in res.message and "raise t_end" in res.message


def test_a_dynamic_angle_past_its_wall_time_budget_is_marked_and_bounded(monkeypatch):
    import time

    monkeypatch.setattr(thresholds, "DYNAMIC_SECONDS", 0.3)
    started = time.monotonic()
    res = hstop_at(24.0, PAPER, "dynamic")
    assert time.monotonic() - started < 5.0
    assert res.status == Status.TIME_BUDGET and not res.ok
    assert "per-angle budget of 0.3 s" in res.message and "the linear method" in res.message
    assert math.isnan(res.hstop) or res.bracket_lo <= res.hstop <= res.bracket_hi


@pytest.mark.parametrize("order", [3, 4, 6])
def test_the_finer_extrapolations_bound_covers_what_richardson_leaves(order):
    # value(n) = 1 + 5/n² − 7/n^order: R(N, 2N) keeps the n^-order term, which the bound
    # |R(N/2, N) − R(N, 2N)|/3 covers for any order ≥ 2 (tightly at order 2).
    for N in (8, 50, 500):
        bound, fine = thresholds.richardson_table(lambda n: 1 + 5 / n**2 - 7 / n**order, N)
        assert abs(fine - 1.0) <= bound <= 0.5 * abs(fine - 1.0) * 2 ** order


def test_refinement_doubles_N_until_met_and_stops_where_N_cannot_help():
    calls = []

    def solve(floor):
        def run(n, guess, factor):
            calls.append((n, guess is None))
            falling = ErrorPart("discretisation (Richardson table)", 1e-6 * (100 / n) ** 3,
                                falls_with_N=True)
            parts = (falling, ErrorPart("rounding", floor))
            root = _root(1.0, 1.0 + 2e-12)
            return from_root(24.0, "linear", root, rtol=1e-8, parts=parts), parts
        return run

    met = thresholds.refined(solve(1e-12), 100, 1e-8)
    assert met.status == Status.CONVERGED and met.message.startswith("N = 800, from 100")
    assert [n for n, _ in calls] == [100, 200, 400, 800] and calls[0][1] and not calls[1][1]
    calls.clear()
    floor = thresholds.refined(solve(2e-8), 100, 1e-8)   # the part that stays is above rtol
    assert floor.status == Status.TOLERANCE_NOT_MET and len(calls) == 1
    assert "(the cost cap)" not in floor.message
    calls.clear()
    capped = thresholds.refined(solve(1e-12), 10, 1e-8)  # needs 800 > 8 × 10
    assert capped.status == Status.TOLERANCE_NOT_MET and "N = 80 (the cost cap)" in capped.message


def test_a_mesh_given_is_kept_and_says_so():
    res = hstop_at(24.0, PAPER, "linear", rtol=1e-11, N=200)
    assert res.status == Status.TOLERANCE_NOT_MET
    assert "N = 200 (as given: not raised)" in res.message
    assert abs(res.hstop / float(hstop_exact(24.0, PAPER)) - 1) <= res.rel_error_estimate


def test_a_failed_dynamic_run_names_its_angle_and_height(monkeypatch):
    from stzgran.status import SolverError

    def fails(theta_deg, H, params, *_args):
        raise SolverError("time integration failed: I − cJ is exactly singular",
                          Status.INTEGRATION_FAILED)

    monkeypatch.setattr(thresholds, "dynamic_verdict", fails)
    with pytest.raises(SolverError) as err:
        hstop_at(85.0, PAPER, "dynamic")
    assert err.value.status == Status.INTEGRATION_FAILED
    assert str(err.value).startswith("dynamic method at θ = 85°, H = ")
    assert "exactly singular" in str(err.value) and "linear method" in str(err.value)


def test_a_dynamic_sweep_past_the_integrators_range_is_refused_before_any_work(
        tmp_path, assert_bad_input):
    # The paper's set at 86° (μ tan θ = 14.0) made I − cJ exactly singular mid-sweep.
    from click.testing import CliRunner

    from stzgran.cli import main

    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["hstop", "--method", "dynamic", "--theta-range",
                                       "20:86:66", "--out", str(out)])
    assert_bad_input(result, "beyond the time integrator", out)
    assert "θ = 86°" in result.output and "linear or nonlinear method" in result.output
