"""Linear stability of the jammed state: the principal eigenvalue of A(θ) · K_h.

At zero amplitude the steady problem is ε̇ = A(θ) K_ℓ[ε̇] (see :mod:`stzgran.model.stz`), so
a layer of height H flows iff A κ1(H) > 1, κ1 the principal eigenvalue of the kernel.
This module computes the eigenvalue of the *discretised* kernel K_h = (M + ℓ²S + ℓB)⁻¹ M
of :class:`stzgran.discretisation.kernel.KernelOperator` (P1 finite elements), without forming it:

    K_h w = κ w   ⇔   (M + ℓ²S + ℓB) w = (1/κ) M w   ⇔   (ℓ²S + ℓB) w = ν M w,

with κ = 1/(1 + ν). The last form is the P1 discretisation of −ℓ² w'' = ν w with the
Robin conditions w' = ±w/ℓ, a symmetric positive definite tridiagonal pencil. Working
with ν instead of λ = 1 + ν avoids the cancellation λ − 1 in thick layers (ν ≈ (πℓ/H)²).

Eigen-solver: two inverse iterations from the constant vector, then Rayleigh-quotient
iteration (cubic convergence), each step one O(N) tridiagonal solve. It stops when the
Rayleigh quotient has converged and checks the eigenpair's backward error. The result is certified principal: ℓ²S + ℓB is an
irreducible M-matrix (off-diagonals −ℓ²/h < 0, weakly diagonally dominant, strictly in
the Robin rows), so (ℓ²S + ℓB)⁻¹ M is entrywise positive and, by Perron–Frobenius, the
eigenvector of the smallest ν is the only one of one sign. The solver checks the sign.

Predicate: f(H) = A κ_h(H) − 1 = (A − 1 − ν_h(H)) / (1 + ν_h(H)), a smooth signed quantity
with a simple root at H_stop (dν/dH < 0). The P1 error of ν is O(h²) with an expansion in
even powers of h on a uniform mesh, so Richardson extrapolation ν_R = (4 ν_2N − ν_N)/3
removes the leading term (measured in the tests and the benchmark).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from stzgran.errors import SolverError
from stzgran.discretisation.kernel import mass_matrix, tridiagonal_product
from stzgran.discretisation.mesh import MIN_INTERVALS, Mesh, uniform_mesh
from stzgran.thresholds.exact import rounding_part
from stzgran.thresholds.result import RICHARDSON_PART, ErrorPart, HstopResult, from_root
from stzgran.parameters import STZParameters
from stzgran.solvers import roots
from stzgran.thresholds.registry import method

#: Default number of intervals of the uniform mesh on [0, H]. The principal eigenfunction
#: is one arch of a cosine, kH/2 < π/2, so the relative P1 error of ν is about
DEFAULT_INTERVALS = method("linear").defaults["N"]
#: Inverse iterations with zero shift before Rayleigh-quotient iteration. The start is the
#: constant vector, symmetric like the principal mode, so the first competing mode is the
#: third (ν1/ν3 ≤ 1/9): two steps leave a contamination below ~1e-2, well inside the
#: basin of the principal eigenvalue for RQI.
PRE_ITERATIONS = 2
#: Rayleigh-quotient iterations allowed (cubic convergence: 3 normally suffice).
MAX_RQI = 12
#: Stop when the Rayleigh quotient changes by less than this, relatively. The quotient's
#: error is quadratic in the eigenvector's, e, and RQI maps e to O(e³): a change of 1e-12
#: means e ≈ 1e-6 before the step and ≈ 1e-18 after it, so the last quotient is exact to
#: rounding.
RQI_RTOL = 1e-12
#: Relative shifts tried, in turn, away from an exactly singular Rayleigh quotient. The
#: last pivot of (S_ℓ − ρM) is a difference of terms of size ℓ²/h_min, so on meshes with
#: h_min ≪ ℓ it rounds to zero for shifts within about ε ℓ²/(h_min² ν) of ν (seen at 1e-14
#: on a graded mesh of H = 0.05ℓ); 1e-12 and 1e-9 clear it.
SHIFT_NUDGES = (64 * np.finfo(float).eps, 1e-12, 1e-9)
#: Accept the eigenpair when its relative backward error is below this. Converged pairs
#: measure a few ulps (tests/thresholds/test_linear.py); 1e-12 leaves room for rounding on
#: extreme meshes and, ν being well separated (ν1/ν3 ≤ 1/9), still bounds its relative
#: error far below any tolerance used.
BACKWARD_TOL = 1e-12


@dataclass(frozen=True)
class EigenResult:
    """Principal eigenpair of the Robin pencil (ℓ²S + ℓB) w = ν M w.

    Attributes
    ----------
    nu : float
        Smallest eigenvalue ν (> 0); the kernel's eigenvalue is κ = 1/(1 + ν).
    vector : ndarray, shape (N + 1,)
        Eigenvector, positive, M-normalised (wᵀ M w = 1).
    iterations : int
        Tridiagonal solves used.
    residual : float
        Relative backward error max|S_ℓ w − ν M w| / max(|S_ℓ||w| + ν|M||w|), S_ℓ = ℓ²S + ℓB.
    """

    nu: float
    vector: np.ndarray
    iterations: int
    residual: float

    @property
    def kappa(self) -> float:
        """The discrete kernel's principal eigenvalue κ_h = 1/(1 + ν)."""
        return 1.0 / (1.0 + self.nu)


