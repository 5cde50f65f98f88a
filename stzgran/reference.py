"""Independent high-order reference for the steady nonlocal profile on an incline.

Shares no discretisation with :mod:`stzgran.numerics.steady` (no mesh, kernel matrix or
quadrature of it is used): it exists to measure that solver's errors. ρg = 1; lengths in
the unit of ℓ; u(0) = 0, du/dy = 2 ε̇.

Formulation
-----------
With ζ = tan θ, τ = tanh(μζ), c = cosh(μζ), g = E0 (σ/α)^{1/3}, σ = (H − y) sin θ and
A = γζτ (:func:`stzgran.physics.linear_gain`), write ε̇ = a φ, ω = a ψ, ψ = ζ K[φ],
b = a^{2/3}, K the kernel (1/2ℓ) e^{−|y−y'|/ℓ} on [0, H]. The per-depth equation
ε̇^{2/3} = g (s − c ε̇/(γω)) becomes, for Δ = φ/(γψ) = m³,

    m³ + β m² = τ,   β = b (γψ)^{2/3} / (g c),                              (1)

one positive root. With δ = τ − Δ = β m², φ = γψΔ = A K[φ] − γψδ. Let e1 be the
kernel's exact principal eigenfunction on [0, H] (K e1 = κ1 e1, e1 = cos(k(y − H/2)),
tan(kH/2) = 1/(kℓ)) and split φ = e1 + χ with ∫ e1 χ dy = 0. Then

    χ − A K[χ] − (A κ1 − 1) e1 + γ ψ δ(ψ, b) = 0,   ψ = ζ (κ1 e1 + K[χ]).    (2)

K is never applied to e1 numerically, and the defect A κ1(H) − 1, which is O(H/H_stop − 1)
near the threshold, is evaluated in 40-digit arithmetic: the discretisation and rounding
errors are then relative to χ, and b keeps its relative accuracy as H → H_stop (b → 0
linearly). Because K is symmetric and K e1 = κ1 e1, errors of size ε in the stored values
of e1 change b only by O(ε b).

Nyström discretisation: :mod:`stzgran.reference_nystrom`. Newton's method on (2) with
the bordered normalisation row; fields at any y from the Nyström interpolant of (2).

Cross-check (route ``"bvp"``)
----------------------------
scipy ``solve_bvp`` on the ODE form ψ − ℓ²ψ'' = ζφ with Robin conditions ℓψ' = ψ at
y = 0 and ℓψ' = −ψ at y = H, state [ψ, ℓ dψ/dy, ∫φ dy] in t, unknown parameter b and the
normalisation ∫_0^H φ dy = H (a different normalisation from the Nyström route).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stzgran.errors import InputError
from stzgran.parameters import STZParameters
from stzgran.physics import check_angle, hstop_exact, linear_gain, stress_ratio
from stzgran.reference_nystrom import (
    _gauss, _integral_from_base, _interpolate, _kernel_rows, _mesh, _Mesh, _Points,
)

#: Refinement ladder: (nodes per element p, surface grading ratio in t, base grading
#: ratio in y). Measured at 24° (1.1 … 1e4 H_stop), against p = 28: relative errors
#: ≤ 2e-11 at p = 8, ≤ 1e-14 at p = 12; convergence is geometric in p.
LADDER = ((8, 0.35, 1.6), (12, 0.35, 1.6), (16, 0.35, 1.6), (20, 0.35, 1.6), (24, 0.35, 1.6))
_NEWTON_STEP_TOL = 1e-15
_NEWTON_MAX = 60
#: Rounding floor of the relative error estimates (a few ulps of the assembled sums).
_FLOOR = 2e-15


# ---------------------------------------------------------------------------- problem


@dataclass(frozen=True)
class _Problem:
    theta_deg: float
    H: float
    zeta: float
    sin_t: float
    A: float
    tau: float
    cosh: float
    gamma: float
    ell: float
    E0: float
    alpha: float
    hstop: float
    k: float
    kappa1: float
    defect: float


def _defect(A, H, ell):
    """A κ1(H) − 1 to full double precision (40-digit evaluation of the eigenvalue)."""
    try:
        import mpmath
    except ImportError:  # pragma: no cover - mpmath ships with the test extra
        mpmath = None
    from scipy.optimize import brentq
    beta = H / (2.0 * ell)
    x = brentq(lambda x: x * math.sin(x) - beta * math.cos(x), 0.0, math.pi / 2,
               xtol=1e-16, rtol=1e-15)
    if mpmath is None:
        z = 2.0 * x * ell / H
        return A / (1.0 + z * z) - 1.0, x
    with mpmath.workdps(40):
        # Newton polish of x sin x = β cos x from the double root (quadratic: 2 steps).
        beta = mpmath.mpf(H) / (2 * mpmath.mpf(ell))
        x = mpmath.mpf(x)
        for _ in range(3):
            s, c = mpmath.sin(x), mpmath.cos(x)
            x -= (x * s - beta * c) / (s + x * c + beta * s)
        z = 2 * x * mpmath.mpf(ell) / mpmath.mpf(H)
        return float(mpmath.mpf(A) / (1 + z * z) - 1), float(x)


def _problem(theta_deg, H, params: STZParameters) -> _Problem:
    check_angle(theta_deg)
    if not (isinstance(H, (int, float)) and math.isfinite(H) and H > 0):
        raise InputError(f"layer height H must be finite and positive, got {H!r}")
    zeta = float(stress_ratio(theta_deg))
    A = float(linear_gain(zeta, params))
    hstop = float(hstop_exact(theta_deg, params))
    if not H > hstop:
        raise InputError(f"H = {H:g} ≤ H_stop(θ = {theta_deg:g}°) = {hstop:.6g}: the layer "
                         "is jammed and has no flowing profile; give H > H_stop")
    defect, x = _defect(A, float(H), params.ell)
    k = 2.0 * x / H
    mz = params.mu * zeta
    return _Problem(float(theta_deg), float(H), zeta, math.sin(math.radians(theta_deg)), A,
                    math.tanh(mz), math.cosh(mz), params.gamma, params.ell, params.E0,
                    params.alpha, hstop, k, 1.0 / (1.0 + (k * params.ell) ** 2), defect)


def _cubic_root(beta, tau):
    """Positive root m of m³ + β m² = τ (β of any sign), by Newton from an upper bound."""
    beta = np.asarray(beta, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        up_pos = np.minimum(np.cbrt(tau), np.where(beta > 0, np.sqrt(tau / beta), np.inf))
    m = np.where(beta >= 0, up_pos, -beta + np.cbrt(tau))
    for _ in range(100):
        f = m * m * (m + beta) - tau
        step = f / (m * (3.0 * m + 2.0 * beta))
        m = m - step
        if np.all(np.abs(step) <= 1e-16 * m):
            break
    return m


def _local_relations(prob: _Problem, psi, b, g):
    """Δ, δ = τ − Δ and the derivatives of G = γψδ for nodes with rate coefficient g > 0."""
    gp = prob.gamma * psi
    beta1 = np.cbrt(gp) ** 2 / (g * prob.cosh)
    beta = b * beta1
    m = _cubic_root(beta, prob.tau)
    delta = beta * m * m
    dd = 3.0 * m ** 3 / (3.0 * m + 2.0 * beta)  # ∂δ/∂β
    dG_dpsi = prob.gamma * (delta + (2.0 / 3.0) * beta * dd)
    dG_db = gp * dd * beta1
    return m ** 3, delta, dG_dpsi, dG_db


def _rate_coefficient(prob: _Problem, z):
    """g = E0 (σ/α)^{1/3} at depth z = H − y (σ = z sin θ)."""
    return prob.E0 * np.cbrt(np.asarray(z) * prob.sin_t / prob.alpha)

# --------------------------------------------------------------------- Nyström solve


def _eigenfunction(prob: _Problem, pts: _Points):
    """The kernel's principal eigenfunction cos(k (y − H/2)) (unit value at mid-height)."""
    return np.cos(prob.k * np.where(pts.y <= 0.5 * prob.H, pts.y - 0.5 * prob.H,
                                    0.5 * prob.H - pts.z))


