"""Steady profiles with a covering error estimate: :func:`controlled_profile`; beneath it
:func:`steady_amplitude` (H_stop's flow/jam predicate), :func:`steady_profile`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import sparse
from scipy.linalg.lapack import dgbsv, dgttrf, dgttrs

from stzgran.model import (
    DepthProfile, bagnold_coefficient, check_rates, gain_defect, hstop_exact,
    kernel_principal_eigenvalue, linear_gain, local_profile, rate_coefficient, shear_stress,
    steady_temperature, stress_ratio,
)
from stzgran.parameters import STZParameters
from stzgran.solvers.mesh import (
    BASE_LAYER_ELLS, KernelOperator, Mesh, check_height, check_height_over_ell, chebyshev,
    chebyshev_interpolate, composite_mesh, element_layout, make_mesh, resample_matrix,
    uniform_mesh,
)
from stzgran.status import InputError, Outcome, Status, shown_against

#: The discretisations of :func:`controlled_profile` ("auto": spectral, then differences).
METHODS = ("auto", "spectral", "differences")
#: The models of ``stzgran profile`` ("auto": local where it is certified).
MODELS = ("auto", "local", "nonlocal")
#: Default relative tolerance of u(H), T(0), Δ(0) and the profiles.
DEFAULT_RTOL = 1e-6
#: Default intervals of :func:`steady_profile` and :func:`steady_amplitude`; coarsest level;
#: the default and largest cost cap, the finest level before rounding dominates.
DEFAULT_N = 1000
N0 = 64
DEFAULT_MAX_N = 16384
#: Newton tolerance (scaled residual, max-norm), that of extrapolated levels, cap per start.
NEWTON_TOL = 1e-10
LEVEL_NEWTON_TOL = 1e-12
MAX_NEWTON_ITER = 60
#: Lower and upper bandwidths of the interleaved finite-difference Jacobian.
BAND = (3, 6)
#: Relative rounding floor added to every estimate; safety factor on extrapolations' spread.
ROUNDING_FLOOR = 1e-13
SAFETY = 5.0
#: The scalar observables (then "profiles": the estimate arrays' order), the fields.
SCALARS = ("u_surface", "T_base", "Delta_base")
FIELDS = ("Delta", "T", "strain_rate", "omega", "u")
#: Spectral degrees per element until the error's geometric rate is known (three levels),
#: and the highest; safety factor on the last difference; :func:`_charged`'s ratios; the
#: fraction of rtol a rate-chosen degree aims at.
DEGREES = (12, 16, 24, 32, 48, 64, 96, 128)
SPECTRAL_SAFETY = 2.0
FAST_RATIO, FAST_FLOOR, PLATEAU_RATIO = 0.1, 1.0 / 3.0, 0.5
AIM = 0.5
#: BLAS threads of a controlled solve (None: the pool as it is): its LU factors are too small
#: for a thread pool to pay, most of all on a loaded machine (``profile_peer.py --blas-pool``).
BLAS_THREADS = 1
#: Intervals of the composite mesh the spectral profiles are reported on.
OUTPUT_INTERVALS = 256
#: Tightest spectral Newton step tolerance; Newton's remaining error is ≤ this factor × step².
STEP_TOL = 1e-6
NEWTON_ERROR_FACTOR = 10.0
EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class AmplitudeResult(Outcome):
    """The amplitude form solved on a finite-difference mesh: angle (degrees), height, nodes;
    b = a^{2/3}, a = u(H)/(2H) (> 0 flowing, < 0 below the discrete H_stop); φ = ε̇/a (unit
    mean) and ψ = ω/a = ζ K_ℓ[φ], shape (N + 1,); Newton's outcome (residual: max-norm)."""

    theta_deg: float
    H: float
    b: float
    mesh: Mesh
    phi: np.ndarray
    psi: np.ndarray
    status: Status
    iterations: int
    residual: float
    message: str

    @property
    def flows(self) -> bool:
        return self.ok and self.b > 0.0


@dataclass(frozen=True)
class SteadyProfile(DepthProfile, Outcome):
    """A steady profile (the :class:`~stzgran.model.DepthProfile` fields) and its solve's
    outcome (jammed: zero fields, Δ NaN); ``method`` ``"nonlocal"`` or ``"local"``, N mesh
    intervals or Σ n_e (``mesh_kind`` ``"spectral"``), b = (u(H)/2H)^{2/3} (NaN for the closed
    form), the exact H_stop(θ), the local form's estimated deviation (NaN if not computed) and
    ``extra`` (``collocation_points`` of a spectral profile)."""

    status: Status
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
    def flows(self) -> bool:
        return self.status == Status.CONVERGED

    def summary(self) -> dict:
        return {
            "theta_deg": self.theta_deg, "H": self.H, "status": self.status,
            "model": self.method, "iterations": self.iterations, "residual": self.residual,
            "N": self.N, "mesh": self.mesh_kind, "b": self.b, "hstop": self.hstop,
            "local_deviation_estimate": self.local_deviation,
            "message": self.message,
            **dict(zip(SCALARS, map(float, _quantities(self)[0]))),
        }


@dataclass(frozen=True)
class ControlledProfile(Outcome):
    """An error-controlled profile (its ``status``, ``message``), rtol, the relative error
    estimate per SCALARS name and "profiles" (empty if none), the level sizes compared (Σ n_e
    or N), the scheme (``"spectral"``, exponents ``"N^-2, N^-4"``, ``"plain"``, ``""``), every
    level's size."""

    profile: SteadyProfile
    rtol: float
    estimate: dict = field(default_factory=dict)
    levels: list = field(default_factory=list)
    scheme: str = ""
    solved: list = field(default_factory=list)

    @property
    def cost(self) -> int:
        return sum(self.solved)

    @property
    def status(self) -> Status:
        return Status(self.profile.status)

    @property
    def message(self) -> str:
        return self.profile.message


def check_max_n(max_N) -> int:
    """max_N as an int, or an InputError unless it is an integer in 16 … DEFAULT_MAX_N."""
    if int(max_N) != max_N or not 16 <= max_N <= DEFAULT_MAX_N:
        raise InputError(f"--max-N {max_N}: give an integer in 16 … {DEFAULT_MAX_N} (beyond it "
                         "rounding grows with N)")
    return int(max_N)


def _resolve_mesh(H, N, mesh, mesh_kind, ell) -> Mesh:
    if mesh is not None:
        return mesh
    check_height_over_ell(H, ell)
    return make_mesh(mesh_kind, H, N, ell=ell)


def positive_cubic_root(quad, cubic, rhs):
    """The positive root w of quad·w² + cubic·w³ = rhs (arrays; cubic, rhs > 0; quad = inf
    gives 0), by Newton from an upper bound (monotone: the cubic is convex there)."""
    surface = ~np.isfinite(quad)
    quad = np.where(surface, 0.0, quad)
    w = np.maximum(0.0, -quad / cubic) + np.cbrt(rhs / cubic)
    w = np.where(quad > 0, np.minimum(w, np.sqrt(rhs / np.where(quad > 0, quad, 1.0))), w)
    w = np.where(surface, 0.0, w)
    for _ in range(60):
        f = quad * w * w + cubic * w ** 3 - rhs
        step = np.where(surface, 0.0, f / np.where(surface, 1.0, 2.0 * quad * w
                                                     + 3.0 * cubic * w * w))
        w = w - step
        if np.max(np.abs(step)) <= 4 * EPS * max(1.0, float(np.max(w))):
            break
    return w


