"""stzgran bench: the quick run's outputs, that its numbers are real, the baseline, guards."""

import json
import math
import os
import platform

import numpy as np
import pandas as pd
import pytest
import scipy
from click.testing import CliRunner

from stzgran.cli import main
from stzgran.cli.bench import ALL_METHODS
from stzgran.thresholds.registry import METHOD_NAMES, VERDICT_METHOD_NAMES
from stzgran.io.schemas import STABILITY_COLUMNS, WORK_PRECISION_COLUMNS
from stzgran.thresholds.fixed_point import PicardPredicate, baseline_hstop
from stzgran.thresholds.sweep import hstop_at
from stzgran.solvers.steady import steady_profile
from stzgran.parameters import STZParameters
from stzgran.model.stz import coulomb_angle, hstop_exact
from stzgran.plotting.bench import OUTCOME_COLOURS, OUTCOME_MARKERS
from stzgran.regression import loglog_slope
from stzgran.status import Status, Verdict
from stzgran.studies import bench
from stzgran.studies.bench.vocabulary import Outcome

PAPER = STZParameters()


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """One `stzgran bench --quick` run shared by the structural tests (≈ 10 s)."""
    out = tmp_path_factory.mktemp("bench")
    result = CliRunner().invoke(main, ["bench", "--quick", "--quiet", "--out", str(out)])
    assert result.exit_code == 0, result.output
    wp = pd.read_csv(out / "work_precision.csv")
    st = pd.read_csv(out / "stability.csv", keep_default_na=False)
    meta = json.loads((out / "bench.json").read_text())
    return out, wp, st, meta, result.output


def test_methods_listed_in_cli_match_the_study():
    assert ALL_METHODS == bench.METHODS == METHOD_NAMES
    assert bench.VERDICT_METHODS == VERDICT_METHOD_NAMES


def test_the_map_draws_every_outcome():
    assert list(OUTCOME_COLOURS) == [o.value for o in Outcome] == list(OUTCOME_MARKERS)


