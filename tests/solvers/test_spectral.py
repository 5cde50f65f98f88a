"""The spectral steady solver against the independent Nyström reference.

Claims guarded:

* near Φ (Φ + 0.01° at 2 H_stop, Φ + 0.02° at 5 H_stop) it meets 1e-8 with the spectral
  method alone (the surface's inner layer placed from the first solved level);
* the collocation converges geometrically: at 2 H_stop the worst error of u(H), T(0),
  Δ(0) falls by at least 10 per level from degree 16 to 48 and reaches 1e-11;
* its estimate covers the actual error, scalars and profiles, near the threshold, in
  the bulk and for a thick multi-element layer, and meets rtol = 1e-8 there;
* the collocation's own rounding near H_stop is in the estimate (the case of 60°,
  1 + 1e-5 H_stop whose last two levels agreed to 1e-11 while both were 2e-9 off);
* it agrees with the finite-difference extrapolation, a different discretisation, within
  the two estimates;
* ``method`` selects the discretisation, and the cost cap holds;
* the sparse Newton step (splu) solves J dx = −F of the residual.
"""

import numpy as np
import pytest

from stzgran.status import InputError, Status
from stzgran.model import coulomb_angle, steady_temperature, hstop_exact, shear_stress
from stzgran.parameters import STZParameters
from stzgran.solvers.mesh import element_layout
from stzgran.solvers.reference import reference_profile
from stzgran.solvers.steady import (
    FIELDS, CollocationSystem, controlled_profile, decay_length, spectral_guess)

P = STZParameters()
EXTREME = STZParameters(gamma=50.0, mu=0.2, ell=0.1)
SCALARS = ("u_surface", "T_base", "Delta_base")


def _reference_scalars(ref):
    return np.array([ref.u_surface, ref.T_base, ref.Delta_base])


def _profile_error(prof, ref):
    # At the depths the solver used (the spectral points reach H − y ~ 1e-18, which y
    # itself no longer resolves), else H − y.
    depth = prof.extra.get("depth", prof.H - prof.y)
    exact = ref.fields(prof.y, depth)
    return max(float(np.max(np.abs(getattr(prof, k) - exact[k])))
               / float(np.max(np.abs(exact[k]))) for k in FIELDS)


def test_collocation_converges_geometrically_against_the_reference():
    H = 2.0 * hstop_exact(24.0, P)
    ref = _reference_scalars(reference_profile(24.0, H, P))
    decay = decay_length(24.0, P)
    start, errors = spectral_guess(24.0, H, P)[0], []
    for n in (16, 24, 32, 48):
        level = CollocationSystem(24.0, H, P, element_layout(H, decay, n)).solve(start)
        assert level.ok, level.status
        # φ has unit mean, so u(H) = 2 H b^{3/2}; the base values from the base point.
        a = level.b ** 1.5
        rate0 = a * level.w[0] ** 3
        T0 = steady_temperature(shear_stress(0.0, H, 24.0), rate0, P)
        scalars = np.array([2.0 * H * a, T0, level.w[0] ** 3 / (P.gamma * level.psi[0])])
        errors.append(float(np.max(np.abs(scalars / ref - 1))))
        start = level
    assert all(b < a / 10 for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-11, errors


@pytest.mark.parametrize("theta,ratio,params", [
    (24.0, 1 + 1e-4, P), (24.0, 1.01, P), (45.0, 5.0, P), (24.0, 23.0, P),
    (24.0, 1e3, P), (30.0, 2.0, EXTREME),
    # Near Φ the start has no surface inner layer: the solved first level places it.
    (coulomb_angle(P) + 0.01, 2.0, P), (coulomb_angle(P) + 0.02, 5.0, P),
])
def test_estimate_covers_scalars_and_profiles_and_meets_1e_8(theta, ratio, params):
    H = ratio * hstop_exact(theta, params)
    ctl = controlled_profile(theta, H, params, 1e-8, method="spectral")
    # 13 digits: the 12-digit reference's fields are ~7e-10 off near a thick layer's
    # surface (its ladder is set by the scalars; benchmarks/error_control.py).
    ref = reference_profile(theta, H, params, digits=13)
    p = ctl.profile
    assert ctl.scheme == "spectral" and p.status == Status.CONVERGED and ctl.ok
    actual = np.abs(np.array([p.u[-1], p.T[0], p.Delta[0]]) / _reference_scalars(ref) - 1)
    est = np.array([ctl.estimate[k] for k in SCALARS])
    assert np.all(actual <= est), (actual, est)
    assert _profile_error(p, ref) <= ctl.estimate["profiles"] <= 1e-8
    assert np.all(est <= 1e-8)


def test_collocation_rounding_near_threshold_is_in_the_estimate():
    H = (1 + 1e-5) * hstop_exact(60.0, P)
    # rtol 1e-12 drives the degree to its cap, where the rounding is largest.
    ctl = controlled_profile(60.0, H, P, 1e-12, method="spectral")
    ref = reference_profile(60.0, H, P)
    p = ctl.profile
    actual = np.abs(np.array([p.u[-1], p.T[0], p.Delta[0]]) / _reference_scalars(ref) - 1)
    est = np.array([ctl.estimate[k] for k in SCALARS])
    assert np.all(actual <= est), (actual, est)


def test_spectral_and_finite_differences_agree_within_their_estimates():
    spec = controlled_profile(24.0, 10.0, P, 1e-7, method="spectral")
    diff = controlled_profile(24.0, 10.0, P, 1e-7, method="differences")
    assert spec.scheme == "spectral" and diff.scheme != "spectral"
    for name, a, b in zip(SCALARS, (spec.profile.u[-1], spec.profile.T[0],
                                    spec.profile.Delta[0]),
                          (diff.profile.u[-1], diff.profile.T[0], diff.profile.Delta[0])):
        assert abs(a / b - 1) <= spec.estimate[name] + diff.estimate[name], name


def test_method_is_checked_and_the_cost_cap_holds():
    H = 5.0
    with pytest.raises(InputError, match="unknown method"):
        controlled_profile(24.0, H, P, 1e-6, method="magic")
    # A cap of 16 points leaves the spectral sequence one level (no estimate): "spectral"
    # alone then reports tolerance-not-met, never a converged profile.
    capped = controlled_profile(24.0, H, P, 1e-6, method="spectral", max_N=16)
    assert not capped.ok and capped.profile.status != Status.CONVERGED
    assert all(n <= 16 for n in capped.solved)


@pytest.mark.parametrize("theta,H,n", [(24.0, 40.0, 12), (24.0, 3.0, 24),
                                       (60.0, (1 + 1e-5) * hstop_exact(60.0, P), 16)])
def test_newton_step_solves_the_linearised_residual(theta, H, n):
    start, b, psi_surface = spectral_guess(theta, H, P)
    system = CollocationSystem(theta, H, P, element_layout(H, decay_length(theta, P), n))
    level = CollocationSystem(theta, H, P, system.elements).solve(start, max_iter=1)
    x = np.concatenate((level.psi, level.chi, level.w, [level.b]))
    F = system.residual(x)
    dx = system.newton_step(x, F)
    t = 1e-4 / max(1.0, float(np.max(np.abs(dx))))
    # Central difference of F along dx: J dx to O(t²), which must be −F.
    J_dx = (system.residual(x + t * dx) - system.residual(x - t * dx)) / (2 * t)
    assert np.max(np.abs(J_dx + F)) <= 1e-6 * max(1.0, float(np.max(np.abs(F))))
