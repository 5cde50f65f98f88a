"""The finite-difference steady solver against closed forms, its own equations and the exact
threshold."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from stzgran.status import Status, Verdict, InputError
from stzgran.solvers.mesh import (BASE_FRACTION, KernelOperator, composite_mesh, make_mesh,
                                  trapezoid_weights)
from stzgran.solvers import steady
from stzgran.solvers.steady import (
    BAND, DifferenceSystem, local_model_deviation_estimate, positive_cubic_root,
    steady_amplitude, steady_profile)
from stzgran.parameters import STZParameters
from stzgran.model import bagnold_coefficient, coulomb_angle, hstop_exact, local_profile, stress_ratio
from tests.model.test_stz import steady_residuals

P = STZParameters()
THETA = 24.0
HSTOP = hstop_exact(THETA, P)


def slope(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


# ------------------------------------------------------------------------------ mesh


@pytest.mark.parametrize("H", [0.05, 2.0, 40.0, 4000.0])
def test_composite_mesh_is_graded_at_both_ends(H):
    N = 400
    mesh = composite_mesh(H, N, P.ell)
    assert mesh.y[0] == 0.0 and mesh.y[-1] == H and np.all(mesh.h > 0)
    # Surface: y ≈ H(1 − t²) with t ≈ s/(1 − β) there, so h_N ≈ H/((1 − β)N)².
    assert mesh.h[-1] == pytest.approx(H / ((1 - BASE_FRACTION) * N) ** 2, rel=0.05)
    if H > 100 * P.ell:
        # Base: spacing λ/(βN), λ = 2ℓ, independent of H.
        assert mesh.h[0] == pytest.approx(2.0 * P.ell / (BASE_FRACTION * N), rel=0.05)


def test_kernel_second_order_on_composite_mesh():
    # K_ℓ[1](y) = 1 − (exp(−y/ℓ) + exp(−(H − y)/ℓ))/2 exactly.
    H = 40.0
    Ns = np.array([100, 200, 400, 800])
    errs = []
    for N in Ns:
        mesh = composite_mesh(H, N, P.ell)
        exact = 1 - 0.5 * (np.exp(-mesh.y / P.ell) + np.exp(-(H - mesh.y) / P.ell))
        errs.append(np.max(np.abs(KernelOperator(mesh, P.ell).apply(np.ones(N + 1)) - exact)))
    assert slope(Ns, errs) == pytest.approx(-2.0, abs=0.1)


# ------------------------------------------------------------------- building blocks


def test_positive_cubic_root_is_the_unique_positive_root():
    rng = np.random.default_rng(3)
    quad = np.concatenate([rng.uniform(-5, 5, 200), [0.0, np.inf]])
    cubic = rng.uniform(0.01, 10, quad.size)
    rhs = rng.uniform(0.01, 10, quad.size)
    w = positive_cubic_root(quad, cubic, rhs)
    for q, c, r, root in zip(quad[:-1], cubic[:-1], rhs[:-1], w[:-1]):
        roots = np.roots([c, q, 0.0, -r])
        positive = roots[(abs(roots.imag) < 1e-9) & (roots.real > 0)].real
        assert positive.size == 1
        assert root == pytest.approx(positive[0], rel=1e-12)
    assert w[-1] == 0.0  # σ = 0 node


def test_banded_jacobian_matches_finite_differences():
    mesh = composite_mesh(5.0, 8, P.ell)
    system = DifferenceSystem(THETA, mesh, P)
    rng = np.random.default_rng(1)
    w = np.sqrt(1.0 - mesh.y / mesh.H) * (1 + 0.05 * rng.random(mesh.y.size))
    x = system.pack(w, 1.0 + rng.random(mesh.y.size), 0.3)
    x = x * (1 + 0.05 * rng.random(x.size))
    lo, up = BAND
    ab = system.jacobian(x)
    n = x.size
    J = np.zeros((n, n))
    for j in range(n):
        for i in range(max(0, j - up), min(n, j + lo + 1)):
            J[i, j] = ab[lo + up + i - j, j]
    J_fd = np.zeros_like(J)
    for j in range(n):
        step = 1e-7 * max(1.0, abs(x[j]))
        e = np.zeros(n)
        e[j] = step
        J_fd[:, j] = (system.residual(x + e) - system.residual(x - e)) / (2 * step)
    # Central differences: error ~ step² × third derivatives.
    assert np.max(np.abs(J - J_fd)) < 1e-7
    # Nothing outside the band.
    assert np.allclose(np.triu(J_fd, up + 1), 0, atol=1e-12)
    assert np.allclose(np.tril(J_fd, -lo - 1), 0, atol=1e-12)


# ---------------------------------------------------------------- self-consistency


@pytest.mark.parametrize("H", [1.001 * HSTOP, 2.0, 5.0, 40.0, 400.0])
def test_profiles_satisfy_the_three_steady_equations(H):
    prof = steady_profile(THETA, H, P, 400)
    assert prof.status == Status.CONVERGED and prof.method == "nonlocal"
    sigma = (H - prof.y) * math.sin(math.radians(THETA))
    r_rate, r_bias, r_temp = steady_residuals(prof.Delta, prof.T, prof.strain_rate,
                                              prof.omega, sigma, stress_ratio(THETA), P)
    scale = prof.strain_rate.max()
    # Newton stops at scaled residual 1e-10; measured ≤ 2e-11 relative after conversion.
    assert np.max(np.abs(r_rate)) < 1e-9 * scale
    assert np.max(np.abs(r_bias)) < 1e-12 * scale  # Δ is defined as ε̇/(γω)
    assert np.max(np.abs(r_temp)) < 1e-12 * scale * sigma.max()
    # And ω is the kernel of the creation rate ζ ε̇ on the same nodes.
    op = KernelOperator(make_mesh("composite", H, 400, ell=P.ell), P.ell)
    omega = stress_ratio(THETA) * op.apply(prof.strain_rate)
    assert np.max(np.abs(omega - prof.omega)) < 1e-9 * prof.omega.max()
    # u(0) = 0 and du/dy = 2 ε̇ (trapezoid).
    assert prof.u[0] == 0.0
    # (differences of a cumulative sum: rounding ~ eps × u(H))
    np.testing.assert_allclose(np.diff(prof.u), np.diff(prof.y)
                               * (prof.strain_rate[1:] + prof.strain_rate[:-1]),
                               rtol=1e-12, atol=1e-14 * prof.u[-1])


@pytest.mark.parametrize("H", [5.0, 10.0, 20.0, 40.0])
def test_delta_rises_near_base_and_vanishes_at_surface(H):
    prof = steady_profile(THETA, H, P, 1000)
    zeta = stress_ratio(THETA)
    delta_local = 1.0 / (P.gamma * zeta)
    D = prof.Delta
    assert D[-1] == 0.0  # ε̇ = 0 at the free surface while ω > 0
    assert D[0] > 1.3 * delta_local  # measured Δ(0)/Δ_local = 1.36 (H = 40) … 1.47 (H = 5)
    assert np.argmax(D) == 0  # the maximum is at the base
    assert D[0] < np.tanh(P.mu * zeta)  # and the flow is stable there
    # Δ decreases away from the base over the boundary layer (a few ℓ) …
    near = prof.y < min(2 * P.ell, H / 2)
    assert np.all(np.diff(D[near]) < 0)
    # … and the paper's small bump before the top, a local maximum above mid-height
    # (measured at H ≥ 10; at H = 5 the base layer still covers the whole depth).
    if H >= 10:
        top = (prof.y > H / 2) & (prof.y < H)
        i = np.argmax(D[top])
        assert D[top][i] > D[top][0] and D[top][i] > D[top][-1]


# ------------------------------------------------------------------ local limit


def l1_deviation(prof):
    """max over Δ, T, u of ∫|X − X_local| dy / ∫|X_local| dy."""
    loc = local_profile(THETA, prof.H, prof.y, P)
    w = trapezoid_weights(prof.y)
    return max(float(w @ np.abs(getattr(prof, k) - getattr(loc, k)))
               / float(w @ np.abs(getattr(loc, k))) for k in ("Delta", "T", "u"))


def test_thick_layers_approach_the_local_closed_form_as_ell_over_H():
    Hs = np.array([100, 200, 400, 800]) * P.ell
    dev = np.array([l1_deviation(steady_profile(THETA, H, P, 2000)) for H in Hs])
    assert slope(Hs, dev) == pytest.approx(-1.0, abs=0.02)


def test_local_model_estimate_is_never_below_the_pointwise_deviation():
    below = coulomb_angle(P) - 1.0
    assert local_model_deviation_estimate(below, 10.0, P) == math.inf
    # At the calibration height and above, the estimate bounds the pointwise deviation
    # of every field and of the base values (the base layer keeps T(0) far off).
    for H in (2000.0, 8000.0):
        nonlocal_ = steady_profile(THETA, H, P, 2000)
        loc = local_profile(THETA, H, nonlocal_.y, P)
        fields = max(float(np.max(np.abs(getattr(nonlocal_, k) - getattr(loc, k))))
                     / float(np.max(np.abs(getattr(nonlocal_, k)))) for k in ("Delta", "T", "u"))
        worst = max(fields, abs(loc.T[0] / nonlocal_.T[0] - 1),
                    abs(loc.u[-1] / nonlocal_.u[-1] - 1))
        assert worst <= local_model_deviation_estimate(THETA, H, P)


# ----------------------------------------------------------------- convergence


def _observables(kind, N, H):
    prof = steady_profile(THETA, H, P, N, mesh_kind=kind)
    return np.array([prof.u[-1], prof.T[0], prof.Delta[0]])


@pytest.mark.parametrize("kind,order,width", [("composite", 2.0, 0.1), ("graded", 2.0, 0.1),
                                              ("uniform", 1.43, 0.1)])
def test_convergence_order_of_surface_velocity_and_base_values(kind, order, width):
    H = 5.0
    ref = _observables("composite", 25600, H)
    Ns = np.array([200, 400, 800, 1600])
    errs = np.array([np.abs(_observables(kind, N, H) / ref - 1) for N in Ns])
    # Measured slopes: composite and graded 2.01–2.02; uniform 1.42–1.43 for all three
    # (ε̇ ∝ √(H − y) at the surface costs the trapezoid rule h^{3/2} there).
    for k in range(3):
        assert slope(Ns, errs[:, k]) == pytest.approx(-order, abs=width)


# ------------------------------------------------------------------ threshold


@pytest.mark.parametrize("kind,order", [("composite", 2.0), ("uniform", 1.0)])
def test_root_of_b_converges_to_exact_hstop(kind, order):
    Ns = np.array([100, 200, 400, 800])
    errs = []
    for N in Ns:
        root = brentq(lambda H: steady_amplitude(THETA, H, P, N, mesh_kind=kind).b,
                      0.98 * HSTOP, 1.02 * HSTOP, xtol=1e-13)
        errs.append(abs(root / HSTOP - 1))
    # Measured composite: 1.27e-4, 3.17e-5, 7.95e-6, 1.99e-6 (slope −2.00);
    # uniform: 5.0e-3 … 6.3e-4 (slope −1.00, the last interval h_N = H/N).
    assert slope(Ns, errs) == pytest.approx(-order, abs=0.05)
    if kind == "composite":
        assert errs[-1] < 3e-6


def test_b_has_a_simple_root_and_first_order_perturbation_matches():
    eps = np.array([-1e-3, -1e-4, 1e-4, 1e-3, 2e-3])
    results = [steady_amplitude(THETA, HSTOP * (1 + e), P, 1600) for e in eps]
    assert all(r.ok for r in results)
    b = np.array([r.b for r in results])
    assert np.all(np.sign(b) == np.sign(eps))
    # Simple root: b/ε is finite, non-zero and nearly constant (measured 0.1610 … 0.1626).
    ratio = b / eps
    assert np.ptp(ratio) < 0.02 * np.mean(ratio)


@pytest.mark.parametrize("E0, alpha", [(2.5, 0.3), (0.2, 5.0)])
def test_E0_and_alpha_scale_the_flow_but_do_not_move_the_threshold(E0, alpha):
    # The Newton solver reads E0 and α through ε̇^{2/3} = E0 (σ/α)^{1/3} (s − c ε̇/(γω)):
    # ε̇ and u scale as E0^{3/2}/√α, T as E0/α, Δ not at all (measured ≤ 3e-13), and the
    # amplitude b = a^{2/3} as E0 α^{-1/3}, so its sign change, H_stop, stays put.
    q = P.with_(E0=E0, alpha=alpha)
    base, other = steady_profile(THETA, 5.0, P, 400), steady_profile(THETA, 5.0, q, 400)
    velocity_scale = E0 ** 1.5 / math.sqrt(alpha)
    np.testing.assert_allclose(other.u / velocity_scale, base.u, rtol=0, atol=1e-11 * base.u[-1])
    np.testing.assert_allclose(other.T * alpha / E0, base.T, rtol=0, atol=1e-11 * base.T.max())
    np.testing.assert_allclose(other.Delta, base.Delta, rtol=1e-11)
    for eps in (-1e-3, 1e-3):
        b_base = steady_amplitude(THETA, HSTOP * (1 + eps), P, 800).b
        b_other = steady_amplitude(THETA, HSTOP * (1 + eps), q, 800).b
        assert np.sign(b_other) == np.sign(b_base) == np.sign(eps)
        assert b_other / (E0 * alpha ** (-1 / 3)) == pytest.approx(b_base, rel=1e-9)


def test_near_hstop_flows_without_false_verdicts():
    above = steady_profile(THETA, 1.001 * HSTOP, P, 1000)
    assert above.status == Status.CONVERGED and above.b > 0
    assert 0 < above.u[-1] < 1e-4 * steady_profile(THETA, 5.0, P, 1000).u[-1]
    below = steady_profile(THETA, 0.999 * HSTOP, P, 1000)
    assert below.status == Verdict.JAMMED
    assert np.all(below.strain_rate == 0) and np.all(below.T == 0)
    assert np.all(np.isnan(below.Delta))
    # The amplitude problem itself converges below H_stop, to b < 0 (not to "small").
    amp = steady_amplitude(THETA, 0.999 * HSTOP, P, 1000)
    assert amp.ok and amp.b < 0


def test_mesh_too_coarse_for_the_threshold_is_reported_not_guessed():
    # At N = 100 the discrete threshold is 1.3e-4 above H_stop (measured), so a layer
    # 1e-5 above H_stop has b < 0 there: neither a false flow nor a false jam.
    prof = steady_profile(THETA, HSTOP * (1 + 1e-5), P, 100)
    assert prof.status == Status.UNRESOLVED_THRESHOLD and "increase N" in prof.message
    assert not prof.ok


def test_coulomb_angle_and_below_jam_at_every_height():
    phi = coulomb_angle(P)
    for H in (0.1, 10.0, 1e4):
        prof = steady_profile(phi - 0.01, H, P, 50)
        assert prof.status == Verdict.JAMMED and math.isinf(prof.hstop)


def test_near_coulomb_angle_converges_by_continuation():
    theta = 17.85  # 0.055° above Φ: the direct starts fail at H ≳ 5 H_stop (measured)
    hs = hstop_exact(theta, P)
    prof = steady_profile(theta, 5 * hs, P, 200)
    assert prof.status == Status.CONVERGED and "continuation" in prof.message
    sigma = (prof.H - prof.y) * math.sin(math.radians(theta))
    r_rate, _, _ = steady_residuals(prof.Delta, prof.T, prof.strain_rate, prof.omega, sigma,
                                    stress_ratio(theta), P)
    assert np.max(np.abs(r_rate)) < 1e-9 * prof.strain_rate.max()


@pytest.mark.parametrize("theta", [18.0, 30.0, 60.0, 85.0])
def test_other_angles_converge_across_heights(theta):
    hs = hstop_exact(theta, P)
    for f in (0.9, 1.01, 2.0, 100.0):
        amp = steady_amplitude(theta, f * hs, P, 300)
        assert amp.ok and (amp.b > 0) == (f > 1)


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize("kwargs,match", [
    (dict(theta_deg=95.0, H=5.0), "outside"),
    (dict(theta_deg=24.0, H=-1.0), "positive"),
    (dict(theta_deg=24.0, H=5.0, N=2), "grid size"),
    (dict(theta_deg=89.95, H=5.0), "too large"),
])
def test_bad_input_raises_input_error(kwargs, match):
    with pytest.raises(InputError, match=match):
        steady_profile(params=P, **kwargs)


def test_local_model_matches_closed_form_and_still_jams_below_hstop():
    prof = steady_profile(THETA, 20.0, P, 100, model="local")
    loc = local_profile(THETA, 20.0, prof.y, P)
    np.testing.assert_array_equal(prof.T, loc.T)
    assert prof.method == "local" and prof.iterations == 0
    assert steady_profile(THETA, 0.5 * HSTOP, P, 100, model="local").status == Verdict.JAMMED
    assert float(bagnold_coefficient(stress_ratio(THETA), P)) > 0


def test_a_controlled_solve_runs_blas_on_one_thread_and_restores_the_pool(monkeypatch):
    from threadpoolctl import threadpool_info

    def pools():
        return {p["filepath"]: p["num_threads"] for p in threadpool_info()
                if p["user_api"] == "blas"}

    seen, real = [], steady.gain_defect

    def spy(*args):
        seen.append(pools())
        return real(*args)

    before = pools()
    monkeypatch.setattr(steady, "gain_defect", spy)
    prof = steady.controlled_profile(24.0, 5.0, STZParameters(), 1e-6)
    assert prof.ok and seen and set(seen[0].values()) == {steady.BLAS_THREADS}
    assert pools() == before