def test_quick_run_writes_every_output_with_its_columns(quick_run):
    out, wp, st, meta, _ = quick_run
    for name in ("work_precision.png", "stability.png"):
        head = (out / name).read_bytes()[:24]
        # PNG signature, then the IHDR chunk with the image's width and height.
        assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
        assert min(int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")) > 300
    assert meta["command"] == "bench" and meta["status"] == "ok"
    assert tuple(wp.columns) == WORK_PRECISION_COLUMNS
    # Every H_stop case at each of the three angles (the fixed-point and dynamic ones at the
    # mid angle only, in quick mode).
    cases = bench.hstop_cases(quick=True)
    expected = sum(1 if c.method in ("fixed-point", "dynamic") else 3 for c in cases)
    assert len(wp[wp.study == "hstop"]) == expected
    assert tuple(st.columns) == STABILITY_COLUMNS
    hs = wp[wp.study == "hstop"]
    assert set(hs.method) == set(bench.METHODS)
    assert set(st.method) == set(bench.VERDICT_METHODS)
    assert set(wp[wp.study == "profile"].variant) == {"uniform", "graded", "composite",
                                                      "picard-dense", "adaptive", "solve_bvp"}
    assert (wp.time_s > 0).all()
    # One straightforward baseline for the H_stop ratios; the profile's Picard rows too.
    assert wp[wp.study == "hstop"].baseline.sum() == 1
    assert wp[wp.study == "profile"].baseline.sum() == (wp.variant == "picard-dense").sum()


def test_bench_json_describes_the_machine_and_the_settings(quick_run):
    _, _, _, meta, _ = quick_run
    machine = meta["results"]["machine"]
    assert machine["cpu_count"] == os.cpu_count()
    assert machine["numpy"] == np.__version__ and machine["scipy"] == scipy.__version__
    assert machine["python"] == platform.python_version()
    assert len(machine["load_average_1_5_15"]) == 3
    if machine["blas_source"] == "threadpoolctl":
        from threadpoolctl import threadpool_info
        assert ({d["internal_api"] for d in machine["blas"]}
                == {d["internal_api"] for d in threadpool_info()})
    else:
        deps = np.show_config(mode="dicts")["Build Dependencies"]
        assert machine["blas"]["blas"]["name"] == deps["blas"]["name"]
        assert machine["blas"]["blas"]["version"] == deps["blas"]["version"]
    assert meta["settings"]["mode"] == "quick"
    assert meta["settings"]["baseline"]["kernel"] == "dense"


def test_bench_summary_counts_what_the_files_hold(quick_run):
    _, wp, st, meta, output = quick_run
    summary = meta["results"]["summary"]
    # Verdict counts, recounted from stability.csv.
    for m, counts in summary["stability"].items():
        rows = st[st.method == m]
        assert counts["total"] == len(rows)
        for outcome in ("correct", "wrong", "undecided", "refused"):
            assert counts[outcome] == (rows.outcome == outcome).sum(), (m, outcome)
    # Estimate coverage, recounted from work_precision.csv.
    hs = wp[(wp.study == "hstop") & wp.ok.astype(bool)]
    for m, cov in summary["estimate_coverage"].items():
        rows = hs[(hs.method == m) & np.isfinite(hs.rel_error_estimate)]
        assert cov["rows"] == len(rows)
        assert cov["error_above_estimate"] == (rows.rel_error > rows.rel_error_estimate).sum()
    # Equal accuracy: every method but the baseline's own, which is not its competitor.
    entry = summary["equal_accuracy"][0]
    assert set(entry["methods"]) == set(bench.METHODS) - {"fixed-point"}
    line = next(ln for ln in output.splitlines() if "faster at equal accuracy" in ln)
    assert "fixed-point" not in line
    for m, v in entry["methods"].items():
        if v["ratio"] == v["ratio"]:
            assert f"{m} ×{v['ratio']:.3g}" in line


def test_reported_hstop_errors_are_real(quick_run):
    """Recompute reported rows independently: same call, error against hstop_exact."""
    _, wp, _, _, _ = quick_run
    for method, variant, N in (("linear", "richardson", 32), ("nonlinear", "richardson", 16)):
        row = wp[(wp.method == method) & (wp.variant == variant) & (wp.N == N)
                 & (wp.theta_deg == 24.0)].iloc[0]
        again = hstop_at(24.0, PAPER, method, row.rtol, N)
        exact = hstop_exact(24.0, PAPER)
        assert again.hstop == pytest.approx(row.value, rel=1e-11)
        # The reference is the 40-digit closed form; it and hstop_exact agree to 1e-14.
        assert abs(again.hstop / exact - 1) == pytest.approx(row.rel_error, rel=1e-3, abs=1e-13)
        assert row.reference == pytest.approx(exact, rel=1e-14)
    # The closed form's row: its error is rounding only, and its row says so.
    exact_rows = wp[wp.method == "exact"]
    assert (exact_rows.rel_error < 1e-14).all()
    assert exact_rows.reference_kind.str.endswith("the same formula, so this error is "
                                                  "rounding only").all()
    assert not wp[wp.method == "linear"].reference_kind.str.contains("rounding").any()
    # The baseline really is off by percents (its bias), not by rounding.
    base = wp[wp.baseline.astype(bool) & (wp.study == "hstop")].iloc[0]
    assert 1e-3 < base.rel_error < 0.1
    assert abs(base.value / hstop_exact(base.theta_deg, PAPER) - 1) == pytest.approx(
        base.rel_error, rel=1e-9)


def test_reported_profile_error_is_real(quick_run):
    from stzgran.solvers.reference import reference_profile

    _, wp, _, meta, _ = quick_run
    row = wp[(wp.study == "profile") & (wp.variant == "graded") & (wp.N == 100)].iloc[0]
    prof = steady_profile(row.theta_deg, row.H, PAPER, 100, mesh_kind="graded")
    assert prof.u[-1] == pytest.approx(row.value, rel=1e-12)
    ref = meta["results"]["profile_references"][f"H={row.H:g}"]
    # The reference is the independent solver, to its 12 digits.
    assert ref["u"] == pytest.approx(reference_profile(row.theta_deg, row.H, PAPER).u_surface,
                                     rel=1e-13)
    assert ref["error_estimate"] < 1e-12
    assert abs(row.value / ref["u"] - 1) == pytest.approx(row.rel_error, rel=1e-9)
    # The error-controlled ladder meets its rtol, and the peer's rows are there.
    for _, r in wp[(wp.study == "profile") & (wp.variant == "adaptive")].iterrows():
        assert r.ok and r.rel_error <= r.rel_error_estimate <= r.rtol
    assert ((wp.study == "profile") & (wp.variant == "solve_bvp")).sum() >= 2


def test_exact_verdicts_and_outcomes_are_consistent(quick_run):
    _, _, st, _, _ = quick_run
    for _, r in st.iterrows():
        params = STZParameters(gamma=r.gamma, mu=r.mu, ell=r.ell)
        hs = hstop_exact(r.theta_deg, params)
        assert r.exact_verdict == (Verdict.FLOWING if r.H > hs else Verdict.JAMMED)
        if r.outcome == "correct":
            assert r.verdict == r.exact_verdict
        elif r.outcome == "wrong":
            assert r.verdict in (Verdict.FLOWING, Verdict.JAMMED)
            assert r.verdict != r.exact_verdict
    # Every verdict column speaks the one vocabulary (empty: no verdict, or not the baseline).
    for column in ("verdict", "exact_verdict", "naive_verdict"):
        assert set(st[column]) <= {v.value for v in Verdict} | {""}, column
    assert set(st.outcome) <= {o.value for o in Outcome}
    # The signed predicates never give a wrong verdict on this grid (0.99 … 1.01 H_stop).
    for m in ("linear", "nonlinear"):
        assert (st[st.method == m].outcome == "correct").all()
    # The fixed-point and dynamic methods say "undecided" near H_stop rather than guess.
    assert (st[st.method.isin(["fixed-point", "dynamic"])].outcome != "wrong").all()
    assert (st.outcome == "undecided").any()


def test_measured_orders_in_the_summary(quick_run):
    _, _, _, meta, _ = quick_run
    orders = meta["results"]["summary"]["orders"]
    for theta, fit in orders["linear (raw)"].items():
        assert fit["order"] == pytest.approx(2.0, abs=0.05)
    for theta, fit in orders["linear (richardson)"].items():
        assert fit["order"] == pytest.approx(4.0, abs=0.1)
    assert orders["profile (graded)"]["H=10"]["order"] == pytest.approx(2.0, abs=0.1)
    assert orders["profile (uniform)"]["H=10"]["order"] < 1.6


def test_equal_accuracy_ratio_is_time_ratio(quick_run):
    _, wp, _, meta, _ = quick_run
    entry = meta["results"]["summary"]["equal_accuracy"][0]
    base = wp[wp.baseline.astype(bool) & (wp.study == "hstop")].iloc[0]
    assert entry["baseline_time_s"] == pytest.approx(base.time_s)
    lin = entry["methods"]["linear"]
    cand = wp[(wp.method == "linear") & (wp.theta_deg == entry["theta_deg"])
              & (wp.rel_error <= base.rel_error)]
    assert lin["time_s"] == pytest.approx(cand.time_s.min())
    assert lin["ratio"] == pytest.approx(base.time_s / cand.time_s.min())


def test_unknown_method_is_refused_without_output(tmp_path, assert_bad_input):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["bench", "--quick", "--methods", "linear,magic",
                                       "--out", str(out)])
    assert_bad_input(result, "Error: --methods 'linear,magic': unknown method(s) magic", out)


