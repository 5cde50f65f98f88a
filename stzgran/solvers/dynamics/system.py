"""The time-dependent STZ equations on the inclined layer as a method-of-lines ODE system.

The equations (Lemaître 2002 on an incline; ζ = tan θ, s = sinh μζ, c = cosh μζ,
σ = (H − y) sin θ, :func:`stzgran.model.stz.shear_stress`)::

    ε̇  = E0 √T (Λ s − Δ c)
    Δ'  = (ε̇ − γ ω Δ) / ε0
    Λ'  = γ ω (1 − Λ) / ε0
    T'  = σ ε̇ − α T^{3/2}
    ω   = K_ℓ[ω0],   ω0 = |σ ε̇| / P = ζ |ε̇|

Unknowns
--------
The method of lines on a mesh y_0 = 0 < … < y_N = H carries four unknowns per node:

``chi`` χ = Λ tanh(μζ) − Δ
    The distance to the local jamming condition: ε̇ = E0 c √T χ, so the layer shears
    forwards where χ > 0 and backwards where χ < 0. In these variables
    χ' = (γ ω (tanh μζ − χ) − E0 c √T χ) / ε0 does not involve Λ (Λ is passive), and a
    jamming layer has χ → 0⁺, a small number the integrator resolves in its own relative
    accuracy instead of as the cancellation Λ s − Δ c of two O(1) numbers.
``Lambda`` Λ
    The STZ density.
``phi`` φ = √T
    √T is not Lipschitz at T = 0, so dT/dt = σ ε̇ − α T^{3/2} has several solutions from
    T = 0 (T ≡ 0 and T = (σ E0 c χ t / 2)²). In φ the equation is smooth,
    φ' = (σ E0 c χ − α φ²)/2, and picks the solution that leaves T = 0 where χ > 0: a
    jammed state with χ > 0 is unstable to any positive T, and this is its limit. T = φ²
    cannot be negative. Where χ < 0 (backward shear) the source σ E0 c χ is negative and
    would drive φ through 0 in finite time, where T really stops at 0; the negative part
    of the source is therefore multiplied by φ/(|φ| + φ_c), which is 1 to within φ_c/φ
    and makes φ = 0 an attracting, invariant state while χ < 0. φ_c =
    ``phi_reg`` × (a temperature scale), 1e-8 by default: it changes the dynamics only
    where T < φ_c², and only in backward shear. The dissipation is written −α φ|φ| so
    that a round-off excursion φ < 0 is pulled back to 0 as well.
``omega`` ω
    The nonlocal creation rate. ω = K_ℓ[ω0] couples every node to every other (K_ℓ is a
    dense operator), which would make the Jacobian dense and each implicit step O(N³).
    The kernel is the Green's function of a tridiagonal problem, A ω = M ω0 (see
    :mod:`stzgran.discretisation.kernel`), so ω is carried as a fast unknown relaxing to it,

        τ m ω' = M ω0 − A ω,   m = lumped mass (row sums of M),

    whose fixed point is exactly ω = A⁻¹ M ω0 and whose relaxation rates are at least
    1/τ (the eigenvalues of m⁻¹A are ≥ about 1 for the smooth modes). With τ =
    ``tau_rel`` / (fastest physical rate) the lag is ω − K[ω0] ≈ −τ dK[ω0]/dt, a relative
    error of about ``tau_rel`` in the transient and none at all in any steady state
    (tests measure it against the dense formulation). The Jacobian is then block
    tridiagonal with 4 × 4 blocks, so BDF's sparse LU costs O(N) per step.

The creation rate uses |ε̇| so that it is never negative in backward shear (the paper's
ω0 = σ ε̇/P assumes forward shear); its derivative uses sign(ε̇).

Reference: A. Lemaître, Phys. Rev. Lett. 89, 064303 (2002).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from stzgran.errors import InputError
from stzgran.discretisation.kernel import KernelOperator, tridiagonal_product
from stzgran.discretisation.mesh import check_height_over_ell, make_mesh
from stzgran.parameters import STZParameters
from stzgran.model.stz import check_angle, check_rates, shear_stress

#: Unknowns per node, in their order in the state vector (node-major, interleaved).
UNKNOWNS = ("chi", "Lambda", "phi", "omega")
_NV = len(UNKNOWNS)
_CHI, _LAM, _PHI, _OMG = range(_NV)

#: Default number of mesh intervals of ``stzgran evolve``: the graded mesh resolves
#: √(H − y) at second order, and at N = 256 the long-time profile (which is the steady
#: solver's discrete profile on the same mesh) is within ~1e-4 of its N → ∞ limit for
#: 2 ≤ H ≤ 20 at 24° (measured; docs/evolve.md). The cost per step is O(N).
DEFAULT_N = 256
#: ω relaxation time as a fraction of the fastest physical time scale (see module doc).
DEFAULT_TAU_REL = 1e-7
#: φ_c as a fraction of the temperature scale √T_ref (backward-shear regularisation).
DEFAULT_PHI_REG = 1e-8
#: Smallest μ tan θ the integrator accepts: the temperature and creation-rate scales
#: (φ_ref ∝ (μζ)^{1/2}, ω_ref ∝ (μζ)^{2.5}) must stay normal doubles. Measured: μζ =
#: 1.7e-22 (θ = 1e-20°) runs (13 steps to t = 100); μζ = 1.7e-302 divides by zero.
#: A lower bound of the integrator's own; the upper bound is the model's
#: (:data:`stzgran.model.stz.MAX_MU_ZETA`, applied by ``check_rates``).
MIN_MU_ZETA = 1e-30


@dataclass(frozen=True)
class LayerState:
    """Physical fields of the layer at one time, arrays of shape (N + 1,).

    Attributes
    ----------
    y : ndarray
        Node heights above the base.
    Delta, Lambda, T : ndarray
        STZ bias Δ, density Λ and granular temperature T = φ².
    strain_rate : ndarray
        ε̇ = E0 c √T χ (negative where the layer shears backwards).
    omega : ndarray
        Creation rate ω carried by the integrator.
    u : ndarray
        Velocity u(y) = ∫_0^y 2 ε̇ dy' (trapezoid rule on the mesh), u(0) = 0.
    """

    y: np.ndarray
    Delta: np.ndarray
    Lambda: np.ndarray
    T: np.ndarray
    strain_rate: np.ndarray
    omega: np.ndarray
    u: np.ndarray

    @property
    def surface_velocity(self) -> float:
        """u(H)."""
        return float(self.u[-1])


class LayerDynamics:
    """Method-of-lines right-hand side and banded Jacobian of the STZ layer equations.

    Parameters
    ----------
    theta_deg : float
        Inclination θ (degrees), in (0°, 90°).
    H : float
        Layer height (> 0), in the length unit of ℓ.
    params : STZParameters
    N : int
        Number of mesh intervals.
    mesh : {"graded", "uniform"}
        Mesh kind; "graded" (default) refines towards the free surface, where the
        steady strain rate behaves as √(H − y).
    tau_rel : float
        ω relaxation time as a fraction of the fastest physical time scale.
    phi_reg : float
        φ_c / √T_ref, the backward-shear regularisation (module docstring).
    """

    def __init__(self, theta_deg, H, params: STZParameters, N=DEFAULT_N, mesh="graded",
                 tau_rel=DEFAULT_TAU_REL, phi_reg=DEFAULT_PHI_REG):
        theta_deg = float(check_angle(theta_deg))
        zeta = math.tan(math.radians(theta_deg))
        mz = check_rates(theta_deg, params)
        if mz < MIN_MU_ZETA:
            raise InputError(
                f"μ tan θ = {mz:.3g} (θ = {theta_deg:g}°) is too small for the time "
                "integrator: its rate scales ∝ (μ tan θ)^2.5 underflow double precision; so "
                f"flat a layer is far below the Coulomb angle and jams; use μ tan θ ≥ "
                f"{MIN_MU_ZETA:g}")
        if not (math.isfinite(tau_rel) and tau_rel > 0):
            raise InputError(f"tau_rel must be finite and positive, got {tau_rel!r}")
        if not (math.isfinite(phi_reg) and phi_reg > 0):
            raise InputError(f"phi_reg must be finite and positive, got {phi_reg!r}")
        self.theta_deg = theta_deg
        self.params = params
        check_height_over_ell(float(H), params.ell)
        self.mesh = make_mesh(mesh, H, N, ell=params.ell)
        self.H = self.mesh.H
        self.y = self.mesh.y
        self.n = self.y.size
        self.kernel = KernelOperator(self.mesh, params.ell)
        p = params
        self.zeta = zeta
        self.s, self.c, self.tanh = math.sinh(mz), math.cosh(mz), math.tanh(mz)
        self.sigma = shear_stress(self.y, self.H, theta_deg)
        self.sigma[-1] = 0.0  # exactly 0 at the free surface, whatever the rounding of y_N
        m_off, m_diag, _ = self.kernel.mass
        a_off, a_diag, _ = self.kernel.helmholtz
        self._m_off, self._m_diag = m_off, m_diag
        self._a_off, self._a_diag = a_off, a_diag
        self.lumped_mass = tridiagonal_product(m_off, m_diag, np.ones(self.n))
        self.weights = self.mesh.trapezoid_weights()
        # Scales. φ_ref bounds √T: with Λ ≤ 1 and Δ ≥ 0, χ ≤ tanh μζ, so the source of φ is
        # at most σ(0) E0 c tanh = σ(0) E0 s and φ relaxes below √(σ(0) E0 s / α).
        self.phi_ref = math.sqrt(self.sigma[0] * p.E0 * self.s / p.alpha)
        self.omega_ref = self.zeta * p.E0 * self.c * self.phi_ref * self.tanh
        fastest = max(p.alpha * self.phi_ref,
                      (p.gamma * self.omega_ref + p.E0 * self.c * self.phi_ref) / p.eps0)
        self.tau = tau_rel / fastest
        self.tau_rel = float(tau_rel)
        self.phi_c = phi_reg * self.phi_ref
        self.phi_reg = float(phi_reg)
        self.scales = np.tile([self.tanh, 1.0, self.phi_ref, self.omega_ref], self.n)
        #: Slowest relaxation time of a flowing state at the basal scale: T relaxes at
        #: α φ, χ at E0 c φ/ε0 and γ ω/ε0 (the verdict needs a horizon ≫ this).
        self.relaxation_time = max(1.0 / (p.alpha * self.phi_ref),
                                   p.eps0 / (p.E0 * self.c * self.phi_ref),
                                   p.eps0 / (p.gamma * self.omega_ref))
        self._build_pattern()

    # ------------------------------------------------------------------ state vector
    def pack(self, chi, Lambda, phi, omega) -> np.ndarray:
        """Interleave per-node unknowns into one state vector, shape (4 (N + 1),)."""
        z = np.empty(_NV * self.n)
        z[_CHI::_NV], z[_LAM::_NV], z[_PHI::_NV], z[_OMG::_NV] = chi, Lambda, phi, omega
        return z

    def unpack(self, z):
        """(χ, Λ, φ, ω), views of shape (N + 1,) (or (N + 1, k) for z of shape (4n, k))."""
        return z[_CHI::_NV], z[_LAM::_NV], z[_PHI::_NV], z[_OMG::_NV]

    def strain_rate(self, chi, phi):
        """ε̇ = E0 c φ χ."""
        return self.params.E0 * self.c * phi * chi

    def creation_source(self, chi, phi):
        """ω0 = ζ |ε̇|, never negative."""
        return self.zeta * np.abs(self.strain_rate(chi, phi))

    def initial_state(self, Delta, Lambda, T) -> np.ndarray:
        """State vector from physical fields, with ω consistent: ω = K_ℓ[ω0] exactly.

        Parameters
        ----------
        Delta, Lambda, T : array_like, shape (N + 1,) or scalar
            Initial bias, density and temperature (T ≥ 0).
        """
        Delta = np.broadcast_to(np.asarray(Delta, float), (self.n,))
        Lambda = np.broadcast_to(np.asarray(Lambda, float), (self.n,))
        T = np.broadcast_to(np.asarray(T, float), (self.n,))
        if np.any(~np.isfinite(Delta)) or np.any(~np.isfinite(Lambda)) or np.any(~np.isfinite(T)):
            raise InputError("initial Δ, Λ and T must be finite")
        if np.any(T < 0):
            raise InputError("initial temperature T must be ≥ 0")
        if np.any(Lambda < 0):
            raise InputError("initial STZ density Λ must be ≥ 0")
        chi = Lambda * self.tanh - Delta
        phi = np.sqrt(T)
        omega = self.kernel.apply(self.creation_source(chi, phi))
        return self.pack(chi, Lambda, phi, omega)

    def fields(self, z) -> LayerState:
        """Physical fields of a state vector z, shape (4 (N + 1),)."""
        chi, Lambda, phi, omega = (np.array(a) for a in self.unpack(z))
        phi = np.maximum(phi, 0.0)
        rate = self.strain_rate(chi, phi)
        u = np.concatenate(([0.0], np.cumsum(np.diff(self.y) * (rate[1:] + rate[:-1]))))
        return LayerState(self.y.copy(), Lambda * self.tanh - chi, Lambda, phi * phi, rate,
                          omega, u)

    def surface_velocity(self, z):
        """u(H) = ∫ 2 ε̇ dy for states z of shape (4 (N + 1),) or (4 (N + 1), k)."""
        chi, _, phi, _ = self.unpack(z)
        rate = self.strain_rate(chi, np.maximum(phi, 0.0))
        return 2.0 * (self.weights @ rate)

    # ------------------------------------------------------------------ right-hand side
    def _phi_source_factor(self, chi, phi):
        """G = χ⁺ + χ⁻ φ/(|φ| + φ_c) and its partial derivatives (∂G/∂χ, ∂G/∂φ)."""
        rho = phi / (np.abs(phi) + self.phi_c)
        neg = chi < 0
        G = np.where(neg, chi * rho, chi)
        dG_dchi = np.where(neg, rho, 1.0)
        drho = self.phi_c / (np.abs(phi) + self.phi_c) ** 2
        dG_dphi = np.where(neg, chi * drho, 0.0)
        return G, dG_dchi, dG_dphi

    def fun(self, t, z):
        """dz/dt, shape (4 (N + 1),)."""
        p = self.params
        chi, Lambda, phi, omega = self.unpack(z)
        rate = self.strain_rate(chi, phi)
        G, _, _ = self._phi_source_factor(chi, phi)
        out = np.empty_like(z)
        dchi, dlam, dphi, domg = self.unpack(out)
        dchi[:] = (p.gamma * omega * (self.tanh - chi) - rate) / p.eps0
        dlam[:] = p.gamma * omega * (1.0 - Lambda) / p.eps0
        dphi[:] = 0.5 * (self.sigma * p.E0 * self.c * G - p.alpha * phi * np.abs(phi))
        domg[:] = self.kernel_residual(self.zeta * np.abs(rate), omega) / (
            self.tau * self.lumped_mass)
        return out

    def kernel_residual(self, source, omega):
        """M ω0 − A ω, evaluated as M (ω0 − ω) − ℓ² S ω − ℓ B ω with S ω from fluxes.

        Forming A ω directly sums terms of size ℓ²/h · ω to a result of size h · ω, a
        cancellation whose round-off (relative ε ℓ²/h², about 1e-9 on the graded mesh's
        smallest interval) is a noise floor that BDF's Newton test can hit. Differences of
        neighbouring values are exact to rounding (Sterbenz), so the flux form loses only
        ε ℓ/h.
        """
        ell = self.params.ell
        flux = np.diff(omega) / self.mesh.h
        stiff = np.zeros_like(omega)
        stiff[:-1] -= flux
        stiff[1:] += flux
        out = tridiagonal_product(self._m_off, self._m_diag, source - omega) - ell * ell * stiff
        out[0] -= ell * omega[0]
        out[-1] -= ell * omega[-1]
        return out

    # ------------------------------------------------------------------ Jacobian
    def _build_pattern(self):
        """Row/column indices of the Jacobian's non-zeros (fixed), in fill order."""
        n, nv = self.n, _NV
        node = np.arange(n)
        rows, cols = [], []

        def add(r_var, c_var, shift=0):
            i = node[(node + shift >= 0) & (node + shift < n)]
            rows.append(nv * i + r_var)
            cols.append(nv * (i + shift) + c_var)

        # Local entries.
        for r, c in ((_CHI, _CHI), (_CHI, _PHI), (_CHI, _OMG), (_LAM, _LAM), (_LAM, _OMG),
                     (_PHI, _CHI), (_PHI, _PHI)):
            add(r, c)
        # ω rows: M ω0 and A ω couple node i to i − 1, i, i + 1.
        for shift in (-1, 0, 1):
            for c in (_CHI, _PHI, _OMG):
                add(_OMG, c, shift)
        self._rows = np.concatenate(rows)
        self._cols = np.concatenate(cols)

    def _local_partials(self, chi, Lambda, phi, omega):
        """The per-node partial derivatives of (χ', Λ', φ'), in the order of the pattern.

        (∂χ'/∂χ, ∂χ'/∂φ, ∂χ'/∂ω, ∂Λ'/∂Λ, ∂Λ'/∂ω, ∂φ'/∂χ, ∂φ'/∂φ), arrays of shape (N + 1,).
        """
        p = self.params
        _, dG_dchi, dG_dphi = self._phi_source_factor(chi, phi)
        Ec = p.E0 * self.c
        return [
            (-p.gamma * omega - Ec * phi) / p.eps0,          # ∂χ'/∂χ
            -Ec * chi / p.eps0,                               # ∂χ'/∂φ
            p.gamma * (self.tanh - chi) / p.eps0,             # ∂χ'/∂ω
            -p.gamma * omega / p.eps0,                        # ∂Λ'/∂Λ
            p.gamma * (1.0 - Lambda) / p.eps0,                # ∂Λ'/∂ω
            0.5 * self.sigma * Ec * dG_dchi,                  # ∂φ'/∂χ
            0.5 * self.sigma * Ec * dG_dphi - p.alpha * np.abs(phi),  # ∂φ'/∂φ
        ]

    def jac(self, t, z):
        """Exact Jacobian ∂(dz/dt)/∂z as a CSC sparse matrix (block tridiagonal)."""
        chi, Lambda, phi, omega = self.unpack(z)
        rate = self.strain_rate(chi, phi)
        local = self._local_partials(chi, Lambda, phi, omega)
        Ec = self.params.E0 * self.c
        sgn = np.sign(rate)
        dsrc_dchi = self.zeta * sgn * Ec * phi
        dsrc_dphi = self.zeta * sgn * Ec * chi
        inv = 1.0 / (self.tau * self.lumped_mass)
        blocks = []
        n = self.n
        for shift in (-1, 0, 1):
            i = np.arange(max(0, -shift), min(n, n - shift))
            j = i + shift
            m_ij = self._m_diag[i] if shift == 0 else self._m_off[np.minimum(i, j)]
            a_ij = self._a_diag[i] if shift == 0 else self._a_off[np.minimum(i, j)]
            blocks += [inv[i] * m_ij * dsrc_dchi[j], inv[i] * m_ij * dsrc_dphi[j],
                       -inv[i] * a_ij]
        data = np.concatenate(local + blocks)
        return sparse.csc_matrix((data, (self._rows, self._cols)),
                                 shape=(_NV * n, _NV * n))
