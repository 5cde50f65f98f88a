"""stzgran bench: the quick run's outputs, that its numbers are real, its verdicts, guards."""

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
from stzgran.io.output import STABILITY_COLUMNS, WORK_PRECISION_COLUMNS
from stzgran.model import coulomb_angle, hstop_exact
from stzgran.parameters import STZParameters
from stzgran.regression import loglog_slope
from stzgran.status import Status, Verdict
from stzgran.studies import bench
from stzgran.studies.bench import VerdictOutcome
from stzgran.solvers.threshold_methods import (METHOD_NAMES as SWEEP_METHOD_NAMES,
                                               VERDICT_METHOD_NAMES)
from stzgran.solvers.thresholds import hstop_at

PAPER = STZParameters()


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """One `stzgran bench --quick` run shared by the structural tests (a few seconds)."""
    out = tmp_path_factory.mktemp("bench")
    result = CliRunner().invoke(main, ["bench", "--quick", "--quiet", "--out", str(out)])
    assert result.exit_code == 0, result.output
    wp = pd.read_csv(out / "work_precision.csv")
    st = pd.read_csv(out / "stability.csv", keep_default_na=False)
    meta = json.loads((out / "bench.json").read_text())
    return out, wp, st, meta, result.output


def test_methods_are_the_sweeps_and_the_verdicts_are_theirs():
    assert ALL_METHODS == bench.METHODS == SWEEP_METHOD_NAMES
    assert bench.VERDICT_METHODS == tuple(m for m in VERDICT_METHOD_NAMES
                                          if m in SWEEP_METHOD_NAMES)


