"""Steady profiles of a layer on a rough incline, local (H ≫ ℓ) and nonlocal.

The steady equations (Λ = 1)
----------------------------
With ζ = tan θ, s = sinh(μζ), c = cosh(μζ), σ(y) = (H − y) sin θ and ρg = 1, a flowing
steady state satisfies ε̇ = E0 √T (s − Δ c), Δ = ε̇/(γω) and α T^{3/2} = σ ε̇, with
ω = ζ K_ℓ[ε̇] (ω0 = σ ε̇ / P = ζ ε̇). Eliminating T = (σ ε̇/α)^{2/3} and Δ leaves, per depth,

    ε̇^{2/3} = g(y) (s − c ε̇ / (γ ω)),    g(y) = E0 (σ(y)/α)^{1/3},        (1)

a nonlinear integral equation for ε̇ that always has the jammed solution ε̇ ≡ 0.

Amplitude-scaled formulation
----------------------------
Write ε̇ = a φ with φ of unit mean (∫_0^H φ dy = H, so a = u(H)/(2H) is the depth-averaged
strain rate) and ω = a ψ, ψ = ζ K_ℓ[φ]. Then Δ = φ/(γψ) does not depend on a, and (1)
becomes, with b = a^{2/3},

    b φ^{2/3} = g (s − c φ / (γ ψ)).                                       (2)

(2) is regular in b: at b = 0 it is the linear eigenproblem φ = γζ tanh(μζ) K_ℓ[φ] whose
solvability is H = H_stop (physics.hstop_exact). The flowing branch b > 0 therefore
reaches b = 0 with a simple root at H_stop instead of collapsing onto the trivial solution
ε̇ ≡ 0, and sign(b) is a well-conditioned flow/jam predicate. With w = φ^{1/3} (so
φ^{2/3} = w²) the discrete equations per node are

    E1_i:  (b_i / g_i) w_i² + c w_i³ / (γ ψ_i) − s = 0      (nodes with g_i > 0),
           w_N = 0                                           (the free surface, σ = 0),
    E2_i:  (A ψ)_i − ζ (M w³)_i = 0                          (kernel as P1 elements),
    E3_i:  b_i − b_{i−1} = 0                                 (b is one number),
    E4_i:  Q_{i+1} − Q_i − h_i (w_i³ + w_{i+1}³)/2 = 0,  Q_0 = 0,  Q_N = H   (unit mean).

A = M + ℓ²S + ℓB and M are the tridiagonal matrices of
:class:`stzgran.discretisation.kernel.KernelOperator`. The scalar b is carried as a constant
nodal field (E3) and the mean as a running integral Q (E4), the classical trick of
boundary-value solvers for unknown parameters and integral constraints: every equation
then couples neighbouring nodes only, the Newton Jacobian is banded (3 sub- and 6
super-diagonals with the unknowns interleaved as (Q, b, ψ, w) per node), and each Newton
step is one O(N) banded LU solve with partial pivoting (LAPACK gbsv). Pivoting keeps the
step well defined at b = 0 itself, where the Jacobian with respect to (w, ψ) alone is
singular (the shape's scale is free there); the bordered system is not.

Newton is damped (Armijo backtracking, steps keeping w, ψ > 0) and starts from the local
closed form or, near H_stop, from the kernel's principal eigenfunction with b from
first-order perturbation theory, each polished by three Picard sweeps. If both fail
(measured: only within ~0.1° of the Coulomb angle, H ≳ 5 H_stop) it continues in H from
1.5 H_stop.

For b > 0 the physical fields follow: a = b^{3/2}, ε̇ = a w³, ω = a ψ, Δ = w³/(γψ),
T = (σ ε̇/α)^{2/3}, u(y) = ∫_0^y 2ε̇ dy' (trapezoid rule on the nodes).

Validity of b < 0
-----------------
Below the discrete threshold the Newton branch continues to b < 0; that is the smooth
continuation of the discrete system (2), not a physical state. It stays regular while
|b| is small compared with g at the last interior node (the continuum problem has no
b < 0 solution: there φ would grow as 1/(H − y) near the surface), which is the
neighbourhood of H_stop where a root finder needs it (measured: converges down to
0.5 H_stop for 18° ≤ θ ≤ 85° at N = 100 and 1000).

The imposed w_N = 0 represents the surface layer of width ~ b³ (where φ drops from the
eigenfunction's value to 0) by one mesh interval; this perturbs the discrete threshold
by O(h_N), which is O(N⁻²) on the graded and composite meshes and O(N⁻¹) on a uniform
one (measured: the root of b(H) approaches hstop_exact with slopes −2.00 and −1.00).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg.lapack import dgbsv as _gbsv
from scipy.linalg.lapack import dgttrf as _gttrf, dgttrs as _gttrs

from stzgran.errors import InputError
from stzgran.discretisation.kernel import KernelOperator
from stzgran.discretisation.mesh import (Mesh, check_grid_size, make_mesh, trapezoid_weights,
                                  uniform_mesh)
from stzgran.parameters import STZParameters
from stzgran.model.stz import (
    check_angle, check_rates, hstop_exact, kernel_principal_eigenvalue, local_profile,
    stress_ratio,
)

#: Default number of mesh intervals. Measured relative errors of u(H), T(0), Δ(0) at this N
#: (θ = 24°, benchmarks/profile_convergence.py): ≤ 1.4e-6 for H = 5, 40, 400; ≤ 4e-6 at
#: 1.5 H_stop; ≤ 2e-4 at 1.01 H_stop, where the amplitude itself is ~1e-4 of H = 5's.
DEFAULT_N = 1000
#: Default mesh: refined at the base (ℓ-wide kernel layer) and graded at the surface.
DEFAULT_MESH = "composite"
#: Newton stops when every scaled residual (dimensionless, O(1) quantities) is below this.
NEWTON_TOL = 1e-10
#: Newton iteration cap (quadratic convergence needs ≲ 10 from the default start).
MAX_NEWTON_ITER = 60
#: Sufficient-decrease constant of the Armijo backtracking line search.
_ARMIJO = 1e-4
#: Smallest damping factor tried before the line search gives up.
_MIN_DAMPING = 2.0 ** -30
#: Fraction of the distance to the boundary w = 0 or ψ = 0 that one step may cover
#: (keeps w and ψ positive; a negative w could satisfy E1 on a spurious branch).
_TO_BOUNDARY = 0.9
#: Lower and upper bandwidths of the interleaved Jacobian (see _AmplitudeSystem).
_BAND = (3, 6)
#: Fixed-point iteration cap of the Picard baseline.
MAX_PICARD_ITER = 20000
#: Picard's naive "jammed" heuristic: amplitude below this fraction of the initial one.
#: Only the baseline uses it; the real solvers decide flow by the exact criterion.
PICARD_DECAY = 1e-8
#: Newton iterations of the per-node cubic in the Picard baseline (monotone from above).
_CUBIC_ITER = 60

#: Picard sweeps that polish the local start before Newton (each O(N)).
_GUESS_SWEEPS = 3

#: Above this fraction of the way from H_stop to the thick-layer limit (in linear gain),
#: Newton starts from the local solution rather than from the threshold mode.
_THRESHOLD_START = 0.5

#: Fields compared by :func:`local_deviation` (those of the paper's Fig. 1).
_DEVIATION_FIELDS = ("Delta", "T", "u")
#: Calibration height for C(θ): at least this many ℓ, …
_CALIBRATION_ELLS = 200.0
#: … this many boundary-layer lengths ℓ_bl, …
_CALIBRATION_LAYERS = 25.0
#: … and this many H_stop (D·H/ℓ is within 2 % of its limit there in the measurements).
_CALIBRATION_HSTOPS = 10.0
#: Mesh intervals of the calibration solve (C(θ) to ~1e-4 relative on the composite mesh).
_CALIBRATION_N = 1000
#: Safety factor on the asymptotic estimate C ℓ/H (see local_deviation_estimate).
_DEVIATION_SAFETY = 1.25

#: Continuation in H (fallback) starts at this multiple of H_stop, …
_CONTINUATION_START = 1.5
#: … with a first height ratio of …
_CONTINUATION_FACTOR = 1.5
#: … never below this ratio, …
_CONTINUATION_MIN_FACTOR = 1.01
#: … and at most this many steps.
_CONTINUATION_MAX_STEPS = 200

MODELS = ("auto", "local", "nonlocal")


# --------------------------------------------------------------------------- results


@dataclass
class AmplitudeResult:
    """Solution of the amplitude-scaled steady problem (2) at one height.

    Attributes
    ----------
    theta_deg, H : float
        Angle (degrees) and layer height.
    b : float
        b = a^{2/3}, a = mean strain rate = u(H)/(2H). Positive on the flowing branch,
        it crosses zero with a simple root at the discrete H_stop and is negative
        (continuation only, not a physical state) below it.
    mesh : Mesh
        The nodes, shape (N + 1,).
    phi : ndarray, shape (N + 1,)
        Shape of the strain rate, φ = ε̇ / a (unit trapezoid mean).
    psi : ndarray, shape (N + 1,)
        ψ = ω / a = ζ K_ℓ[φ].
    status : str
        ``"converged"`` or a failure: ``"max-iterations"``, ``"line-search-failed"``,
        ``"singular-jacobian"``, ``"diverged"``.
    iterations : int
        Newton iterations performed.
    residual : float
        Max-norm of the scaled residual of (E1–E4) at the returned point.
    message : str
        One line on what happened.
    """

    theta_deg: float
    H: float
    b: float
    mesh: Mesh
    phi: np.ndarray
    psi: np.ndarray
    status: str
    iterations: int
    residual: float
    message: str

    @property
    def N(self) -> int:
        return self.mesh.N

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def flows(self) -> bool:
        """Converged with b > 0 (the discrete problem has a flowing state)."""
        return self.converged and self.b > 0.0


@dataclass
class SteadyProfile:
    """A steady profile of an inclined layer; arrays have shape (n,) on the nodes ``y``.

    Attributes
    ----------
    theta_deg, H : float
        Angle (degrees) and layer height (length unit of ℓ).
    y : ndarray
        Node heights above the base, 0 … H.
    Delta : ndarray
        STZ bias Δ = ε̇/(γω); NaN where the layer is jammed (any Δ is then steady).
    T : ndarray
        Granular temperature.
    strain_rate : ndarray
        ε̇ (du/dy = 2 ε̇).
    omega : ndarray
        Nonlocal creation rate ω (= ζ ε̇ in the local model).
    u : ndarray
        Velocity, u(0) = 0.
    status : str
        ``"converged"`` (flowing steady state found), ``"jammed"`` (H ≤ H_stop by the
        exact criterion: no flowing steady state), or a failure status.
    iterations : int
        Solver iterations (0 for closed forms).
    residual : float
        Final scaled residual (0 for closed forms).
    message : str
        One line on what happened.
    method : str
        ``"nonlocal"``, ``"local"`` (closed form) or a baseline's name.
    N : int
        Number of mesh intervals.
    mesh_kind : str
        Kind of mesh.
    b : float
        Amplitude variable b = (u(H)/2H)^{2/3} (NaN for the closed form and baselines).
    hstop : float
        The exact H_stop(θ) used for the jammed decision.
    local_deviation : float
        Estimated deviation of the local closed form from the nonlocal profile
        (:func:`local_deviation_estimate`); NaN if not computed.
    """

    theta_deg: float
    H: float
    y: np.ndarray
    Delta: np.ndarray
    T: np.ndarray
    strain_rate: np.ndarray
    omega: np.ndarray
    u: np.ndarray
    status: str
    iterations: int
    residual: float
    message: str
    method: str
    N: int
    mesh_kind: str
    b: float = math.nan
    hstop: float = math.nan
    local_deviation: float = math.nan
    extra: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return self.status in ("converged", "jammed")

    @property
    def flows(self) -> bool:
        return self.status == "converged"

    def summary(self) -> dict:
        """Per-profile metadata for sidecars (scalars only)."""
        return {
            "theta_deg": self.theta_deg, "H": self.H, "status": self.status,
            "model": self.method, "iterations": self.iterations, "residual": self.residual,
            "N": self.N, "mesh": self.mesh_kind, "b": self.b, "hstop": self.hstop,
            "local_deviation_estimate": self.local_deviation,
            "local_deviation_measured": self.extra.get("local_deviation_measured", math.nan),
            "message": self.message,
            "u_surface": float(self.u[-1]), "T_base": float(self.T[0]),
            "Delta_base": float(self.Delta[0]),
        }


# ------------------------------------------------------------------------- the system


def _rate_coefficient(sigma, params: STZParameters):
    """g = E0 (σ/α)^{1/3}, shape of sigma."""
    return params.E0 * np.cbrt(np.maximum(sigma, 0.0) / params.alpha)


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
        sinh(μζ), cosh(μζ), γ and ζ.
    op : KernelOperator
        The P1 kernel on the same nodes.
    """

    def __init__(self, g, s, c, gamma, zeta, op: KernelOperator):
        self.g = np.asarray(g, dtype=float)
        self.n = self.g.size
        self.s, self.c, self.gamma, self.zeta = float(s), float(c), float(gamma), float(zeta)
        #: Bagnold coefficient K = s − c/(γζ) (> 0 iff θ > Φ) and linear gain A = γζ s/c.
        self.bagnold = self.s - self.c / (self.gamma * self.zeta)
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
        return x, "diverged", 0, res
    for it in range(1, max_iter + 1):
        if res <= tol:
            return x, "converged", it - 1, res
        dx = system.newton_step(x, F)
        if dx is None or not np.all(np.isfinite(dx)):
            return x, "singular-jacobian", it, res
        lam = system.max_step(x, dx)
        merit = float(F @ F)
        while True:
            x_try = x + lam * dx
            F_try = system.residual(x_try)
            merit_try = float(F_try @ F_try)
            if np.isfinite(merit_try) and merit_try <= (1.0 - 2.0 * _ARMIJO * lam) * merit:
                break
            lam *= 0.5
            if lam < _MIN_DAMPING:
                return x, "line-search-failed", it, res
        x, F = x_try, F_try
        res = float(np.max(np.abs(F)))
    if res <= tol:
        return x, "converged", max_iter, res
    return x, "max-iterations", max_iter, res