@dataclass(frozen=True)
class _Level:
    """One Nyström solve: mesh, solution (χ at nodes, b) and Newton record."""
    mesh: _Mesh
    chi: np.ndarray
    b: float
    iterations: int
    residual: float


def _residual(prob, W, e1, g, chi, b, jac=False):
    Wchi = W @ chi
    psi = prob.zeta * (prob.kappa1 * e1 + Wchi)
    _, delta, dG_dpsi, dG_db = _local_relations(prob, psi, b, g)
    R = chi - prob.A * Wchi - prob.defect * e1 + prob.gamma * psi * delta
    if not jac:
        return R, psi
    J = (dG_dpsi * prob.zeta - prob.A)[:, None] * W
    J[np.diag_indices_from(J)] += 1.0
    return R, psi, J, dG_db


def _start_threshold(prob, mesh, e1, g):
    """χ = 0 and b from the projection of (2) on e1 (first-order perturbation theory)."""
    from scipy.optimize import brentq
    psi = prob.zeta * prob.kappa1 * e1
    lhs = prob.defect * np.dot(mesh.q, e1 * e1)

    def f(b):
        return np.dot(mesh.q, e1 * prob.gamma * psi * _local_relations(prob, psi, b, g)[1]) - lhs

    hi = 1e-3
    while f(hi) < 0 and hi < 1e12:
        hi *= 10.0
    return np.zeros_like(e1), brentq(f, 0.0, hi, xtol=1e-300, rtol=1e-14)