def robin_pencil(mesh: Mesh, ell: float):
    """P1 matrices of (ℓ²S + ℓB) and M on a mesh, as tridiagonal (off, diag) pairs.

    M + (ℓ²S + ℓB) is exactly :attr:`KernelOperator.helmholtz`; assembling ℓ²S + ℓB
    directly keeps ν accurate when h ≫ ℓ, where subtracting M would cancel.

    Returns
    -------
    (stiff_off, stiff_diag), (mass_off, mass_diag) : tuple of ndarray
        Shapes (N,) and (N + 1,).
    """
    h = mesh.h
    n = mesh.y.size
    ell = float(ell)
    stiff_diag = np.zeros(n)
    stiff_diag[:-1] += ell * ell / h
    stiff_diag[1:] += ell * ell / h
    stiff_diag[0] += ell
    stiff_diag[-1] += ell
    stiff_off = -ell * ell / h
    return (stiff_off, stiff_diag), mass_matrix(mesh)


def _tri_solve(off, diag, rhs):
    # dgtsv overwrites its inputs: pass copies. Partial pivoting keeps it stable when the
    # shifted matrix is nearly singular, which is what inverse iteration relies on.
    _, _, _, x, info = lapack.dgtsv(off.copy(), diag.copy(), off.copy(), rhs)
    if info != 0:
        return None
    return x


def _rayleigh_quotient(w, h, ell, mw):
    """wᵀ(ℓ²S + ℓB)w / wᵀMw, the stiffness form summed as squares of differences.

    Forming (ℓ²S + ℓB) w first would cancel terms of size ℓ²/h down to the second
    difference; Σ ℓ² (Δw)²/h + ℓ (w0² + wN²) has no cancellation.
    """
    dw = np.diff(w)
    num = ell * ell * float(np.sum(dw * dw / h)) + ell * (w[0] ** 2 + w[-1] ** 2)
    return num / float(w @ mw)


def principal_eigenpair(mesh: Mesh, ell: float) -> EigenResult:
    """Smallest eigenvalue ν of (ℓ²S + ℓB) w = ν M w, O(N) per solve.

    Parameters
    ----------
    mesh : Mesh
        Nodes on [0, H], shape (N + 1,).
    ell : float
        Kernel range ℓ (> 0).

    Raises
    ------
    SolverError
        If the iteration does not reach a backward error of :data:`BACKWARD_TOL`, or the
        eigenvector is not of one sign (then it is not the principal one).
    """
    ell = float(ell)
    h = mesh.h
    (s_off, s_diag), (m_off, m_diag) = robin_pencil(mesh, ell)
    w = np.ones(mesh.y.size)
    solves = 0
    for _ in range(PRE_ITERATIONS):
        w = _tri_solve(s_off, s_diag, tridiagonal_product(m_off, m_diag, w))
        solves += 1
        w /= np.max(np.abs(w))
    rho = math.nan
    for _ in range(MAX_RQI):
        mw = tridiagonal_product(m_off, m_diag, w)
        rho_new = _rayleigh_quotient(w, h, ell, mw)
        change = abs(rho_new - rho)
        rho = rho_new
        if change <= RQI_RTOL * rho:
            break
        z = _tri_solve(s_off - rho * m_off, s_diag - rho * m_diag, mw)
        solves += 1
        for nudge in SHIFT_NUDGES:
            if z is not None:
                break
            # A pivot is exactly zero: rho is an eigenvalue to working precision. Move the
            # shift off it; inverse iteration with a shift this close still converges in
            # one step (contamination ∝ nudge·ν1/(ν3 − ν1)).
            shift = rho * (1.0 + nudge)
            z = _tri_solve(s_off - shift * m_off, s_diag - shift * m_diag, mw)
            solves += 1
        if z is None or not np.all(np.isfinite(z)):
            break
        w = z / np.max(np.abs(z))
    residual = _backward_error(w, rho, s_off, s_diag, m_off, m_diag)
    if not residual <= BACKWARD_TOL:
        raise SolverError("principal eigenvalue: Rayleigh-quotient iteration did not converge",
                          status="max-iterations", iterations=solves, residual=residual)
    if not (np.all(w > 0) or np.all(w < 0)):
        raise SolverError("principal eigenvalue: eigenvector changes sign, so it is not the "
                          "principal mode", status="wrong-mode", iterations=solves,
                          residual=residual)
    w = np.abs(w) / math.sqrt(float(np.abs(w) @ np.abs(mw)))
    return EigenResult(rho, w, solves, residual)


