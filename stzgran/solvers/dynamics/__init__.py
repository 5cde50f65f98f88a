"""Time-dependent STZ equations on the inclined layer, and the dynamic jamming verdict.

The equations (Lemaître 2002 on an incline; ζ = tan θ, s = sinh μζ, c = cosh μζ, σ = (H − y) sin θ)::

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
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.integrate import solve_ivp

from stzgran.errors import InputError, SolverError
from stzgran.discretisation.kernel import KernelOperator, tridiagonal_product
from stzgran.discretisation.mesh import MIN_INTERVALS, make_mesh
from stzgran.parameters import STZParameters
from stzgran.model.stz import check_angle, check_rates, local_profile

#: Unknowns per node, in their order in the state vector (node-major, interleaved).
UNKNOWNS = ("chi", "Lambda", "phi", "omega")
_NV = len(UNKNOWNS)
_CHI, _LAM, _PHI, _OMG = range(_NV)

#: Default number of mesh intervals of ``stzgran evolve``: the graded mesh resolves
#: √(H − y) at second order, and at N = 256 the long-time profile (which is the steady
#: solver's discrete profile on the same mesh) is within ~1e-4 of its N → ∞ limit for
#: 2 ≤ H ≤ 20 at 24° (measured; README section). The cost per step is O(N).
DEFAULT_N = 256
#: Mesh intervals of the dynamic predicate: its discrete threshold is within 1e-4 of
#: hstop_exact at N = 64 (measured), far inside the band a finite horizon leaves open.
PREDICATE_N = 64
#: ω relaxation time as a fraction of the fastest physical time scale (see module doc).
DEFAULT_TAU_REL = 1e-7
#: φ_c as a fraction of the temperature scale √T_ref (backward-shear regularisation).
DEFAULT_PHI_REG = 1e-8
#: Smallest μ tan θ the integrator accepts: the temperature and creation-rate scales
#: (φ_ref ∝ (μζ)^{1/2}, ω_ref ∝ (μζ)^{2.5}) must stay normal doubles. Measured: μζ =
#: 1.7e-22 (θ = 1e-20°) runs (13 steps to t = 100); μζ = 1.7e-302 divides by zero.
MIN_MU_ZETA = 1e-30
#: Relative tolerance of the integrator.
DEFAULT_RTOL = 1e-7
#: Absolute tolerance as a fraction of each unknown's scale: small, because a jamming
#: layer's χ, φ and ω decay algebraically and the verdict reads their decay laws.
DEFAULT_ATOL_REL = 1e-14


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
        self.mesh = make_mesh(mesh, H, N, ell=params.ell)
        self.H = self.mesh.H
        self.y = self.mesh.y
        self.n = self.y.size
        self.kernel = KernelOperator(self.mesh, params.ell)
        p = params
        self.zeta = zeta
        self.s, self.c, self.tanh = math.sinh(mz), math.cosh(mz), math.tanh(mz)
        self.sigma = (self.H - self.y) * math.sin(math.radians(theta_deg))
        self.sigma[-1] = 0.0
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


# ---------------------------------------------------------------------- initial states
#: Default relative size of the T perturbation of ``init="jammed"``.
DEFAULT_PERTURBATION = 1e-6


def uniform_initial_state(dyn: LayerDynamics, Lambda0=1.0):
    """Mean-field state: Δ = 1/(γζ), T = σ E0 K/α at every depth (the local profile).

    Raises
    ------
    InputError
        If θ ≤ Φ, where there is no mean-field flowing state.
    """
    prof = local_profile(dyn.theta_deg, dyn.H, dyn.y, dyn.params)
    if not prof.flows:
        raise InputError(
            f"--init uniform needs a mean-field flowing state, which exists only above the "
            f"Coulomb angle; θ = {dyn.theta_deg:g}° is not; use --init jammed")
    return prof.Delta, Lambda0, prof.T


def jammed_initial_state(dyn: LayerDynamics, Lambda0=1.0, perturbation=DEFAULT_PERTURBATION):
    """Jammed state Δ = 0 (isotropic fabric), T = 0, with T perturbed to ε σ E0 s/α.

    Δ = 0 is the jammed state farthest from the yield condition Δ = Λ tanh μζ; any
    positive T makes it shear, so it shows whether a layer started from rest stays
    jammed or builds up a flow. The perturbation is proportional to σ (T = 0 at the
    free surface) with relative size ``perturbation`` of the temperature scale.
    """
    if not (math.isfinite(perturbation) and perturbation > 0):
        raise InputError(f"the T perturbation must be finite and positive, got {perturbation!r}")
    p = dyn.params
    return np.zeros(dyn.n), Lambda0, perturbation * dyn.sigma * p.E0 * dyn.s / p.alpha


def profile_initial_state(dyn: LayerDynamics, source, Lambda0=1.0):
    """The steady state of another layer (height H0, angle θ0) mapped onto this one.

    Fields are taken at the same relative height y/H; T is rescaled by the ratio of basal
    stresses H sin θ / (H0 sin θ0), so that T/σ (the Bagnold ratio) is kept at every y/H.

    Parameters
    ----------
    source : object
        With attributes ``y``, ``Delta``, ``T`` (arrays over [0, H0]), ``H`` and
        ``theta_deg`` (e.g. a steady profile).
    """
    y0 = np.asarray(source.y, float)
    H0 = float(source.H)
    delta0 = np.asarray(source.Delta, float)
    T0 = np.asarray(source.T, float)
    if not np.all(np.isfinite(delta0)):
        raise InputError("the source profile has no Δ (it is jammed); choose a flowing one")
    x = dyn.y / dyn.H
    scale = (dyn.H * math.sin(math.radians(dyn.theta_deg))) / (
        H0 * math.sin(math.radians(float(source.theta_deg))))
    Delta = np.interp(x, y0 / H0, delta0)
    T = np.maximum(np.interp(x, y0 / H0, T0), 0.0) * scale
    return Delta, Lambda0, T


#: Default source height of ``init="steady"``, in units of max(H, H_stop(θ0)).
STEADY_SOURCE_FACTOR = 2.0


def steady_initial_state(dyn: LayerDynamics, H0=None, theta0_deg=None, Lambda0=1.0):
    """The flowing steady state of a thicker (or steeper) layer, mapped onto this one.

    As when a flowing layer is thinned, or the slope lowered: the steady nonlocal
    profile of a layer of height H0 at angle θ0 (:func:`stzgran.solvers.steady.
    steady_profile`, on its default converged mesh) is carried over by
    :func:`profile_initial_state`.

    Parameters
    ----------
    H0 : float, optional
        Source height (default 2 max(H, H_stop(θ0))).
    theta0_deg : float, optional
        Source angle (default: this layer's θ).

    Returns
    -------
    (Delta, Lambda, T, source)
        The fields and the source :class:`SteadyProfile`.

    Raises
    ------
    InputError
        If the source layer does not flow (θ0 ≤ Φ, or H0 ≤ H_stop(θ0)).
    SolverError
        If the steady solver does not converge.
    """
    from stzgran.solvers.steady import steady_profile
    from stzgran.model.stz import hstop_exact

    theta0 = dyn.theta_deg if theta0_deg is None else float(check_angle(theta0_deg))
    hstop0 = float(hstop_exact(theta0, dyn.params))
    if not math.isfinite(hstop0):
        raise InputError(
            f"--init steady: no layer flows at θ0 = {theta0:g}° (at or below the Coulomb "
            "angle); give --theta-init above it, or use --init jammed")
    if H0 is None:
        H0 = STEADY_SOURCE_FACTOR * max(dyn.H, hstop0)
    H0 = float(H0)
    if not (math.isfinite(H0) and H0 > 0):
        raise InputError(f"--H-init must be finite and positive, got {H0!r}")
    if H0 <= hstop0:
        raise InputError(
            f"--init steady: the source layer H0 = {H0:g} at θ0 = {theta0:g}° is below "
            f"H_stop = {hstop0:.6g} and has no flowing steady state; give --H-init above it")
    source = steady_profile(theta0, H0, dyn.params)
    if not source.flows:
        raise SolverError(f"steady solver for the initial state: {source.message}",
                          status=source.status, iterations=source.iterations,
                          residual=source.residual)
    Delta, Lambda, T = profile_initial_state(dyn, source, Lambda0)
    return Delta, Lambda, T, source


# ---------------------------------------------------------------------- integration
@dataclass
class EvolveResult:
    """Time integration of the layer, from 0 to ``t_end``.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Snapshot times (0 first, then log-spaced).
    states : list of LayerState
        The fields at each snapshot.
    t_samples : ndarray, shape (m,)
        Log-spaced times at which the verdict's observables are sampled.
    surface_velocity : ndarray, shape (m,)
        u(H, t) at ``t_samples``.
    log_slope : ndarray, shape (m,)
        q = d ln u(H)/d ln t at ``t_samples``, from the right-hand side (not differenced).
    state_rate : ndarray, shape (m,)
        t · max_y |∂ε̇/∂t| / max_y |ε̇|: the relative change of the whole strain-rate
        profile per e-fold of time (0 for a steady state).
    max_T : ndarray, shape (m,)
        max_y T at ``t_samples``.
    strain_rate_samples, chi_samples : ndarray, shape (m, N + 1)
        ε̇(y, t) and χ(y, t) = Λ tanh μζ − Δ at ``t_samples`` (for the space-time map).
    resolved : ndarray of bool, shape (m,)
        Whether χ and φ = √T at the node of largest |ε̇| exceed RESOLUTION_FACTOR times
        their absolute tolerances, so that u(H) and q carry relative accuracy.
    status : str
        "ok" or the solver's failure status.
    message : str
    nfev, njev, nlu, nsteps : int
        Solver statistics (right-hand sides, Jacobians, LU factorisations, steps).
    settings : dict
        Method and settings, for the sidecar.
    dyn : LayerDynamics
    """

    t: np.ndarray
    states: list
    t_samples: np.ndarray
    surface_velocity: np.ndarray
    log_slope: np.ndarray
    state_rate: np.ndarray
    max_T: np.ndarray
    strain_rate_samples: np.ndarray
    chi_samples: np.ndarray
    resolved: np.ndarray
    status: str
    message: str
    nfev: int
    njev: int
    nlu: int
    nsteps: int
    settings: dict = field(default_factory=dict)
    dyn: LayerDynamics = None


#: Samples per decade of time for the verdict's observables.
SAMPLES_PER_DECADE = 20
#: The first snapshot after t = 0 is at t_end × this (six decades of log axis).
FIRST_OUTPUT_FRACTION = 1e-6


#: Longest horizon accepted (model time units). Measured (θ = 24°, H = 1.5, default
#: settings): t_end = 1e12 takes 1139 steps in ~1 s, a jamming layer's u(H) having
#: decayed to 1e-31 of its start; at 1e20 u(H) has crossed zero (it is below the absolute
#: tolerance: nothing is left for the verdict to read) and at 1e50 the integration does
#: not finish in 40 s.
MAX_T_END = 1e12
#: Most snapshots accepted (each is a full profile: 9 columns × (N + 1) rows of the CSV).
MAX_N_OUT = 10_000
#: Most rows (snapshots × nodes) of evolve.csv: 2e6 rows of 9 numbers are ~200 MB.
MAX_SNAPSHOT_ROWS = 2_000_000
#: Most mesh intervals accepted: 8 × the largest N measured in
#: benchmarks/evolve_speed.py (2048), whose cost per step is linear in N; the integrator's
#: history and Jacobian then take a few hundred MB, N = 1e8 would need tens of GB.
MAX_N = 16_384


def _check_horizon(t_end, n_out):
    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
        raise InputError(f"--t-end must be finite and positive, got {t_end!r}")
    if t_end > MAX_T_END:
        raise InputError(f"--t-end {t_end:g} is beyond the longest horizon, {MAX_T_END:g}: "
                         "past it a jamming layer's velocity is below the integrator's "
                         "tolerance and the run only costs time; use --t-end ≤ "
                         f"{MAX_T_END:g}")
    if int(n_out) != n_out or n_out < 2:
        raise InputError(f"--n-out must be an integer ≥ 2 (t = 0 and t_end), got {n_out!r}")
    if n_out > MAX_N_OUT:
        raise InputError(f"--n-out {n_out} is above the most snapshots written, "
                         f"{MAX_N_OUT}; use fewer")


def check_sizes(N, n_out) -> None:
    """Refuse a mesh or a snapshot table too large to hold, before any allocation.

    Parameters
    ----------
    N : int
        Mesh intervals (at most :data:`MAX_N`).
    n_out : int
        Snapshots (at most :data:`MAX_N_OUT`, and n_out × (N + 1) rows at most
        :data:`MAX_SNAPSHOT_ROWS`).
    """
    if int(N) != N or not MIN_INTERVALS <= N <= MAX_N:
        raise InputError(f"--N {N}: grid size N must be an integer ≥ {MIN_INTERVALS} and at "
                         f"most {MAX_N} for the time integrator (its memory grows with N)")
    _check_horizon(1.0, n_out)
    if n_out * (N + 1) > MAX_SNAPSHOT_ROWS:
        raise InputError(f"--n-out {n_out} × (N + 1) = {n_out * (N + 1)} rows of evolve.csv "
                         f"is above {MAX_SNAPSHOT_ROWS}; use fewer snapshots or a coarser "
                         "mesh")


def evolve(dyn: LayerDynamics, z0, t_end, n_out=25, method="BDF", rtol=DEFAULT_RTOL,
           atol_rel=DEFAULT_ATOL_REL) -> EvolveResult:
    """Integrate the layer equations from state z0 over [0, t_end].

    Parameters
    ----------
    dyn : LayerDynamics
    z0 : ndarray, shape (4 (N + 1),)
        Initial state (see :meth:`LayerDynamics.initial_state`).
    t_end : float
        Horizon, in the model's time unit (E0 = α = 1: the collision time at T = 1).
    n_out : int
        Number of snapshots: t = 0 and n_out − 1 log-spaced times from
        t_end × 1e-6 to t_end (just t_end if n_out = 2).
    method : {"BDF", "Radau"}
        Implicit scipy integrator; both take the sparse Jacobian.
    rtol, atol_rel : float
        Relative tolerance; absolute tolerance per unknown as a fraction of its scale.

    Raises
    ------
    SolverError
        If the integrator stops before t_end.
    """
    _check_horizon(t_end, n_out)
    if method not in ("BDF", "Radau"):
        raise InputError(f"unknown method {method!r}; use 'BDF' or 'Radau'")
    t_first = t_end * FIRST_OUTPUT_FRACTION
    later = np.geomspace(t_first, t_end, int(n_out) - 1) if n_out > 2 else np.array([t_end])
    t_out = np.concatenate(([0.0], later))
    decades = math.log10(t_end / t_first)
    t_samples = np.geomspace(t_first, t_end, int(round(SAMPLES_PER_DECADE * decades)) + 1)
    sol = solve_ivp(dyn.fun, (0.0, float(t_end)), z0, method=method, jac=dyn.jac,
                    rtol=rtol, atol=atol_rel * dyn.scales, dense_output=True)
    if sol.status != 0:
        raise SolverError(f"time integration stopped at t = {sol.t[-1]:.4g} < t_end = "
                          f"{t_end:g}: {sol.message}", status="integrator-failed",
                          iterations=sol.nfev)
    # Snapshots and samples from BDF's own interpolant (same order as its steps), so
    # that sol.t lists the accepted steps.
    snaps = [dyn.fields(z) for z in sol.sol(t_out).T]
    snaps[0] = dyn.fields(z0)
    Zs = sol.sol(t_samples)
    us, q, rate_rel, maxT = _observables(dyn, t_samples, Zs)
    chi_s = Zs[_CHI::_NV].T.copy()
    phi_s = np.maximum(Zs[_PHI::_NV].T, 0.0)
    rate_s = dyn.strain_rate(chi_s, phi_s)
    peak = np.argmax(np.abs(rate_s), axis=1)
    rows = np.arange(peak.size)
    resolved = ((np.abs(chi_s[rows, peak]) > RESOLUTION_FACTOR * atol_rel * dyn.tanh)
                & (phi_s[rows, peak] > RESOLUTION_FACTOR * atol_rel * dyn.phi_ref))
    settings = dict(method=method, formulation="fast-omega method of lines",
                    N=dyn.mesh.N, mesh=dyn.mesh.kind, grading=dyn.mesh.grading,
                    rtol=rtol, atol_rel=atol_rel, tau_rel=dyn.tau_rel, tau=dyn.tau,
                    phi_reg=dyn.phi_reg, t_end=float(t_end), n_out=int(n_out),
                    samples_per_decade=SAMPLES_PER_DECADE)
    return EvolveResult(t_out, snaps, t_samples, us, q, rate_rel, maxT, rate_s, chi_s,
                        resolved, "ok", sol.message,
                        int(sol.nfev), int(sol.njev), int(sol.nlu), int(sol.t.size - 1),
                        settings, dyn)


def _observables(dyn: LayerDynamics, t, Z):
    """u(H), q = d ln u(H)/d ln t, the relative profile rate and max T at each column of Z."""
    n_t = t.size
    us = np.empty(n_t)
    q = np.empty(n_t)
    rel = np.empty(n_t)
    maxT = np.empty(n_t)
    Ec = dyn.params.E0 * dyn.c
    for k in range(n_t):
        z = Z[:, k]
        dz = dyn.fun(t[k], z)
        chi, _, phi, _ = dyn.unpack(z)
        dchi, _, dphi, _ = dyn.unpack(dz)
        rate = Ec * phi * chi
        drate = Ec * (dphi * chi + phi * dchi)
        us[k] = 2.0 * dyn.weights @ rate
        dus = 2.0 * dyn.weights @ drate
        q[k] = t[k] * dus / us[k] if us[k] != 0 else 0.0
        peak = np.max(np.abs(rate))
        rel[k] = t[k] * np.max(np.abs(drate)) / peak if peak > 0 else 0.0
        maxT[k] = np.max(np.maximum(phi, 0.0)) ** 2
    return us, q, rel, maxT


# ---------------------------------------------------------------------- the verdict
#: The verdict reads the last half decade of the horizon, [t_end/√10, t_end].
WINDOW_DECADES = 0.5
#: ... which must start after this many relaxation times (transients of the initial
#: state decay like exp(−t / relaxation_time); only the algebraic dynamics is left).
MIN_WINDOW_START = 100.0
#: A jamming layer whose strain rate falls below the integrator's resolution before the
#: window can start at MIN_WINDOW_START (fast fabric, ε0 ≪ 1, far below H_stop) may still
#: be judged jammed from an earlier window starting after DEEP_WINDOW_START relaxation
#: times, if u(H) has also fallen below DEEP_DECAY times its largest value. Measured on
#: the flowing side (the grid of the verdict study, H/H_stop = 1.001–3, t ≥ one
#: relaxation time): q never below −1.28 and u(H) never below 2.2e-5 of its running
#: maximum.
DEEP_WINDOW_START = 1.0
DEEP_DECAY = 1e-8
#: Jammed: the surface velocity decays faster than t^Q_JAM throughout the window, and
#: its log-slope rises by less than RISE_MIN across it.
#: Near the marginal state the flowing side never decays faster than about t^-1 (the
#: law u ∝ 1/t of the nonlinear regime, from which a layer above H_stop then saturates;
#: measured worst case −1.10 after MIN_WINDOW_START relaxation times over θ = 19–40°,
#: ε0 = 0.01–100, two parameter sets and three initial states), while a jamming layer
#: steepens to t^-3 or faster.
Q_JAM = -1.5
#: Flowing, settled: at t_end, u(H) and the whole strain-rate profile change by less
#: than this per e-fold of time, and these rates have decreased across the window.
Q_FLOW = 1e-3
#: Flowing, levelling off: q ≥ Q_LEVEL at t_end, having risen by at least RISE_MIN and
#: monotonically across the window (the decay slows down, away from the marginal law
#: t^-1 by as much as Q_JAM on the other side). A jamming layer's q falls through −1
#: (it can still be −0.23 at MIN_WINDOW_START relaxation times, but falling); the
#: largest late rise measured on the jamming side was 0.1, below q = −1.
Q_LEVEL = -0.5
RISE_MIN = 0.1
#: Slack on "q rises monotonically" (sample-to-sample) for the levelling-off test.
TREND_SLACK = 1e-3
#: Slack on "the rates of change decrease" for the settled test: rates this small
#: (per e-fold of time) are at the integrator's noise level, where "decrease" is moot.
SETTLED_SLACK = 1e-4
#: A sample is resolved while χ and √T at the node of largest strain rate exceed this many
#: absolute tolerances (measured: q then agrees to 1e-3 between atol_rel = 1e-12 and
#: 1e-15; it is left out of the verdict otherwise).
RESOLUTION_FACTOR = 100.0


@dataclass(frozen=True)
class ArrestVerdict:
    """Verdict of a finite-horizon integration: does the layer flow or jam?

    Attributes
    ----------
    verdict : {"flowing", "jammed", "undecided"}
    reason : str
        One sentence: which criterion decided, or why none could.
    evidence : dict
        The numbers the verdict rests on (window, log-slopes, rates, thresholds).
    """

    verdict: str
    reason: str
    evidence: dict


def _power_law_exponent(t, f):
    """Least-squares slope of ln|f| against ln t (NaN if fewer than 2 usable points)."""
    ok = np.isfinite(f) & (np.abs(f) > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(t[ok]), np.log(np.abs(f[ok])), 1)[0])


def classify_arrest(result: EvolveResult) -> ArrestVerdict:
    """Decide flowing / jammed / undecided from an integration, honestly.

    The decay to the jammed state is algebraic, so "the amplitude looks small" proves
    nothing: a layer just above H_stop first decays like a jamming one. The criterion
    reads the log-slope q = d ln u(H)/d ln t over the window [t_end/√10, t_end]:

    * near the marginal jammed state (Δ → Λ tanh μζ, T → 0) the strain rate obeys, per
      depth, χ' = −(E0 c/ε0)[(1 − A K)(φχ) + (γζ/c) χ K(φχ)] with A = γζ tanh μζ, T
      slaved to χ. The nonlinear term alone gives u ∝ 1/t (q = −1); a layer above H_stop
      (1 − A K has a negative direction) decays more slowly and saturates (q → 0), one
      below it crosses over to the linear law χ ∝ t⁻², u ∝ t⁻³ (q → −3).
    * **jammed** if q ≤ Q_JAM = −1.5 at every sample of the window and q rises by less
      than RISE_MIN across it (the decay is past the marginal law, and not recovering);
    * **flowing** if at t_end |q| ≤ Q_FLOW and the relative rate of change of the whole
      strain-rate profile is ≤ Q_FLOW, both having decreased across the window: the
      layer is settling on a steady flow with u(H) > 0 (the only steady states are the
      flowing one and jammed ones, which have u = 0);
    * **flowing** also if q ≥ Q_LEVEL = −0.5 at t_end after rising monotonically by at
      least RISE_MIN = 0.1 across the window: the decay is slower than the marginal law by
      as much as the jamming criterion asks on the other side, and slowing down;
    * **undecided** otherwise, e.g. q near −1 (still in the nonlinear regime, or crossing
      over), or if the window starts before MIN_WINDOW_START relaxation times.

    The margins (0.5 either side of the marginal exponent −1) are wider than any excursion
    measured across θ = 19–40°, ε0 = 0.01–100, two parameter sets and three initial
    states (benchmarks/evolve_verdict_study.py; no wrong verdict in 1890).

    A deep, fast arrest (ε0 ≪ 1 far below H_stop) can fall below the integrator's
    resolution before the window may start; it is judged jammed from an earlier window
    (after DEEP_WINDOW_START relaxation times) if q ≤ Q_JAM throughout it and u(H) has
    dropped below DEEP_DECAY = 1e-8 of its peak, which no flowing layer does (measured).

    If T = 0 at every depth the layer has stopped exactly (finite-time arrest, possible
    after backward shear): jammed. Samples where χ or √T at the peak of the strain rate
    is within RESOLUTION_FACTOR absolute tolerances of 0 are dropped (``resolved``),
    which moves the window back to the last resolved half decade.
    """
    dyn = result.dyn
    t = result.t_samples
    u = result.surface_velocity
    q = result.log_slope
    rate = result.state_rate
    t_end = float(t[-1])
    thresholds = dict(Q_JAM=Q_JAM, Q_FLOW=Q_FLOW, Q_LEVEL=Q_LEVEL, RISE_MIN=RISE_MIN,
                      window_decades=WINDOW_DECADES,
                      min_window_start_relaxation_times=MIN_WINDOW_START,
                      resolution_factor=RESOLUTION_FACTOR)
    evidence = dict(t_end=t_end, relaxation_time=dyn.relaxation_time,
                    surface_velocity_start=float(result.states[0].surface_velocity),
                    surface_velocity_end=float(u[-1]), max_T_end=float(result.max_T[-1]),
                    thresholds=thresholds)
    if result.max_T[-1] == 0.0:
        return ArrestVerdict("jammed", "T = 0 at every depth: the layer has stopped exactly",
                             evidence)
    resolved = result.resolved & (u != 0)
    last = int(np.nonzero(resolved)[0][-1]) if resolved.any() else -1
    if last < 0:
        return ArrestVerdict("undecided", "the strain rate is below the integrator's "
                             "resolution at every sample; lower atol_rel", evidence)
    t_b = float(t[last])
    t_a = t_b * 10.0 ** (-WINDOW_DECADES)
    win = (t >= t_a * (1 - 1e-12)) & (t <= t_b)
    tw, uw, qw, rw = t[win], u[win], q[win], rate[win]
    evidence.update(
        window=[t_a, t_b],
        window_in_relaxation_times=[t_a / dyn.relaxation_time, t_b / dyn.relaxation_time],
        log_slope_start=float(qw[0]), log_slope_end=float(qw[-1]),
        log_slope_min=float(qw.min()), log_slope_max=float(qw.max()),
        profile_rate_end=float(rw[-1]), profile_rate_max=float(rw.max()),
        surface_velocity_exponent=_power_law_exponent(tw, uw),
        max_T_exponent=_power_law_exponent(tw, result.max_T[win]),
        velocity_resolved_to=t_b,
    )
    peak = float(np.max(np.abs(u[:last + 1])))
    depth = float(abs(uw[-1]) / peak) if peak > 0 else 0.0
    evidence.update(decay_from_peak=depth)
    steep = bool(np.all(qw <= Q_JAM) and qw[-1] <= qw[0] + RISE_MIN)
    same_sign = bool(np.all(np.sign(uw) == np.sign(uw[0])))
    if (t_a < MIN_WINDOW_START * dyn.relaxation_time and steep and same_sign
            and depth <= DEEP_DECAY
            and t_a >= DEEP_WINDOW_START * dyn.relaxation_time):
        until = ("until it dropped below the integrator's resolution at" if last < t.size - 1
                 else "by t_end =")
        return ArrestVerdict(
            "jammed",
            f"u(H) fell to {depth:.2g} of its peak, decaying like t^{qw[-1]:.3g} (faster "
            f"than t^{Q_JAM:g}), {until} {t_b / dyn.relaxation_time:.3g} relaxation "
            "times: a deep, fast arrest no flowing layer shows", evidence)
    if t_a < MIN_WINDOW_START * dyn.relaxation_time:
        resolution_limited = last < t.size - 1
        return ArrestVerdict(
            "undecided",
            (f"the strain rate fell below the integrator's resolution at "
             f"{t_b / dyn.relaxation_time:.3g} relaxation times, before a verdict window "
             f"could start at {MIN_WINDOW_START:g}; lower atol_rel") if resolution_limited
            else (f"horizon too short: the window starts at "
                  f"{t_a / dyn.relaxation_time:.3g} relaxation times, fewer than "
                  f"{MIN_WINDOW_START:g}; raise t_end above "
                  f"{MIN_WINDOW_START * 10 ** WINDOW_DECADES * dyn.relaxation_time:.3g}"),
            evidence)
    if not same_sign:
        return ArrestVerdict("undecided", "the surface velocity changes sign in the window",
                             evidence)
    if steep:
        return ArrestVerdict(
            "jammed",
            f"u(H) decays like t^{qw[-1]:.2f} at the end, faster than t^{Q_JAM:g} over the "
            "whole window and not recovering: past the marginal law u ∝ 1/t, on the "
            "jamming branch (T ~ 1/t², u ~ t⁻³ asymptotically)", evidence)
    if (abs(qw[-1]) <= Q_FLOW and rw[-1] <= Q_FLOW
            and abs(qw[-1]) <= abs(qw[0]) + SETTLED_SLACK and rw[-1] <= rw[0] + SETTLED_SLACK):
        return ArrestVerdict(
            "flowing",
            f"u(H) = {uw[-1]:.4g} and the strain-rate profile change by less than "
            f"{Q_FLOW:g} per e-fold of time at t_end, and less and less: a steady flow",
            evidence)
    if (Q_LEVEL <= qw[-1] <= 0.0 and qw[-1] - qw[0] >= RISE_MIN
            and np.all(np.diff(qw) >= -TREND_SLACK)):
        return ArrestVerdict(
            "flowing",
            f"the decay of u(H) slows from t^{qw[0]:.2f} to t^{qw[-1]:.2f} across the window: "
            f"slower than the marginal law u ∝ 1/t by more than {Q_LEVEL + 1:g} and "
            "levelling off towards a steady flow", evidence)
    return ArrestVerdict(
        "undecided",
        f"u(H) decays like t^{qw[-1]:.3g} at the end (between t^{Q_JAM:g}, jamming, and "
        f"steady, |q| ≤ {Q_FLOW:g}); the horizon is too short to tell, raise t_end",
        evidence)



#: Level of χ / tanh μζ that marks a depth as arrested for :func:`jamming_front`.
FRONT_LEVEL = 1e-2


def jamming_front(result: EvolveResult, level=FRONT_LEVEL, heights=(0.0, 0.25, 0.5, 0.75)):
    """When the distance to yield χ/tanh μζ first falls below ``level`` at given heights.

    Jamming is Δ reaching the yield value Λ tanh μζ (χ → 0). The paper's picture is that
    it happens first at the base, where Δ is largest, and propagates upwards.

    Parameters
    ----------
    result : EvolveResult
    level : float
        Threshold on χ / tanh μζ (0 < level < 1).
    heights : sequence of float
        Relative heights y/H (nodes nearest to them are used).

    Returns
    -------
    dict
        ``level``, ``y_over_H`` (the nodes used), ``t`` (crossing times, inf if not
        reached by t_end), ``base_first`` (crossing times non-decreasing upwards and the
        base reached), ``base_is_closest_to_yield`` (χ smallest at the base at every
        sample).
    """
    dyn = result.dyn
    rel = result.chi_samples[:, :-1] / dyn.tanh
    x = dyn.y[:-1] / dyn.H
    nodes = sorted({int(np.argmin(np.abs(x - h))) for h in heights})
    below = rel < level
    t_cross = np.array([result.t_samples[np.argmax(below[:, i])] if below[:, i].any()
                        else math.inf for i in range(rel.shape[1])])
    reached = np.isfinite(t_cross)
    # Base first: the crossing times never decrease upwards; nodes not yet reached (inf)
    # may only lie above the reached ones (compared, not subtracted: inf − inf is NaN).
    ordered = np.where(reached, t_cross, math.inf)
    monotone = bool(reached[0] and np.all(ordered[1:] >= ordered[:-1]))
    return dict(level=level, y_over_H=x[nodes].tolist(), t=t_cross[nodes].tolist(),
                base_first=monotone,
                base_is_closest_to_yield=bool(np.all(np.argmin(rel, axis=1) == 0)))