class DifferenceSystem:
    """Residual and banded Jacobian of E1–E4 on a mesh, unknowns x[4i:4i+4] = (Q, b, ψ, w);
    row 4i + k holds E3, E2, E1, E4 for k = 0 … 3 (the cheapest banded LU).
    ``match_threshold``: c = cosh(μζ) scaled by κ_h/κ1, the discrete threshold at H_stop."""

    def __init__(self, theta_deg, mesh: Mesh, params: STZParameters, match_threshold=False):
        mz = check_rates(theta_deg, params)
        self.op = op = KernelOperator(mesh, params.ell)
        self.mesh, self.H, self.h = mesh, float(mesh.H), mesh.h
        self.g = rate_coefficient(shear_stress(mesh.y, mesh.H, theta_deg), params)
        self.n = self.g.size
        self.free = self.g > 0.0
        self.s, self.c = math.sinh(mz), math.cosh(mz)
        if match_threshold:
            self.c *= (discrete_threshold_eigenvalue(op, self.free)
                       / kernel_principal_eigenvalue(mesh.H, params.ell))
        self.gamma, self.zeta = float(params.gamma), float(stress_ratio(theta_deg))
        # Bagnold coefficient and linear gain (check_rates caps μζ: no overflow).
        self.bagnold = self.s - self.c / (self.gamma * self.zeta)
        self.gain = self.gamma * self.zeta * self.s / self.c
        self.g_safe = np.where(self.free, self.g, 1.0)
        # E2 over A_ii ζ reads as an error in ψ (~ζ), resolved to rounding even for h ≪ ℓ.
        self.kernel_scale = 1.0 / (op.helmholtz[1] * self.zeta)
        self.b_scale = 1.0 / (float(np.max(self.g)) * self.s)      # b ~ g s
        self.weights = op.mesh.trapezoid_weights()
        # The unknowns kept positive: w where σ > 0, and ψ.
        self.positive = np.append(4 * np.flatnonzero(self.free) + 3, np.arange(2, 4 * self.n, 4))
        self._ab = np.zeros((2 * BAND[0] + BAND[1] + 1, 4 * self.n), order="F")

    def split(self, x):
        return x[0::4], x[1::4], x[2::4], x[3::4]

    def pack(self, w, psi, b):
        """x from (w, ψ, b), with Q the running integral of w³ (E4 exact)."""
        x = np.empty(4 * self.n)
        Q, bb, pp, ww = self.split(x)
        ww[:], pp[:], bb[:] = w, psi, b
        phi = w ** 3
        Q[:] = np.append(0.0, np.cumsum(0.5 * self.h * (phi[1:] + phi[:-1])))
        return x

    def mean(self, phi):
        return float(self.weights @ phi) / self.H

    def residual(self, x):
        Q, b, psi, w = self.split(x)
        phi = w ** 3
        F = np.empty_like(x)
        F0, F1, F2, F3 = self.split(F)
        F0[0] = Q[0] / self.H
        F0[1:] = (b[1:] - b[:-1]) * self.b_scale
        # Stiffness as fluxes ℓ²Δψ/h: the product's terms ~ℓ²ψ/h would cancel and round.
        ell = self.op.ell
        flux = ell * ell * np.diff(psi) / self.h
        a_psi = self.op.mass_product(psi)
        a_psi[:-1] -= flux
        a_psi[1:] += flux
        a_psi[[0, -1]] += ell * psi[[0, -1]]
        F1[:] = (a_psi - self.zeta * self.op.mass_product(phi)) * self.kernel_scale
        e1 = ((b / self.g_safe) * w * w + self.c * phi / (self.gamma * psi)) / self.s - 1.0
        F2[:] = np.where(self.free, e1, w)
        F3[:-1] = (Q[1:] - Q[:-1] - 0.5 * self.h * (phi[1:] + phi[:-1])) / self.H
        F3[-1] = (Q[-1] - self.H) / self.H
        return F

    def _put(self, eq, unknown, node_offset, values, first=0, last=None):
        """J[4i + eq, 4(i + node_offset) + unknown] = values for nodes first … last − 1."""
        last = self.n if last is None else last
        row = sum(BAND) + eq - unknown - 4 * node_offset
        start = 4 * (first + node_offset) + unknown
        self._ab[row, start:4 * (last - 1 + node_offset) + unknown + 1:4] = values

    def jacobian(self, x):
        _, b, psi, w = self.split(x)
        n, put = self.n, self._put
        self._ab[BAND[0]:] = 0.0       # gbsv overwrote the band with the last factors
        put(0, 0, 0, 1.0 / self.H, 0, 1)
        put(0, 1, 0, self.b_scale, 1, n)
        put(0, 1, -1, -self.b_scale, 1, n)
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
        gp, free, inv_s = self.gamma * psi, self.free, 1.0 / self.s
        put(2, 3, 0, np.where(free, (2.0 * b * w / self.g_safe + 3.0 * self.c * w * w / gp)
                              * inv_s, 1.0))
        put(2, 2, 0, np.where(free, -self.c * w ** 3 / (gp * psi) * inv_s, 0.0))
        put(2, 1, 0, np.where(free, w * w / self.g_safe * inv_s, 0.0))
        half = 0.5 * self.h / self.H
        put(3, 0, 1, 1.0 / self.H, 0, n - 1)
        put(3, 0, 0, -1.0 / self.H, 0, n - 1)
        put(3, 3, 0, -half * 3.0 * w[:-1] ** 2, 0, n - 1)
        put(3, 3, 1, -half * 3.0 * w[1:] ** 2, 0, n - 1)
        put(3, 0, 0, 1.0 / self.H, n - 1, n)
        return self._ab

    def newton_step(self, x, F):     # None if singular
        _, _, dx, info = dgbsv(*BAND, self.jacobian(x), -F[:, None], overwrite_ab=1,
                               overwrite_b=1)
        return dx[:, 0] if info == 0 else None


def _newton(system, x, max_iter, tol=None, step_tol=None, merit_floor=0.0, relative=False):
    """Damped Newton to residual ≤ tol or full step ≤ step_tol: (x, F, status, its, step)."""
    step = math.inf
    F = system.residual(x)
    if not np.isfinite(F).all():
        return x, F, Status.DIVERGED, 0, step
    for it in range(1, max_iter + 1):
        if tol is not None and np.abs(F).max() <= tol:
            return x, F, Status.CONVERGED, it - 1, step
        try:
            dx = system.newton_step(x, F)
        except np.linalg.LinAlgError:
            dx = None
        if dx is None or not np.isfinite(dx).all():
            return x, F, Status.SINGULAR_JACOBIAN, it, step
        # From the largest λ ≤ 1 covering ≤ 0.9 of each positive unknown's way to 0 (no
        # spurious branch), Armijo backtracking (or merit ≤ merit_floor, rounding) to λ = 2⁻³⁰.
        value, down = x[system.positive], dx[system.positive]
        shrink = down < 0
        lam = min(1.0, 0.9 * float((-value[shrink] / down[shrink]).min())) if shrink.any() else 1.0
        merit = float(F @ F)
        while lam >= 2.0 ** -30:
            x_try = x + lam * dx
            F_try = system.residual(x_try)
            merit_try = float(F_try @ F_try)
            if np.isfinite(merit_try) and (merit_try <= (1.0 - 2e-4 * lam) * merit
                                           or merit_try <= merit_floor):
                break
            lam *= 0.5
        else:
            # No decrease at all: rounding, if the full step was already negligible.
            full = system.relative_step(x, dx) if step_tol is not None else math.inf
            status = (Status.CONVERGED if step_tol is not None and full <= step_tol
                      else Status.LINE_SEARCH_FAILED)
            return x, F, status, it, full
        F = F_try
        if step_tol is not None:
            step = system.relative_step(x, lam * dx)
            # NEWTON_ERROR_FACTOR step² ≤ 1e-3 × the first step, a start from a coarser
            # level (its error): far below the difference of the two levels.
            first = step if it == 1 else first
            step_tol_now = max(step_tol, 0.01 * math.sqrt(first) if relative else 0.0)
        x = x_try
        if step_tol is not None and step <= step_tol_now and lam == 1.0:
            return x, F, Status.CONVERGED, it, step
    converged = tol is not None and np.abs(F).max() <= tol
    return x, F, Status.CONVERGED if converged else Status.MAX_ITERATIONS, max_iter, step