def _start_local(prob, mesh, e1):
    """The thick-layer closed form ε̇ = (E0 K)^{3/2} √(σ/α), scaled to ⟨e1, φ⟩ = ⟨e1, e1⟩."""
    K = prob.cosh * (prob.tau - 1.0 / (prob.gamma * prob.zeta))
    rate = (prob.E0 * K) ** 1.5 * np.sqrt(mesh.nodes.z * prob.sin_t / prob.alpha)
    a = np.dot(mesh.q, e1 * rate) / np.dot(mesh.q, e1 * e1)
    return rate / a - e1, a ** (2.0 / 3.0)


def _newton(prob, mesh, W, e1, g, chi, b):
    """Damped Newton on (2) bordered by ⟨e1, χ⟩ = 0; returns (χ, b, iterations, |R|).

    The factorisation (SuperLU: single-threaded, so its cost does not depend on how busy
    the machine's BLAS threads are) is kept while it still divides the residual by 10
    per step (chord iteration) and refreshed otherwise.
    """
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    n = chi.size
    row = mesh.q * e1 / np.dot(mesh.q, e1 * e1)
    M = np.zeros((n + 1, n + 1))
    M[n, :n] = row

    def norm(R, c):
        return max(np.max(np.abs(R)), abs(c))

    R, psi = _residual(prob, W, e1, g, chi, b)
    res, lu = norm(R, row @ chi), None
    for it in range(1, _NEWTON_MAX + 1):
        fresh = lu is None
        if fresh:
            R, psi, J, dG_db = _residual(prob, W, e1, g, chi, b, jac=True)
            M[:n, :n] = J
            M[:n, n] = dG_db
            lu = splu(csc_matrix(M))
        step = lu.solve(-np.append(R, row @ chi))
        lam = 1.0
        while lam > 1e-6:
            chi_n, b_n = chi + lam * step[:n], b + lam * step[n]
            R_n, psi_n = _residual(prob, W, e1, g, chi_n, b_n)
            res_n = norm(R_n, row @ chi_n)
            if np.all(psi_n > 0) and np.all(np.isfinite(R_n)) and res_n < (1 - 1e-4 * lam) * res:
                break
            lam *= 0.5
        else:
            if fresh:           # no descent even along the Newton direction: converged
                return chi, b, it, res
            lu = None
            continue
        small = (np.max(np.abs(lam * step[:n])) <= _NEWTON_STEP_TOL * np.max(np.abs(e1 + chi_n))
                 and abs(lam * step[n]) <= _NEWTON_STEP_TOL * abs(b_n))
        if lam < 1.0 or res_n > 0.1 * res:
            lu = None
        chi, b, R, res = chi_n, b_n, R_n, res_n
        if small or res == 0.0:
            return chi, b, it, res
    return chi, b, _NEWTON_MAX, res


def _solve_level(prob, spec, previous: _Level | None):
    mesh = _mesh(prob.H, prob.ell, *spec)
    W = _kernel_rows(prob.H, prob.ell, mesh, mesh.nodes)
    e1 = _eigenfunction(prob, mesh.nodes)
    g = _rate_coefficient(prob, mesh.nodes.z)
    if previous is not None:
        starts = [(_interpolate(previous.mesh, previous.chi, mesh.nodes.t, mesh.nodes.s),
                   previous.b)]
    else:
        near = prob.defect < 0.5 * (prob.A - 1.0) / prob.A  # closer to H_stop than to H = ∞
        starts = [_start_threshold(prob, mesh, e1, g), _start_local(prob, mesh, e1)]
        if not near:
            starts.reverse()
    best = None
    for chi0, b0 in starts:
        chi, b, it, res = _newton(prob, mesh, W, e1, g, chi0, b0)
        cand = _Level(mesh, chi, b, it, res)
        if best is None or res < best.residual:
            best = cand
        if res < 1e-12:
            break
    return best


# ------------------------------------------------------------------------ public API


