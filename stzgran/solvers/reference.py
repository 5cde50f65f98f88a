"""Independent reference for the steady profile: Nyström on the kernel in t, y = H(1 − t²), on
Gauss–Legendre elements (``docs/reference.md``). Entry: :func:`reference_profile`."""

import functools
import math
from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import splu

try:
    import mpmath
except ImportError as exc:  # pragma: no cover - mpmath ships with the test extra
    raise ImportError("stzgran.solvers.reference needs mpmath: "
                      "pip install 'stzgran[test]'") from exc

from stzgran.model import check_rates, hstop_exact, linear_gain, stress_ratio
from stzgran.parameters import STZParameters
from stzgran.solvers.steady import SCALARS, positive_cubic_root
from stzgran.status import InputError, Outcome, Status, shown_against

#: Refinement ladder: (nodes per element p, surface grading ratio in t, base ratio in y).
LADDER = ((8, 0.35, 1.6), (12, 0.35, 1.6), (16, 0.35, 1.6), (20, 0.35, 1.6), (24, 0.35, 1.6))
#: Newton stops when a step changes χ and b by less than this (relative).
_NEWTON_STEP_TOL = 1e-15
_NEWTON_MAX = 60
#: A rung whose final residual of (2) exceeds this did not converge (no estimate from it).
_RESIDUAL_TOL = 1e-12
#: Product-integration cut points in units of ℓ: pieces of ≤ 8ℓ keep e^{−x/ℓ} resolved.
_BREAKS = np.array([0.0, 0.5, 1.0, 2.0, 3.0, 4.5, 6.5, 9.0, 12.0, 16.0, 21.0, 27.0,
                    34.0, 42.0, 50.0])
#: Beyond this many ℓ the kernel is below e^{-50} ≈ 2e-22 and is dropped.
_CUTOFF = 50.0


#: The constants of the problem (2) at (θ, H).
_Problem = namedtuple("_Problem", "H zeta sin_t A tau cosh gamma ell E0 alpha k kappa1 defect")


def _problem(theta_deg, H, params: STZParameters) -> _Problem:
    zeta = float(stress_ratio(theta_deg))
    A = float(linear_gain(zeta, params))
    hstop = float(hstop_exact(theta_deg, params))
    if not H > hstop:
        raise InputError(f"H = {H:g} ≤ H_stop(θ = {theta_deg:g}°) = {hstop:.6g}: the layer "
                         "is jammed and has no flowing profile; give H > H_stop")
    # x = kH/2, the root in (0, π/2) of x tan x = H/(2ℓ); A κ1 − 1 in 40 digits.
    with mpmath.workdps(40):
        beta = mpmath.mpf(H) / (2 * mpmath.mpf(params.ell))
        x = mpmath.findroot(lambda x: x * mpmath.sin(x) - beta * mpmath.cos(x),
                            (0, mpmath.pi / 2), solver="anderson")
        z = 2 * x * mpmath.mpf(params.ell) / mpmath.mpf(H)
        defect, x = float(mpmath.mpf(A) / (1 + z * z) - 1), float(x)
    k = 2.0 * x / H
    mz = params.mu * zeta
    return _Problem(float(H), zeta, math.sin(math.radians(theta_deg)), A, math.tanh(mz),
                    math.cosh(mz), params.gamma, params.ell, params.E0, params.alpha, k,
                    1.0 / (1.0 + (k * params.ell) ** 2), defect)


def _local_relations(prob: _Problem, psi, b, g):
    """Δ, δ = τ − Δ and the derivatives of G = γψδ (nodes with g > 0)."""
    gp = prob.gamma * psi
    beta1 = np.cbrt(gp) ** 2 / (g * prob.cosh)
    beta, tau = b * beta1, prob.tau
    m = positive_cubic_root(beta, 1.0, tau)  # m³ + β m² = τ
    delta = beta * m * m
    dd = 3.0 * m ** 3 / (3.0 * m + 2.0 * beta)  # ∂δ/∂β
    dG_dpsi = prob.gamma * (delta + (2.0 / 3.0) * beta * dd)
    dG_db = gp * dd * beta1
    return m ** 3, delta, dG_dpsi, dG_db


