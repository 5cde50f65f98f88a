"""The banded Newton system of the amplitude-scaled steady problem, and its iteration.

The unknowns (Q, b, ψ, w) per node and the equations E1–E4 are those of the package
docstring (:mod:`stzgran.solvers.steady`). :class:`_AmplitudeSystem` evaluates the scaled
residual and its banded Jacobian; :func:`_newton` is damped Newton on it, one O(N) banded
LU solve (LAPACK gbsv) per step; :func:`_system_for` builds the system on a mesh.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgbsv as _gbsv

from stzgran.discretisation.kernel import KernelOperator
from stzgran.discretisation.mesh import Mesh
from stzgran.model.stz import (
    check_rates, kernel_principal_eigenvalue, shear_stress, stress_ratio,
)
from stzgran.model.steady import rate_coefficient
from stzgran.parameters import STZParameters
from stzgran.solvers.line_search import backtrack
from stzgran.solvers.steady.threshold import discrete_threshold_eigenvalue
from stzgran.status import Status

#: Newton stops when every scaled residual (dimensionless, O(1) quantities) is below this.
NEWTON_TOL = 1e-10
#: Newton iteration cap (quadratic convergence needs ≲ 10 from the default start).
MAX_NEWTON_ITER = 60
#: Fraction of the distance to the boundary w = 0 or ψ = 0 that one step may cover
#: (keeps w and ψ positive; a negative w could satisfy E1 on a spurious branch).
_TO_BOUNDARY = 0.9
#: Lower and upper bandwidths of the interleaved Jacobian (see _AmplitudeSystem).
_BAND = (3, 6)


class _AmplitudeSystem:
    """Residual and banded Jacobian of the discrete equations, unknowns (Q, b, ψ, w) per node.

    Unknowns are interleaved, x[4i:4i+4] = (Q_i, b_i, ψ_i, w_i), and so are the equations;
    row 4i+k holds, for node i,

    ====  ==============================================  ==========================
    k     generic node i                                  ends
    ====  ==============================================  ==========================
    0     E3: (b_i − b_{i−1}) / b_ref                     i = 0: Q_0 / H
    1     E2: ((Aψ)_i − ζ (M w³)_i) / (A_ii ζ)
    2     E1: ((b/g) w² + c w³/(γψ)) / s − 1              g = 0 (surface): w_N
    3     E4: (Q_{i+1} − Q_i − h_i (φ_i + φ_{i+1})/2) / H   i = N: (Q_N − H) / H
    ====  ==============================================  ==========================

    Q is the running trapezoid integral of φ = w³, so the last row normalises the shape
    to a unit mean, ∫φ dy = H: b^{3/2} is then the depth-averaged strain rate,
    u(H)/(2H). (Normalising at one node would do for the algebra, but near the Coulomb
    angle ε̇(0) is far below the bulk rate and a base normalisation gives a poor start.)
    Every row couples nodes i − 1, i, i + 1 only. Of all orderings of the four unknowns
    and four equations per node, this one has the smallest banded-LU cost: 3 sub- and 6
    super-diagonals (work ∝ kl (kl + ku) = 27 per row).

    Parameters
    ----------
    g : ndarray, shape (n,)
        Rate coefficient E0 (σ/α)^{1/3} at the nodes (0 where σ = 0).
    s, c, gamma, zeta : float
        sinh(μζ), cosh(μζ) (or its threshold-matched multiple), γ and ζ.
    op : KernelOperator
        The P1 kernel on the same nodes.
    """

    def __init__(self, g, s, c, gamma, zeta, op: KernelOperator):
        self.g = np.asarray(g, dtype=float)
        self.n = self.g.size
        self.s, self.c, self.gamma, self.zeta = float(s), float(c), float(gamma), float(zeta)
        #: Bagnold coefficient K = s − c/(γζ) of these equations (> 0 iff θ > Φ; with a
        #: threshold-matched c, the matched one). It is the model's K
        #: (stzgran.model.stz.bagnold_coefficient) in the direct form: that form's
        #: overflow (cosh(μζ) = inf beyond μζ ≈ 710) cannot happen once check_rates has
        #: capped μζ at MAX_MU_ZETA, and its last bits set Newton's local start, on which
        #: the converged iterate's last bits depend (the time integrator of ``evolve``,
        #: started from this profile, amplifies those to ~1e-9).
        self.bagnold = self.s - self.c / (self.gamma * self.zeta)
        #: Linear gain G = γζ s/c of the discrete equations at b = 0 (the model's
        #: γζ tanh(μζ) when c is cosh(μζ); with a threshold-matched c, the matched gain).
        self.gain = self.gamma * self.zeta * self.s / self.c
        self.op = op
        self.mesh = op.mesh
        self.H = float(op.mesh.H)
        self.h = op.mesh.h
        self.free = self.g > 0.0
        self.g_safe = np.where(self.free, self.g, 1.0)
        # E2 is divided by (diagonal of A × ζ): A's rows sum to ~ the lumped mass but hold
        # entries ~ℓ²/h, so this makes the residual read as an error in ψ (whose size is
        # ~ζ: ψ = ζ K[φ] with φ of unit mean) that rounding resolves to ~1e-16 even where
        # h ≪ ℓ.
        self.kernel_scale = 1.0 / (op.helmholtz[1] * self.zeta)
        # b ~ g s (E1 with w ~ 1); E3 is scaled to read relative to that.
        self.b_scale = 1.0 / (float(np.max(self.g)) * self.s)
        self.weights = op.mesh.trapezoid_weights()
        lo, up = _BAND
        # LAPACK gbsv storage: rows kl … 2kl+ku hold the band, rows 0 … kl−1 the fill-in.
        self._ab = np.zeros((2 * lo + up + 1, 4 * self.n), order="F")

    def split(self, x):
        """Views (Q, b, ψ, w), each shape (n,)."""
        return x[0::4], x[1::4], x[2::4], x[3::4]

    def pack(self, w, psi, b):
        """x from (w, ψ, b), with Q the running integral of w³ (E4 exact)."""
        x = np.empty(4 * self.n)
        Q, bb, pp, ww = self.split(x)
        ww[:], pp[:], bb[:] = w, psi, b
        phi = w ** 3
        Q[0] = 0.0
        Q[1:] = np.cumsum(0.5 * self.h * (phi[1:] + phi[:-1]))
        return x

    def residual(self, x):
        Q, b, psi, w = self.split(x)
        phi = w ** 3
        F = np.empty_like(x)
        F0, F1, F2, F3 = self.split(F)
        F0[0] = Q[0] / self.H
        F0[1:] = (b[1:] - b[:-1]) * self.b_scale
        F1[:] = (self._helmholtz_differences(psi)
                 - self.zeta * self.op.mass_product(phi)) * self.kernel_scale
        e1 = ((b / self.g_safe) * w * w + self.c * phi / (self.gamma * psi)) / self.s - 1.0
        F2[:] = np.where(self.free, e1, w)
        F3[:-1] = (Q[1:] - Q[:-1] - 0.5 * self.h * (phi[1:] + phi[:-1])) / self.H
        F3[-1] = (Q[-1] - self.H) / self.H
        return F

    def _helmholtz_differences(self, psi):
        """A ψ with the stiffness part summed as differences ℓ² (ψ_{i+1} − ψ_i)/h_i.

        The tridiagonal product sums terms ~ ℓ²ψ/h that cancel to ~ ℓ²ψ''h; near the
        surface (h_N ~ 2H/N²) its rounding, ~ eps ℓ²ψ/h_N, perturbs ψ by ~ eps ℓ/h_N, which
        the near-threshold conditioning 1/(H/H_stop − 1) then amplifies (measured: a floor
        of ~5e-7 in u(H) at 1.01 H_stop, N ≥ 8000). Differences of neighbouring ψ are
        exact in floating point, so this form rounds like the physical terms themselves.
        """
        ell = self.op.ell
        flux = ell * ell * np.diff(psi) / self.h
        out = self.op.mass_product(psi)
        out[:-1] -= flux
        out[1:] += flux
        out[0] += ell * psi[0]
        out[-1] += ell * psi[-1]
        return out

    def _put(self, eq, unknown, node_offset, values, first=0, last=None):
        """Set J[4i + eq, 4(i + node_offset) + unknown] = values for nodes first … last−1."""
        lo, up = _BAND
        last = self.n if last is None else last
        band_row = lo + up + eq - unknown - 4 * node_offset
        start = 4 * (first + node_offset) + unknown
        stop = 4 * (last - 1 + node_offset) + unknown + 1
        self._ab[band_row, start:stop:4] = values

    def jacobian(self, x):
        """The Jacobian in LAPACK gbsv band storage, shape (2kl + ku + 1, 4n)."""
        Q_, b, psi, w = self.split(x)
        n = self.n
        # Rows 0 … kl−1 are LAPACK's workspace for the fill-in and need not be set; the
        # band rows are cleared because gbsv overwrote them with the previous factors.
        self._ab[_BAND[0]:] = 0.0
        put = self._put
        # Slot 0: E3 (b chain), Q_0 at the base.
        put(0, 0, 0, 1.0 / self.H, 0, 1)
        put(0, 1, 0, self.b_scale, 1, n)
        put(0, 1, -1, -self.b_scale, 1, n)
        # Slot 1: E2 (kernel).
        a_lower, a_diag, a_upper = self.op.helmholtz
        m_lower, m_diag, m_upper = self.op.mass
        ks = self.kernel_scale
        dphi = -self.zeta * 3.0 * w * w
        put(1, 2, 0, a_diag * ks)
        put(1, 3, 0, m_diag * dphi * ks)
        put(1, 2, -1, a_lower * ks[1:], 1, n)
        put(1, 3, -1, m_lower * dphi[:-1] * ks[1:], 1, n)
        put(1, 2, 1, a_upper * ks[:-1], 0, n - 1)
        put(1, 3, 1, m_upper * dphi[1:] * ks[:-1], 0, n - 1)
        # Slot 2: E1 (local rate equation).
        gp = self.gamma * psi
        free = self.free
        inv_s = 1.0 / self.s
        put(2, 3, 0, np.where(free, (2.0 * b * w / self.g_safe + 3.0 * self.c * w * w / gp)
                              * inv_s, 1.0))
        put(2, 2, 0, np.where(free, -self.c * w ** 3 / (gp * psi) * inv_s, 0.0))
        put(2, 1, 0, np.where(free, w * w / self.g_safe * inv_s, 0.0))
        # Slot 3: E4 (running integral), normalisation at the surface.
        half = 0.5 * self.h / self.H
        put(3, 0, 1, 1.0 / self.H, 0, n - 1)
        put(3, 0, 0, -1.0 / self.H, 0, n - 1)
        put(3, 3, 0, -half * 3.0 * w[:-1] ** 2, 0, n - 1)
        put(3, 3, 1, -half * 3.0 * w[1:] ** 2, 0, n - 1)
        put(3, 0, 0, 1.0 / self.H, n - 1, n)
        return self._ab

    def newton_step(self, x, F):
        """Solve J dx = −F by banded LU (LAPACK gbsv); None if J is singular."""
        lo, up = _BAND
        ab = self.jacobian(x)
        _, _, dx, info = _gbsv(lo, up, ab, -F[:, None], overwrite_ab=1, overwrite_b=1)
        if info != 0:
            return None
        return dx[:, 0]

    def max_step(self, x, dx):
        """Largest damping in (0, 1] keeping w (free nodes) and ψ positive."""
        _, _, psi, w = self.split(x)
        _, _, dpsi, dw = self.split(dx)
        lam = 1.0
        for value, step, mask in ((w, dw, self.free), (psi, dpsi, None)):
            shrink = step < 0
            if mask is not None:
                shrink &= mask
            if np.any(shrink):
                lam = min(lam, _TO_BOUNDARY * float(np.min(-value[shrink] / step[shrink])))
        return lam

    def mean(self, phi):
        """Trapezoid mean of φ over [0, H] (the normalisation)."""
        return float(self.weights @ phi) / self.H


def _newton(system: _AmplitudeSystem, x0, tol, max_iter):
    """Damped Newton with Armijo backtracking; returns (x, status, iterations, residual)."""
    x = x0.copy()
    F = system.residual(x)
    res = float(np.max(np.abs(F)))
    if not np.isfinite(res):
        return x, Status.DIVERGED, 0, res
    for it in range(1, max_iter + 1):
        if res <= tol:
            return x, Status.CONVERGED, it - 1, res
        dx = system.newton_step(x, F)
        if dx is None or not np.all(np.isfinite(dx)):
            return x, Status.SINGULAR_JACOBIAN, it, res
        accepted = backtrack(system.residual, x, dx, F, system.max_step(x, dx))
        if accepted is None:
            return x, Status.LINE_SEARCH_FAILED, it, res
        x, F, _ = accepted
        res = float(np.max(np.abs(F)))
    if res <= tol:
        return x, Status.CONVERGED, max_iter, res
    return x, Status.MAX_ITERATIONS, max_iter, res


def _system_for(theta_deg, mesh: Mesh, params: STZParameters, sigma=None,
                match_threshold=False):
    """The discrete system on a mesh; ``match_threshold`` moves its threshold onto the exact one.

    With ``match_threshold`` the weakening coefficient c = cosh(μζ) of E1 is multiplied by
    κ_h/κ1, the discrete over the exact principal kernel eigenvalue at this H
    (:func:`~stzgran.solvers.steady.threshold.discrete_threshold_eigenvalue`,
    :func:`stzgran.model.stz.kernel_principal_eigenvalue`).
    At b = 0 the discrete equations are the eigenproblem G κ_h = 1 (G = γζ s/c the
    linear gain), so the factor makes the discrete threshold the exact H_stop. The factor
    is 1 + O(h²) and smooth in h: the scheme stays consistent of second order, but the
    O(h²) threshold shift, amplified by 1/(H/H_stop − 1) in u(H), is gone.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees).
    mesh : Mesh
        The nodes, shape (N + 1,).
    params : STZParameters
    sigma : ndarray, shape (N + 1,), optional
        Shear stress at the nodes; default :func:`stzgran.model.stz.shear_stress`.
    match_threshold : bool
        Scale c as above.
    """
    zeta = float(stress_ratio(theta_deg))
    if sigma is None:
        sigma = shear_stress(mesh.y, mesh.H, theta_deg)
    mz = check_rates(theta_deg, params)
    op = KernelOperator(mesh, params.ell)
    g = rate_coefficient(sigma, params)
    c = math.cosh(mz)
    if match_threshold:
        c *= (discrete_threshold_eigenvalue(op, g > 0.0)
              / kernel_principal_eigenvalue(mesh.H, params.ell))
    return _AmplitudeSystem(g, math.sinh(mz), c, params.gamma, zeta, op)