# ------------------------------------------------------------------- initial guesses


def _positive_cubic_root(quad, cubic, rhs):
    """The positive root w of quad·w² + cubic·w³ = rhs (cubic > 0, rhs > 0, any quad).

    f(w) = quad·w² + cubic·w³ − rhs has f(0) < 0 and exactly one positive root, beyond
    which f is increasing and convex; Newton's method from any point above the root
    therefore decreases monotonically to it. The start is the upper bound
    max(0, −quad/cubic) + (rhs/cubic)^{1/3}, tightened to √(rhs/quad) when quad > 0.
    ``quad = inf`` (a node with σ = 0) gives w = 0.
    """
    surface = ~np.isfinite(quad)
    quad = np.where(surface, 0.0, quad)
    w = np.maximum(0.0, -quad / cubic) + np.cbrt(rhs / cubic)
    with np.errstate(divide="ignore"):
        w = np.where(quad > 0, np.minimum(w, np.sqrt(rhs / np.where(quad > 0, quad, 1.0))), w)
    w = np.where(surface, 0.0, w)
    for _ in range(_CUBIC_ITER):
        f = quad * w * w + cubic * w ** 3 - rhs
        slope = 2.0 * quad * w + 3.0 * cubic * w * w
        step = np.where(surface, 0.0, f / np.where(surface, 1.0, slope))
        w = w - step
        if np.max(np.abs(step)) <= 4 * np.finfo(float).eps * max(1.0, float(np.max(w))):
            break
    return w