def _eigenfunction(prob: _Problem, pts):  # cos(k (y − H/2))
    return np.cos(prob.k * np.where(pts.y <= 0.5 * prob.H, pts.y - 0.5 * prob.H,
                                    0.5 * prob.H - pts.z))


#: Points t, s = 1 − t, height y and depth z = H t², each to full relative precision.
_Points = namedtuple("_Points", "t s y z")


def _points(H, t, s):
    t, s = np.asarray(t, dtype=float), np.asarray(s, dtype=float)
    upper = t * t <= 0.5
    z = np.where(upper, H * t * t, H - H * s * (2.0 - s))
    y = np.where(upper, H - H * t * t, H * s * (2.0 - s))
    return _Points(t, s, y, z)


def _distance(H, a: _Points, b: _Points):
    """|y_a − y_b| from differences of t (upper half) or s (lower half), free of y's noise."""
    up_a, up_b = a.t * a.t <= 0.5, b.t * b.t <= 0.5
    return np.where(up_a & up_b, H * np.abs(a.t - b.t) * (a.t + b.t),
                    np.where(~up_a & ~up_b, H * np.abs(a.s - b.s) * (2.0 - a.s - b.s),
                             np.abs(a.y - b.y)))


#: M elements of p Gauss nodes: ends in t and in s = 1 − t, shape (M + 1,); ``upper`` (M,):
#: in the upper half (t² ≤ 1/2), where t is the accurate variable (s below); N = M p ``nodes``,
#: weights ``q`` (∫_0^H f dy ≈ q · f); ``ref_inv`` (p, p): Legendre coefficients from values.
_Mesh = namedtuple("_Mesh", "t_edges s_edges upper p nodes q ref_inv H")


@functools.cache
def _gauss(p):  # Gauss–Legendre nodes and weights on [−1, 1], polished in 40 digits
    with mpmath.workdps(40):
        P = functools.partial(mpmath.legendre, p)
        roots = [mpmath.findroot(P, mpmath.mpf(x0)) for x0 in np.polynomial.legendre.leggauss(p)[0]]
        weights = [2 / ((1 - r * r) * mpmath.diff(P, r) ** 2) for r in roots]
    return np.array(roots, dtype=float), np.array(weights, dtype=float)


def _capped(edges, width):
    out = [edges[0]]
    for x in edges[1:]:
        n = max(1, int(math.ceil((x - out[-1]) / width - 1e-9)))
        out.extend(np.linspace(out[-1], x, n + 1)[1:])
    return np.array(out)


def _mesh(H, ell, p, surface_ratio, base_ratio) -> _Mesh:
    """Elements graded geometrically in t towards the surface and in y towards the base."""
    t_mid = math.sqrt(0.5)
    # Below t = 1e-7 the surface layer changes ∫φ by < 1e-14 relative.
    up = [0.0] + [surface_ratio ** j for j in range(60, 0, -1)
                  if 1e-7 <= surface_ratio ** j < t_mid] + [t_mid]
    d = 0.5 * min(ell, H)
    lo = [0.0]
    while d < 0.5 * H * (1.0 - 1e-9):
        lo.append((d / H) / (1.0 + math.sqrt(1.0 - d / H)))
        d *= base_ratio
    lo.append(1.0 - t_mid)
    lo = sorted(set(lo))
    # Drop base breakpoints that would make a sliver next to the mid point.
    if len(lo) > 2 and lo[-1] - lo[-2] < 0.25 * (lo[-2] - lo[-3]):
        del lo[-2]
    up = _capped(np.array(up), 0.2)
    lo = _capped(np.array(lo), 0.1)
    t_edges = np.concatenate([up, 1.0 - lo[-2::-1]])
    s_edges = np.concatenate([1.0 - up, lo[-2::-1]])
    xg, wg = _gauss(p)
    ta, tb, sa, sb = t_edges[:-1, None], t_edges[1:, None], s_edges[:-1, None], s_edges[1:, None]
    upper = t_edges[1:] ** 2 <= 0.5 + 1e-15
    hw = np.where(upper[:, None], 0.5 * (tb - ta), 0.5 * (sa - sb))
    nodes = _points(H, (0.5 * (ta + tb) + hw * xg).ravel(), (0.5 * (sa + sb) - hw * xg).ravel())
    inv = np.linalg.inv(np.polynomial.legendre.legvander(xg, p - 1))
    return _Mesh(t_edges, s_edges, upper, p, nodes, (hw * wg).ravel() * 2.0 * H * nodes.t, inv, H)