def _backward_error(w, rho, s_off, s_diag, m_off, m_diag) -> float:
    """max |S w − ρ M w| / max (|S| |w| + ρ |M| |w|): the eigenpair's relative backward error."""
    r = tridiagonal_product(s_off, s_diag, w) - rho * tridiagonal_product(m_off, m_diag, w)
    aw = np.abs(w)
    scale = (tridiagonal_product(np.abs(s_off), np.abs(s_diag), aw)
             + abs(rho) * tridiagonal_product(m_off, m_diag, aw))
    return float(np.max(np.abs(r)) / np.max(scale))


def discrete_nu(H: float, ell: float, N: int = DEFAULT_INTERVALS) -> float:
    """ν_h of the uniform N-interval mesh on [0, H]: κ_h = 1/(1 + ν_h)."""
    return principal_eigenpair(uniform_mesh(H, N), ell).nu


def richardson_nu(H: float, ell: float, N: int = DEFAULT_INTERVALS):
    """Richardson-extrapolated ν from meshes of N and 2N intervals.

    Returns
    -------
    nu_extrapolated, nu_2N : float
        (4 ν_2N − ν_N)/3, which removes the O(h²) term, and the finer raw value.
    """
    nu_n = discrete_nu(H, ell, N)
    nu_2n = discrete_nu(H, ell, 2 * N)
    return (4.0 * nu_2n - nu_n) / 3.0, nu_2n


class LinearPredicate:
    """The signed flow predicate f(H) = A κ_h(H) − 1 of the linearised steady problem.

    Parameters
    ----------
    gain_minus_one : float
        A(θ) − 1 = γ tanθ tanh(μ tanθ) − 1 (> 0 above the Coulomb angle).
    ell : float
        Kernel range ℓ.
    N : int
        Intervals of the uniform mesh on [0, H].
    richardson : bool
        Extrapolate ν from N and 2N intervals (default) or use ν_N as it is.

    Attributes
    ----------
    last_raw : float
        Predicate value at the last H with the un-extrapolated ν_2N (for error estimates).
    """

    def __init__(self, gain_minus_one: float, ell: float, N: int = DEFAULT_INTERVALS,
                 richardson: bool = True):
        self.excess = float(gain_minus_one)
        self.ell = float(ell)
        self.N = int(N)
        self.richardson = bool(richardson)
        self.last_raw = math.nan

    def _value(self, nu: float) -> float:
        # A κ − 1 = (A − 1 − ν)/(1 + ν): A − 1 enters directly, never 1 + small − 1.
        return (self.excess - nu) / (1.0 + nu)

    def __call__(self, H: float) -> float:
        if self.richardson:
            nu, nu_raw = richardson_nu(H, self.ell, self.N)
            self.last_raw = self._value(nu_raw)
        else:
            nu = discrete_nu(H, self.ell, self.N)
            self.last_raw = self._value(nu)
        return self._value(nu)


def discretisation_error(H: float, ell: float, N: int) -> float:
    """Relative error estimate of the Richardson value of ν (hence of H_stop) at H.

    Two extrapolations, R1 from meshes (M, N) with M = N//2 and R2 from (N, 2N). R1 is
    the less accurate (its O(h⁴) remainder is 4r² = 16 times R2's, r = N/M, measured), so
    |R1 − R2| bounds R2's error with a wide margin. |d ln H / d ln ν| ≤ 1 at the root
    (docs/hstop.md), so the relative error of ν bounds that of H.
    """
    coarse = max(MIN_INTERVALS, N // 2)
    r2 = (N / coarse) ** 2
    nu_c = discrete_nu(H, ell, coarse)
    nu_n = discrete_nu(H, ell, N)
    r1 = (r2 * nu_n - nu_c) / (r2 - 1.0)
    r2_value, _ = richardson_nu(H, ell, N)
    return abs(r1 - r2_value) / abs(r2_value)


def linear_hstop(theta: float, params: STZParameters, *, excess: float, rtol: float, N: int,
                 start: float, root_method: str, **_settings) -> HstopResult:
    """The ``linear`` method at one angle above Φ: the root of A κ_h(H) − 1.

    Parameters
    ----------
    theta : float
        Inclination (degrees).
    params : STZParameters
    excess : float
        A − 1 > 0 at this angle.
    rtol : float
        Tolerance on the estimated relative error: the root finder shrinks its bracket
        to it, and a result whose whole estimate (bracket, discretisation, rounding)
        exceeds it has status ``tolerance-not-met``.
    N : int
        Intervals of the uniform mesh (Richardson also uses 2N, the estimate N/2).
    start : float
        Starting height of the bracket search (unit of ℓ).
    root_method : {"itp", "bisect"}

    Returns
    -------
    HstopResult
        Its bracket is the root finder's widened by the discretisation and rounding
        estimates (:func:`~stzgran.thresholds.result.from_root`).
    """
    predicate = LinearPredicate(excess, params.ell, N)
    root = roots.find_threshold(predicate, start, rtol, method=root_method)
    parts = ((ErrorPart(RICHARDSON_PART, discretisation_error(root.root, params.ell, N),
                        falls_with_N=True),
              rounding_part(theta, params))
             if root.ok else ())
    return from_root(theta, "linear", root, rtol=rtol, parts=parts, widen=True)