def _polish(system: _AmplitudeSystem, b, psi, sweeps, w):
    """Picard sweeps at fixed amplitude, then pack; w, ψ, b rescaled to a unit-mean φ.

    Each sweep solves E1 exactly at every node for w given (b, ψ), rescales to a
    unit-mean φ (E1 is invariant under φ → φ/λ, ψ → ψ/λ, b → b λ^{2/3}) and updates
    ψ = ζ K[w³].
    """
    inv_g = np.where(system.free, 1.0 / system.g_safe, np.inf)
    for _ in range(sweeps):
        w = _positive_cubic_root(b * inv_g, system.c / (system.gamma * psi), system.s)
        scale = system.mean(w ** 3)
        w, b = w / np.cbrt(scale), b * scale ** (2.0 / 3.0)
        psi = system.zeta * system.op.apply(w ** 3)
    return system.pack(w, psi, b)


def _unit_mean(system, phi):
    phi = np.where(system.free, np.maximum(phi, 0.0), 0.0)
    return phi / system.mean(phi)


def _local_shape(y, H):
    """The local (H ≫ ℓ) shape √(1 − y/H) of ε̇."""
    return np.sqrt(np.maximum(1.0 - y / H, 0.0))


def _local_guess(system: _AmplitudeSystem, sweeps):
    """Start from the local closed form: its shape and b, ψ = ζ K[φ], then Picard sweeps.

    The local solution has ε̇ = ε̇(0) √(1 − y/H), mean (2/3) ε̇(0), so its b is
    (2/3)^{2/3} g(0) K(ζ) with K(ζ) = s − c/(γζ) (needs K > 0, θ above the Coulomb
    angle). Starting Newton with b > 0 matters: from a start with b < 0 far above H_stop
    the near-surface nodes grow without bound (see "Validity of b < 0").
    """
    phi = _unit_mean(system, _local_shape(system.mesh.y, system.H))
    psi = system.zeta * system.op.apply(phi)
    b = (2.0 / 3.0) ** (2.0 / 3.0) * float(system.g[0]) * system.bagnold
    return _polish(system, b, psi, sweeps, np.cbrt(phi))