def _kernel_rows(H, ell, mesh: _Mesh, tg: _Points):
    """W, shape (n_targets, N): (W f)(y_i) ≈ (1/2ℓ) ∫_0^H e^{−|y_i − y'|/ℓ} f(y') dy'."""
    p = mesh.p
    dist = _distance(H, _Points._make(a[:, None] for a in tg),
                     _Points._make(a[None, :] for a in mesh.nodes))
    W = np.exp(-dist / ell) * mesh.q[None, :] / (2.0 * ell)
    xg, wg = _gauss(16)
    log_gauss = math.lgamma(2 * p + 1)
    for e, upper in enumerate(mesh.upper):
        ta, tb = mesh.t_edges[e], mesh.t_edges[e + 1]
        ends = _points(H, [ta, tb], [mesh.s_edges[e], mesh.s_edges[e + 1]])
        width = ends.z[1] - ends.z[0] if upper else ends.y[0] - ends.y[1]
        cols = slice(e * p, (e + 1) * p)
        inside = (tg.t >= ta) & (tg.t <= tb)
        to_a, to_b = (_distance(H, tg, _Points._make(a[i] for a in ends)) for i in (0, 1))
        gap = np.where(inside, 0.0, np.minimum(to_a, to_b))
        W[gap >= _CUTOFF * ell, cols] = 0.0
        # Native Gauss error ~ w (w/2ℓ)^{2p}/(2p)! e^{−gap/ℓ}, with a margin for the t map.
        with np.errstate(divide="ignore"):
            native_log = (math.log(width / ell) + 2 * p * math.log(0.75 * width / ell)
                          - log_gauss - gap / ell)
        idx = np.nonzero(inside | ((native_log > math.log(1e-18)) & (gap < _CUTOFF * ell)))[0]
        if idx.size == 0:
            continue
        # Variable v (t above the middle, s below), its range and the near point v0.
        v_lo, v_hi = sorted((mesh.t_edges if upper else mesh.s_edges)[e:e + 2])
        v_t = (tg.t if upper else tg.s)[idx]
        near_lo = to_a[idx] <= to_b[idx] if upper else to_b[idx] <= to_a[idx]
        v0 = np.where(inside[idx], v_t, np.where(near_lo, v_lo, v_hi))[:, None]
        g0 = gap[idx][:, None, None]
        rows = np.zeros((idx.size, p))
        orient = 1.0 if upper else -1.0
        for sign, v_end in ((-1.0, v_lo), (1.0, v_hi)):
            span = sign * (v_end - v0)                     # ≥ 0, in the variable v
            along = (v_end + v0) if upper else (2.0 - v_end - v0)
            x_end = np.where(span > 0, H * np.abs(v_end - v0) * along, 0.0)
            nb = min(len(_BREAKS), int(np.searchsorted(_BREAKS * ell, x_end.max())) + 1)
            cut_x = np.minimum(_BREAKS[None, :nb] * ell, x_end)
            # Offsets δ from v0, in the element's variable, that reach the distances cut_x.
            r = cut_x / H
            r0 = v0 if upper else 1.0 - v0
            root = np.sqrt(np.maximum(r0 * r0 + sign * orient * r, 0.0))
            with np.errstate(invalid="ignore", divide="ignore"):
                dv = np.where(r > 0, sign * r / (r0 + root), 0.0)
            dv = sign * np.minimum(sign * dv, span)
            d0, d1 = dv[:, :-1, None], dv[:, 1:, None]
            dq = 0.5 * (d0 + d1) + 0.5 * (d1 - d0) * xg
            vq = v0[..., None] + dq
            xq = H * np.abs(dq) * (2.0 * r0[..., None] + orient * dq)
            wq = 0.5 * np.abs(d1 - d0) * wg * 2.0 * H * (vq if upper else 1.0 - vq)
            kern = np.exp(-(g0 + xq) / ell) * wq / (2.0 * ell)
            ref = (2.0 * vq - v_lo - v_hi) / (v_hi - v_lo) * orient
            rows += np.einsum("nkq,nkqm->nm", kern, np.polynomial.legendre.legvander(ref, p - 1))
        W[idx, cols] = rows @ mesh.ref_inv
    return W