def test_picard_verdicts_far_from_and_near_the_threshold():
    hs = hstop_exact(24.0, PAPER)
    pred = PicardPredicate(24.0, PAPER, N=25, max_iter=300)
    assert pred.verdict(2 * hs).verdict == Verdict.FLOWING
    assert pred.verdict(0.5 * hs).verdict == Verdict.JAMMED
    near = pred.verdict(1.01 * hs)
    # 300 sweeps cannot converge there (spectral radius → 1): undecided, naive forced.
    assert near.status == Status.MAX_ITERATIONS and near.verdict == Verdict.UNDECIDED
    assert near.naive in (Verdict.FLOWING, Verdict.JAMMED)
    assert pred.capped == 1 and pred.iterations >= 300


def test_baseline_hstop_is_biased_and_says_its_verdicts_were_forced():
    res = baseline_hstop(24.0, PAPER, N=25, max_iter=300, rtol=1e-3)
    err = res.hstop / hstop_exact(24.0, PAPER) - 1
    # Percent-level, biased high (flowing amplitude ∝ (H − H_stop)^{3/2} < τ × start).
    assert 1e-3 < err < 0.06
    assert res.status == "forced-verdicts" and res.capped > 0
    assert "forced" in res.message


def test_guard_refuses_overflowing_parameters():
    p = PAPER.with_(mu=200.0)
    v = bench.method_verdict("nonlinear", 60.0, 0.5 * hstop_exact(60.0, p), p)
    assert v.failure == Outcome.REFUSED and v.verdict is None and "too large" in v.message
    assert bench.outcome(v, Verdict.JAMMED) == Outcome.REFUSED


