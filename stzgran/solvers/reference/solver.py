"""Independent high-order reference for the steady nonlocal profile on an incline.

It exists to measure the errors of :mod:`stzgran.solvers.steady` and shares no
discretisation with it (no mesh, kernel matrix, quadrature or solver of it is used). Units:
ρg = 1, lengths in the unit of ℓ, u(0) = 0 and du/dy = 2 ε̇.

Use :func:`reference_profile` (θ, H, parameters, ``digits``) → :class:`ReferenceResult`:
u(H), T(0), Δ(0), their relative error estimates, the refinement ladder, and the profiles
at any heights (:meth:`ReferenceResult.fields`).

- The formulation (the per-depth algebra, and the split of the strain-rate shape around
  the kernel's exact principal mode, which keeps full relative accuracy of the amplitude
  as H → H_stop) is in :mod:`stzgran.solvers.reference.model`.
- The discretisation: Gauss–Legendre spectral elements in t, y = H(1 − t²), graded
  towards the surface and the base, with product integration of the kernel
  (:mod:`stzgran.solvers.reference.nystrom`). Newton's method on the bordered system (2) of
  :mod:`stzgran.solvers.reference.model`; fields at any y from the Nyström interpolant.
- The estimate: each rung of :data:`LADDER` (p nodes per element) starts from the previous
  solution; the estimate is the relative change between the last two rungs (the error of
  the coarser one: convergence is geometric in p), never below :data:`_FLOOR`.
- Independent checks (solve_bvp on the ODE form; the threshold amplitude by quadrature):
  :mod:`stzgran.solvers.reference.bvp`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stzgran.errors import InputError
from stzgran.model.stz import check_rates
from stzgran.parameters import STZParameters
from stzgran.status import Status
from stzgran.solvers.reference.model import (
    _eigenfunction, _local_relations, _Problem, _problem, _rate_coefficient,
)
from stzgran.solvers.reference.nystrom import (
    _integral_from_base, _interpolate, _kernel_rows, _mesh, _Mesh, _Points,
)

#: Refinement ladder: (nodes per element p, surface grading ratio in t, base grading
#: ratio in y). Measured at 24° (1.1 … 1e4 H_stop), against p = 28: relative errors
#: ≤ 2e-11 at p = 8, ≤ 1e-14 at p = 12; convergence is geometric in p.
LADDER = ((8, 0.35, 1.6), (12, 0.35, 1.6), (16, 0.35, 1.6), (20, 0.35, 1.6), (24, 0.35, 1.6))
#: Newton stops when a step changes χ and b by less than this (relative).
_NEWTON_STEP_TOL = 1e-15
_NEWTON_MAX = 60
#: A rung whose final residual of (2) (O(1) terms, at rounding ~1e-16 when converged)
#: exceeds this did not converge: its values are not used for an estimate.
_RESIDUAL_TOL = 1e-12
#: Rounding floor of the relative error estimates (a few ulps of the assembled sums).
_FLOOR = 2e-15


# --------------------------------------------------------------------- Nyström solve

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
    lo_value, hi_value = f(0.0), f(hi)
    if not (np.isfinite(lo_value) and np.isfinite(hi_value) and lo_value * hi_value <= 0):
        return None  # no bracket (extreme rates): the local start is tried alone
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
        starts = [start for start in starts if start is not None]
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


def _at(prob: _Problem, y, depth=None) -> _Points:
    y = np.atleast_1d(np.asarray(y, dtype=float))
    if np.any(~np.isfinite(y)) or np.any((y < 0) | (y > prob.H)):
        raise InputError(f"heights y must lie in [0, H = {prob.H:g}]")
    if depth is None:
        z = prob.H - y             # exact near the surface (Sterbenz), where it matters
    else:
        z = np.atleast_1d(np.asarray(depth, dtype=float))
        if z.shape != y.shape or np.any(~np.isfinite(z)) or np.any((z < 0) | (z > prob.H)):
            raise InputError(f"depths must match the heights and lie in [0, H = {prob.H:g}]")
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
        Exact H_stop(θ) (:func:`stzgran.model.stz.hstop_exact`).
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
        "newton_iterations", "newton_residual"}``. A rung whose Newton residual exceeds
        _RESIDUAL_TOL ends the ladder with infinite estimates.
    digits : int
        Digits asked for; ``status`` is :attr:`Status.CONVERGED` when every estimate ≤ 10^−digits,
        :attr:`Status.TOLERANCE_NOT_MET` otherwise (``ok`` False).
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
    def ok(self) -> bool:
        """Every estimate met the digits asked for."""
        return self.status == Status.CONVERGED

    def fields(self, y, depth=None) -> dict:
        """Profiles at heights y (array_like, shape (n,), 0 ≤ y ≤ H).

        ``depth`` (shape of y), if given, is H − y to full relative precision: near the
        surface a height rounds to H long before its depth is negligible (at depth
        1e-12 H, y holds it to 1e-4), and fields that vary there (Δ, ε̇ near H_stop) are
        then compared at the right depth.

        Returns ``{"y", "Delta", "T", "strain_rate", "omega", "u"}``, arrays of shape (n,)
        (Nyström interpolation: as accurate as the nodal values).
        """
        prob, lev = self._prob, self._level
        pts = _at(prob, y, depth)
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
    return {"u_surface": float(2.0 * level.b ** 1.5 * np.dot(level.mesh.q, phi_nodes)),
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
        Relative accuracy asked, 10^−digits, for u(H), T(0) and Δ(0) (1 … 16; above 14
        the rounding floor _FLOOR = 2e-15 makes the status ``"tolerance-not-met"``).
    ladder : sequence of (p, surface_ratio, base_ratio)
        Rungs tried in order (each starts from the previous solution); stops at the first
        rung whose estimate meets the target.

    Returns
    -------
    ReferenceResult
    """
    if not (isinstance(digits, int) and 1 <= digits <= 16) or not ladder:
        raise InputError(f"digits must be an integer from 1 to 16 and the ladder non-empty, "
                         f"got digits = {digits!r}")
    H = float(H)
    check_rates(theta_deg, params)  # the model's domain: beyond it the rates overflow
    prob = _problem(theta_deg, H, params)
    target = 10.0 ** (-digits)
    rungs, previous, values = [], None, []
    estimate = {k: math.inf for k in _QUANTITIES}
    for spec in ladder:
        level = _solve_level(prob, spec, previous)
        vals = _quantities(prob, level)
        rungs.append({"p": spec[0], "N": level.mesh.nodes.t.size,
                      "elements": level.mesh.elements, **vals,
                      "newton_iterations": level.iterations,
                      "newton_residual": level.residual})
        if level.residual > _RESIDUAL_TOL:
            # Newton did not converge on this rung: no estimate, and do not go on from it.
            estimate = {k: math.inf for k in _QUANTITIES}
            values.append(vals)
            previous = level
            break
        if values:
            estimate = {k: max(abs(vals[k] - values[-1][k]) / abs(vals[k]), _FLOOR)
                        for k in _QUANTITIES}
        values.append(vals)
        previous = level
        if len(values) >= 2 and max(estimate.values()) <= target:
            break
    status = Status.CONVERGED if max(estimate.values()) <= target else Status.TOLERANCE_NOT_MET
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