def _at(prob: _Problem, y) -> _Points:
    y = np.atleast_1d(np.asarray(y, dtype=float))
    if np.any(~np.isfinite(y)) or np.any((y < 0) | (y > prob.H)):
        raise InputError(f"heights y must lie in [0, H = {prob.H:g}]")
    z = np.where(y >= 0.5 * prob.H, prob.H - y, prob.H - y)
    t = np.sqrt(z / prob.H)
    s = (y / prob.H) / (1.0 + t)
    return _Points(t, s, y, z)


def _fields(prob: _Problem, level: _Level, pts: _Points):
    """φ, ψ, Δ at points (Nyström interpolation of (2))."""
    W = _kernel_rows(prob.H, prob.ell, level.mesh, pts)
    psi = prob.zeta * (prob.kappa1 * _eigenfunction(prob, pts) + W @ level.chi)
    g = _rate_coefficient(prob, pts.z)
    Delta = np.zeros_like(psi)
    pos = g > 0
    Delta[pos] = _local_relations(prob, psi[pos], level.b, g[pos])[0]
    return prob.gamma * psi * Delta, psi, Delta

_QUANTITIES = ("u_surface", "T_base", "Delta_base")


@dataclass(frozen=True)
class ReferenceResult:
    """Reference steady profile of a layer of height H on a plane inclined at θ.

    Attributes
    ----------
    theta_deg, H : float
        Angle (degrees) and layer height (length unit of ℓ).
    hstop : float
        Exact H_stop(θ) (:func:`stzgran.physics.hstop_exact`).
    u_surface : float
        u(H), velocity at the free surface (ρg = 1 units; u(0) = 0, du/dy = 2 ε̇).
    T_base : float
        T(0), granular temperature at the base.
    Delta_base : float
        Δ(0), STZ bias at the base (dimensionless).
    error_estimate : dict
        Relative error estimates of the three, ``{"u_surface": …, "T_base": …,
        "Delta_base": …}``: the change between the last two rungs of the ladder (the error
        of the coarser one, spectral convergence makes the finer one's far smaller), never
        below the rounding floor _FLOOR.
    ladder : tuple of dict
        Each rung solved: ``{"p", "N", "elements", "u_surface", "T_base", "Delta_base",
        "newton_iterations"}``.
    digits : int
        Digits asked for; ``status`` is ``"converged"`` when every estimate ≤ 10^−digits,
        ``"tolerance-not-met"`` otherwise.
    b : float
        Amplitude variable b = a^{2/3}, a the scale of ε̇ = a φ with ∫ e1 φ = ∫ e1².
    defect : float
        A κ1(H) − 1 (40-digit evaluation): b/defect tends to
        :func:`threshold_coefficient` as H → H_stop.
    """

    theta_deg: float
    H: float
    hstop: float
    u_surface: float
    T_base: float
    Delta_base: float
    error_estimate: dict
    ladder: tuple
    digits: int
    status: str
    b: float
    defect: float
    method: str = "nystrom"
    _prob: _Problem = field(default=None, repr=False, compare=False)
    _level: _Level = field(default=None, repr=False, compare=False)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    def fields(self, y) -> dict:
        """Profiles at heights y (array_like, shape (n,), 0 ≤ y ≤ H).

        Returns ``{"y", "Delta", "T", "strain_rate", "omega", "u"}``, arrays of shape (n,)
        (Nyström interpolation: as accurate as the nodal values).
        """
        prob, lev = self._prob, self._level
        pts = _at(prob, y)
        phi, psi, Delta = _fields(prob, lev, pts)
        a = lev.b ** 1.5
        T = np.cbrt(pts.z * prob.sin_t / prob.alpha) ** 2 * lev.b * np.cbrt(phi) ** 2
        phi_nodes = _eigenfunction(prob, lev.mesh.nodes) + lev.chi
        u = 2.0 * a * _integral_from_base(lev.mesh, phi_nodes, pts)
        return {"y": pts.y, "Delta": Delta, "T": T, "strain_rate": a * phi,
                "omega": a * psi, "u": u}

    def Delta(self, y):
        """Δ(y), STZ bias (dimensionless)."""
        return self.fields(y)["Delta"]

    def T(self, y):
        """T(y), granular temperature."""
        return self.fields(y)["T"]

    def strain_rate(self, y):
        """ε̇(y) (du/dy = 2 ε̇)."""
        return self.fields(y)["strain_rate"]

    def u(self, y):
        """u(y), velocity (u(0) = 0)."""
        return self.fields(y)["u"]


