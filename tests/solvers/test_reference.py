"""The independent reference solver (stzgran.solvers.reference), checked against closed forms,
an independent ladder and the solve_bvp peer (another discretisation of the ODE form)."""

import math

import numpy as np
import pytest

from stzgran.status import Status, InputError
from stzgran.parameters import STZParameters
from stzgran.model import hstop_exact, local_profile
from stzgran.solvers.peer import peer_profile
from stzgran.solvers.reference import reference_profile

PAPER = STZParameters()
EXTREME = STZParameters(gamma=50.0, mu=0.2, ell=0.1)
KEYS = ("u_surface", "T_base", "Delta_base")
#: A ladder on a different mesh family (finer surface grading, coarser base grading) and
#: higher order than the default: a check of the default's estimate that is not a
#: continuation of the same sequence of meshes.
OTHER_LADDER = ((14, 0.5, 1.3), (20, 0.5, 1.3))


def threshold_coefficient(theta, params):
    """The first-order perturbation coefficient, from benchmarks/reference_digits.py."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "reference_digits.py"
    spec = importlib.util.spec_from_file_location("reference_digits", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.threshold_coefficient(theta, params)


def H_at(theta, ratio, params=PAPER):
    return ratio * hstop_exact(theta, params)


@pytest.mark.parametrize("theta, ratio, params", [
    (24.0, 1 + 1e-5, PAPER), (24.0, 1.1, PAPER), (30.0, 20.0, PAPER),
    (18.0, 2.0, PAPER), (30.0, 1e3, EXTREME),
])
def test_twelve_digits_and_the_estimate_covers_an_independent_ladder(theta, ratio, params):
    res = reference_profile(theta, H_at(theta, ratio, params), params, digits=12)
    assert res.status == Status.CONVERGED
    assert max(res.error_estimate.values()) <= 1e-12
    other = reference_profile(theta, H_at(theta, ratio, params), params, digits=15,
                              ladder=OTHER_LADDER)
    for k in KEYS:
        actual = abs(getattr(res, k) / getattr(other, k) - 1.0)
        assert actual <= res.error_estimate[k] + other.error_estimate[k], k


def test_coarse_ladder_estimate_covers_its_error_and_says_when_digits_are_missed():
    """The estimate is the change between the last two rungs: the error of the coarser
    one (measured against the default ladder), which bounds the finer one's."""
    H = H_at(24.0, 1.5)
    coarse = reference_profile(24.0, H, PAPER, digits=12, ladder=((5, 0.35, 1.6),
                                                                   (7, 0.35, 1.6)))
    rung5 = reference_profile(24.0, H, PAPER, digits=12, ladder=((5, 0.35, 1.6),))
    fine = reference_profile(24.0, H, PAPER, digits=12)
    assert coarse.status == Status.TOLERANCE_NOT_MET
    assert rung5.status == Status.TOLERANCE_NOT_MET        # one rung: no estimate, never met
    for k in KEYS:
        actual = abs(getattr(coarse, k) / getattr(fine, k) - 1.0)
        error5 = abs(getattr(rung5, k) / getattr(fine, k) - 1.0)
        assert actual <= coarse.error_estimate[k]
        assert 0.5 * error5 <= coarse.error_estimate[k] <= 2.0 * error5


def test_the_solve_bvp_peer_agrees_within_its_tolerance():
    """solve_bvp on the ODE form (no kernel quadrature, another variable and mesh)."""
    H = H_at(24.0, 2.0)
    nys = reference_profile(24.0, H, PAPER)
    assert nys.ok and "rung" in nys.message
    peer = peer_profile(24.0, H, PAPER, 1e-9)
    assert peer["status"] == 0
    for k in KEYS:
        assert abs(peer[k] / getattr(nys, k) - 1.0) <= 1e-8, k


@pytest.mark.parametrize("theta, params", [(24.0, PAPER), (30.0, EXTREME)])
def test_amplitude_vanishes_at_the_exact_threshold_with_the_perturbative_slope(theta, params):
    """b/(A κ1 − 1), extrapolated to H_stop (quadratic through 1 + 1, 2, 3e-6), equals
    the first-order coefficient from quadrature of the exact mode."""
    hs = hstop_exact(theta, params)
    d, q = [], []
    for eps in (1e-6, 2e-6, 3e-6):
        res = reference_profile(theta, hs * (1 + eps), params)
        assert res.ok
        d.append(res.defect)
        q.append(res.b / res.defect)
    extrap = sum(q[i] * math.prod(d[j] / (d[j] - d[i]) for j in range(3) if j != i)
                 for i in range(3))
    assert extrap == pytest.approx(threshold_coefficient(theta, params), rel=1e-11)


def test_no_flowing_profile_at_or_below_the_threshold():
    hs = hstop_exact(24.0, PAPER)
    with pytest.raises(InputError):
        reference_profile(24.0, hs, PAPER)
    with pytest.raises(InputError):
        reference_profile(17.0, 100.0, PAPER)     # below the Coulomb angle