def _threshold_shape(y, H, ell, kappa):
    """The principal eigenfunction cos(k(y − H/2)) of K_ℓ on [0, H] (unnormalised).

    It is the exact shape at b = 0 (H = H_stop); κ1 = 1/(1 + k²ℓ²) is the principal
    eigenvalue (:func:`stzgran.model.stz.kernel_principal_eigenvalue`).
    """
    k = math.sqrt(1.0 / kappa - 1.0) / ell
    return np.cos(k * (y - H / 2.0))


def _threshold_guess(system: _AmplitudeSystem, sweeps):
    """Start near H_stop: the eigenfunction φ0 and b from first-order perturbation theory.

    Projecting (2), written as φ = A K[φ] − (γζ/c) b K[φ] φ^{2/3}/g with A = γζ tanh(μζ),
    on the (self-adjoint) kernel's principal eigenfunction φ0 (K[φ0] = κ1 φ0) gives

        b ≈ s (A κ1 − 1) ∫φ0² dy / ∫(φ0^{8/3}/g) dy,

    exact to first order in A κ1 − 1 and of the right sign on both sides of H_stop. The
    integrals use the nodes with g > 0 (the integrand ~ (H − y)^{-1/3} is integrable).
    The start is then polished by Picard sweeps at fixed b, as in :func:`_polish`.
    """
    mesh = system.mesh
    kappa = kernel_principal_eigenvalue(mesh.H, system.op.ell)
    phi0 = _unit_mean(system, _threshold_shape(mesh.y, mesh.H, system.op.ell, kappa))
    free = system.free
    num = float(system.weights @ phi0 ** 2)
    den = float(np.sum((system.weights * phi0 ** (8.0 / 3.0))[free] / system.g[free]))
    b = system.s * (system.gain * kappa - 1.0) * num / den
    psi = system.zeta * system.op.apply(phi0)
    return _polish(system, b, psi, sweeps, np.cbrt(phi0))


def _interpolated_guess(system, previous: AmplitudeResult):
    """Continuation: a previous solution's shape mapped onto this mesh in y/H."""
    eta = previous.mesh.y / previous.mesh.H
    phi = _unit_mean(system, np.interp(system.mesh.y / system.H, eta, previous.phi))
    psi = system.zeta * system.op.apply(phi)
    # b ∝ H^{1/3} in the thick-layer limit (b^{3/2} = mean rate ∝ √H).
    return system.pack(np.cbrt(phi), psi, previous.b * (system.H / previous.H) ** (1.0 / 3.0))


# ------------------------------------------------------------------------ public API


def _check_height(H):
    try:
        H = float(H)
    except (TypeError, ValueError):
        raise InputError(f"layer height H must be a number, got {H!r}") from None
    if not (math.isfinite(H) and H > 0):
        raise InputError(f"layer height H must be finite and positive, got {H!r}")
    return H


def _resolve_mesh(H, N, mesh, mesh_kind, ell) -> Mesh:
    if mesh is not None:
        if not math.isclose(mesh.H, H, rel_tol=1e-12):
            raise InputError(f"mesh height {mesh.H} differs from H = {H}")
        return mesh
    check_grid_size(N)
    check_height_over_ell(H, ell)
    return make_mesh(mesh_kind, H, int(N), ell=ell)


def check_height_over_ell(H: float, ell: float) -> None:
    """InputError unless H/ℓ lies in :data:`H_OVER_ELL_RANGE` (the meshes' resolvable range)."""
    ratio = H / ell
    if not H_OVER_ELL_RANGE[0] <= ratio <= H_OVER_ELL_RANGE[1]:
        raise InputError(
            f"H/ℓ = {ratio:.3g} (H = {H:g}, ℓ = {ell:g}) is outside {H_OVER_ELL_RANGE[0]:g} … "
            f"{H_OVER_ELL_RANGE[1]:g}, the range a mesh of up to 200000 intervals resolves in "
            "double precision; choose H or ℓ so that H/ℓ lies in it")


#: Layer heights, in units of ℓ, that the meshes resolve for every N up to the CLI's
#: largest (200000): measured, the composite mesh (base layer ~ℓ) keeps its nodes
#: distinct for 1e-9 ≤ H/ℓ ≤ 1e10 and loses them at 1e-12 and 1e12 (N = 200000).
H_OVER_ELL_RANGE = (1e-9, 1e10)


def _system_for(theta_deg, mesh: Mesh, params: STZParameters, sigma=None,
                match_threshold=False):
    """The discrete system on a mesh; ``match_threshold`` moves its threshold onto the exact one.

    With ``match_threshold`` the weakening coefficient c = cosh(μζ) of E1 is multiplied by
    κ_h/κ1, the discrete over the exact principal kernel eigenvalue at this H
    (:func:`discrete_threshold_eigenvalue`, :func:`physics.kernel_principal_eigenvalue`).
    At b = 0 the discrete equations are the eigenproblem G κ_h = 1 (G = γζ s/c the
    linear gain), so the factor makes the discrete threshold the exact H_stop. The factor
    is 1 + O(h²) and smooth in h: the scheme stays consistent of second order, but the
    O(h²) threshold shift, amplified by 1/(H/H_stop − 1) in u(H), is gone.
    """
    zeta = float(stress_ratio(theta_deg))
    if sigma is None:
        sigma = (mesh.H - mesh.y) * math.sin(math.radians(theta_deg))
    mz = check_rates(theta_deg, params)
    op = KernelOperator(mesh, params.ell)
    g = _rate_coefficient(sigma, params)
    c = math.cosh(mz)
    if match_threshold:
        c *= (discrete_threshold_eigenvalue(op, g > 0.0)
              / kernel_principal_eigenvalue(mesh.H, params.ell))
    return _AmplitudeSystem(g, math.sinh(mz), c, params.gamma, zeta, op)


#: Shift-invert iterations for the discrete principal eigenvectors (the shift, the exact
#: eigenvalue, is O(h²) from the discrete one, so each iteration gains ~ a factor h²).
_EIGEN_ITER = 2