def test_quick_run_writes_every_output_with_its_columns(quick_run):
    out, wp, st, meta, _ = quick_run
    for name in ("work_precision.png", "stability.png"):
        head = (out / name).read_bytes()[:24]
        # PNG signature, then the IHDR chunk with the image's width and height.
        assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
        assert min(int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")) > 300
    assert meta["command"] == "bench" and meta["status"] == "ok"
    # The schemas' columns, in their order (the retired fixed-point naive_* ones aside).
    assert tuple(wp.columns) == WORK_PRECISION_COLUMNS
    assert tuple(st.columns) == tuple(c for c in STABILITY_COLUMNS if not c.startswith("naive"))
    cases = bench.hstop_cases(quick=True)
    expected = sum(1 if c.method == "dynamic" else 3 for c in cases)
    assert len(wp[wp.study == "hstop"]) == expected
    assert set(wp[wp.study == "hstop"].method) == set(bench.METHODS)
    assert set(st.method) == set(bench.VERDICT_METHODS)
    assert set(wp[wp.study == "profile"].variant) == {"adaptive", "solve_bvp"}
    assert (wp.time_s > 0).all()
    # The peer is the profile study's comparison; the H_stop study has no baseline.
    assert (wp.baseline.astype(bool) == (wp.variant == "solve_bvp")).all()


def test_every_status_is_a_status_word_and_ok_is_status_ok(quick_run):
    _, wp, st, meta, _ = quick_run
    for table in (wp, st):
        assert set(table.status) <= {s.value for s in Status}
    assert (wp.ok.astype(bool) == [Status(s).ok for s in wp.status]).all()
    # A missed tolerance is charted but never ok, and the caption counts it.
    missed = wp[wp.status.isin(["tolerance-not-met", "horizon-limited"])]
    assert not missed.ok.astype(bool).any()
    assert meta["results"]["summary"]["tolerance_not_met"] == len(missed)
    caption = next(f["caption"] for f in meta["figures"] if f["file"] == "work_precision.png")
    assert (f"{len(missed)} plotted point(s) missed their tolerance" in caption) == bool(
        len(missed))


def test_bench_json_describes_the_machine_and_the_settings(quick_run):
    _, _, _, meta, _ = quick_run
    machine, environment = meta["results"]["machine"], meta["environment"]
    assert machine["cpu_count"] == os.cpu_count()
    assert environment["numpy"] == np.__version__ and environment["scipy"] == scipy.__version__
    assert environment["python"] == platform.python_version()
    assert len(machine["load_average_1_5_15"]) == 3 and len(machine["load_average_end"]) == 3
    deps = np.show_config(mode="dicts")["Build Dependencies"]
    assert machine["blas"]["blas"]["name"] == deps["blas"]["name"]
    assert meta["settings"]["mode"] == "quick"
    assert meta["settings"]["budget_s"] == bench.MODES["quick"]["budget_s"]


def test_bench_summary_counts_what_the_files_hold(quick_run):
    _, wp, st, meta, output = quick_run
    summary = meta["results"]["summary"]
    for m, counts in summary["stability"].items():
        rows = st[st.method == m]
        assert counts["total"] == len(rows)
        for outcome in VerdictOutcome:
            assert counts[outcome.value] == (rows.outcome == outcome.value).sum(), (m, outcome)
        assert len(counts["failures"]) == (rows.outcome != "correct").sum()
    hs = wp[(wp.study == "hstop") & wp.status.isin(sorted(bench.USABLE_STATUSES))]
    for m, cov in summary["estimate_coverage"].items():
        rows = hs[(hs.method == m) & np.isfinite(hs.rel_error_estimate)]
        assert cov["rows"] == len(rows)
        assert cov["error_above_estimate"] == (rows.rel_error > rows.rel_error_estimate).sum()
    for acc in bench.MODES["quick"]["accuracies"]:
        line = next(ln for ln in output.splitlines() if ln.startswith(f"profile at accuracy "
                                                                      f"{acc:g}:"))
        ratios = [e["ratio"] for e in summary["equal_accuracy"] if e["accuracy"] == acc]
        assert f"×{min(ratios):.3g} … ×{max(ratios):.3g} faster than the peer" in line


def test_reported_hstop_errors_are_real(quick_run):
    """Recompute reported rows independently: same call, error against hstop_exact."""
    _, wp, _, _, _ = quick_run
    for method, N in (("linear", 32), ("nonlinear", 16)):
        row = wp[(wp.method == method) & (wp.N == N) & (wp.theta_deg == 24.0)].iloc[0]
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
    # Every estimate of an ok row covers its error.
    ok = wp[wp.ok.astype(bool) & (wp.study == "hstop") & np.isfinite(wp.rel_error_estimate)]
    assert (ok.rel_error <= ok.rel_error_estimate).all()


def _worst_error(u, T, Delta, ref):
    return max(abs(u / ref["u"] - 1), abs(T / ref["T_base"] - 1),
               abs(Delta / ref["Delta_base"] - 1))


def test_reported_profile_errors_are_real(quick_run):
    """The public call and the peer again, their worst error against the reference."""
    from stzgran import profile
    from stzgran.solvers.peer import peer_profile
    from stzgran.solvers.reference import reference_profile

    _, wp, _, meta, _ = quick_run
    prof = wp[wp.study == "profile"]
    assert sorted(set(zip(prof.theta_deg, prof.H))) == sorted(
        bench.profile_cases(PAPER, quick=True))
    row = prof[(prof.variant == "adaptive") & (prof.rtol == 1e-6)].iloc[0]
    ref = meta["results"]["profile_references"][f"theta={row.theta_deg:g},H={row.H:g}"]
    again = profile(row.theta_deg, row.H, PAPER, rtol=1e-6)
    assert float(again.u[-1]) == pytest.approx(row.value, rel=1e-12)
    err = _worst_error(float(again.u[-1]), float(again.T[0]), float(again.Delta[0]), ref)
    assert err == pytest.approx(row.rel_error, rel=1e-6, abs=1e-14)
    peer = prof[(prof.variant == "solve_bvp") & (prof.rtol == 1e-6) & (prof.H == row.H)].iloc[0]
    out = peer_profile(row.theta_deg, row.H, PAPER, 1e-6)
    assert out["u_surface"] == pytest.approx(peer.value, rel=1e-12)
    err = _worst_error(out["u_surface"], out["T_base"], out["Delta_base"], ref)
    assert err == pytest.approx(peer.rel_error, rel=1e-6, abs=1e-14)
    # The reference is the independent solver, to its 12 digits.
    r = reference_profile(row.theta_deg, row.H, PAPER)
    assert ref["u"] == pytest.approx(r.u_surface, rel=1e-13)
    assert ref["T_base"] == pytest.approx(r.T_base, rel=1e-13)
    assert ref["error_estimate"] < 1e-12
    # The public call meets its rtol, and its estimate covers its error.
    for _, r in prof[prof.variant == "adaptive"].iterrows():
        assert r.ok and r.rel_error <= r.rel_error_estimate <= r.rtol


def test_speedups_are_the_ratios_of_the_csv_times(quick_run):
    _, wp, _, meta, _ = quick_run
    prof = wp[(wp.study == "profile") & wp.ok.astype(bool)]
    equal = meta["results"]["summary"]["equal_accuracy"]
    assert len(equal) == len(bench.profile_cases(PAPER, quick=True)) * len(
        bench.MODES["quick"]["accuracies"])
    for e in equal:
        mine = prof[(prof.theta_deg == e["theta_deg"]) & (prof.H == e["H"])
                    & (prof.rel_error <= e["accuracy"])]
        peer = mine[mine.baseline.astype(bool)].time_s.min()
        ours = mine[~mine.baseline.astype(bool)].time_s.min()
        assert e["peer_time_s"] == pytest.approx(peer) and e["time_s"] == pytest.approx(ours)
        assert e["ratio"] == pytest.approx(peer / ours)
        assert e["error"] <= e["accuracy"] and e["peer_error"] <= e["accuracy"]


def test_work_precision_chart_has_one_readable_panel_per_question(quick_run):
    """Issue 23: legends few and in their panels, markers as drawn, the peer beside
    stzgran.profile, the speed-ups drawn as recorded, each caption sentence its panel's."""
    from stzgran.plotting.bench import plot_work_precision, work_precision_text

    _, wp, _, meta, _ = quick_run
    rows = [r for r in wp.to_dict("records") if r["status"] in bench.USABLE_STATUSES]
    summary = meta["results"]["summary"]
    text = work_precision_text(summary, PAPER)
    heights = [min(meta["settings"]["heights"]), max(meta["settings"]["heights"])]  # charted
    assert text.caption == next(f["caption"] for f in meta["figures"]
                                if f["file"] == "work_precision.png")
    fig = plot_work_precision(rows, bench.work_precision_angles(PAPER),
                              summary["equal_accuracy"], heights, text=text)
    assert len(fig.axes) == 5 and not fig.legends  # no detached legend block
    for ax in fig.axes:
        legend = ax.get_legend()
        lines = {ln.get_label(): ln for ln in ax.get_lines() if not ln.get_label().startswith("_")}
        assert legend is not None and len(legend.get_texts()) <= 8
        for handle, label in zip(legend.legend_handles, legend.get_texts()):
            line = lines[label.get_text()]
            assert (handle.get_marker(), handle.get_color()) == (line.get_marker(),
                                                                 line.get_color())
    hstop_labels = {ln.get_label() for ax in fig.axes[:3] for ln in ax.get_lines()}
    assert not any("profile" in lab or "peer" in lab for lab in hstop_labels)
    profile_labels = [ln.get_label() for ln in fig.axes[3].get_lines()]
    for H in heights:
        assert f"peer, H = {H:g}" in profile_labels and f"stzgran.profile, H = {H:g}" in \
            profile_labels
    drawn = sorted(y for ln in fig.axes[4].get_lines() if ln.get_label().startswith("accuracy")
                   for y in ln.get_ydata())
    assert drawn == pytest.approx(sorted(e["ratio"] for e in summary["equal_accuracy"]))
    hstop_words, rest = text.caption.split("(d)")
    assert "closed form" in hstop_words and "closed form" not in rest
    assert "independent reference" in rest and "independent reference" not in hstop_words


def test_exact_verdicts_and_outcomes_are_consistent(quick_run):
    _, _, st, _, _ = quick_run
    for _, r in st.iterrows():
        params = STZParameters(gamma=r.gamma, mu=r.mu, ell=r.ell)
        hs = hstop_exact(r.theta_deg, params)
        assert r.exact_verdict == (Verdict.FLOWING if r.H > hs else Verdict.JAMMED)
        if r.outcome == "correct":
            assert r.verdict == r.exact_verdict
        elif r.outcome == "wrong":
            assert r.verdict in (Verdict.FLOWING, Verdict.JAMMED) and r.verdict != r.exact_verdict
    for column in ("verdict", "exact_verdict"):
        assert set(st[column]) <= {v.value for v in Verdict} | {""}, column
    assert set(st.outcome) <= {o.value for o in VerdictOutcome}
    # The signed predicates never give a wrong verdict on this grid (0.99 … 1.01 H_stop);
    # the dynamic method says "undecided" near H_stop rather than guess.
    for m in ("linear", "nonlinear"):
        assert (st[st.method == m].outcome == "correct").all()
    assert (st[st.method == "dynamic"].outcome != "wrong").all()


def test_measured_orders_in_the_summary(quick_run):
    _, _, _, meta, _ = quick_run
    orders = meta["results"]["summary"]["orders"]
    # Richardson extrapolation of a second-order scheme: fourth order for the linear
    # operator; between 2 and 4 for the nonlinear one (down to its noise floor).
    for theta, fit in orders["linear (richardson)"].items():
        assert fit["order"] == pytest.approx(4.0, abs=0.1)
    for theta, fit in orders["nonlinear (richardson)"].items():
        assert 2.0 < fit["order"] < 4.2


def test_unknown_method_is_refused_without_output(tmp_path, assert_bad_input):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["bench", "--quick", "--methods", "linear,magic",
                                       "--out", str(out)])
    assert_bad_input(result, "Error: --methods 'linear,magic': unknown method(s) magic", out)