def _interpolate(mesh: _Mesh, values, t, s, element=None):
    e = (np.clip(np.searchsorted(mesh.t_edges, t, side="right") - 1, 0, mesh.upper.size - 1)
         if element is None else np.broadcast_to(element, t.shape))
    out = np.empty_like(t)
    for k in np.unique(e):
        sel = e == k
        lo, hi = (mesh.t_edges if mesh.upper[k] else mesh.s_edges)[k:k + 2]
        v = (t if mesh.upper[k] else s)[sel]
        ref = (2.0 * v - lo - hi) / (hi - lo)
        basis = np.polynomial.legendre.legvander(ref, mesh.p - 1) @ mesh.ref_inv
        out[sel] = basis @ values[k * mesh.p:(k + 1) * mesh.p]
    return out


def _integral_from_base(mesh: _Mesh, phi_nodes, pts: _Points):
    """∫_0^y φ dy' at each point, from the nodal interpolant (Gauss on the partial element)."""
    e = np.clip(np.searchsorted(mesh.t_edges, pts.t, side="right") - 1, 0, mesh.upper.size - 1)
    per_element = (mesh.q * phi_nodes).reshape(-1, mesh.p).sum(axis=1)
    below = np.append(np.cumsum(per_element[::-1])[::-1][1:], 0.0)   # elements k+1 … end
    upper = mesh.upper[e]
    v0 = np.where(upper, pts.t, pts.s)[:, None]
    v1 = np.where(upper, mesh.t_edges[e + 1], mesh.s_edges[e + 1])[:, None]
    xg, wg = _gauss(mesh.p)
    vq = 0.5 * (v0 + v1) + 0.5 * (v1 - v0) * xg
    tq = np.where(upper[:, None], vq, 1.0 - vq)
    vals = _interpolate(mesh, phi_nodes, tq, np.where(upper[:, None], 1.0 - vq, vq),
                        element=e[:, None])
    return below[e] + np.sum(0.5 * np.abs(v1 - v0) * wg * 2.0 * mesh.H * tq * vals, axis=1)

#: One rung: mesh, χ at the nodes, b, Newton iterations and residual.
_Level = namedtuple("_Level", "mesh chi b iterations residual")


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