def discrete_threshold_eigenvalue(op: KernelOperator, free) -> float:
    """κ_h: the largest eigenvalue of A⁻¹ M D, the discrete kernel at b = 0.

    At b = 0 the discrete equations are φ_i = (γs/c) ψ_i on the free nodes, φ = 0 where
    σ = 0 (D = diag(free)), and A ψ = ζ M φ: the layer is at its discrete threshold when
    the gain G = γζ s/c equals 1/κ_h. The right (A ψ = λ M D ψ) and left
    (A v = λ D M v) eigenvectors come from shift-invert iteration with the exact eigenvalue
    1/κ1 as shift and the exact eigenfunction as start, O(N) per iteration; λ = 1/κ_h is
    their two-sided quotient vᵀAψ / vᵀMDψ, stationary in both vectors, with vᵀAψ summed as
    ℓ² Σ (Δv Δψ)/h + vᵀMψ + ℓ(v₀ψ₀ + v_Nψ_N): every term is positive-definite in form, so
    the quotient does not suffer the cancellation of entries ~ℓ²/h_N (which near H_stop,
    amplified by 1/(H/H_stop − 1), would dominate the error of u(H) at large N).

    Parameters
    ----------
    op : KernelOperator
        Kernel on the mesh, N + 1 nodes.
    free : ndarray of bool, shape (N + 1,)
        Nodes with σ > 0.
    """
    mesh = op.mesh
    kappa = kernel_principal_eigenvalue(mesh.H, op.ell)
    shift = 1.0 / kappa
    d = np.asarray(free, dtype=float)
    a_off, a_diag, _ = op.helmholtz
    m_off, m_diag, _ = op.mass
    # (A − shift·M D): column j of M D is column j of M times d_j.
    diag = a_diag - shift * m_diag * d
    lower = a_off - shift * m_off * d[:-1]  # entry (i + 1, i)
    upper = a_off - shift * m_off * d[1:]   # entry (i, i + 1)
    dl, dd, du, du2, ipiv, info = _gttrf(lower, diag, upper)
    if info != 0:
        return kappa  # singular shift: the discrete eigenvalue is the exact one
    psi = _threshold_shape(mesh.y, mesh.H, op.ell, kappa)
    v = psi.copy()
    for _ in range(_EIGEN_ITER):
        psi, info_r = _gttrs(dl, dd, du, du2, ipiv, op.mass_product(d * psi))
        v, info_l = _gttrs(dl, dd, du, du2, ipiv, d * op.mass_product(v), trans="T")
        if info_r != 0 or info_l != 0 or not (np.all(np.isfinite(psi))
                                               and np.all(np.isfinite(v))):
            return kappa
        psi /= float(np.max(np.abs(psi)))
        v /= float(np.max(np.abs(v)))
    ell = op.ell
    form = (ell * ell * float(np.sum(np.diff(v) * np.diff(psi) / mesh.h))
            + float(v @ op.mass_product(psi)) + ell * (v[0] * psi[0] + v[-1] * psi[-1]))
    return float(v @ op.mass_product(d * psi)) / form


def _near_threshold(system) -> bool:
    """Whether the layer is closer to H_stop than to the thick-layer limit.

    Measured by the linear gain: (A κ1 − 1)/(A − 1) is 0 at H_stop and 1 for H → ∞.
    """
    gain = system.gain
    if gain <= 1.0:
        return True
    kappa = kernel_principal_eigenvalue(system.H, system.op.ell)
    return (gain * kappa - 1.0) / (gain - 1.0) <= _THRESHOLD_START


def _solve_system(system, tol, max_iter, initial, fallbacks=True):
    """Newton from the given start, then from the threshold mode and the local solution.

    The threshold start comes first near H_stop (see :func:`_near_threshold`), the local
    one first otherwise; each is the other's fallback.
    """
    starts = []
    if initial is not None:
        starts.append(("continuation", lambda: _interpolated_guess(system, initial)))
    if not fallbacks:
        starts = starts[:1]
    threshold = ("threshold mode", lambda: _threshold_guess(system, _GUESS_SWEEPS))
    local = [] if system.bagnold <= 0 else \
        [("local solution", lambda: _local_guess(system, _GUESS_SWEEPS))]
    if fallbacks or not starts:
        starts += [threshold] + local if _near_threshold(system) else local + [threshold]
    total = 0
    attempts = []
    best = None
    for name, make in starts:
        x, status, its, res = _newton(system, make(), tol, max_iter)
        total += its
        attempts.append(f"{name}: {status} after {its} iterations, residual {res:.2g}")
        if best is None or res < best[3]:
            best = (x, status, its, res, name)
        if status == "converged":
            return x, status, total, res, f"Newton from the {name} converged in {its} iterations"
    x, status, _, res, name = best
    return x, status, total, res, "Newton failed; " + "; ".join(attempts)


def steady_amplitude(theta_deg, H, params: STZParameters, N: int = DEFAULT_N, *,
                     mesh: Mesh | None = None, mesh_kind: str = DEFAULT_MESH,
                     tol: float = NEWTON_TOL, max_iter: int = MAX_NEWTON_ITER,
                     initial: AmplitudeResult | None = None,
                     match_threshold: bool = False) -> AmplitudeResult:
    """Solve the amplitude-scaled steady problem (2): b = (mean ε̇)^{2/3} and the shape φ.

    This is the flow/jam predicate for root finders: b(H) is smooth and has a simple
    root at the discrete H_stop (which converges to :func:`stzgran.model.stz.hstop_exact`
    at O(N⁻²) on the graded and composite meshes); b > 0 means the layer flows. It never
    decides from "the amplitude looks small": b is computed at b = 0 as easily as
    anywhere else. Cost: O(N) per Newton step.

    Parameters
    ----------
    theta_deg : float
        Inclination in degrees, in (0, 90).
    H : float
        Layer height (> 0), length unit of ℓ.
    params : STZParameters
    N : int
        Number of mesh intervals (ignored when ``mesh`` is given).
    mesh : Mesh, optional
        Nodes to use instead of ``make_mesh(mesh_kind, H, N)``.
    mesh_kind : str
        ``"composite"`` (default), ``"graded"`` or ``"uniform"``.
    tol : float
        Newton tolerance on the max-norm of the scaled residual.
    max_iter : int
        Newton iteration cap per start.
    initial : AmplitudeResult, optional
        A solution at a nearby H (continuation start; tried first).
    match_threshold : bool
        Put the discrete threshold on the exact H_stop (see :func:`_system_for`); then
        b has its root at :func:`stzgran.model.stz.hstop_exact` itself.

    Returns
    -------
    AmplitudeResult
        Check ``status``: anything but ``"converged"`` is a failure and ``b`` is then
        the best iterate, not a solution.
    """
    check_angle(theta_deg)
    H = _check_height(H)
    mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
    result = _amplitude_on_mesh(theta_deg, mesh, params, tol, max_iter, initial, True,
                                match_threshold)
    if result.converged or initial is not None:
        return result
    continued = _continue_in_height(theta_deg, mesh, params, tol, max_iter, match_threshold)
    if continued is None:
        return result
    continued.iterations += result.iterations
    return continued