def test_fits_recover_a_power_law():
    N = np.array([64, 128, 256, 512])
    assert loglog_slope(N, 3.0 * N ** -2.0) == pytest.approx(-2.0, abs=1e-12)
    rows = [dict(N=n, rel_error=e, rtol=1e-12, time_s=1e-3 * n) for n, e in
            zip(N, 5.0 * N ** -4.0)]
    assert bench.ladder_fit(rows, "order")["order"] == pytest.approx(4.0, abs=1e-9)
    assert bench.ladder_fit(rows, "exponent")["exponent"] == pytest.approx(1.0, abs=1e-9)


def test_work_precision_angles():
    phi = coulomb_angle(PAPER)
    assert bench.work_precision_angles(PAPER) == pytest.approx((phi + 0.2, 24.0, 60.0))
    steep = PAPER.with_(gamma=0.2)
    near, mid, hi = bench.work_precision_angles(steep)
    assert coulomb_angle(steep) < near < mid < hi < 89.0


def test_a_verdict_over_its_time_budget_is_not_converged_not_a_guess():
    hs = hstop_exact(24.0, PAPER)
    # The dynamic integration to t_end = 1e4 takes far longer than 10 ms.
    v = bench.method_verdict("dynamic", 24.0, 1.01 * hs, PAPER, budget_s=0.01)
    assert v.status == Status.TIME_BUDGET and v.verdict is None
    assert v.judged(Verdict.FLOWING) == VerdictOutcome.NOT_CONVERGED and not v.ok
    # The alarm is cleared afterwards: a normal verdict still runs to the end.
    v = bench.method_verdict("linear", 24.0, 2 * hs, PAPER, budget_s=5.0)
    assert v.verdict == Verdict.FLOWING and v.ok