def test_loglog_slope_recovers_a_power_law_and_needs_two_points():
    N = np.array([64, 128, 256, 512])
    assert loglog_slope(N, 3.0 * N ** -2.0) == pytest.approx(-2.0, abs=1e-12)
    assert math.isnan(loglog_slope([8], [1.0]))
    rows = [dict(N=n, rel_error=e, rtol=1e-12, time_s=1e-3 * n) for n, e in
            zip(N, 5.0 * N ** -4.0)]
    assert bench.convergence_order(rows)["order"] == pytest.approx(4.0, abs=1e-9)
    assert bench.cost_exponent(rows)["exponent"] == pytest.approx(1.0, abs=1e-9)


def test_work_precision_angles():
    phi = coulomb_angle(PAPER)
    assert bench.work_precision_angles(PAPER) == (phi + 0.2, 24.0, 60.0)
    steep = PAPER.with_(gamma=0.2)
    near, mid, hi = bench.work_precision_angles(steep)
    assert coulomb_angle(steep) < near < mid < hi < 89.0


def test_a_verdict_over_its_time_budget_is_not_converged_not_a_guess():
    hs = hstop_exact(24.0, PAPER)
    # 3000 Picard sweeps at 1.01 H_stop take ~0.2 s; a 20 ms budget interrupts them.
    v = bench.method_verdict("fixed-point", 24.0, 1.01 * hs, PAPER, budget_s=0.02)
    assert v.status == Status.TIME_BUDGET and v.failure == Outcome.NOT_CONVERGED
    assert bench.outcome(v, Verdict.FLOWING) == Outcome.NOT_CONVERGED
    # The alarm is cleared afterwards: a normal verdict still runs to the end.
    assert bench.method_verdict("linear", 24.0, 2 * hs, PAPER, budget_s=5.0).verdict \
        == Verdict.FLOWING


def test_nonlinear_predicate_refuses_angles_below_the_coulomb_angle():
    """Found by the stability map: below Φ the steady solve failed (NaN); now a guard."""
    from stzgran.errors import InputError
    from stzgran.thresholds.nonlinear import NonlinearPredicate

    phi = coulomb_angle(PAPER)
    with pytest.raises(InputError, match="at or below the Coulomb angle"):
        NonlinearPredicate(phi - 0.5, PAPER, 16)
    # The bench's nonlinear verdict there follows the method (hstop_at): jams.
    v = bench.method_verdict("nonlinear", phi - 0.5, PAPER.ell, PAPER)
    assert v.verdict == Verdict.JAMMED and v.status == "jams-at-any-height"
    assert hstop_at(phi - 0.5, PAPER, "nonlinear").hstop == math.inf


def test_dynamic_method_refuses_mu_tan_theta_where_it_overflowed():
    """Found by the stability map: μ = 200 at 60° (μ tan θ = 346) overflowed in the
    dynamic integrator (crash in the BDF factorisation); now refused up front."""
    from stzgran.errors import InputError
    from stzgran.thresholds.dynamic import dynamic_verdict

    p = PAPER.with_(mu=200.0)
    with pytest.raises(InputError, match="too large"):
        dynamic_verdict(60.0, 2 * hstop_exact(60.0, p), p)
    v = bench.method_verdict("dynamic", 60.0, 2 * hstop_exact(60.0, p), p)
    assert v.failure == Outcome.REFUSED


def test_settings_describe_the_extreme_ratios_the_run_uses():
    from stzgran.parameters import PAPER_PARAMETERS
    from stzgran.studies import bench

    for quick in (True, False):
        described = bench.settings_description(PAPER_PARAMETERS, quick, ["linear"])
        used = sorted({pt.ratio for pt in bench.stability_points(PAPER_PARAMETERS, quick)
                       if pt.set_name != "main" and pt.ratio > 0})
        assert sorted(described["stability"]["extreme_ratios"]) == used


def test_failures_are_classified_by_status_not_by_message():
    from stzgran.studies.bench.vocabulary import failure_outcome

    assert failure_outcome("diverged") == Outcome.BLOW_UP
    # A status that says nothing about the range of numbers, whatever its message says.
    for status in ("max-iterations", "integrator-failed", "predicate-failed"):
        assert failure_outcome(status) == Outcome.NOT_CONVERGED


def test_a_mu_whose_rates_overflow_at_the_profile_angle_is_refused(tmp_path, assert_bad_input):
    """μ tan 24° > 200 (found by the slow fuzz test at μ = 1062): refused before any work,
    naming the largest usable μ, not an internal error from the reference's Newton."""
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["bench", "--quick", "--methods", "exact", "--mu",
                                       "1062", "--out", str(out)])
    assert_bad_input(result, "the profile study of stzgran bench runs at θ = 24°", out,
                     also=("μ tan θ = 472.8", "use μ ≤ 449.2"))
