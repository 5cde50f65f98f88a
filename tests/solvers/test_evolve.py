"""Time-dependent STZ layer: formulation, exact laws, steady limit, arrest, verdict, CLI."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.integrate import solve_ivp

from stzgran.cli import main
from stzgran.solvers.thresholds import bracket_result, dynamic_threshold, dynamic_verdict
from stzgran.solvers import dynamics as dy
from stzgran.solvers.mesh import tridiagonal_product
from stzgran.solvers.steady import steady_profile
from stzgran.parameters import PAPER_PARAMETERS as P
from stzgran.model import hstop_exact
from stzgran.status import Status, Verdict

THETA = 24.0
HSTOP = float(hstop_exact(THETA, P))


def finite_difference_jacobian(fun, z, h_rel=1e-7):
    J = np.zeros((z.size, z.size))
    for k in range(z.size):
        h = h_rel * max(1.0, abs(z[k]))
        e = np.zeros_like(z)
        e[k] = h
        J[:, k] = (fun(0.0, z + e) - fun(0.0, z - e)) / (2 * h)
    return J


def random_state(dyn, rng, chi_low=-0.1):
    n = dyn.n
    return np.stack((rng.uniform(chi_low, 0.4, n), rng.uniform(0.5, 1.5, n),
                     rng.uniform(0.01, 0.5, n), rng.uniform(0.0, 0.1, n)), axis=1).ravel()


# ---------------------------------------------------------------- the formulation
@pytest.mark.parametrize("mesh", ["graded", "composite", "uniform"])
def test_the_jacobian_sparsity_holds_every_non_zero(mesh):
    # scipy forms the Jacobian by grouped finite differences on this pattern: an entry
    # outside it would be silently wrong, so the full Jacobian (central differences,
    # backward shear included) must vanish outside it, and the pattern be O(N).
    dyn = dy.LayerDynamics(THETA, 1.5, P, N=12, mesh=mesh)
    z = random_state(dyn, np.random.default_rng(0))
    Jn = finite_difference_jacobian(dyn.fun, z)
    outside = dyn.jac_sparsity.toarray() == 0
    assert np.max(np.abs(Jn[outside])) <= 1e-12 * np.max(np.abs(Jn))
    assert dyn.jac_sparsity.nnz <= 48 * dyn.n


def test_kernel_residual_flux_form_equals_tridiagonal_form():
    dyn = dy.LayerDynamics(THETA, 2.0, P, N=40)
    rng = np.random.default_rng(3)
    src, omega = rng.uniform(0, 1, dyn.n), rng.uniform(0, 1, dyn.n)
    a_off, a_diag, _ = dyn.kernel.helmholtz
    direct = dyn.kernel.mass_product(src) - tridiagonal_product(a_off, a_diag, omega)
    scale = np.max(np.abs(a_diag)) * np.max(omega)
    assert np.max(np.abs(dyn.kernel_residual(src, omega) - direct)) < 1e-13 * scale
    # Its zero is the kernel: ω = K_ℓ[ω0].
    exact = dyn.kernel.apply(src)
    assert np.max(np.abs(dyn.kernel_residual(src, exact))) < 1e-13 * scale


def test_fast_omega_lag_is_first_order_in_tau(monkeypatch):
    # The lag of the fast-ω formulation is τ dω/dt: the difference of u(H, t) from a run
    # with a 1e3 times smaller τ (a stand-in for ω = K[ω0] exactly) scales like tau_rel,
    # and is negligible at the default 1e-7.
    default = dy.DEFAULT_TAU_REL

    def surface_velocity(tau_rel):
        monkeypatch.setattr(dy, "DEFAULT_TAU_REL", tau_rel)
        dyn = dy.LayerDynamics(THETA, 1.5, P, N=16)
        z0 = dyn.initial_state(*dy.initial_fields(dyn, "uniform")[:3])
        sol = solve_ivp(dyn.fun, (0, 50.0), z0, method="BDF", jac_sparsity=dyn.jac_sparsity,
                        rtol=1e-10, atol=1e-14 * dyn.scales, t_eval=[5.0, 20.0, 50.0])
        return np.array([dyn.fields(z).surface_velocity for z in sol.y.T])

    u_ref = surface_velocity(1e-10)
    taus = np.array([1e-2, 1e-3, 1e-4])
    errors = [np.max(np.abs(surface_velocity(t) - u_ref) / u_ref) for t in taus]
    slope = np.polyfit(np.log(taus), np.log(errors), 1)[0]
    assert slope == pytest.approx(1.0, abs=0.1)
    assert np.max(np.abs(surface_velocity(default) - u_ref) / u_ref) < 1e-7


# ---------------------------------------------------------------- exact laws
def test_free_surface_temperature_decays_as_four_over_alpha_squared_t_squared():
    # At y = H, σ = 0: φ' = −α φ²/2 exactly, so T(H, t) = T0 / (1 + α √T0 t/2)²
    # (T ~ 4/(α² t²), the algebraic decay of the jammed state), whatever the layer does.
    params = P.with_(alpha=2.0)
    dyn = dy.LayerDynamics(THETA, 1.5, params, N=16)
    Delta, Lambda, T = dy.initial_fields(dyn, "uniform")[:3]
    T = T.copy()
    T[-1] = 0.04
    res = dy.evolve(dyn, dyn.initial_state(Delta, Lambda, T), 1e3, n_out=6)
    for t, s in zip(res.t, res.states):
        exact = 0.04 / (1 + params.alpha * 0.2 * t / 2) ** 2
        assert s.T[-1] == pytest.approx(exact, rel=1e-5)


def test_lambda_relaxes_to_one_at_the_exact_rate_in_a_steady_flow():
    # Λ is passive: with (χ, φ, ω) at their steady values, Λ' = γω(1 − Λ)/ε0 gives
    # Λ(t) = 1 − (1 − Λ0) exp(−γ ω t / ε0) at each depth, with ω fixed.
    params = P.with_(eps0=2.0)
    dyn = dy.LayerDynamics(THETA, 3.0, params, N=32)
    prof = steady_profile(THETA, 3.0, params, mesh=dyn.mesh)
    Lambda0 = 0.4
    chi = dyn.tanh - prof.Delta
    z0 = dyn.initial_state(Lambda0 * dyn.tanh - chi, Lambda0, prof.T)
    res = dy.evolve(dyn, z0, 2000.0, n_out=5)
    omega = res.states[0].omega
    for t, s in zip(res.t[1:], res.states[1:]):
        exact = 1 - (1 - Lambda0) * np.exp(-params.gamma * omega * t / params.eps0)
        assert np.max(np.abs(s.Lambda - exact)) < 1e-6
        assert np.max(np.abs(s.strain_rate - prof.strain_rate)) < 1e-8
    assert np.max(np.abs(res.states[-1].Lambda - 1)) < 1e-6


def test_results_are_frozen_and_say_ok():
    import dataclasses

    dyn = dy.LayerDynamics(THETA, 2.5, P, N=16)
    res = dy.evolve(dyn, dyn.initial_state(*dy.initial_fields(dyn, "uniform")[:3]), 10.0, n_out=2)
    assert res.ok and res.status == Status.CONVERGED
    verdict = dy.classify_arrest(res)
    for obj, name in ((res, "status"), (verdict, "verdict")):
        with pytest.raises((dataclasses.FrozenInstanceError, AttributeError)):
            setattr(obj, name, None)
    assert isinstance(verdict.verdict, Verdict)
    # The verdict's exponents are the one log-log slope of stzgran.regression, of |u(H)|.
    from stzgran.regression import loglog_slope

    evidence = verdict.evidence
    if "window" in evidence:
        t_a, t_b = evidence["window"]
        win = (res.t_samples >= t_a * (1 - 1e-12)) & (res.t_samples <= t_b)
        assert evidence["surface_velocity_exponent"] == pytest.approx(loglog_slope(
            res.t_samples[win], res.surface_velocity[win], magnitude=True), rel=1e-12)


def test_a_singular_implicit_step_is_an_integration_failure(monkeypatch):
    # SuperLU's "Factor is exactly singular" (met by the fuzz at μ = 36 on 8 intervals,
    # on one machine only) is a failed run, which the spatial estimate reports; any other
    # RuntimeError is still a bug and propagates.
    from stzgran.status import SolverError

    dyn = dy.LayerDynamics(THETA, 2.5, P, N=16)
    z0 = dyn.initial_state(*dy.initial_fields(dyn, "uniform")[:3])

    def singular(*args, **kwargs):
        raise RuntimeError("Factor is exactly singular")

    monkeypatch.setattr(dy, "solve_ivp", singular)
    with pytest.raises(SolverError) as caught:
        dy.evolve(dyn, z0, 10.0, n_out=2)
    assert caught.value.status == Status.INTEGRATION_FAILED
    assert "exactly singular" in str(caught.value) and "--N" in str(caught.value)

    def other(*args, **kwargs):
        raise RuntimeError("something else")

    monkeypatch.setattr(dy, "solve_ivp", other)
    with pytest.raises(RuntimeError, match="something else"):
        dy.evolve(dyn, z0, 10.0, n_out=2)


@pytest.mark.parametrize("args", [["--mu", "36"], ["--theta", "85", "--gamma", "3", "--mu", "5",
                                                   "--ell", "0.3"], ["--theta", "88"]])
def test_rates_beyond_double_precision_are_refused_before_any_work(tmp_path, args,
                                                                     assert_bad_input):
    # μ tan θ > 12: χ relaxes cosh(μζ) ≳ 1e5 times faster than T and I − cJ loses the
    # identity to rounding (SuperLU found it exactly singular at μ = 36, 24°, at 85° with
    # γ = 3, μ = 5, ℓ = 0.3, and at 86° with the paper's set): one Error line, no file.
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["evolve", *args, "--t-end", "10", "--N", "32",
                                       "--out", str(out)])
    assert_bad_input(result, "beyond the time integrator", out)
    assert "exact, linear or nonlinear method" in result.output


def test_shear_cell_slope_is_the_regression_slope_of_the_late_samples():
    from stzgran.regression import loglog_slope

    t = np.geomspace(1.0, 1e4, 30)
    f = -3.0 * t ** -2.0
    f[12] = 0.0  # a decayed sample (t ≈ 45) drops out
    late = t >= 10.0
    assert dy.late_slope(t, f, 10.0) == pytest.approx(
        loglog_slope(t[late], f[late], magnitude=True), rel=1e-12)
    assert dy.late_slope(t, f, 10.0) == pytest.approx(-2.0, abs=1e-12)
    assert math.isnan(dy.late_slope(t, f, 1e5))


# ---------------------------------------------------------------- the steady limit
@pytest.mark.parametrize("H, init", [(2.5, "uniform"), (5.0, "steady"), (2.5, "jammed")])
def test_long_time_state_is_the_steady_solvers_profile(H, init):
    # Same mesh, same P1 kernel: the discrete steady problems coincide, so the long-time
    # state must match steady_profile to the integrator's accuracy (measured ≤ 9.7e-12
    # relative, Δ the largest; asserted within ~10×).
    dyn = dy.LayerDynamics(THETA, H, P, N=64)
    fields = dy.initial_fields(dyn, init)[:3]
    res = dy.evolve(dyn, dyn.initial_state(*fields), 1e4, n_out=3)
    assert dy.classify_arrest(res).verdict == Verdict.FLOWING
    prof = steady_profile(THETA, H, P, mesh=dyn.mesh)
    s = res.states[-1]
    for key in ("Delta", "T", "strain_rate", "omega", "u"):
        ref = getattr(prof, key)
        assert np.max(np.abs(getattr(s, key) - ref)) < 1e-10 * np.max(np.abs(ref)), key
    assert np.max(np.abs(s.Lambda - 1)) < 1e-12


def test_long_time_state_matches_the_converged_steady_profile_to_1e4():
    # Against the steady solver on a 4× finer graded mesh, which contains the N = 256
    # nodes (s = i/N): what remains is the O(N⁻²) mesh error of N = 256 (measured
    # 4e-5 in ε̇ at H = 5, 2.5e-5 in Δ).
    from stzgran.solvers.mesh import graded_mesh

    H = 5.0
    dyn = dy.LayerDynamics(THETA, H, P)
    res = dy.evolve(dyn, dyn.initial_state(*dy.initial_fields(dyn, "uniform")[:3]), 1e4, n_out=2)
    ref = steady_profile(THETA, H, P, mesh=graded_mesh(H, 4 * dyn.mesh.N))
    assert np.allclose(ref.y[::4], dyn.y, rtol=0, atol=1e-12)
    s = res.states[-1]
    for key in ("T", "strain_rate", "u", "Delta"):
        r = getattr(ref, key)[::4]
        assert np.max(np.abs(getattr(s, key) - r)) < 1e-4 * np.max(np.abs(r)), key


def test_steady_state_does_not_depend_on_eps0():
    finals = []
    for eps0 in (0.1, 1.0, 10.0):
        dyn = dy.LayerDynamics(THETA, 2.5, P.with_(eps0=eps0), N=48)
        res = dy.evolve(dyn, dyn.initial_state(*dy.initial_fields(dyn, "uniform")[:3]), 1e5,
                        n_out=2)
        assert dy.classify_arrest(res).verdict == Verdict.FLOWING
        finals.append(res.states[-1])
    for s in finals[1:]:
        for key in ("Delta", "T", "strain_rate"):
            a, b = getattr(s, key), getattr(finals[0], key)
            assert np.max(np.abs(a - b)) < 1e-7 * np.max(np.abs(b)), key


# ---------------------------------------------------------------- arrest
@pytest.mark.parametrize("init", ["uniform", "steady", "jammed"])
def test_below_hstop_the_flow_stops_from_the_base_up(init):
    dyn = dy.LayerDynamics(THETA, 1.5, P, N=64)
    fields = dy.initial_fields(dyn, init)[:3]
    res = dy.evolve(dyn, dyn.initial_state(*fields), 1e4, n_out=2)
    verdict = dy.classify_arrest(res)
    assert verdict.verdict == Verdict.JAMMED, verdict.reason
    front = dy.jamming_front(res)
    # Δ reaches the yield value Λ tanh μζ first at the base, and the front moves up.
    assert front["base_first"] and front["base_is_closest_to_yield"]
    assert np.all(np.diff(front["t"]) > 0)
    # The algebraic decay: T ~ t⁻² (measured exponent −1.88 over the last half decade,
    # approaching −2), u(H) ~ t⁻³ (measured −2.8).
    assert verdict.evidence["max_T_exponent"] == pytest.approx(-2.0, abs=0.2)
    assert verdict.evidence["surface_velocity_exponent"] < -2.5


def test_backward_shear_keeps_T_and_the_creation_rate_non_negative():
    # With Λ0 = 0.3 the mapped steady state has Δ > Λ tanh μζ at most depths: the layer
    # shears backwards (ε̇ < 0), T stops at exactly 0 in finite time, ω stays ≥ 0.
    dyn = dy.LayerDynamics(THETA, 3.0, P, N=48)
    Delta, Lambda, T, _ = dy.initial_fields(dyn, "steady", Lambda0=0.3)
    res = dy.evolve(dyn, dyn.initial_state(Delta, Lambda, T), 1e4, n_out=40)
    assert min(s.strain_rate.min() for s in res.states) < -0.01
    assert min(s.T.min() for s in res.states) >= 0.0
    assert min(s.omega.min() for s in res.states) >= 0.0
    # Interior nodes (not just the free surface) arrest in finite time, to T < 1e-30 ≪
    # φ_c², then restart when the flow above lowers Δ again.
    assert any(np.sum(s.T[:-1] < 1e-30) >= 2 for s in res.states)
    # Λ relaxes to 1 once the layer flows forwards again (H = 3 > H_stop).
    assert dy.classify_arrest(res).verdict == Verdict.FLOWING
    assert np.max(np.abs(res.states[-1].Lambda - 1)) < 1e-9


def test_radau_gives_the_same_trajectory():
    dyn = dy.LayerDynamics(THETA, 1.5, P, N=24)
    z0 = dyn.initial_state(*dy.initial_fields(dyn, "uniform")[:3])
    a = dy.evolve(dyn, z0, 1e3, n_out=5, method="BDF")
    b = dy.evolve(dyn, z0, 1e3, n_out=5, method="Radau")
    assert np.max(np.abs(a.surface_velocity - b.surface_velocity)
                  / np.abs(a.surface_velocity)) < 1e-5


# ---------------------------------------------------------------- the verdict
def test_short_horizon_is_undecided():
    verdict, _ = dynamic_verdict(THETA, 1.2, P, t_end=50.0)
    assert verdict.verdict == Verdict.UNDECIDED and "horizon too short" in verdict.reason


def test_near_threshold_a_horizon_decides_only_as_far_as_it_resolves():
    # ±0.2 % of H_stop: undecided at t_end = 1e4, decided right at the default 1e6;
    # ±0.05 % stays undecided at the default rather than guess.
    for ratio, at_default in ((0.998, Verdict.JAMMED), (1.002, Verdict.FLOWING),
                              (0.9995, Verdict.UNDECIDED), (1.0005, Verdict.UNDECIDED)):
        if at_default != Verdict.UNDECIDED:
            short, _ = dynamic_verdict(THETA, ratio * HSTOP, P, t_end=1e4)
            assert short.verdict == Verdict.UNDECIDED, (ratio, short.reason)
        verdict, _ = dynamic_verdict(THETA, ratio * HSTOP, P)
        assert verdict.verdict == at_default, (ratio, verdict.reason)


def test_far_from_threshold_is_decided():
    assert dynamic_verdict(THETA, 0.9 * HSTOP, P)[0].verdict == Verdict.JAMMED
    assert dynamic_verdict(THETA, 1.1 * HSTOP, P)[0].verdict == Verdict.FLOWING


def test_dynamic_threshold_brackets_the_exact_one_at_the_default_horizon():
    # Horizon 1e4: measured band [−1.7 %, +0.74 %] around hstop_exact at 24°.
    res = dynamic_threshold(THETA, P)
    assert res.status == Status.HORIZON_LIMITED
    assert res.bracket_lo < HSTOP < res.bracket_hi
    assert (res.bracket_hi - res.bracket_lo) / res.hstop < 0.03
    assert abs(res.hstop - HSTOP) / HSTOP < 0.01


def test_deep_fast_arrest_below_resolution_is_jammed():
    # ε0 = 0.01, half of H_stop at 40°: u(H) decays exponentially (q ≈ −25) and drops
    # below the integrator's resolution after ~11 relaxation times, before the usual
    # window could start; the deep-decay rule still decides.
    params = P.with_(eps0=0.01)
    H = 0.5 * float(hstop_exact(40.0, params))
    verdict, res = dynamic_verdict(40.0, H, params, t_end=1e4)
    assert verdict.verdict == Verdict.JAMMED and "deep, fast arrest" in verdict.reason
    assert verdict.evidence["decay_from_peak"] < dy.DEEP_DECAY
    assert not res.resolved[-1]


@pytest.mark.parametrize("params, theta", [(P, 85.0), (P.with_(gamma=3.0, mu=5.0, ell=0.3), 60.0)])
def test_steep_slopes_jam_below_and_flow_above_hstop(params, theta):
    # χ relaxes cosh(μζ) (3e3 … 4e4) times faster than T: below H_stop u(H) falls by 1e-12
    # within a relaxation time, under the integrator's resolution (once before the first
    # sample at 85°); measured against the initial flow that is a deep, fast arrest.
    hs = float(hstop_exact(theta, params))
    below, run = dynamic_verdict(theta, 0.9 * hs, params, N=16)
    above, _ = dynamic_verdict(theta, 1.1 * hs, params, N=16)
    assert (below.verdict, above.verdict) == (Verdict.JAMMED, Verdict.FLOWING), below.reason
    assert below.evidence["decay_from_peak"] < dy.DEEP_DECAY
    # Past the arrest the run is continued exactly (no noise to hunt): T cools freely,
    # T → 4/(α t)² once t ≫ the arrest time.
    assert run.settings["arrested_at"] < 1e-3 * run.t[-1]
    assert run.max_T[-1] == pytest.approx(4.0 / (params.alpha * run.t[-1]) ** 2, rel=1e-2)


def test_dynamic_threshold_as_an_hstop_row():
    row = bracket_result(24.0, 1e4, 1.7, 1.76, [1.72], Status.HORIZON_LIMITED, 7, 0)
    assert row.method == "dynamic" and row.status == Status.HORIZON_LIMITED
    assert (row.bracket_lo, row.bracket_hi, row.evaluations) == (1.7, 1.76, 7)
    # The estimate covers the midpoint's error relative to every height in the bracket (so
    # to the exact threshold, which the bracket holds), and no more: it is reached at one end.
    est = row.rel_error_estimate
    worst = max(abs(row.hstop / getattr(row, end) - 1) for end in ("bracket_lo", "bracket_hi"))
    assert worst <= est * (1 + 1e-12) and est <= worst * (1 + 1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("theta", [20.0, 24.0, 30.0])
def test_dynamic_threshold_band_shrinks_with_the_horizon(theta):
    # Band width ∝ t_end^(-2/3) (critical slowing down near the bifurcation); measured at
    # 24°: 11.7 %, 2.5 %, 0.56 % for t_end = 1e3, 1e4, 1e5.
    hs = float(hstop_exact(theta, P))
    widths = []
    for t_end in (1e4, 1e5):
        res = dynamic_threshold(theta, P, t_end=t_end)
        assert res.bracket_lo < hs < res.bracket_hi
        widths.append((res.bracket_hi - res.bracket_lo) / res.hstop)
    assert widths[1] < widths[0] / 3


def _verdict_study():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "evolve_verdict_study.py"
    spec = importlib.util.spec_from_file_location("evolve_verdict_study", path)
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    return study


def test_verdict_is_never_wrong_on_a_small_grid():
    # The verdict study's grid at its closest ratios, 1 % on either side of H_stop, three
    # initial states, three horizons (18 verdicts, ~4 s): none wrong, all decided by the
    # longest horizon. The full 1890 are in the slow test and the benchmark.
    wrong, counts = _verdict_study().run(quick=True, eps0s=(1.0,), ratios=(0.99, 1.01))
    assert wrong == []
    assert counts[1e5] == {"flowing": 3, "jammed": 3, "undecided": 0}


@pytest.mark.slow
def test_verdict_is_never_wrong_on_a_grid_of_cases():
    wrong, counts = _verdict_study().run(quick=True)
    assert wrong == []
    assert counts[1e5]["undecided"] < counts[1e3]["undecided"]


# ---------------------------------------------------------------- the command
def run(args):
    return CliRunner().invoke(main, args)


def test_evolve_command_writes_its_outputs(tmp_path):
    # A jammed layer with the default mesh and tolerances (issue 21): u(H) ~ 1e-8 at t_end is
    # measured against the initial flow, and the run exits 0.
    result = run(["evolve", "--H", "1.2", "--n-out", "5", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "jammed" in result.output and "Warning" not in result.output
    assert "u ∝ t^-2.9" in result.output
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["evolve.csv", "evolve.json", "evolve.png"]
    import pandas as pd

    frame = pd.read_csv(tmp_path / "evolve.csv")
    for col in ("t", "y", "y_over_H", "Delta", "Lambda", "T", "strain_rate", "u"):
        assert col in frame.columns
    assert len(frame) == 5 * 257 and frame["t"].nunique() == 5
    assert (frame["T"] >= 0).all()
    first = frame[frame["t"] == 0]
    assert first["u"].iloc[0] == 0.0
    side = json.loads((tmp_path / "evolve.json").read_text())
    assert side["command"] == "evolve" and Status(side["status"]).ok
    res = side["results"]
    assert res["verdict"] == Verdict.JAMMED
    assert res["initial_state"]["kind"] == "steady"
    assert res["jamming_front"]["base_first"]
    assert res["evidence"]["window"][1] == pytest.approx(1e4)
    assert side["settings"]["N"] == 256
    space = res["spatial_error"]
    assert set(space["verdicts"].values()) == {Verdict.JAMMED}
    assert space["scales"]["u_surface"] > 1e5 * res["final"]["surface_velocity"]
    assert 0 < res["rel_error_estimate"]["u_exponent"] < 1e-2


def test_evolve_flowing_and_json_output(tmp_path):
    result = run(["evolve", "--H", "2.5", "--init", "uniform", "--N", "24", "--json",
                  "--space-rtol", "0.2", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.output[result.output.index("{"):])
    assert payload["verdict"] == Verdict.FLOWING
    assert payload["final"]["Lambda_min"] == pytest.approx(1.0)
    # u(H) and max T at t_end have one home in the sidecar (evidence does not repeat them).
    assert payload["final"]["surface_velocity"] > 0 and payload["final"]["max_T"] > 0
    assert "surface_velocity_end" not in payload["evidence"]


@pytest.mark.parametrize("args, message", [
    (["--H", "-1"], "--H must be finite and positive"),
    (["--t-end", "0"], "--t-end must be finite and positive"),
    (["--theta", "95"], "outside (0°, 90°)"),
    (["--n-out", "1"], "--n-out must be an integer ≥ 2"),
    (["--N", "2"], "grid size N must be an integer ≥ 4"),
    (["--init", "jammed", "--H-init", "3"], "only apply to --init steady"),
    (["--init", "jammed", "--perturbation", "-1"], "perturbation must be finite and positive"),
    (["--theta", "10", "--init", "uniform"], "above the Coulomb angle"),
    (["--theta", "10"], "no layer flows at θ0 = 10°"),
    (["--H-init", "1.0"], "below H_stop"),
    (["--lambda-init", "-0.5"], "--lambda-init must be finite and ≥ 0"),
    (["--rtol", "0.5"], "--rtol 0.5 is outside [1e-12, 0.01]"),
    (["--space-rtol", "0"], "--space-rtol must be finite and positive"),
    (["--eps0", "-1"], "must be finite and positive"),
])
def test_evolve_bad_input(tmp_path, args, message, assert_bad_input):
    out = tmp_path / "out"
    result = run(["evolve", "--N", "16", *args, "--out", str(out)])
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and message in errors[0]
    assert_bad_input(result, message, out)


# ---------------------------------------------------------------- hstop --method dynamic
def test_hstop_at_dynamic_brackets_the_exact_threshold():
    from stzgran.solvers.thresholds import hstop_at

    res = hstop_at(30.0, P, method="dynamic")     # its defaults: rtol 1e-2, t_end 1e6
    hs = float(hstop_exact(30.0, P))
    assert res.ok and res.status == Status.CONVERGED and res.method == "dynamic"
    assert res.rel_error_estimate <= 1e-2
    assert res.bracket_lo < hs < res.bracket_hi
    # The estimate covers the actual error against the exact threshold, and is not
    # inflated beyond the bracket it comes from.
    assert abs(hs / res.hstop - 1) <= res.rel_error_estimate
    assert res.rel_error_estimate <= (res.bracket_hi - res.bracket_lo) / res.hstop
    assert 0 < res.iterations < res.evaluations


def test_hstop_command_dynamic_method(tmp_path):
    result = run(["hstop", "--method", "dynamic", "--theta", "28", "--theta", "15",
                  "--t-end", "3e3", "--N", "32", "--no-data", "--quiet", "--out",
                  str(tmp_path)])
    # A horizon-limited bracket misses rtol: it is written, marked and warned of, exit 1.
    assert result.exit_code == 1, result.output
    assert "Warning:" in result.output and "horizon-limited" in result.output
    import pandas as pd

    frame = pd.read_csv(tmp_path / "hstop.csv")
    row = frame[frame["theta_deg"] == 28].iloc[0]
    assert row["status"] == "horizon-limited" and row["method"] == "dynamic"
    assert row["bracket_lo"] < float(hstop_exact(28.0, P)) < row["bracket_hi"]
    assert frame[frame["theta_deg"] == 15].iloc[0]["status"] == "jams-at-any-height"
    side = json.loads((tmp_path / "hstop.json").read_text())
    assert side["settings"]["t_end"] == 3e3 and side["settings"]["N"] == 32


@pytest.mark.parametrize("args, message", [
    (["--t-end", "1e3"], "--t-end only applies to --method dynamic"),
    (["--method", "dynamic", "--t-end", "-5"], "--t-end must be finite and positive"),
])
def test_hstop_dynamic_bad_input(tmp_path, args, message, assert_bad_input):
    out = tmp_path / "out"
    result = run(["hstop", "--theta", "24", *args, "--out", str(out)])
    assert message in result.output
    assert_bad_input(result, message, out)


# ---------------------------------------------------------------- spatial error estimate
def _runner(theta, H, init):
    """run(n): the integration of the CLI (same start, horizon, settings) on n intervals."""
    source = {}

    def run(n):
        dyn = dy.LayerDynamics(theta, H, P, N=n)
        Delta, Lambda, T, source["profile"] = dy.initial_fields(
            dyn, init, source=source.get("profile"))
        return dy.evolve(dyn, dyn.initial_state(Delta, Lambda, T), 1e4)
    return run


@pytest.mark.parametrize("theta, H, init, N, reference", [
    # A layer jamming at t_end: first-order convergence (observed ratio 3.3 at N = 64,
    # heading to ~1.9); measured actual 1.27e-2 in u(H) against an estimate of 1.9e-2.
    (24.0, 1.5, "steady", 64, "fine"),
    # A settled flow: second order; checked against the steady solver on a 4000-interval
    # composite mesh (an independent solve: Newton on the steady equations, another
    # mesh); measured actual 3.6e-3 in u(H) against an estimate of 9.3e-3.
    (24.0, 2.5, "uniform", 32, "steady"),
])
def test_spatial_error_estimate_covers_the_actual_error(theta, H, init, N, reference):
    run = _runner(theta, H, init)
    result = run(N)
    est = dy.estimate_spatial_error(run, N, result)
    fields = ("u_surface", "T_base", "Delta_base")
    assert all(est.asymptotic[q] for q in fields)
    if reference == "fine":
        ref = dy.final_quantities(run(1024))
    else:
        prof = steady_profile(theta, H, P, N=4000)
        ref = {"u_surface": prof.u[-1], "T_base": prof.T[0], "Delta_base": prof.Delta[0],
               "u_exponent": 0.0}
    for q in dy.FINAL_QUANTITIES:
        actual = abs(est.values[str(N)][q] - ref[q]) / est.scales[q]
        assert actual <= est.rel_error_estimate[q], q
        if q in fields:     # and not far above it
            assert est.rel_error_estimate[q] <= 10 * actual, q


def test_extrapolated_error_rules():
    # Order 2 (ratio 4): error of f0 = d1/3, estimate SAFETY d1/3.
    est, ratio, asym = dy.extrapolated_error(1.0 + 1e-4, 1.0 + 4e-4, 1.0 + 16e-4, 1.0 + 1e-4)
    assert ratio == pytest.approx(4.0) and asym
    assert est == pytest.approx(dy.SAFETY * 3e-4 / 3 / (1 + 1e-4))
    # A ratio above 2^MAX_ORDER is capped (a coincidence would shrink the estimate).
    est, ratio, _ = dy.extrapolated_error(1.0, 1.0 + 1e-6, 1.0 + 1e-4, 1.0)
    assert ratio == pytest.approx(99.0) and est == pytest.approx(dy.SAFETY * 1e-6 / 3)
    # Not converging (d2 < d1): not asymptotic, a wide estimate from the larger difference.
    est, _, asym = dy.extrapolated_error(1.0, 1.1, 1.15, 1.0)
    assert not asym and est == pytest.approx(dy.SAFETY * 0.1 / (dy.MIN_RATIO - 1))


def test_evolve_reports_spatial_error_and_flags_a_coarse_mesh(tmp_path):
    out = tmp_path / "coarse"
    result = run(["evolve", "--H", "2.5", "--init", "uniform", "--N", "16",
                  "--space-rtol", "1e-3", "--out", str(out)])
    # The estimate at N = 16 (~1.5e-2 in u(H)) is above 1e-3: files written and marked,
    # one warning line, exit 1.
    assert result.exit_code == 1, result.output
    warnings = [line for line in result.output.splitlines() if line.startswith("Warning:")]
    assert len(warnings) == 1 and "increase --N" in warnings[0]
    side = json.loads((out / "evolve.json").read_text())
    assert side["status"] == "tolerance-not-met"
    est = side["results"]["rel_error_estimate"]
    assert set(est) == {"u_surface", "T_base", "Delta_base", "u_exponent"}
    assert est["u_surface"] > 1e-3
    assert side["results"]["spatial_error"]["values"].keys() == {"16", "8", "4"}
    # The figure says so in its title, and the scheme that ran is the sidecar's method.
    titles = json.dumps(side["figures"], ensure_ascii=False)
    assert "(spatial error above tolerance)" in titles
    assert side["method"].startswith("fast-ω method of lines on 16 graded intervals, scipy BDF")
    # Below N = 16 there is no N/4 mesh: said so in one line, nothing made up.
    result = run(["evolve", "--H", "2.5", "--init", "uniform", "--N", "8", "--out",
                  str(tmp_path / "tiny")])
    assert result.exit_code == 0, result.output
    assert "not estimated: needs N ≥ 16" in result.output
    side = json.loads((tmp_path / "tiny" / "evolve.json").read_text())
    assert side["results"]["spatial_error"]["status"] == "not-estimated"


def test_evolution_and_its_integration_have_short_reprs_naming_the_scheme():
    from stzgran.studies.evolve import run_evolve

    run = run_evolve(24.0, 2.5, P, t_end=10.0, init="uniform", N=16, n_out=3)
    text = repr(run)
    assert 3 <= len(text.splitlines()) <= 6 and len(text) < 800
    assert "scipy BDF (rtol 1e-07)" in text and run.scheme in text
    assert len(repr(run.result)) < 300 and run.result.scheme in repr(run.result)