def _threshold_mode(H, ell):
    """(k, κ1, mean over [0, H]) of the kernel's principal mode cos(k(y − H/2))."""
    kappa = kernel_principal_eigenvalue(H, ell)
    k = math.sqrt(1.0 / kappa - 1.0) / ell
    return k, kappa, (2.0 / (k * H) * math.sin(0.5 * k * H) if k * H > 1e-8 else 1.0)


def discrete_threshold_eigenvalue(op: KernelOperator, free) -> float:
    """κ_h, the largest eigenvalue of A⁻¹ M D (D = diag(free), the nodes with σ > 0), by two
    shift-invert steps and a two-sided quotient."""
    mesh, ell = op.mesh, op.ell
    k, kappa, _ = _threshold_mode(mesh.H, ell)
    shift = 1.0 / kappa
    d = np.asarray(free, dtype=float)
    a_off, a_diag, _ = op.helmholtz
    m_off, m_diag, _ = op.mass
    dl, dd, du, du2, ipiv, info = dgttrf(a_off - shift * m_off * d[:-1],
                                         a_diag - shift * m_diag * d,
                                         a_off - shift * m_off * d[1:])
    psi = np.cos(k * (mesh.y - 0.5 * mesh.H))
    v = psi.copy()
    for _ in range(2):
        psi, info_r = dgttrs(dl, dd, du, du2, ipiv, op.mass_product(d * psi))
        v, info_l = dgttrs(dl, dd, du, du2, ipiv, d * op.mass_product(v), trans="T")
        if info or info_r or info_l or not np.isfinite(psi).all() or not np.isfinite(v).all():
            return kappa
        psi /= float(np.max(np.abs(psi)))
        v /= float(np.max(np.abs(v)))
    form = (ell * ell * float(np.sum(np.diff(v) * np.diff(psi) / mesh.h))
            + float(v @ op.mass_product(psi)) + ell * (v[0] * psi[0] + v[-1] * psi[-1]))
    return float(v @ op.mass_product(d * psi)) / form


def _unit_mean(system, phi):
    phi = np.where(system.free, np.maximum(phi, 0.0), 0.0)
    return phi / system.mean(phi)


def _closed_form_guess(system: DifferenceSystem, local: bool):
    # The local closed form (b > 0) or the threshold mode, polished by Picard sweeps.
    if local:
        phi = _unit_mean(system, np.sqrt(np.maximum(1.0 - system.mesh.y / system.H, 0.0)))
        b = (2.0 / 3.0) ** (2.0 / 3.0) * float(system.g[0]) * system.bagnold
    else:
        k, kappa, _ = _threshold_mode(system.H, system.op.ell)
        phi = _unit_mean(system, np.cos(k * (system.mesh.y - 0.5 * system.H)))
        b = _perturbation_amplitude(system.s, system.gain * kappa - 1.0, system.weights, phi,
                                    system.g, system.free)
    psi, w = system.zeta * system.op.apply(phi), np.cbrt(phi)
    inv_g = np.where(system.free, 1.0 / system.g_safe, np.inf)
    for _ in range(3):
        w = positive_cubic_root(b * inv_g, system.c / (system.gamma * psi), system.s)
        scale = system.mean(w ** 3)
        w, b = w / np.cbrt(scale), b * scale ** (2.0 / 3.0)
        psi = system.zeta * system.op.apply(w ** 3)
    return system.pack(w, psi, b)


def _perturbation_amplitude(s, defect, weights, phi0, g, free):
    """b ≈ s (G κ1 − 1) ∫φ0² dy / ∫φ0^{8/3}/g dy (perturbation about the mode φ0)."""
    den = float(np.sum((weights * np.maximum(phi0, 0.0) ** (8.0 / 3.0))[free] / g[free]))
    return s * defect * float(weights @ phi0 ** 2) / den


def _interpolated_guess(system, previous: AmplitudeResult):     # b ∝ H^{1/3} (thick limit)
    eta = previous.mesh.y / previous.mesh.H
    phi = _unit_mean(system, np.interp(system.mesh.y / system.H, eta, previous.phi))
    return system.pack(np.cbrt(phi), system.zeta * system.op.apply(phi),
                       previous.b * (system.H / previous.H) ** (1.0 / 3.0))


def _near_threshold(theta_deg, H, params) -> bool:
    # Nearer H_stop than the thick-layer limit, in linear gain.
    gain = float(linear_gain(stress_ratio(theta_deg), params))
    return gain <= 1.0 or gain_defect(theta_deg, H, params) / (gain - 1.0) <= 0.5


def _amplitude_on_mesh(theta_deg, mesh, params, tol, max_iter, initial, fallbacks=True,
                       match_threshold=False) -> AmplitudeResult:
    system = DifferenceSystem(theta_deg, mesh, params, match_threshold)
    starts = [] if initial is None else [
        ("continuation", functools.partial(_interpolated_guess, system, initial))]
    if fallbacks or not starts:
        near = _near_threshold(theta_deg, mesh.H, params)
        for local in (False, True) if near else (True, False):
            if system.bagnold > 0 or not local:
                starts.append(("local solution" if local else "threshold mode",
                               functools.partial(_closed_form_guess, system, local)))
    total, attempts, best = 0, [], None
    for name, make in starts:
        x, F, status, its, _ = _newton(system, make(), max_iter, tol=tol)
        res = float(np.max(np.abs(F)))
        total += its
        attempts.append(f"{name}: {status} after {its} iterations, residual {res:.2g}")
        if best is None or res < best[2] or status == Status.CONVERGED:
            best = (x, status, res)
        if status == Status.CONVERGED:
            message = f"Newton from the {name} converged in {its} iterations"
            break
    else:
        message = "Newton failed; " + "; ".join(attempts)
    x, status, res = best
    _, b, psi, w = system.split(x)
    return AmplitudeResult(float(theta_deg), mesh.H, float(b[0]), mesh, w ** 3, psi.copy(),
                           status, total, res, message)