def test_thick_layer_approaches_the_local_closed_form_as_ell_over_H():
    """u(H)/u_local(H) − 1 = C(H) ℓ/H with C(H) = C∞ + C' √(ℓ/H) (measured: the surface
    layer's (ℓ/H)^{3/2}); C at 1e2 and 1e3 H_stop predict C at 1e4 H_stop."""
    x, C = [], []
    for ratio in (1e2, 1e3, 1e4):
        H = H_at(24.0, ratio)
        res = reference_profile(24.0, H, PAPER)
        u_loc = local_profile(24.0, H, [H], PAPER).u[0]
        x.append(math.sqrt(PAPER.ell / H))
        C.append((res.u_surface / u_loc - 1.0) * H / PAPER.ell)
    assert all(c < 0 for c in C)
    predicted = C[1] + (C[1] - C[0]) / (x[1] - x[0]) * (x[2] - x[1])
    assert C[2] == pytest.approx(predicted, rel=1e-3)
    assert C[2] == pytest.approx(C[1], rel=3e-2)


def test_bagnold_scaling_in_E0_and_alpha():
    H = H_at(30.0, 3.0)
    base = reference_profile(30.0, H, PAPER)
    E0, alpha = 2.0, 3.0
    scaled = reference_profile(30.0, H, PAPER.with_(E0=E0, alpha=alpha))
    assert scaled.u_surface == pytest.approx(base.u_surface * E0 ** 1.5 / alpha ** 0.5,
                                             rel=1e-12)
    assert scaled.T_base == pytest.approx(base.T_base * E0 / alpha, rel=1e-12)
    assert scaled.Delta_base == pytest.approx(base.Delta_base, rel=1e-13)


def test_profiles_at_any_height_agree_between_ladders_and_with_the_end_values():
    H = H_at(24.0, 5.0)
    res = reference_profile(24.0, H, PAPER)
    other = reference_profile(24.0, H, PAPER, ladder=OTHER_LADDER)
    y = np.concatenate([[0.0], np.geomspace(1e-6, H, 40)[:-1], H - np.geomspace(1e-9, 1.0, 5),
                        [H]])
    a, b = res.fields(y), other.fields(y)
    for name in ("Delta", "T", "strain_rate", "omega", "u"):
        scale = np.max(np.abs(b[name]))
        assert np.max(np.abs(a[name] - b[name])) <= 1e-12 * scale, name
    assert a["u"][0] == 0.0
    assert a["u"][-1] == pytest.approx(res.u_surface, rel=1e-13)
    assert a["T"][0] == pytest.approx(res.T_base, rel=1e-13)
    assert a["Delta"][0] == pytest.approx(res.Delta_base, rel=1e-13)
    # du/dy = 2 ε̇: a centred difference of the interpolated velocity.
    y0, h = 0.4 * H, 1e-3
    du = np.diff(res.fields([y0 - h, y0 + h])["u"])[0] / (2 * h)
    assert du == pytest.approx(2 * res.fields([y0])["strain_rate"][0], rel=1e-6)
    with pytest.raises(InputError):
        res.fields([H * 1.01])


def test_bad_digits_are_refused():
    with pytest.raises(InputError):
        reference_profile(24.0, 5.0, PAPER, digits=0)


@pytest.mark.slow
@pytest.mark.parametrize("params", [PAPER, STZParameters(gamma=5.0, mu=2.0, ell=1.5),
                                    STZParameters(gamma=2.0, mu=1.0, ell=0.3),
                                    STZParameters(gamma=20.0, mu=0.5, ell=5.0), EXTREME])
def test_every_case_of_the_grid_reaches_twelve_digits_within_its_estimate(params):
    """θ above Φ (plus Φ + 0.5° when Φ > 20°) × H/H_stop from 1 + 1e-6 to 1e4: 12 digits,
    and the estimate covers the difference from the other ladder."""
    from stzgran.model import coulomb_angle
    phi = coulomb_angle(params)
    thetas = [th for th in (18.0, 20.0, 24.0, 30.0, 45.0, 60.0) if th > phi + 0.05]
    if thetas[0] > 20.0:
        thetas = sorted({round(phi + 0.5, 2), *thetas})
    ratios = (1 + 1e-6, 1 + 1e-5, 1 + 1e-4, 1.001, 1.01, 1.1, 1.5, 2.0, 5.0, 20.0, 1e3, 1e4)
    for theta in thetas:
        for ratio in ratios:
            H = H_at(theta, ratio, params)
            res = reference_profile(theta, H, params)
            assert res.ok, (theta, ratio, res.error_estimate)
            other = reference_profile(theta, H, params, digits=15, ladder=OTHER_LADDER)
            for k in KEYS:
                diff = abs(getattr(res, k) / getattr(other, k) - 1.0)
                assert diff <= res.error_estimate[k] + other.error_estimate[k], (theta, ratio, k)


def test_the_reference_refuses_rates_beyond_double_precision():
    """Outside the model's domain (μ tan θ > MAX_MU_ZETA) the reference says so, in the
    model's words, instead of failing inside its Newton iteration."""
    from stzgran.status import InputError
    from stzgran.parameters import STZParameters

    with pytest.raises(InputError, match="μ tan θ = 472.8"):
        reference_profile(24.0, 10.0, STZParameters(mu=1062.0))