def _amplitude_on_mesh(theta_deg, mesh, params, tol, max_iter, initial, fallbacks,
                       match_threshold=False):
    system = _system_for(theta_deg, mesh, params, match_threshold=match_threshold)
    x, status, its, res, message = _solve_system(system, tol, max_iter, initial, fallbacks)
    _, b, psi, w = system.split(x)
    return AmplitudeResult(float(theta_deg), mesh.H, float(b[0]), mesh, w ** 3, psi.copy(),
                           status, its, res, message)


def _continue_in_height(theta_deg, mesh: Mesh, params, tol, max_iter, match_threshold=False):
    """Natural continuation in H from near H_stop, where the threshold start is reliable.

    Used only when both direct starts fail (measured: within ~0.1° of the Coulomb angle,
    H ≳ 5 H_stop). Heights grow geometrically by a factor that doubles its exponent after
    a success and is square-rooted after a failure; intermediate meshes are of the same
    kind and size. Returns None if continuation is impossible or stalls.
    """
    hstop = float(hstop_exact(theta_deg, params))
    H = mesh.H
    H_cur = _CONTINUATION_START * hstop
    if not (math.isfinite(hstop) and H_cur < H):
        return None

    def mesh_at(height):
        if height >= H:
            return mesh
        if mesh.kind in ("uniform", "graded", "composite"):
            return make_mesh(mesh.kind, height, mesh.N, ell=params.ell)
        return Mesh(mesh.y * (height / H), height, mesh.kind, mesh.grading)

    prev = _amplitude_on_mesh(theta_deg, mesh_at(H_cur), params, tol, max_iter, None, True,
                              match_threshold)
    total, steps = prev.iterations, 0
    factor = _CONTINUATION_FACTOR
    while prev.converged and steps < _CONTINUATION_MAX_STEPS:
        H_next = min(H, H_cur * factor)
        trial = _amplitude_on_mesh(theta_deg, mesh_at(H_next), params, tol, max_iter, prev,
                                   False, match_threshold)
        total += trial.iterations
        steps += 1
        if trial.converged:
            prev, H_cur = trial, H_next
            if H_cur >= H:
                trial.iterations = total
                trial.message = (f"Newton by continuation in H from {_CONTINUATION_START:g} "
                                 f"H_stop converged ({steps} steps, {total} iterations)")
                return trial
            factor = factor ** 2
        else:
            factor = math.sqrt(factor)
            if factor < _CONTINUATION_MIN_FACTOR:
                break
    return None


def _trapezoid_cumulative(y, f):
    out = np.zeros_like(f)
    out[1:] = np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(y))
    return out


def _jammed_profile(theta_deg, H, mesh, method, hstop, message):
    zero = np.zeros_like(mesh.y)
    return SteadyProfile(float(theta_deg), H, mesh.y, np.full_like(mesh.y, np.nan), zero,
                         zero.copy(), zero.copy(), zero.copy(), "jammed", 0, 0.0, message,
                         method, mesh.N, mesh.kind, hstop=hstop)


def _profile_from_amplitude(amp: AmplitudeResult, params: STZParameters, hstop) -> SteadyProfile:
    mesh = amp.mesh
    y = mesh.y
    sigma = (amp.H - y) * math.sin(math.radians(amp.theta_deg))
    a = amp.b ** 1.5
    rate = a * amp.phi
    omega = a * amp.psi
    Delta = amp.phi / (params.gamma * amp.psi)
    T = np.cbrt(sigma * rate / params.alpha) ** 2
    u = _trapezoid_cumulative(y, 2.0 * rate)
    return SteadyProfile(amp.theta_deg, amp.H, y, Delta, T, rate, omega, u, "converged",
                         amp.iterations, amp.residual, amp.message, "nonlocal", mesh.N,
                         mesh.kind, b=amp.b, hstop=hstop)


