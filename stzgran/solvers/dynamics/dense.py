"""The dense baseline of the layer equations: ω = K_ℓ[ω0] exactly, no fast unknown."""

from __future__ import annotations

import numpy as np

from stzgran.solvers.dynamics.system import _CHI, _LAM, _NV, _PHI, LayerDynamics


class DenseLayerDynamics:
    """Baseline: the same equations with ω = K_ℓ[ω0] computed exactly, dense Jacobian.

    Unknowns (χ, Λ, φ) per node; ω is not an unknown. The Jacobian has the dense block
    ∂ω/∂(χ, φ) = K diag(∂ω0/∂(χ, φ)), so every LU is O(N³). Used in the tests (to
    measure the lag of the fast-ω formulation) and in the benchmark (as the cost
    baseline); not by the command.
    """

    def __init__(self, fast: LayerDynamics):
        self.fast = fast
        self.n = fast.n
        self._K = fast.kernel.dense_matrix()

    def from_fast(self, z):
        chi, Lambda, phi, _ = self.fast.unpack(z)
        out = np.empty(3 * self.n)
        out[0::3], out[1::3], out[2::3] = chi, Lambda, phi
        return out

    def to_fast(self, x):
        f = self.fast
        chi, Lambda, phi = x[0::3], x[1::3], x[2::3]
        omega = self._K @ f.creation_source(chi, phi)
        return f.pack(chi, Lambda, phi, omega)

    def fun(self, t, x):
        f = self.fast
        z = self.to_fast(x)
        dz = f.fun(t, z)
        out = np.empty_like(x)
        out[0::3], out[1::3], out[2::3] = dz[_CHI::_NV], dz[_LAM::_NV], dz[_PHI::_NV]
        return out

    def jac(self, t, x):
        f, n = self.fast, self.n
        chi, Lambda, phi = x[0::3], x[1::3], x[2::3]
        omega = self._K @ f.creation_source(chi, phi)
        rate = f.strain_rate(chi, phi)
        (d_chi_chi, d_chi_phi, d_omega_chi, d_lam_lam, d_omega_lam, d_phi_chi,
         d_phi_phi) = f._local_partials(chi, Lambda, phi, omega)
        Ec = f.params.E0 * f.c
        J = np.zeros((3 * n, 3 * n))
        idx = np.arange(n)
        ic, il, ip = 3 * idx, 3 * idx + 1, 3 * idx + 2
        J[ic, ic] = d_chi_chi
        J[ic, ip] = d_chi_phi
        J[il, il] = d_lam_lam
        J[ip, ic] = d_phi_chi
        J[ip, ip] = d_phi_phi
        sgn = np.sign(rate)
        dW_dchi = self._K * (f.zeta * sgn * Ec * phi)[None, :]
        dW_dphi = self._K * (f.zeta * sgn * Ec * chi)[None, :]
        J[np.ix_(ic, ic)] += d_omega_chi[:, None] * dW_dchi
        J[np.ix_(ic, ip)] += d_omega_chi[:, None] * dW_dphi
        J[np.ix_(il, ic)] += d_omega_lam[:, None] * dW_dchi
        J[np.ix_(il, ip)] += d_omega_lam[:, None] * dW_dphi
        return J
