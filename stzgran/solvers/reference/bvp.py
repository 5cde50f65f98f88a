"""Independent checks of :mod:`stzgran.solvers.reference`: solve_bvp on the ODE form, and the
first-order amplitude at the threshold by quadrature (:func:`threshold_coefficient`).

The kernel (1/2ℓ) e^{−|y−y'|/ℓ} on [0, H] is the Green's function of 1 − ℓ² d²/dy² with
the Robin conditions ℓψ' = ψ at y = 0 and ℓψ' = −ψ at y = H, so ψ = ζ K[φ] solves

    ψ − ℓ² ψ'' = ζ φ,    φ = γ ψ Δ(ψ, b),   Δ = m³, m³ + β m² = τ  (reference.py (1)).

This route shares with the Nyström one only that per-depth algebra: it discretises the ODE
(4th-order collocation with scipy's residual-controlled mesh adaptation) instead of the
integral, and normalises by the mean, ∫_0^H φ dy = H, so that u(H) = 2 b^{3/2} H. In
t (y = H(1 − t²), dy = −2Ht dt) the state [ψ, P = ℓ dψ/dy, Q = ∫_y^H φ dy'] obeys

    dψ/dt = −2Ht P/ℓ,   dP/dt = −2Ht (ψ − ζφ)/ℓ,   dQ/dt = 2Ht φ,

with P + ψ = 0, Q = 0 at t = 0 (surface) and P − ψ = 0, Q = H at t = 1 (base); b is the
unknown parameter. Near H_stop this plain form loses digits as 1/(H/H_stop − 1) (ψ − ζφ is
then a small difference of O(1) terms); the estimate, from two tolerances, says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.parameters import STZParameters
from stzgran.status import Status
from stzgran.errors import InputError
from stzgran.model.stz import hstop_exact, linear_gain, stress_ratio
from stzgran.solvers.reference.model import _cubic_root, _problem, _Problem

#: Collocation tolerances, tightened in turn (each run starts from the last); the estimate
#: is the change between the last two that converged. Measured: below ~1e-10 solve_bvp's
#: residual control stalls on rounding and runs out of nodes.
BVP_TOLERANCES = (1e-3, 1e-6, 1e-8, 1e-9, 1e-10)
#: Node cap of one solve_bvp run (a run that needs more has stalled on rounding).
_MAX_NODES = 8000
#: The change between the last two tolerances can understate the last run's error (the
#: runs share most of their mesh): measured up to 1.5x at 24°, 2 H_stop, tolerances 1e-8
#: and 1e-9, against the Nyström route. The estimate is this many times the change.
_SAFETY = 10.0
#: Rounding floor of the relative estimates.
_FLOOR = 1e-14
_KEYS = ("u_surface", "T_base", "Delta_base")


@dataclass(frozen=True)
class BVPResult:
    """u(H), T(0), Δ(0) from solve_bvp, with relative error estimates (dict) and status."""

    u_surface: float
    T_base: float
    Delta_base: float
    error_estimate: dict
    status: str
    nodes: int
    message: str
    ladder: tuple = ()


def _phi_and_derivatives(prob: _Problem, t, psi, b):
    """φ = γψΔ, ∂φ/∂ψ, ∂φ/∂b at points t (φ = 0 at the surface t = 0)."""
    z = prob.H * t * t
    g = prob.E0 * np.cbrt(z * prob.sin_t / prob.alpha)
    phi, dpsi, db = np.zeros_like(psi), np.zeros_like(psi), np.zeros_like(psi)
    ok = (g > 0) & (psi > 0)
    gp = prob.gamma * psi[ok]
    beta1 = np.cbrt(gp) ** 2 / (g[ok] * prob.cosh)
    beta = b * beta1
    m = _cubic_root(beta, prob.tau)
    Delta = m ** 3
    dd = 3.0 * m ** 3 / (3.0 * m + 2.0 * beta)          # ∂δ/∂β, δ = τ − Δ
    phi[ok] = gp * Delta
    dpsi[ok] = prob.gamma * Delta - gp * dd * (2.0 / 3.0) * beta / psi[ok]
    db[ok] = -gp * dd * beta1
    return phi, dpsi, db, ok


def _solve(prob: _Problem, tol, guess):
    from scipy.integrate import solve_bvp

    H, ell, zeta = prob.H, prob.ell, prob.zeta

    def f(t, Y, p):
        phi = _phi_and_derivatives(prob, t, Y[0], p[0])[0]
        j = -2.0 * H * t
        return np.vstack([j * Y[1] / ell, j * (Y[0] - zeta * phi) / ell, -j * phi])

    def jac(t, Y, p):
        phi, dpsi, db, _ = _phi_and_derivatives(prob, t, Y[0], p[0])
        j = -2.0 * H * t
        n = t.size
        dfdy = np.zeros((3, 3, n))
        dfdy[0, 1] = j / ell
        dfdy[1, 0] = j * (1.0 - zeta * dpsi) / ell
        dfdy[2, 0] = -j * dpsi
        dfdp = np.zeros((3, 1, n))
        dfdp[1, 0] = -j * zeta * db / ell
        dfdp[2, 0] = -j * db
        return dfdy, dfdp

    def bc(ya, yb, p):
        return np.array([ya[1] + ya[0], ya[2], yb[1] - yb[0], yb[2] - H])

    def bc_jac(ya, yb, p):
        dya = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
        dyb = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        return dya, dyb, np.zeros((4, 1))

    t, Y, b = guess
    return solve_bvp(f, bc, t, Y, p=[b], fun_jac=jac, bc_jac=bc_jac, tol=tol,
                     bc_tol=tol, max_nodes=_MAX_NODES)


def _initial_guess(prob: _Problem):
    """The thick-layer closed form far from H_stop, the threshold mode near it."""
    H, ell = prob.H, prob.ell
    # Nodes graded towards the surface (t → 0) and to the base layer (width ~ℓ/2H in t).
    t = np.unique(np.concatenate([np.geomspace(1e-6, 1.0, 60), [0.0],
                                  1.0 - np.geomspace(min(ell / (8 * H), 0.1), 0.5, 40)]))
    y = H * (1.0 - t * t)
    e1 = np.cos(prob.k * (y - 0.5 * H))
    K = prob.cosh * (prob.tau - 1.0 / (prob.gamma * prob.zeta))
    near = prob.defect < 0.5 * (prob.A - 1.0) / prob.A
    if near:
        mean = (2.0 / prob.k) * math.sin(0.5 * prob.k * H) / H
        phi = e1 / mean
        psi = prob.zeta * prob.kappa1 * phi
        dpsi = -prob.zeta * prob.kappa1 * prob.k * np.sin(prob.k * (y - 0.5 * H)) / mean
        # First-order amplitude: project onto e1, δ ≈ β τ^{2/3} (b → 0), on a fine y grid.
        yy = np.linspace(0.0, H, 4001)[:-1]
        ee = np.cos(prob.k * (yy - 0.5 * H))
        gg = prob.E0 * np.cbrt((H - yy) * prob.sin_t / prob.alpha)
        w = ee * (prob.gamma * prob.zeta * prob.kappa1 * ee) ** (5.0 / 3.0) * \
            np.cbrt(prob.tau) ** 2 / (gg * prob.cosh)
        b_ls = max(prob.defect, 1e-300) * np.mean(ee * ee) / np.mean(w)
        b = b_ls * np.cbrt(mean) ** 2
    else:
        rate = (prob.E0 * K) ** 1.5 * np.sqrt((H - y) * prob.sin_t / prob.alpha)
        a = (4.0 / 3.0) * (prob.E0 * K) ** 1.5 * math.sqrt(prob.sin_t / prob.alpha) * \
            H ** 1.5 / (2.0 * H)
        phi = rate / a
        psi = prob.zeta * phi
        dpsi = np.gradient(psi, y)
        b = a ** (2.0 / 3.0)
    # Q(t) = ∫_y^H φ: cumulative trapezoid from the surface.
    order = np.argsort(t)
    yy = y[order]
    Q = np.concatenate([[0.0], np.cumsum(0.5 * (phi[order][1:] + phi[order][:-1]) * -np.diff(yy))])
    Q *= H / Q[-1]
    return t, np.vstack([psi, ell * dpsi, Q]), b


def bvp_reference(theta_deg, H, params: STZParameters, *, tolerances=BVP_TOLERANCES) -> BVPResult:
    """u(H), T(0), Δ(0) by solve_bvp at each tolerance in turn.

    The runs stop at the first tolerance solve_bvp cannot meet; the relative estimate is
    _SAFETY times the change between the last two that did, never below _FLOOR. Status
    :attr:`Status.CONVERGED`, or :attr:`Status.NOT_CONVERGED` when fewer than two
    tolerances were met.
    """
    prob = _problem(theta_deg, float(H), params)
    guess = _initial_guess(prob)
    values, nodes, message = [], 0, ""
    for tol in tolerances:
        sol = _solve(prob, tol, guess)
        message = sol.message
        if sol.status != 0:
            break
        guess, nodes = (sol.x, sol.y, sol.p[0]), sol.x.size
        b = sol.p[0]
        phi0 = _phi_and_derivatives(prob, np.array([1.0]), sol.y[0, -1:], b)[0][0]
        psi0 = sol.y[0, -1]
        T0 = np.cbrt(H * prob.sin_t / prob.alpha) ** 2 * b * np.cbrt(phi0) ** 2
        values.append({"tol": tol, "u_surface": 2.0 * b ** 1.5 * H, "T_base": float(T0),
                       "Delta_base": float(phi0 / (prob.gamma * psi0))})
    if len(values) < 2:
        return BVPResult(math.nan, math.nan, math.nan, {}, Status.NOT_CONVERGED, nodes, message)
    last, prev = values[-1], values[-2]
    est = {k: max(_SAFETY * abs(last[k] - prev[k]) / abs(last[k]), _FLOOR) for k in _KEYS}
    return BVPResult(last["u_surface"], last["T_base"], last["Delta_base"], est, Status.CONVERGED,
                     nodes, f"tol {last['tol']:g} reached; " + message, tuple(values))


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