def _quantities(prob: _Problem, level: _Level) -> dict:
    ends = _Points(np.array([0.0, 1.0]), np.array([1.0, 0.0]),
                   np.array([prob.H, 0.0]), np.array([0.0, prob.H]))
    phi, _, Delta = _fields(prob, level, ends)
    phi_nodes = _eigenfunction(prob, level.mesh.nodes) + level.chi
    T0 = np.cbrt(prob.H * prob.sin_t / prob.alpha) ** 2 * level.b * np.cbrt(phi[1]) ** 2
    return {"u_surface": 2.0 * level.b ** 1.5 * float(np.dot(level.mesh.q, phi_nodes)),
            "T_base": float(T0), "Delta_base": float(Delta[1])}


def reference_profile(theta_deg, H, params: STZParameters, *, digits: int = 12,
                      ladder=LADDER) -> ReferenceResult:
    """Solve the steady nonlocal problem to ``digits`` correct digits, with estimates.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees), above the Coulomb angle.
    H : float
        Layer height (length unit of ℓ), H > H_stop(θ).
    params : STZParameters
    digits : int
        Relative accuracy asked, 10^−digits, for u(H), T(0) and Δ(0).
    ladder : sequence of (p, surface_ratio, base_ratio)
        Rungs tried in order (each starts from the previous solution); stops at the first
        rung whose estimate meets the target.

    Returns
    -------
    ReferenceResult
    """
    H = float(H)
    prob = _problem(theta_deg, H, params)
    target = 10.0 ** (-digits)
    rungs, previous, values = [], None, []
    estimate = {k: math.inf for k in _QUANTITIES}
    for spec in ladder:
        level = _solve_level(prob, spec, previous)
        vals = _quantities(prob, level)
        rungs.append({"p": spec[0], "N": level.mesh.nodes.t.size,
                      "elements": level.mesh.elements, **vals,
                      "newton_iterations": level.iterations})
        if values:
            estimate = {k: max(abs(vals[k] - values[-1][k]) / abs(vals[k]), _FLOOR)
                        for k in _QUANTITIES}
        values.append(vals)
        previous = level
        if len(values) >= 2 and max(estimate.values()) <= target:
            break
    status = "converged" if max(estimate.values()) <= target else "tolerance-not-met"
    return ReferenceResult(prob.theta_deg, H, prob.hstop, values[-1]["u_surface"],
                           values[-1]["T_base"], values[-1]["Delta_base"], estimate,
                           tuple(rungs), int(digits), status, previous.b, prob.defect,
                           _prob=prob, _level=previous)


def reference_quantities(theta_deg, H, params: STZParameters, *, digits: int = 12) -> dict:
    """``{"u_surface", "T_base", "Delta_base", "error_estimate", "status"}`` of
    :func:`reference_profile` (plain floats and strings, for tables and sidecars)."""
    r = reference_profile(theta_deg, H, params, digits=digits)
    return {"u_surface": r.u_surface, "T_base": r.T_base, "Delta_base": r.Delta_base,
            "error_estimate": dict(r.error_estimate), "status": r.status}


def threshold_coefficient(theta_deg, params: STZParameters) -> float:
    """lim b/(A κ1 − 1) as H → H_stop, from first-order perturbation theory.

    Projecting (2) on e1 with χ → 0 and δ ≈ β τ^{2/3} (b → 0) gives
    b/(A κ1 − 1) → ∫ e1² dy / ∫ e1 (γζκ1 e1)^{5/3} τ^{2/3}/(g c) dy at H = H_stop, with
    κ1 = 1/A there. Evaluated by adaptive quadrature (scipy quad, H − y = w³ removing the
    g ∝ (H − y)^{1/3} singularity): independent of the Nyström discretisation.
    """
    from scipy.integrate import quad

    zeta = float(stress_ratio(theta_deg))
    A = float(linear_gain(zeta, params))
    H = float(hstop_exact(theta_deg, params))
    if not math.isfinite(H):
        raise InputError(f"θ = {theta_deg:g}° is at or below the Coulomb angle: no threshold")
    k = 2.0 * math.sqrt(A - 1.0) / (2.0 * params.ell)   # kℓ = q at the threshold
    mz = params.mu * zeta
    coef = params.E0 * (math.sin(math.radians(theta_deg)) / params.alpha) ** (1.0 / 3.0)
    mode = quad(lambda w: 3.0 * w * math.cos(k * (0.5 * H - w ** 3)) ** (8.0 / 3.0) / coef,
                0.0, H ** (1.0 / 3.0), epsabs=0.0, epsrel=1e-13, limit=200)[0]
    norm = 0.5 * H + math.sin(k * H) / (2.0 * k)
    return norm * math.cosh(mz) / ((params.gamma * zeta / A) ** (5.0 / 3.0)
                                   * math.tanh(mz) ** (2.0 / 3.0) * mode)