def test_guards_refuse_overflowing_rates():
    """Found by the stability map: μ = 200 at 60° (μ tan θ = 346) overflowed in the
    steady and the dynamic solvers; both now refuse it up front."""
    p = PAPER.with_(mu=200.0)
    for name, ratio in (("nonlinear", 0.5), ("dynamic", 2.0)):
        v = bench.method_verdict(name, 60.0, ratio * hstop_exact(60.0, p), p)
        assert v.judged(Verdict.FLOWING) == VerdictOutcome.REFUSED and v.verdict is None
        assert "too large" in v.message and v.judged(Verdict.JAMMED) == VerdictOutcome.REFUSED


def test_nonlinear_verdict_below_the_coulomb_angle_follows_the_method():
    """Found by the stability map: below Φ the steady solve failed (NaN); the predicate
    now refuses, and the method (hstop_at) says it jams at every height."""
    phi = coulomb_angle(PAPER)
    v = bench.method_verdict("nonlinear", phi - 0.5, PAPER.ell, PAPER)
    assert v.verdict == Verdict.JAMMED and v.status == Status.JAMS_AT_ANY_HEIGHT and v.ok
    assert hstop_at(phi - 0.5, PAPER, "nonlinear").hstop == math.inf


def test_settings_describe_the_extreme_ratios_the_run_uses():
    for quick in (True, False):
        described = bench.settings_description(PAPER, quick, ["linear"])
        used = sorted({pt.ratio for pt in bench.stability_points(PAPER, quick)
                       if pt.set_name != "main" and pt.ratio > 0})
        assert sorted(described["extreme_ratios"]) == used