def _newton(prob, mesh, W, e1, g, chi, b):
    """Damped Newton on (2) bordered by ⟨e1, χ⟩ = 0; returns (χ, b, iterations, |R|)."""
    n = chi.size
    row = mesh.q * e1 / np.dot(mesh.q, e1 * e1)
    M = np.zeros((n + 1, n + 1))
    M[n, :n] = row
    res = max(np.max(np.abs(_residual(prob, W, e1, g, chi, b)[0])), abs(row @ chi))
    for it in range(1, _NEWTON_MAX + 1):
        R, _, M[:n, :n], M[:n, n] = _residual(prob, W, e1, g, chi, b, jac=True)
        step = splu(csc_matrix(M)).solve(-np.append(R, row @ chi))
        lam = 1.0
        while lam > 1e-6:
            chi_n, b_n = chi + lam * step[:n], b + lam * step[n]
            R_n, psi_n = _residual(prob, W, e1, g, chi_n, b_n)
            res_n = max(np.max(np.abs(R_n)), abs(row @ chi_n))
            if np.all(psi_n > 0) and np.all(np.isfinite(R_n)) and res_n < (1 - 1e-4 * lam) * res:
                break
            lam *= 0.5
        else:  # no descent even along the Newton direction: converged
            return chi, b, it, res
        small = (np.max(np.abs(lam * step[:n])) <= _NEWTON_STEP_TOL * np.max(np.abs(e1 + chi_n))
                 and abs(lam * step[n]) <= _NEWTON_STEP_TOL * abs(b_n))
        chi, b, res = chi_n, b_n, res_n
        if small or res == 0.0:
            return chi, b, it, res
    return chi, b, _NEWTON_MAX, res

def _fields(prob: _Problem, level: _Level, pts: _Points) -> dict:
    """y, Δ, T, ε̇, ω (Nyström interpolation) and u (the nodal interpolant's integral)."""
    W = _kernel_rows(prob.H, prob.ell, level.mesh, pts)
    psi = prob.zeta * (prob.kappa1 * _eigenfunction(prob, pts) + W @ level.chi)
    g = prob.E0 * np.cbrt(pts.z * prob.sin_t / prob.alpha)
    Delta = np.zeros_like(psi)
    pos = g > 0
    Delta[pos] = _local_relations(prob, psi[pos], level.b, g[pos])[0]
    phi = prob.gamma * psi * Delta
    T = np.cbrt(pts.z * prob.sin_t / prob.alpha) ** 2 * level.b * np.cbrt(phi) ** 2
    a = level.b ** 1.5
    u = 2.0 * a * _integral_from_base(level.mesh, _eigenfunction(prob, level.mesh.nodes)
                                      + level.chi, pts)
    return {"y": pts.y, "Delta": Delta, "T": T, "strain_rate": a * phi, "omega": a * psi, "u": u}


@dataclass(frozen=True)
class ReferenceResult(Outcome):
    """Reference steady profile of a layer of height H on a plane inclined at θ."""

    theta_deg: float       # angle (degrees)
    H: float               # layer height (units of ℓ)
    u_surface: float       # u(H)
    T_base: float          # T(0)
    Delta_base: float      # Δ(0)
    error_estimate: dict   # relative estimate of each of the three (last two rungs)
    ladder: tuple          # per rung: p, N, elements, the three, Newton iterations, residual
    status: Status
    b: float               # amplitude b = a^{2/3}, ε̇ = a φ with ∫ e1 φ = ∫ e1²
    defect: float          # A κ1(H) − 1 (40 digits)
    message: str = ""      # what ran and the largest estimate against the target
    _prob: _Problem = field(default=None, repr=False, compare=False)
    _level: _Level = field(default=None, repr=False, compare=False)

    def fields(self, y, depth=None) -> dict:
        """Profiles at heights y, shape (n,), 0 ≤ y ≤ H.

        Parameters
        ----------
        y : array_like — heights (units of ℓ).
        depth : array_like, optional — H − y to full relative precision (near the surface).

        Returns
        -------
        dict — ``y``, ``Delta``, ``T``, ``strain_rate``, ``omega``, ``u``: arrays of shape (n,).
        """
        prob = self._prob
        y = np.atleast_1d(np.asarray(y, dtype=float))
        # H − y is exact near the surface (Sterbenz).
        z = prob.H - y if depth is None else np.atleast_1d(np.asarray(depth, dtype=float))
        if z.shape != y.shape or not np.all((y >= 0) & (y <= prob.H) & (z >= 0) & (z <= prob.H)):
            raise InputError(f"heights y and depths H − y must lie in [0, H = {prob.H:g}]")
        t = np.sqrt(z / prob.H)
        return _fields(prob, self._level, _Points(t, (y / prob.H) / (1.0 + t), y, z))