def _continue_in_height(theta_deg, mesh: Mesh, params, tol, max_iter, match_threshold, spent):
    # From 1.5 H_stop on alike meshes, after ``spent`` iterations; None if it stalls.
    H, H_cur = mesh.H, 1.5 * float(hstop_exact(theta_deg, params))
    if not (math.isfinite(H_cur) and H_cur < H):
        return None

    def mesh_at(height):
        return mesh if height >= H else make_mesh(mesh.kind, height, mesh.N, ell=params.ell)

    prev = _amplitude_on_mesh(theta_deg, mesh_at(H_cur), params, tol, max_iter, None,
                              True, match_threshold)
    total, steps, factor = prev.iterations, 0, 1.5
    while prev.ok and steps < 200:
        H_next = min(H, H_cur * factor)
        trial = _amplitude_on_mesh(theta_deg, mesh_at(H_next), params, tol, max_iter, prev,
                                   False, match_threshold)
        total += trial.iterations
        steps += 1
        if trial.ok:
            prev, H_cur = trial, H_next
            if H_cur >= H:
                return replace(trial, iterations=total + spent, message="Newton by "
                               "continuation in H from 1.5 H_stop converged "
                               f"({steps} steps, {total} iterations)")
            factor = factor ** 2
        else:
            factor = math.sqrt(factor)
            if factor < 1.01:
                break
    return None


def steady_amplitude(theta_deg, H, params: STZParameters, N: int = DEFAULT_N, *,
                     mesh: Mesh | None = None, mesh_kind: str = "composite",
                     tol: float = NEWTON_TOL, max_iter: int = MAX_NEWTON_ITER,
                     initial: AmplitudeResult | None = None,
                     match_threshold: bool = False) -> AmplitudeResult:
    """Amplitude b = (mean ε̇)^{2/3} and shape φ by finite differences (b(H) = 0: H_stop).

    Parameters
    ----------
    theta_deg, H : float — inclination (degrees, in (0, 90)) and layer height (> 0, unit of ℓ)
    N, mesh, mesh_kind — N intervals of ``make_mesh(mesh_kind, H, N)``, or the nodes ``mesh``
    tol, max_iter — Newton tolerance (scaled residual, max-norm) and iteration cap per start
    initial : AmplitudeResult, optional — a solution at a nearby H (tried first)
    match_threshold : bool — put the discrete threshold on the exact H_stop

    Returns
    -------
    AmplitudeResult — any status but converged is a failure (``b`` the best iterate)
    """
    H = check_height(H)
    mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
    result = _amplitude_on_mesh(theta_deg, mesh, params, tol, max_iter, initial, True,
                                match_threshold)
    continued = None if result.ok or initial is not None else _continue_in_height(
        theta_deg, mesh, params, tol, max_iter, match_threshold, result.iterations)
    return result if continued is None else continued


def _jammed_profile(theta_deg, H, mesh, method, hstop, message, status=Status.JAMMED,
                    iterations=0, residual=0.0, b=math.nan) -> SteadyProfile:
    zero = np.zeros_like(mesh.y)
    return SteadyProfile(float(theta_deg), H, mesh.y, np.full_like(mesh.y, np.nan), zero,
                         zero.copy(), zero.copy(), zero.copy(), status, iterations, residual,
                         message, method, mesh.N, mesh.kind, b=b, hstop=hstop)


def _unflowing_profile(amp: AmplitudeResult, H, hstop, message) -> SteadyProfile:
    return _jammed_profile(amp.theta_deg, H, amp.mesh, "nonlocal", hstop, message,
                           status=amp.status if not amp.ok else Status.UNRESOLVED_THRESHOLD,
                           iterations=amp.iterations, residual=amp.residual, b=amp.b)


def _profile_from_amplitude(amp: AmplitudeResult, params: STZParameters, hstop) -> SteadyProfile:
    y = amp.mesh.y
    a = amp.b ** 1.5
    rate = a * amp.phi
    u = np.append(0.0, np.cumsum((rate[1:] + rate[:-1]) * np.diff(y)))
    return SteadyProfile(amp.theta_deg, amp.H, y, amp.phi / (params.gamma * amp.psi),
                         steady_temperature(shear_stress(y, amp.H, amp.theta_deg), rate, params),
                         rate, a * amp.psi, u, amp.status, amp.iterations, amp.residual,
                         amp.message, "nonlocal", amp.mesh.N, amp.mesh.kind, b=amp.b, hstop=hstop)


def steady_profile(theta_deg, H, params: STZParameters, N: int = DEFAULT_N, *,
                   model: str = "nonlocal", mesh: Mesh | None = None,
                   mesh_kind: str = "composite", **newton) -> SteadyProfile:
    """Steady profile Δ, T, ε̇, ω, u on one finite-difference mesh (no error control).

    Parameters
    ----------
    model : {"nonlocal", "local"} — the Newton solve, or the closed form; the others as for
        :func:`steady_amplitude`

    Returns
    -------
    SteadyProfile — converged, jammed, unresolved-threshold (N too coarse) or a failure
    """
    check_rates(theta_deg, params)
    H = check_height(H)
    hstop = float(hstop_exact(theta_deg, params))
    if H <= hstop:
        try:
            mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
        except InputError:      # zero fields need nodes only: any H/ℓ will do
            mesh = uniform_mesh(H, N)
        why = (f"θ = {theta_deg:g}° is at or below the Coulomb angle: no layer flows"
               if math.isinf(hstop) else
               f"H = {H:g} ≤ H_stop(θ = {theta_deg:g}°) = {hstop:.6g}: no flowing steady state")
        return _jammed_profile(theta_deg, H, mesh, model, hstop, why)
    mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
    if model == "local":
        loc = local_profile(theta_deg, H, mesh.y, params)
        return SteadyProfile(float(theta_deg), H, mesh.y, *(getattr(loc, n) for n in FIELDS),
                             Status.CONVERGED, 0, 0.0, "closed-form local solution (H ≫ ℓ limit)",
                             "local", mesh.N, mesh.kind, hstop=hstop)
    amp = steady_amplitude(theta_deg, H, params, mesh=mesh, **newton)
    if amp.flows or (not amp.ok and amp.b > 0):
        return _profile_from_amplitude(amp, params, hstop)
    return _unflowing_profile(amp, H, hstop, amp.message if not amp.ok else (
        f"H = {H:g} exceeds H_stop = {hstop:.6g} but on this N = {mesh.N} mesh the "
        f"discrete threshold lies above H (b = {amp.b:.3g}); increase N"))


def decay_length(theta_deg, params: STZParameters) -> float:
    """λ, the boundary layers' decay length: ℓ_bl ≥ ℓ, that of the nonlocal fields towards the
    local ones, or ℓ for θ ≤ Φ (where ℓ_bl is infinite)."""
    zeta = float(stress_ratio(theta_deg))
    bagnold = float(bagnold_coefficient(zeta, params))
    if bagnold <= 0:
        return params.ell
    weak = math.cosh(params.mu * zeta) / (params.gamma * zeta)
    return params.ell / math.sqrt(1.0 - weak / (2.0 * bagnold / 3.0 + weak))


def _calibration_height(theta_deg, params: STZParameters) -> float:
    # Infinite for θ ≤ Φ (H_stop is; bagnold ≤ 0 there too).
    return max(200.0 * params.ell, 25.0 * decay_length(theta_deg, params),
               10.0 * float(hstop_exact(theta_deg, params)))


@functools.lru_cache(maxsize=64)
def _calibration_deviation(theta_deg, params: STZParameters) -> float:
    # The local form's largest relative deviation from the nonlocal solve at H_ref.
    prof = steady_profile(theta_deg, _calibration_height(theta_deg, params), params, 1000)
    if not prof.flows:
        return math.inf
    loc = local_profile(prof.theta_deg, prof.H, prof.y, params)   # flows: H_ref is finite
    worst = max(float(np.max(np.abs(getattr(prof, n) - getattr(loc, n))))
                / float(np.max(np.abs(getattr(prof, n)))) for n in ("Delta", "T", "u"))
    scalars = _quantities(loc)[0] / _quantities(prof)[0]
    return max(worst, *np.abs(scalars - 1.0))