def test_failures_are_classified_by_status_not_by_message():
    def failure(status):
        return bench.MethodVerdict(None, status, 0, math.nan, "a message").judged(Verdict.FLOWING)

    assert failure(Status.DIVERGED) == VerdictOutcome.BLOW_UP
    assert failure(Status.REFUSED) == VerdictOutcome.REFUSED
    for status in (Status.MAX_ITERATIONS, Status.INTEGRATION_FAILED, Status.PREDICATE_FAILED):
        assert failure(status) == VerdictOutcome.NOT_CONVERGED


def test_a_mu_whose_rates_overflow_at_the_profile_angle_is_refused(tmp_path, assert_bad_input):
    """μ tan 24° > 200 (found by the slow fuzz test at μ = 1062): refused before any work,
    naming the largest usable μ, not an internal error from the reference's Newton."""
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["bench", "--quick", "--methods", "exact", "--mu",
                                       "1062", "--out", str(out)])
    assert_bad_input(result, "the profile study of stzgran bench runs up to θ = 24°", out,
                     also=("μ tan θ = 472.8", "use μ ≤ 449.2"))
    # The full run's profile study goes up to 30°.
    result = CliRunner().invoke(main, ["bench", "--methods", "exact", "--mu", "400",
                                       "--out", str(out)])
    assert_bad_input(result, "runs up to θ = 30°", out, also=("use μ ≤ 346.4",))


def test_a_set_whose_coulomb_angle_is_above_the_profile_angles_runs(tmp_path):
    """γ = 3 (Φ ≈ 31.7°): the quick grid stays above Φ (it put 24° below it: an internal
    error), no profile case flows, and the chart's profile panel says so."""
    p = PAPER.with_(gamma=3.0)
    assert all(math.isfinite(pt.H) for pt in bench.stability_points(p, quick=True))
    assert bench.profile_cases(p, quick=False) == []
    result = CliRunner().invoke(main, ["bench", "--quick", "--quiet", "--methods",
                                       "exact,linear", "--gamma", "3", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert (pd.read_csv(tmp_path / "work_precision.csv").study == "hstop").all()