def reference_profile(theta_deg, H, params: STZParameters, *, digits: int = 12,
                      ladder=LADDER) -> ReferenceResult:
    """Solve the steady nonlocal problem to ``digits`` correct digits, with estimates.

    Parameters
    ----------
    theta_deg : float — inclination (degrees), above the Coulomb angle.
    H : float — layer height (length unit of ℓ), H > H_stop(θ).
    digits : int — relative accuracy asked for u(H), T(0) and Δ(0), 10^−digits (1 … 16).
    ladder : sequence of (p, surface_ratio, base_ratio) — rungs, until an estimate meets digits.
    """
    if not (isinstance(digits, int) and 1 <= digits <= 16) or not ladder:
        raise InputError(f"digits must be an integer from 1 to 16 and the ladder non-empty, "
                         f"got digits = {digits!r}")
    H = float(H)
    check_rates(theta_deg, params)
    prob = _problem(theta_deg, H, params)
    target = 10.0 ** (-digits)
    rungs, level = [], None
    estimate = dict.fromkeys(SCALARS, math.inf)
    ends = _points(H, [0.0, 1.0], [1.0, 0.0])
    for spec in ladder:
        mesh = _mesh(H, prob.ell, *spec)
        e1 = _eigenfunction(prob, mesh.nodes)
        if level is None:  # the thick-layer closed form, scaled to ⟨e1, φ⟩ = ⟨e1, e1⟩
            K = prob.cosh * (prob.tau - 1.0 / (prob.gamma * prob.zeta))
            rate = (prob.E0 * K) ** 1.5 * np.sqrt(mesh.nodes.z * prob.sin_t / prob.alpha)
            a = np.dot(mesh.q, e1 * rate) / np.dot(mesh.q, e1 * e1)
            chi0, b0 = rate / a - e1, a ** (2.0 / 3.0)
        else:  # the previous rung, interpolated
            chi0 = _interpolate(level.mesh, level.chi, mesh.nodes.t, mesh.nodes.s)
            b0 = level.b
        g = prob.E0 * np.cbrt(mesh.nodes.z * prob.sin_t / prob.alpha)
        W = _kernel_rows(H, prob.ell, mesh, mesh.nodes)
        level = _Level(mesh, *_newton(prob, mesh, W, e1, g, chi0, b0))
        end = _fields(prob, level, ends)
        u = 2.0 * level.b ** 1.5 * np.dot(mesh.q, e1 + level.chi)
        vals = {"u_surface": float(u), "T_base": float(end["T"][1]),
                "Delta_base": float(end["Delta"][1])}
        rungs.append({"p": spec[0], "N": mesh.nodes.t.size, "elements": mesh.upper.size, **vals,
                      "newton_iterations": level.iterations, "newton_residual": level.residual})
        if level.residual > _RESIDUAL_TOL:
            estimate = dict.fromkeys(SCALARS, math.inf)
            break
        if len(rungs) >= 2:  # floored at a few ulps of the assembled sums
            estimate = {k: max(abs(vals[k] - rungs[-2][k]) / abs(vals[k]), 2e-15)
                        for k in SCALARS}
            if max(estimate.values()) <= target:
                break
    worst = max(estimate.values())
    status = Status.CONVERGED if worst <= target else Status.TOLERANCE_NOT_MET
    message = (f"Nyström, {len(rungs)} rung(s) up to p = {rungs[-1]['p']}: largest relative "
               f"estimate {shown_against(worst, target)} {'≤' if status.ok else '>'} {target:g}")
    return ReferenceResult(float(theta_deg), H, vals["u_surface"], vals["T_base"],
                           vals["Delta_base"], estimate, tuple(rungs), status,
                           level.b, prob.defect, message, _prob=prob, _level=level)