def local_model_deviation_estimate(theta_deg, H, params: STZParameters) -> float:
    """The local form's estimated deviation at H: 1.1 × that at H_ref if H ≥ H_ref, else inf."""
    H_ref = _calibration_height(theta_deg, params)
    if not (math.isfinite(H_ref) and H >= H_ref):
        return math.inf
    return 1.1 * _calibration_deviation(float(theta_deg), params)


def _quantities(prof, stride=1):
    fields = prof if isinstance(prof, dict) else vars(prof)
    return (np.array([fields["u"][-1], fields["T"][0], fields["Delta"][0]]),
            {name: fields[name][::stride] for name in FIELDS})


def _relative_differences(a, b, stride=1):
    (sa, fa), (sb, fb) = a, b
    worst = 0.0
    for name in FIELDS:
        scale = float(np.max(np.abs(fb[name])))
        if scale > 0:
            worst = max(worst, float(np.max(np.abs(fb[name][::stride] - fa[name]))) / scale)
    return np.append(np.abs(sb - sa) / np.abs(sb), worst)


def _extrapolate(profs, exponents, last):
    m = len(exponents)
    j = np.arange(m + 1)
    c = np.linalg.solve(np.vstack([np.ones(m + 1)] + [2.0 ** (-j * e) for e in exponents]),
                        np.eye(m + 1)[0])
    q = [_quantities(profs[k], 2 ** (k - last + m)) for k in range(last - m, last + 1)]
    return (sum(cj * sj for cj, (sj, _) in zip(c, q)),
            {name: sum(cj * fj[name] for cj, (_, fj) in zip(c, q)) for name in FIELDS})


def _best_extrapolation(profs, floor):
    # (value, estimate, window N's, scheme) of the best candidate (``docs/profile.md``).
    K = len(profs) - 1
    found = []
    # The exponent sets eliminated (N^{-4/3}: the surface correction).
    for exps in ((2.0,), (2.0, 4.0), (2.0, 3.0), (2.0, 3.0, 4.0), (4.0 / 3.0, 2.0),
                 (4.0 / 3.0, 2.0, 8.0 / 3.0)):
        m = len(exps)
        if K < m + 2:
            continue
        y = [_extrapolate(profs, exps, k) for k in (K - 2, K - 1, K)]
        older = _relative_differences(y[0], y[1], 2)
        newer = _relative_differences(y[1], y[2], 2)
        converging = (newer <= older / (4.0 / 3.0)) | (newer <= ROUNDING_FLOOR)
        if not np.any(converging):
            continue
        spread = np.where(converging, np.maximum(newer, older / 16.0), older + newer)
        est = SAFETY * spread + floor
        found.append((float(np.max(est)), y[2], est,
                      [profs[k].N for k in range(K - m, K + 1)],
                      ", ".join(f"N^-{e:.3g}" for e in exps), m))
    if not found:   # the plain estimate of the finest level
        q = [_quantities(profs[k]) for k in range(max(K - 2, 0), K + 1)]
        diffs = [_relative_differences(a, b, 2) for a, b in zip(q[:-1], q[1:])]
        spread = np.maximum(*diffs[-2:]) if len(diffs) >= 2 else np.full(4, np.inf)
        return q[-1], SAFETY * spread + floor, [profs[K].N], "plain"
    found.sort(key=lambda f: f[0])
    _, value, est, window, name, m = found[0]
    if len(found) > 1:
        other = found[1]
        coarse, fine = (other[1], value) if other[5] > m else (value, other[1])
        gap = _relative_differences(coarse, fine, 2 ** abs(other[5] - m))
        est = np.maximum(est, SAFETY * gap + floor)
    return value, est, window, name


def _controlled(prof, est, rtol, what, levels, scheme, solved):
    estimate = {name: float(v) for name, v in zip((*SCALARS, "profiles"), est)}
    met = bool(np.all(est <= rtol))
    shown = ", ".join(f"{k} {shown_against(v, rtol)}" for k, v in estimate.items())
    text = (f"estimated relative errors {shown} "
            f"({'≤' if met else '>'} rtol {rtol:g})")
    prof = replace(prof, status=Status.CONVERGED if met else Status.TOLERANCE_NOT_MET,
                   message=what.format(text))
    return ControlledProfile(prof, rtol, estimate, levels, scheme, solved)


