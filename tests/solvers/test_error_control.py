"""The error-controlled profile solver: its estimate covers the actual error, it says when it
misses rtol, and the threshold-matched scheme has the exact H_stop as discrete threshold.

The reference is :func:`stzgran.solvers.reference.reference_profile` (spectral-element Nyström in
y = H(1 − t²), 12 digits), which shares no discretisation with the FE solver.
"""

import math

import numpy as np
import pytest

from stzgran.status import Status
from stzgran.solvers import steady
from stzgran.solvers.mesh import make_mesh
from stzgran.solvers.steady import (
    controlled_profile, DifferenceSystem, discrete_threshold_eigenvalue,
    local_model_deviation_estimate)
from stzgran.parameters import STZParameters
from stzgran.model import gain_defect, hstop_exact, kernel_principal_eigenvalue
from stzgran.solvers.reference import reference_profile

P = STZParameters()
EXTREME = STZParameters(gamma=50.0, mu=0.2, ell=0.1)


def reference(theta, H, params):
    r = reference_profile(theta, H, params)
    assert r.ok
    return np.array([r.u_surface, r.T_base, r.Delta_base])


@pytest.mark.parametrize("theta,ratio,params,rtol", [
    (24.0, 1 + 1e-5, P, 1e-6), (24.0, 1.01, P, 1e-6), (24.0, 5.0, P, 1e-8),
    (30.0, 20.0, P, 1e-6), (45.0, 2.0, EXTREME, 1e-6), (60.0, 100.0, P, 1e-8),
    (18.0, 20.0, P, 1e-6),
    # The thick layer near Φ whose wide base layer a 2ℓ refinement would miss.
    (18.0, 1e3, P, 1e-6),
])
def test_estimate_covers_the_actual_error(theta, ratio, params, rtol):
    H = ratio * hstop_exact(theta, params)
    ctl = controlled_profile(theta, H, params, rtol)
    p = ctl.profile
    actual = np.abs(np.array([p.u[-1], p.T[0], p.Delta[0]]) / reference(theta, H, params) - 1)
    est = np.array([ctl.estimate[k] for k in ("u_surface", "T_base", "Delta_base")])
    assert p.status == Status.CONVERGED and ctl.ok
    assert np.all(actual <= est), (actual, est)
    # Not wildly pessimistic either, except for the gain defect's rounding floor, which
    # every estimate carries and no level can see. Finite differences: measured
    # estimate/actual 10 … 300. The spectral estimate is the previous level's error, so
    # its pessimism is one level's convergence factor (measured up to ~4e3 at 30°,
    # 20 H_stop).
    floor = 1e-13 + 1.5e-14 / gain_defect(theta, H, params)
    pessimism = 3e4 if ctl.scheme == "spectral" else 3e3
    assert np.all(est <= pessimism * np.maximum(actual, floor)), (actual, est)
    assert np.all(est <= rtol)


def test_threshold_matched_scheme_has_the_exact_threshold():
    hs = hstop_exact(24.0, P)
    for N in (50, 400):
        system = DifferenceSystem(24.0, make_mesh("composite", hs, N, ell=P.ell), P,
                                   match_threshold=True)
        kappa_h = discrete_threshold_eigenvalue(system.op, system.free)
        assert system.gain * kappa_h == pytest.approx(1.0, abs=1e-13)
        # The plain scheme is O(h²) off: the matching does something.
        assert abs(kappa_h / kernel_principal_eigenvalue(hs, P.ell) - 1) > 1e-7


def test_near_threshold_misses_rtol_honestly_under_a_small_cap():
    hs = hstop_exact(24.0, P)
    ctl = controlled_profile(24.0, (1 + 1e-7) * hs, P, 3e-7, max_N=256, N_start=32)
    assert ctl.profile.status == Status.TOLERANCE_NOT_MET and not ctl.ok
    assert ctl.solved and max(ctl.solved) <= 256          # the cap holds, whichever ran
    assert max(ctl.estimate.values()) > 3e-7
    assert "> rtol" in ctl.profile.message
    # Missed, but still honest: the estimate covers the actual error.
    p = ctl.profile
    actual = np.abs(np.array([p.u[-1], p.T[0], p.Delta[0]])
                    / reference(24.0, (1 + 1e-7) * hs, P) - 1)
    assert np.all(actual <= [ctl.estimate[k] for k in ("u_surface", "T_base", "Delta_base")])


def test_auto_never_certifies_the_closed_form_when_base_values_miss_rtol():
    # At H = 1e4 (24°) the local T(0) is 852 against the nonlocal 503: the base layer.
    est = local_model_deviation_estimate(24.0, 1e4, P)
    nonlocal_ = steady.steady_profile(24.0, 1e4, P, 1000)
    local = steady.steady_profile(24.0, 1e4, P, 1000, model="local")
    base = max(abs(local.T[0] / nonlocal_.T[0] - 1), abs(local.Delta[0] / nonlocal_.Delta[0] - 1))
    assert base > 0.2 and est >= base
    assert local_model_deviation_estimate(24.0, 10.0, P) == math.inf
