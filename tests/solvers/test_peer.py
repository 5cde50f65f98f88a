"""The scipy solve_bvp peer (stzgran.solvers.peer) fails quietly where it fails.

Claims guarded: on a layer it cannot solve (ℓ = 2⁻⁷ at 24°, H = 10 ≈ 730 H_stop, where
its trial iterates overflow the rate's cubic, from 41 initial nodes) it returns solve_bvp's failure status and
message and emits no numpy warning (the slow CLI fuzz found ``bench --ell 0.0078125``
printing "overflow encountered in divide"); where it converges it agrees with the
independent reference within its tolerance.
"""

import warnings

import numpy as np

from stzgran.parameters import STZParameters
from stzgran.solvers.peer import peer_profile
from stzgran.solvers.reference import reference_profile


def test_a_failing_peer_reports_its_status_without_warnings():
    params = STZParameters(ell=2.0 ** -7)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # From 41 initial nodes (101, the default, converges here).
        result = peer_profile(24.0, 10.0, params, 1e-4, nodes=41)
    assert result["status"] != 0 and result["message"]


def test_a_converged_peer_agrees_with_the_reference():
    params = STZParameters()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = peer_profile(24.0, 10.0, params, 1e-8)
    assert result["status"] == 0
    ref = reference_profile(24.0, 10.0, params)
    got = np.array([result["u_surface"], result["T_base"], result["Delta_base"]])
    exact = np.array([ref.u_surface, ref.T_base, ref.Delta_base])
    # Measured in benchmarks/profile_peer.py: 5.4e-9 at tol 1e-6, better at 1e-8.
    assert np.max(np.abs(got / exact - 1)) < 1e-8