def _extrapolated(theta_deg, H, params, rtol, max_N, N_start, floor, hstop,
                  max_iter) -> ControlledProfile:
    N = max(4, min(int(N_start), max_N // 4))
    base_layer = BASE_LAYER_ELLS * decay_length(theta_deg, params)
    profs, amps = [], []
    best_worst, stopped = math.inf, ""
    while True:
        mesh = composite_mesh(H, N, params.ell, base_layer=base_layer)
        solve = functools.partial(steady_amplitude, theta_deg, H, params, mesh=mesh,
                                  tol=LEVEL_NEWTON_TOL, max_iter=max_iter, match_threshold=True)
        amp = solve(initial=amps[-1] if amps else None)
        if not amp.ok and amps:
            amp = solve()
        amps.append(amp)
        solved = [a.mesh.N for a in amps]
        if not amp.flows:
            prof = _unflowing_profile(amp, H, hstop, f"level N = {N}: {amp.message}")
            return ControlledProfile(prof, rtol, {}, [N], "", solved)
        profs.append(_profile_from_amplitude(amp, params, hstop))
        # Up to three levels: the plain estimate (infinite below three) of the finest.
        result = _best_extrapolation(profs, floor)
        worst = float(np.max(result[1]))
        if len(profs) <= 3 or worst < best_worst:
            best, best_worst = result, worst
        elif worst > 4.0 * best_worst:       # the rounding floor
            stopped = f"; the estimate grew at N = {N} (rounding), so no finer level"
            break
        if best_worst <= rtol or 2 * N > max_N:
            break
        N *= 2
    (_, fields), est, window, scheme = best
    prof = replace(next(p for p in profs if p.N == window[0]), **fields,
                   iterations=sum(a.iterations for a in amps))
    what = f"{scheme} extrapolation on N = {'/'.join(map(str, window))}: {{}}{stopped}"
    return _controlled(prof, est, rtol, what, window, scheme, solved)


@functools.lru_cache(maxsize=32)
def _collocation_layout(elements, zeta, ell) -> dict:
    # All of a level's system that depends only on its elements, ζ and ℓ (read-only).
    off = np.concatenate(([0], np.cumsum([e.n + 1 for e in elements])))
    m = int(off[-1])
    geometry = [e.geometry(chebyshev(e.n)[0]) for e in elements]
    y, depth, y_xi = (np.concatenate(v) for v in zip(*geometry))
    weights = np.concatenate([chebyshev(e.n)[3][-1] for e in elements]) * y_xi
    # Rows A and B read as errors in ψ (ψ ~ ζ, χ ~ ζ/ℓ).
    kA, kB = 1.0 / zeta, ell / zeta
    special = [(0, ((m, 1.0), (0, -1.0 / ell))),                  # ψ'(0) = ψ/ℓ
               (m - 1, ((2 * m - 1, 1.0), (m - 1, 1.0 / ell)))]   # ψ'(H) = −ψ/ℓ
    for e in range(len(elements) - 1):
        top, bottom = off[e + 1] - 1, off[e + 1]
        special += [(top, ((top, 1.0), (bottom, -1.0))),               # ψ continuous
                    (bottom, ((m + bottom, 1.0), (m + top, -1.0)))]    # ψ' continuous
    interior = np.ones(m, dtype=bool)
    interior[[row for row, _ in special]] = False
    rows, cols, vals = [], [], []
    for e, el in enumerate(elements):
        D = chebyshev(el.n)[2]
        block = np.arange(off[e], off[e + 1])
        r, c = np.meshgrid(block, block, indexing="ij")
        keep = interior[r]                     # B rows replaced by conditions
        rows += [r.ravel(), m + r[keep]]
        cols += [c.ravel(), m + c[keep]]
        vals += [kA * D.ravel(), kB * D[keep]]
    diag = np.arange(m)
    inner = diag[interior]
    rows += [diag, m + inner]
    cols += [m + diag, inner]
    vals += [-y_xi * kA, -y_xi[inner] / ell ** 2 * kB]
    for row, entries in special:
        rows.append(np.full(len(entries), m + row))
        cols.append(np.array([col for col, _ in entries]))
        vals.append(np.array([value * kB for _, value in entries]))
    rows, cols, vals = (np.concatenate(v) for v in (rows, cols, vals))
    # Rows and unknowns interleaved per point, (A_j, B_j) and (ψ_j, χ_j): a band as wide as
    # an element, for LAPACK's banded LU (gbsv).
    band_rows = np.where(rows < m, 2 * rows, 2 * (rows - m) + 1)
    band_cols = np.where(cols < m, 2 * cols, 2 * (cols - m) + 1)
    kl, ku = int(np.max(band_rows - band_cols)), int(np.max(band_cols - band_rows))
    band = np.zeros((2 * kl + ku + 1, 2 * m), order="F")
    np.add.at(band, (kl + ku + band_rows - band_cols, band_cols), vals)
    return {"offsets": off, "m": m, "y": y, "depth": depth, "y_xi": y_xi,
            "norm_weights": weights, "size": 3 * m + 1, "interior": interior,
            "_phi_row": np.where(interior, y_xi * zeta / ell ** 2 * kB, 0.0),
            "_linear": sparse.csr_matrix((vals, (rows, cols)), shape=(2 * m, 2 * m)),
            "_band": band, "_widths": (kl, ku)}


class CollocationSystem(Outcome):
    """One spectral level: the collocated equations on elements (from the base up) and
    (:meth:`solve`) their solution; x = (ψ, χ, w, b) on m = Σ (n_e + 1) points, rows A
    (ψ_ξ = y_ξ χ), B (χ_ξ = y_ξ(ψ − ζφ)/ℓ², or end and interface conditions), C (E1), the mean.

    Attributes
    ----------
    y, depth, y_xi, psi, chi, w : ndarray, shape (m,) — heights, depths H − y, dy/dξ at the
        points; ψ = ω/a, χ = dψ/dy, w = φ^{1/3}; b — (u(H)/(2H))^{2/3}; and Newton's outcome
    """

    def __init__(self, theta_deg, H, params: STZParameters, elements):
        self.elements = tuple(elements)
        self.H, self.ell = float(H), float(params.ell)
        mz = check_rates(theta_deg, params)
        self.zeta = float(stress_ratio(theta_deg))
        self.sh, self.ch = math.sinh(mz), math.cosh(mz)
        self.gamma = float(params.gamma)
        vars(self).update(_collocation_layout(self.elements, self.zeta, self.ell))
        # The stress at depth d is the base stress of a layer of height d (no H − y).
        self.g = rate_coefficient(shear_stress(0.0, self.depth, theta_deg), params)
        self.free = self.g > 0.0
        self.g_safe = np.where(self.free, self.g, 1.0)
        # E1 over s: (b/(g s)) w² + (c/(γ s)) w³/ψ − 1.
        self._b_coefficient = np.where(self.free, 1.0 / (self.g_safe * self.sh), 0.0)
        self._phi_coefficient = self.ch / (self.gamma * self.sh)
        self.positive = np.append(2 * self.m + np.flatnonzero(self.free), np.arange(self.m))

    @property
    def degree(self) -> int:        # Σ n_e, the level's size measure
        return sum(e.n for e in self.elements)

    def blocks(self, values):
        return np.split(values, self.offsets[1:-1])

    def evaluate_at(self, values, degrees):
        return np.concatenate([resample_matrix(el.n, n) @ mine for el, mine, n
                               in zip(self.elements, self.blocks(values), degrees)])

    def solve(self, start, max_iter: int = 30, step_tol: float = STEP_TOL, relative=False):
        """Newton from ``start``: a solved level on the same elements, or a function of the
        system returning (ψ, χ, b) (``relative``: from a coarser level); returns self."""
        # Trial iterates may overflow; Newton reads that as a non-finite residual.
        with np.errstate(all="ignore"):
            if isinstance(start, CollocationSystem):
                stacked = np.column_stack((start.psi, start.chi, start.w))
                psi, chi, w = start.evaluate_at(stacked, [e.n for e in self.elements]).T
                w = np.where(self.free, np.maximum(w, 0.0), 0.0)
                b = start.b
            else:
                psi, chi, b = start(self)
                psi = np.maximum(psi, 1e-12 * float(np.max(psi)))
                quad = np.where(self.free, b / self.g_safe, np.inf)
                w = positive_cubic_root(quad, self.ch / (self.gamma * psi), self.sh)
            x, F, self.status, self.iterations, self.step = _newton(
                self, np.concatenate((psi, chi, w, [b])), max_iter, step_tol=step_tol,
                merit_floor=1e-26, relative=relative)
            self.residual_norm = float(np.max(np.abs(F)))
        self.psi, self.chi, self.w = (v.copy() for v in self.split(x)[:3])
        self.b = float(x[-1])
        self.message = f"collocation Newton: {self.status} after {self.iterations} iterations"
        return self

    def split(self, x):
        m = self.m
        return x[:m], x[m:2 * m], x[2 * m:3 * m], x[-1]

    def residual(self, x):
        m = self.m
        psi, _, w, b = self.split(x)
        phi = w * w * w
        F = np.empty(self.size)
        F[:2 * m] = self._linear @ x[:2 * m]
        F[m:2 * m] += self._phi_row * phi
        e1 = b * self._b_coefficient * w * w + self._phi_coefficient * phi / psi - 1.0
        F[2 * m:3 * m] = np.where(self.free, e1, w)
        F[-1] = (self.norm_weights @ phi - self.H) / self.H
        return F

    def _band_solve(self, correction, rhs):
        # The (ψ, χ) rows, B's ψ diagonal plus ``correction``, for rhs of shape (2m, k).
        kl, ku = self._widths
        band = self._band.copy(order="F")
        band[kl + ku + 1, 0::2] += correction
        stacked = np.empty_like(rhs)
        stacked[0::2], stacked[1::2] = rhs[:self.m], rhs[self.m:]
        _, _, sol, info = dgbsv(kl, ku, band, stacked, overwrite_ab=1, overwrite_b=1)
        if info != 0:
            raise np.linalg.LinAlgError("singular collocation matrix")
        return np.concatenate((sol[0::2], sol[1::2]))

    def newton_step(self, x, F):
        """Solve J dx = −F, w eliminated point by point (E1 is local), b bordered."""
        m = self.m
        psi, _, w, b = self.split(x)
        ww = w * w
        c_w = np.where(self.free, 2.0 * b * self._b_coefficient * w
                       + 3.0 * self._phi_coefficient * ww / psi, 1.0)
        # dw = −f_w − a_ψ dψ − a_b db, from C's row.
        f_w = F[2 * m:3 * m] / c_w
        a_psi = np.where(self.free, -self._phi_coefficient * ww * w / (psi * psi), 0.0) / c_w
        a_b = self._b_coefficient * ww / c_w
        p = 3.0 * ww * self._phi_row                # B's coefficient of dw
        rhs = np.zeros((2 * m, 2))
        rhs[:m, 0] = -F[:m]
        rhs[m:, 0] = -F[m:2 * m] + p * f_w
        rhs[m:, 1] = -p * a_b
        sol = self._band_solve(-p * a_psi, rhs)
        z, v = sol[:, 0], sol[:, 1]         # (dψ, dχ) = z − v db
        q = self.norm_weights * 3.0 * ww / self.H   # the mean's coefficient of dw
        qa = q * a_psi
        db = (q @ f_w + qa @ z[:m] - F[-1]) / (qa @ v[:m] - q @ a_b)
        d = z - v * db
        return np.concatenate((d, -f_w - a_psi * d[:m] - a_b * db, [db]))

    def relative_step(self, x, dx) -> float:
        """Max-norm of dx in ψ, w and b relative to their scales (χ's rounding is large)."""
        d_psi, _, d_w, d_b = self.split(dx)
        return max(float(np.abs(d_psi).max()) / self.zeta, float(np.abs(d_w).max()),
                   abs(float(d_b)) / max(abs(float(x[-1])), 1e-300))

    def kernel(self, phi):
        """(ψ, χ) = (ζ K_ℓ[φ], dψ/dy) at the points."""
        m = self.m
        sol = self._band_solve(0.0, np.append(np.zeros(m), -self._phi_row * phi)[:, None])
        return sol[:m, 0], sol[m:, 0]


def spectral_guess(theta_deg, H, params: STZParameters):
    """(start, b, ψ(H)): the closed-form start (a function of the system returning
    (ψ, χ, b)) and rough b, ψ(H) for the surface's inner layer (inf, 0 far from H_stop)."""
    zeta = float(stress_ratio(theta_deg))
    g0 = float(rate_coefficient(shear_stress(0.0, H, theta_deg), params))
    if not _near_threshold(theta_deg, H, params):
        b = (2.0 / 3.0) ** (2.0 / 3.0) * g0 * float(bagnold_coefficient(zeta, params))

        def local(system):
            psi, chi = system.kernel(1.5 * np.sqrt(system.depth / H))
            return psi, chi, b
        return local, math.inf, 0.0
    k, kappa, mean = _threshold_mode(H, params.ell)
    defect = gain_defect(theta_deg, H, params)

    def threshold(system):
        phi0 = np.cos(k * (system.y - 0.5 * H)) / mean
        b = _perturbation_amplitude(system.sh, defect, system.norm_weights, phi0, system.g,
                                    system.free)
        chi = -zeta * kappa * k * np.sin(k * (system.y - 0.5 * H)) / mean
        return zeta * kappa * phi0, chi, b
    return (threshold, math.sinh(params.mu * zeta) * defect * g0,
            zeta * kappa * math.cos(0.5 * k * H) / mean)


def _surface_depth(theta_deg, b, psi_surface, params: STZParameters) -> float:
    """Depth d* of the surface's inner layer, where E1's two terms are equal; 0 if none."""
    if not (math.isfinite(b) and b > 0 and psi_surface > 0):
        return 0.0
    mz = params.mu * float(stress_ratio(theta_deg))
    gp = params.gamma * psi_surface
    g_star = b * gp / (math.cosh(mz) * (gp * math.tanh(mz)) ** (1.0 / 3.0))
    return params.alpha * (g_star / params.E0) ** 3 / math.sin(math.radians(theta_deg))


def _difference_start(theta_deg, H, params: STZParameters):
    mesh = composite_mesh(H, 256, params.ell,
                          base_layer=BASE_LAYER_ELLS * decay_length(theta_deg, params))
    amp = steady_amplitude(theta_deg, H, params, mesh=mesh, tol=1e-8, match_threshold=True)
    if not amp.flows:
        return None

    def interpolated(system):
        psi = np.interp(system.y, amp.mesh.y, amp.psi)
        return psi, np.zeros_like(psi), amp.b
    return interpolated


def _charged(diff, prev_diff):
    # On a plateau the larger; converging at ratio ρ ≤ FAST_RATIO, diff × max(√ρ, FAST_FLOOR).
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(prev_diff > 0, diff / prev_diff, np.inf)
        fast = diff * np.maximum(np.sqrt(ratio), FAST_FLOOR)
    return np.where(ratio > PLATEAU_RATIO, np.maximum(diff, prev_diff),
                    np.where(ratio <= FAST_RATIO, fast, diff))


def _next_degree(n, steps, diff, prev_diff, rtol):
    # The ladder's until the differences' geometric rate r is known; then the step, by r, to
    # a level estimated at AIM rtol, or to one that shows it; ≥ the last step (_charged's
    # premise), ≤ n. The rate only chooses degrees, never the estimate.
    ladder = next((d for d in DEGREES if d > n), 2 * n)
    if prev_diff is None:
        return ladder
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = diff / prev_diff
        rate = ratio ** (1.0 / steps[0])
        error = diff * rate ** steps[1]         # this level's, were the decay geometric
        # A next level with error/9 is charged _charged(error, diff); else a level at error
        # AIM rtol/(2 FAST_FLOOR) comes first.
        goal = np.where(SPECTRAL_SAFETY * _charged(error, diff) <= AIM * rtol, 1.0 / 9.0,
                        AIM * rtol / (SPECTRAL_SAFETY * FAST_FLOOR * error))
        step = np.log(goal) / np.log(rate)
    if not np.all((ratio <= PLATEAU_RATIO) & (goal > 0) & np.isfinite(step)):
        return ladder
    return n + int(min(n, max(steps[1], 4 * math.ceil(float(np.max(step)) / 4))))


def _resampled(level: CollocationSystem):      # a start from a level on other elements
    def start(system):
        psi, chi = _piecewise(level.elements, level.offsets,
                              np.column_stack((level.psi, level.chi)), system.y).T
        return psi, chi, level.b
    return start


def _spectral_fields(level: CollocationSystem, theta_deg, params) -> np.ndarray:
    a = level.b ** 1.5
    phi = level.w ** 3
    rate = a * phi
    u, offset = [], 0.0
    for el, block in zip(level.elements, level.blocks(2.0 * rate * level.y_xi)):
        part = chebyshev(el.n)[3] @ block
        u.append(offset + part)
        offset += part[-1]
    sigma = shear_stress(0.0, level.depth, theta_deg)
    return np.column_stack([phi / (params.gamma * level.psi),
                            steady_temperature(sigma, rate, params), rate, a * level.psi,
                            np.concatenate(u)])


def _piecewise(elements, offsets, values, y):
    out = np.empty(y.shape + values.shape[1:])
    done = np.zeros(y.shape, dtype=bool)
    for el, block in zip(elements, np.split(values, offsets[1:-1])):
        inside = ~done & (y >= el.lower) & (y <= el.upper)
        if np.any(inside):
            out[inside] = chebyshev_interpolate(el.n, block, el.to_xi(y[inside]))
            done |= inside
    return out


@functools.lru_cache(maxsize=32)
def _output_matrix(elements, H, ell):
    # (y, E): the reported heights (Chebyshev points crowd H), the interpolation, ends nodal.
    y = composite_mesh(H, OUTPUT_INTERVALS, ell).y
    offsets = np.cumsum([0] + [e.n + 1 for e in elements])
    matrix = _piecewise(elements, offsets, np.eye(offsets[-1]), y)
    matrix[[0, -1]] = 0.0
    matrix[0, 0] = matrix[-1, -1] = 1.0
    return y, matrix


def _spectral_profile(theta_deg, H, params: STZParameters, rtol, floor, hstop, max_degree,
                      max_iter):
    decay = decay_length(theta_deg, params)
    defect = gain_defect(theta_deg, H, params)
    start, b_guess, psi_surface = spectral_guess(theta_deg, H, params)
    inner = _surface_depth(theta_deg, b_guess, psi_surface, params)
    # Newton's remaining error NEWTON_ERROR_FACTOR step² is then ≤ rtol/10.
    step_tol = min(1e-3, max(STEP_TOL, math.sqrt(0.1 * rtol / NEWTON_ERROR_FACTOR)))
    prev = prev_nodal = prev_diff = best = None
    solved, degrees, iterations, n = [], [], 0, DEGREES[0]
    while True:
        elements = element_layout(H, decay, n, inner)
        if n < (24 if len(elements) == 1 else 16 if rtol < 1e-5 else 0):   # too loose to use
            n = next(d for d in DEGREES if d > n)
            continue
        if n * len(elements) > min(max_degree, 1280) or n > DEGREES[-1]:
            break
        level = CollocationSystem(theta_deg, H, params, elements).solve(
            prev or start, max_iter, step_tol, relative=prev is not None)
        if prev is None and not (level.ok and level.b > 0):
            fallback = _difference_start(theta_deg, H, params)
            if fallback is not None:
                iterations += level.iterations
                level = CollocationSystem(theta_deg, H, params, elements).solve(
                    fallback, max_iter, step_tol)
        iterations += level.iterations
        solved.append(level.degree)
        if prev is None and level.ok and level.b > 0:
            # The solved b, ψ(H) place the surface's inner layer; near Φ the start misplaces
            # it (no inner elements), so the next level is solved on the layout it implies.
            inner = _surface_depth(theta_deg, level.b, float(level.psi[-1]), params)
            if element_layout(H, decay, n, inner) != level.elements:
                n = next(d for d in DEGREES if d > n)
                moved = element_layout(H, decay, n, inner)
                if n * len(moved) > min(max_degree, 1280):
                    break
                level = CollocationSystem(theta_deg, H, params, moved).solve(
                    _resampled(level), max_iter, step_tol, relative=True)
                iterations += level.iterations
                solved.append(level.degree)
        if not (level.ok and level.b > 0):
            break
        nodal = _spectral_fields(level, theta_deg, params)
        if prev is not None:
            # Both levels on the output mesh by one interpolation; the ends stay nodal.
            both = np.hstack((nodal, prev.evaluate_at(prev_nodal,
                                                      [e.n for e in level.elements])))
            y_out, interpolation = _output_matrix(level.elements, H, params.ell)
            values = interpolation @ both
            fields = {"y": y_out, **dict(zip(FIELDS, values[:, :len(FIELDS)].T))}
            coarse = dict(zip(FIELDS, values[:, len(FIELDS):].T))
            diff = _relative_differences(_quantities(coarse), _quantities(fields))
            charged = diff if prev_diff is None else _charged(diff, prev_diff)
            est = (SPECTRAL_SAFETY * charged + floor + 0.1 * EPS * n ** 2 / defect
                   + NEWTON_ERROR_FACTOR * level.step ** 2)
            best = (level, fields, est)
            if np.all(est <= rtol):
                break
            n_next = _next_degree(n, np.diff(degrees[-2:] + [n]), diff, prev_diff, rtol)
            prev_diff = diff
        prev, prev_nodal = level, nodal
        degrees.append(n)
        n = n_next if best is not None else next((d for d in DEGREES if d > n), 2 * n)
    if best is None:
        return ControlledProfile(None, rtol, {}, solved[-2:], "spectral", solved)
    level, fields, est = best
    n_el = len(level.elements)
    prof = SteadyProfile(
        float(theta_deg), float(H), *(fields[name] for name in ("y", *FIELDS)),
        status=Status.CONVERGED, iterations=iterations, residual=level.residual_norm,
        message="", method="nonlocal", N=level.degree, mesh_kind="spectral", b=level.b,
        hstop=hstop, extra={"collocation_points": int(level.y.size - (n_el - 1))})
    what = (f"spectral collocation, {n_el} element{'s' if n_el > 1 else ''} of degree "
            f"{level.elements[0].n}: {{}}")
    return _controlled(prof, est, rtol, what, solved[-2:], "spectral", solved)


@functools.cache
def _blas_pools():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()   # the BLAS libraries loaded by now: numpy's and scipy's


def controlled_profile(theta_deg, H, params: STZParameters, rtol: float = DEFAULT_RTOL, *,
                       max_N: int = DEFAULT_MAX_N, N_start: int = N0,
                       max_iter: int = MAX_NEWTON_ITER, method: str = "auto"
                       ) -> ControlledProfile:
    """Steady nonlocal profile with relative error ≤ rtol, or an honest estimate.

    Parameters
    ----------
    theta_deg, H, params — as for :func:`steady_amplitude`
    rtol : float — relative tolerance of u(H), T(0), Δ(0) and the profiles, in [1e-12, 0.1]
    max_N, N_start : int — cost cap (finest level's intervals, largest Σ n_e); coarsest level
    max_iter : int — Newton iteration cap of each level
    method : {"auto", "spectral", "differences"} — ``"auto"``: spectral, and where it
        misses rtol the finite differences too, the smaller estimate winning

    Returns
    -------
    ControlledProfile — converged, tolerance-not-met (values and estimates kept), jammed
    for H ≤ H_stop, or a solver failure
    """
    with _blas_pools().limit(limits=BLAS_THREADS, user_api="blas"):   # None: as it is
        H = check_height(H)
        if method not in METHODS:
            raise InputError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
        hstop = float(hstop_exact(theta_deg, params))
        if H <= hstop:
            return ControlledProfile(steady_profile(theta_deg, H, params, N_start), rtol)
        check_height_over_ell(H, params.ell)
        # Every level shares the gain defect's rounding (u ∝ (G κ1 − 1)^{3/2}).
        defect = gain_defect(theta_deg, H, params)
        floor = ROUNDING_FLOOR + (1.5e-14 / defect if defect > 0 else math.inf)
        spectral = None
        if method in ("auto", "spectral"):
            spectral = _spectral_profile(theta_deg, H, params, rtol, floor, hstop, max_N,
                                         max_iter)
            prof, degrees = spectral.profile, spectral.solved
            if prof is not None and (prof.ok or method == "spectral"):
                return spectral
            if method == "spectral":
                why = (f"spectral collocation: Newton failed at total degree {degrees[-1]}"
                       if degrees else f"spectral collocation: no level fits the cost cap {max_N}")
                failed = _jammed_profile(theta_deg, H, composite_mesh(H, N_start, params.ell),
                                         "nonlocal", hstop, why, status=Status.NOT_CONVERGED)
                return replace(spectral, profile=failed, estimate={}, levels=[], scheme="")
        differences = _extrapolated(theta_deg, H, params, rtol, max_N, N_start, floor, hstop,
                                    max_iter)
        if (spectral is not None and spectral.profile is not None and differences.estimate
                and max(spectral.estimate.values()) < max(differences.estimate.values())):
            return spectral
        return differences