def steady_profile(theta_deg, H, params: STZParameters, N: int = DEFAULT_N, *,
                   model: str = "nonlocal", mesh: Mesh | None = None,
                   mesh_kind: str = DEFAULT_MESH, tol: float = NEWTON_TOL,
                   model_tol: float | None = None, max_iter: int = MAX_NEWTON_ITER,
                   initial: AmplitudeResult | None = None,
                   match_threshold: bool = False) -> SteadyProfile:
    """Steady profile Δ, T, ε̇, ω, u of a layer of height H on a plane inclined at θ.

    The layer is ``"jammed"`` (zero rate and temperature, Δ undefined) when
    H ≤ H_stop(θ) by the exact criterion :func:`stzgran.model.stz.hstop_exact`
    (equivalently γζ tanh(μζ) κ1(H) ≤ 1): it has no flowing steady state there.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees, in (0, 90)).
    H : float
        Layer height (> 0).
    params : STZParameters
    N : int
        Mesh intervals.
    model : {"nonlocal", "local", "auto"}
        ``"nonlocal"``: the Newton solver of the module docstring. ``"local"``: the
        closed form of :func:`stzgran.model.stz.local_profile` (H ≫ ℓ limit; still jammed
        below H_stop). ``"auto"``: local where :func:`local_deviation_estimate` ≤
        ``model_tol``, nonlocal otherwise.
    mesh, mesh_kind : optional
        Nodes, or the kind of mesh to build (see :func:`steady_amplitude`).
    tol : float
        Newton tolerance (scaled residual).
    model_tol : float, optional
        Accuracy asked of the local model under ``"auto"`` (required then).
    max_iter : int
        Newton cap per start.
    initial : AmplitudeResult, optional
        Continuation start for Newton.
    match_threshold : bool
        Discretisation whose threshold is the exact H_stop (see :func:`_system_for`).

    Returns
    -------
    SteadyProfile
        ``status`` is ``"converged"``, ``"jammed"`` or a failure (then the fields are
        the last iterate's and must not be used).
    """
    if model not in MODELS:
        raise InputError(f"unknown model {model!r}; use one of {', '.join(MODELS)}")
    check_rates(theta_deg, params)
    H = _check_height(H)
    if model == "auto" and (model_tol is None or not model_tol > 0):
        raise InputError("model 'auto' needs a positive tolerance model_tol")
    hstop = float(hstop_exact(theta_deg, params))
    if H <= hstop:
        # A jammed layer needs nodes only to write its zero fields on: a layer too thin
        # (or too thick) for the refined mesh gets them on the uniform one.
        try:
            mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
        except InputError:
            check_grid_size(N)
            mesh = uniform_mesh(H, int(N))
    else:
        mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
    if H <= hstop:
        # The exact criterion, never the size of an iterate: no flowing state exists.
        if math.isinf(hstop):
            why = f"θ = {theta_deg:g}° is at or below the Coulomb angle: no layer flows"
        else:
            why = (f"H = {H:g} ≤ H_stop(θ = {theta_deg:g}°) = {hstop:.6g}: "
                   "no flowing steady state")
        return _jammed_profile(theta_deg, H, mesh, "nonlocal" if model == "auto" else model,
                               hstop, why)
    deviation = math.nan
    if model == "auto":
        deviation = local_deviation_estimate(theta_deg, H, params)
        model = "local" if deviation <= model_tol else "nonlocal"
    if model == "local":
        loc = local_profile(theta_deg, H, mesh.y, params)
        return SteadyProfile(float(theta_deg), H, mesh.y, loc.Delta, loc.T, loc.strain_rate,
                             loc.omega, loc.u, "converged", 0, 0.0,
                             "closed-form local solution (H ≫ ℓ limit)", "local", mesh.N,
                             mesh.kind, hstop=hstop, local_deviation=deviation)
    amp = steady_amplitude(theta_deg, H, params, mesh=mesh, tol=tol, max_iter=max_iter,
                           initial=initial, match_threshold=match_threshold)
    if amp.converged and amp.b > 0.0:
        prof = _profile_from_amplitude(amp, params, hstop)
        prof.extra["local_deviation_measured"] = local_deviation(prof, params)
    elif amp.converged:
        prof = _jammed_profile(theta_deg, H, mesh, "nonlocal", hstop, "")
        prof.status = "unresolved-threshold"
        prof.message = (f"H = {H:g} exceeds H_stop = {hstop:.6g} but on this N = {mesh.N} "
                        f"mesh the discrete threshold lies above H (b = {amp.b:.3g}); "
                        "increase N")
    else:
        prof = _profile_from_amplitude(amp, params, hstop) if amp.b > 0 else \
            _jammed_profile(theta_deg, H, mesh, "nonlocal", hstop, "")
        prof.status, prof.message = amp.status, amp.message
    prof.iterations, prof.residual, prof.b = amp.iterations, amp.residual, amp.b
    prof.local_deviation = deviation
    return prof


def local_deviation(profile: SteadyProfile, params: STZParameters) -> float:
    """Measured deviation of the local closed form from a profile (e.g. a nonlocal one).

    D = max over X ∈ {Δ, T, u} of ∫|X − X_local| dy / ∫|X_local| dy (trapezoid rule on
    the profile's nodes): the relative L1 distance over the depth of the three fields of
    the paper's Fig. 1. For H ≫ ℓ it is C(θ) ℓ/H (see :func:`local_deviation_estimate`).
    0 when both are jammed.
    """
    if not profile.flows:
        return 0.0
    loc = local_profile(profile.theta_deg, profile.H, profile.y, params)
    if not loc.flows:
        return math.inf
    weights = trapezoid_weights(profile.y)
    worst = 0.0
    for name in _DEVIATION_FIELDS:
        mine, theirs = getattr(profile, name), getattr(loc, name)
        worst = max(worst, float(weights @ np.abs(mine - theirs)) / float(weights @ np.abs(theirs)))
    return worst


def boundary_layer_length(theta_deg, params: STZParameters) -> float:
    """Relaxation length ℓ_bl = ℓ/√(1 − r) of the nonlocal fields towards the local ones.

    Linearising the uniform-stress steady equation K f^{2/3} = s − c f/(γζ K_ℓ[f]) about
    f = 1 gives η = r K_ℓ[η] with r = (c/γζ) / (2K/3 + c/γζ) < 1, whose solutions decay as
    exp(−√(1 − r) y/ℓ). r → 1 (ℓ_bl → ∞) at the Coulomb angle, where K → 0. Returns inf
    for θ ≤ Φ.
    """
    zeta = float(stress_ratio(theta_deg))
    mz = params.mu * zeta
    bagnold = math.sinh(mz) - math.cosh(mz) / (params.gamma * zeta)
    if bagnold <= 0:
        return math.inf
    weak = math.cosh(mz) / (params.gamma * zeta)
    r = weak / (2.0 * bagnold / 3.0 + weak)
    return params.ell / math.sqrt(1.0 - r)


def _calibration_height(theta_deg, params: STZParameters) -> float:
    """H_ref for measuring C(θ): deep in the ℓ/H regime (see _CALIBRATION_* constants)."""
    return max(_CALIBRATION_ELLS * params.ell,
               _CALIBRATION_LAYERS * boundary_layer_length(theta_deg, params),
               _CALIBRATION_HSTOPS * float(hstop_exact(theta_deg, params)))


