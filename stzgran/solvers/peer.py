"""The steady profile's peer, as a competent user would write it: scipy ``solve_bvp`` on the
kernel's ODE form ω − ℓ² ω'' = ζ ε̇(ω), Robin ends, u' = 2 ε̇, in t, y = H(1 − t²), from the
local closed form (``docs/reference.md``). Entry: :func:`peer_profile`."""

import math

import numpy as np
from scipy.integrate import solve_bvp

from stzgran.model import local_profile, stress_ratio
from stzgran.parameters import STZParameters


def _rate(omega, g, s, c, gamma):  # ε̇(ω) and dε̇/dω from w² + (g c/(γω)) w³ = g s, w = ε̇^{1/3}
    omega = np.maximum(omega, 1e-300)
    q = g * c / (gamma * omega)
    rhs = g * s
    w = np.minimum(np.sqrt(rhs), np.cbrt(rhs / np.maximum(q, 1e-300)))
    for _ in range(40):  # Newton, monotone from the upper bound
        dfw = 2.0 * w + 3.0 * q * w * w
        step = np.divide(w * w + q * w ** 3 - rhs, dfw, out=np.zeros_like(w), where=dfw > 0)
        w = w - step
        if np.max(np.abs(step)) <= 1e-16 * max(1.0, float(np.max(w))):
            break
    dfw = 2.0 * w + 3.0 * q * w * w
    dw = np.divide((q / omega) * w ** 3, dfw, out=np.zeros_like(w), where=dfw > 0)
    return w ** 3, 3.0 * w * w * dw


def peer_profile(theta_deg, H, params: STZParameters, tol, nodes=101):
    """Solve the steady profile with scipy's solve_bvp in t, y = H(1 − t²).

    Parameters
    ----------
    theta_deg, H : float — inclination (degrees) and layer height (units of ℓ).
    tol : float — solve_bvp's ``tol`` (``bc_tol`` at its default, equal to it).
    nodes : int — nodes of the initial mesh.

    Returns
    -------
    dict — ``u_surface``, ``T_base``, ``Delta_base``, ``nodes`` (final mesh size), ``status``
        (solve_bvp's, 0 converged), ``message``.
    """
    zeta = float(stress_ratio(theta_deg))
    sin_t = math.sin(math.radians(theta_deg))
    mz = params.mu * zeta
    s, c, gamma, ell = math.sinh(mz), math.cosh(mz), params.gamma, params.ell

    def g_of(t):
        return params.E0 * np.cbrt(H * t * t * sin_t / params.alpha)

    def fun(t, Y):
        rate = _rate(Y[0], g_of(t), s, c, gamma)[0]
        dy = -2.0 * H * t
        return np.vstack((dy * Y[1], dy * (Y[0] - zeta * rate) / ell ** 2, dy * 2.0 * rate))

    def jac(t, Y):
        drate = _rate(Y[0], g_of(t), s, c, gamma)[1]
        dy = -2.0 * H * t
        J = np.zeros((3, 3, t.size))
        J[0, 1] = dy
        J[1, 0] = dy * (1.0 - zeta * drate) / ell ** 2
        J[2, 0] = dy * 2.0 * drate
        return J

    def bc(ya, yb):  # ya at t = 0 (surface), yb at t = 1 (base)
        return np.array([ya[1] + ya[0] / ell, yb[1] - yb[0] / ell, yb[2]])

    def bc_jac(ya, yb):
        return (np.array([[1.0 / ell, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
                np.array([[0.0, 0.0, 0.0], [-1.0 / ell, 1.0, 0.0], [0.0, 0.0, 1.0]]))

    t = np.linspace(0.0, 1.0, nodes)
    y = H * (1.0 - t * t)
    loc = local_profile(theta_deg, H, y, params)
    domega_dy = -0.5 * loc.omega / np.maximum(H - y, 1e-300)  # ω_loc ∝ √(H − y)
    domega_dy[0] = domega_dy[1]
    # Far trial iterates overflow the cubic; solve_bvp's status reports the failure.
    with np.errstate(all="ignore"):
        sol = solve_bvp(fun, bc, t, np.vstack((loc.omega, domega_dy, loc.u)), fun_jac=jac,
                        bc_jac=bc_jac, tol=tol, max_nodes=100_000)
        omega0 = float(sol.y[0, -1])
        rate0 = float(_rate(np.array([omega0]), g_of(np.array([1.0])), s, c, gamma)[0][0])
        T_base = (H * sin_t * rate0 / params.alpha) ** (2.0 / 3.0)
        Delta_base = rate0 / (gamma * omega0)
    return {"u_surface": float(sol.y[2, 0]), "T_base": T_base, "Delta_base": Delta_base,
            "nodes": int(sol.x.size), "status": int(sol.status), "message": sol.message}