@functools.lru_cache(maxsize=64)
def _deviation_constant(theta_deg, params: STZParameters) -> float:
    """C(θ) = D(H_ref) H_ref/ℓ, measured on one nonlocal solve at H_ref; inf on failure."""
    H_ref = _calibration_height(theta_deg, params)
    if not math.isfinite(H_ref):
        return math.inf
    prof = steady_profile(theta_deg, H_ref, params, _CALIBRATION_N, model="nonlocal")
    if not prof.flows:
        return math.inf
    return local_deviation(prof, params) * H_ref / params.ell


def local_deviation_estimate(theta_deg, H, params: STZParameters) -> float:
    """Estimated deviation D(H) of the local closed form from the nonlocal profile.

    The nonlocal fields differ from the local ones in layers of width ~ℓ_bl at the base
    (Δ up, ε̇ and T down: the kernel sees no material below y = 0) and ~ℓ at the surface
    (Δ → 0), so the relative L1 deviation :func:`local_deviation` behaves as C(θ) ℓ/H for
    H ≫ ℓ, ℓ_bl (measured slopes −1.00 ± 0.01 over H/ℓ = 100 … 3200 at 18°, 24°, 60°).
    C(θ) is measured once per angle and parameter set from a nonlocal solve at
    H_ref = max(200ℓ, 25ℓ_bl, 10 H_stop) (cached); the estimate is
    ``_DEVIATION_SAFETY · C ℓ/H``, the safety factor covering the slow drift of
    D·H/ℓ with H (≤ 2 % beyond H_ref at 18°). 0 for θ ≤ Φ (both models jam);
    inf if the calibration fails (then "auto" uses the nonlocal solver).

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees).
    H : float
        Layer height.
    params : STZParameters

    Returns
    -------
    float
        Estimated D, dimensionless.
    """
    check_angle(theta_deg)
    H = _check_height(H)
    if not math.isfinite(boundary_layer_length(theta_deg, params)):
        return 0.0
    return _DEVIATION_SAFETY * _deviation_constant(float(theta_deg), params) * params.ell / H


# ------------------------------------------------------------------- Picard baseline


def solve_picard(theta_deg, H, params: STZParameters, N: int = DEFAULT_N, *,
                 mesh: Mesh | None = None, mesh_kind: str = "uniform", kernel: str = "dense",
                 tol: float = 1e-8, max_iter: int = MAX_PICARD_ITER) -> SteadyProfile:
    """The straightforward baseline: fixed-point (Picard) iteration on ε̇.

    Each sweep computes ω = ζ K_ℓ[ε̇] and solves the local equation (1) for ε̇ at every
    node, starting from the local closed form (or, at or below the Coulomb angle, from the
    upper bound ε̇ = (g s)^{3/2}). The map is monotone, and near H_stop its linearisation
    has spectral radius → 1, so the number of sweeps grows without bound there; its
    stopping test (relative change ≤ ``tol``) also understates the error by 1/(1 − ρ).
    It is kept for benchmarks, not used by the command line.

    Parameters
    ----------
    theta_deg, H, params, N, mesh, mesh_kind
        As for :func:`steady_amplitude` (default mesh: uniform).
    kernel : {"dense", "fast"}
        ``"dense"``: the O(N²) product-integration matrix
        (:meth:`KernelOperator.dense_quadrature_matrix`); ``"fast"``: the O(N) operator.
    tol : float
        Stop when max |Δε̇| ≤ tol · max ε̇.
    max_iter : int
        Sweep cap.

    Returns
    -------
    SteadyProfile
        ``method`` ``"picard-dense"`` or ``"picard-fast"``; ``status`` ``"converged"``,
        ``"decayed"`` (the amplitude fell below ``PICARD_DECAY`` of its start: the naive
        "looks jammed" verdict, reported as such and not as a decision) or
        ``"max-iterations"``.
    """
    if kernel not in ("dense", "fast"):
        raise InputError(f"unknown kernel {kernel!r}; use 'dense' or 'fast'")
    check_angle(theta_deg)
    H = _check_height(H)
    mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
    system = _system_for(theta_deg, mesh, params)
    op = system.op
    if kernel == "dense":
        W = op.dense_quadrature_matrix()
        smooth = W.__matmul__
    else:
        smooth = op.apply
    sigma = (H - mesh.y) * math.sin(math.radians(theta_deg))
    g = system.g
    inv_g = np.where(system.free, 1.0 / system.g_safe, np.inf)
    bagnold = system.bagnold
    rate = (g * (bagnold if bagnold > 0 else system.s)) ** 1.5
    start = float(np.max(rate))
    status, it, change = "max-iterations", 0, math.inf
    omega = system.zeta * smooth(rate)
    for it in range(1, max_iter + 1):
        new = _positive_cubic_root(inv_g, system.c / (system.gamma * omega), system.s) ** 3
        top = float(np.max(new))
        change = float(np.max(np.abs(new - rate))) / top if top > 0 else 0.0
        rate = new
        omega = system.zeta * smooth(rate)
        if top < PICARD_DECAY * start:
            status = "decayed"
            break
        if change <= tol:
            status = "converged"
            break
    Delta = rate / (params.gamma * omega)
    T = np.cbrt(sigma * rate / params.alpha) ** 2
    u = _trapezoid_cumulative(mesh.y, 2.0 * rate)
    message = {"converged": f"Picard converged in {it} sweeps (relative change {change:.2g})",
               "decayed": f"amplitude decayed below {PICARD_DECAY:g} of its start after {it} sweeps",
               "max-iterations": f"Picard did not converge in {max_iter} sweeps "
                                 f"(relative change {change:.2g})"}[status]
    return SteadyProfile(float(theta_deg), H, mesh.y, Delta, T, rate, omega, u, status, it,
                         change, message, f"picard-{kernel}", mesh.N, mesh.kind,
                         hstop=float(hstop_exact(theta_deg, params)))
