"""Spectral collocation of the steady problem in the kernel's ODE form.

The exponential kernel is the Green's function of 1 − ℓ² d²/dy² with Robin conditions, so
ψ = ω/a (a the mean strain rate, as in the amplitude form of
:mod:`stzgran.solvers.steady.system`) solves

    ψ − ℓ² ψ'' = ζ φ,   ψ'(0) = ψ(0)/ℓ,   ψ'(H) = −ψ(H)/ℓ,
    (b/g) w² + c w³/(γψ) = s   (E1, φ = w³, g = E0 (σ/α)^{1/3}, w = 0 where σ = 0),
    ∫_0^H φ dy = H             (the shape has unit mean; b^{3/2} = u(H)/(2H)).

Change of variable. Near the free surface w ∝ (H − y)^{1/6} times a power series in
(H − y)^{1/6} (E1 with g ∝ (H − y)^{1/3}); the surface elements of
:mod:`stzgran.discretisation.elements` are linear in t = (H − y)^{1/6}, which makes w, φ,
ψ and u analytic in their variable ξ, so polynomials converge geometrically where
polynomials in y converge algebraically (the finite-difference solver's O(N⁻²), and the
N^(−4/3) of its near-threshold correction, come from that singularity). The base's and
the surface's boundary layers (width ~max(ℓ, ℓ_bl)) get graded elements of their own.
The system is written first order in each element's ξ, ψ_ξ = y_ξ χ and
χ_ξ = y_ξ (ψ − ζ φ)/ℓ², which keeps every coefficient regular at the surface (y_ξ → 0).

Collocation. Unknowns (ψ, χ, w) at the Chebyshev points of each element
(:mod:`stzgran.discretisation.chebyshev`; an interface twice), and b. The ψ equation
holds at every point; the χ equation at interior points, with the two Robin conditions
at the layer's ends and continuity of ψ and ψ' at the interfaces; E1 at every point
(w = 0 at the surface); the Clenshaw–Curtis normalisation once. Newton's step eliminates
w exactly (E1's w block is diagonal) and solves the (ψ, χ, b) system, banded in (ψ, χ)
and bordered by b (:mod:`stzgran.solvers.steady.spectral_linear`);
the first level starts from a closed-form guess
(:mod:`stzgran.solvers.steady.spectral_starts`), each later one from the previous level
interpolated.

This discretisation shares nothing with the finite-difference solver (mesh, kernel
quadrature, variable) nor with the Nyström reference of :mod:`stzgran.solvers.reference`
(which integrates the kernel itself, in t = (1 − y/H)^{1/2}).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from stzgran.discretisation import chebyshev
from stzgran.model.stz import check_rates, shear_stress, stress_ratio
from stzgran.model.steady import rate_coefficient
from stzgran.parameters import STZParameters
from stzgran.solvers.line_search import backtrack
from stzgran.solvers.steady.spectral_linear import BorderedSolver
from stzgran.solvers.steady.starts import _positive_cubic_root
from stzgran.status import Status

#: Newton stops after a full step whose max-norm, relative to each unknown's scale (b
#: relative to itself), is below the level's step tolerance (:func:`step_tolerance`).
#: Quadratic convergence leaves ~step² behind (measured: steps 3e-1, 4e-2, 8e-4, 3e-7,
#: 2e-13 at 24°, H = 5, each ≈ 0.5 × the last one squared), which the estimate adds
#: (:data:`NEWTON_ERROR_FACTOR` · step²), so one more step would only confirm it.
#: This is the tightest tolerance, used for rtol ≤ 1e-10: it keeps that term ≤ 1e-11.
STEP_TOL = 1e-6
#: The loosest step tolerance: steps below it are well inside the quadratic regime
#: (the measured constant, ~0.5, holds from steps of 0.3 down).
MAX_STEP_TOL = 1e-3
#: Share of rtol the remaining Newton error may take: the step tolerance is
#: √(NEWTON_SHARE · rtol / NEWTON_ERROR_FACTOR), within [STEP_TOL, MAX_STEP_TOL], so a
#: loose rtol stops a step earlier (at rtol 1e-6 the second level needs one step, not
#: two) while the term stays ≤ a tenth of rtol.
NEWTON_SHARE = 0.1
#: Bound on the error a converged level keeps from Newton, in units of its last step²
#: (the quadratic-convergence constant, step over the previous step², measured 0.33 … 0.93
#: from a closed-form start and 0.76 … 3.1 from an interpolated one at 24°, H = 5 … 40,
#: benchmarks/spectral_solves.py; 10 gives a margin of 3).
NEWTON_ERROR_FACTOR = 10.0
#: Newton stops at this many iterations (quadratic convergence from an interpolated start
#: needs ≤ 6).
MAX_ITER = 30
#: Fraction of the distance to w = 0 or ψ = 0 that one step may cover (keeps both
#: positive, as in the finite-difference Newton).
_TO_BOUNDARY = 0.9
#: A merit (squared residual) this small is rounding: any step is accepted there.
_MERIT_FLOOR = 1e-26


def _point_offsets(elements) -> np.ndarray:
    """Index of each element's first point in the stacked points (an interface twice),
    and their total: shape (len(elements) + 1,)."""
    return np.concatenate(([0], np.cumsum([e.n + 1 for e in elements])))


@dataclass(frozen=True)
class SpectralLevel:
    """The collocation solution on one set of elements.

    Attributes
    ----------
    elements : tuple of Element
        From the base up; element e has elements[e].n + 1 points.
    y : ndarray, shape (Σ (n_e + 1),)
        Heights of the points, element by element (an interface appears twice).
    depth : ndarray, shape of y
        H − y at the points, without the rounding of y near the surface.
    slope : ndarray, shape of y
        dy/dξ at the points, each element's own map.
    b : float
        Amplitude b = (u(H)/(2H))^{2/3}.
    psi, chi, w : ndarray, shape of y
        ψ = ω/a, χ = dψ/dy, w = φ^{1/3} at the points.
    status : Status
    iterations : int
    step : float
        Relative max-norm of the last Newton step.
    residual : float
        Max-norm of the scaled residual at the returned point.
    """

    elements: tuple
    y: np.ndarray
    depth: np.ndarray
    slope: np.ndarray
    b: float
    psi: np.ndarray
    chi: np.ndarray
    w: np.ndarray
    status: str
    iterations: int
    step: float
    residual: float = math.nan

    @property
    def ok(self) -> bool:
        return self.status == Status.CONVERGED

    @property
    def degree(self) -> int:
        """Σ n_e, the level's size measure."""
        return sum(e.n for e in self.elements)

    @cached_property
    def _offsets(self):
        return _point_offsets(self.elements)

    def blocks(self, values):
        """``values`` (shape of y) split element by element (views)."""
        off = self._offsets
        return [values[off[e]:off[e + 1]] for e in range(len(self.elements))]

    def evaluate(self, values, y):
        """The piecewise interpolant of ``values`` (shape (len(self.y),) or (len(self.y),
        k)) at heights y (each height in the first element that holds it)."""
        y = np.asarray(y, dtype=float)
        values = np.asarray(values, dtype=float)
        out = np.empty(y.shape + values.shape[1:])
        done = np.zeros(y.shape, dtype=bool)
        for el, block in zip(self.elements, self.blocks(values)):
            inside = ~done & (y >= el.lower) & (y <= el.upper)
            if np.any(inside):
                out[inside] = chebyshev.interpolate(el.n, block, el.to_xi(y[inside]))
                done |= inside
        return out

    def evaluate_at(self, values, degrees):
        """The interpolant of ``values`` (shape of self.y, or (len(y), k)) at the points of
        the same elements at other ``degrees`` (one per element); concatenated."""
        return np.concatenate([chebyshev.resample_matrix(el.n, n) @ mine for el, mine, n
                               in zip(self.elements, self.blocks(values), degrees)])


class _CollocationSystem:
    """Residual of the collocated equations on the elements, and the Newton step.

    Unknowns x = (ψ, χ, w, b), ψ, χ and w of shape (m,) over all points (an interface
    twice), m = Σ (n_e + 1). Rows: A (ψ equation, every point), B (χ equation, interior
    points; Robin and interface conditions at element ends), C (E1, every point), and the
    normalisation. The A and B rows are linear in (ψ, χ) but for B's ζφ term, so their
    residual is one product with the static matrix plus that term. The step eliminates
    w: C's block in w is diagonal, so the Schur complement on (ψ, χ, b) is exact, and of
    its entries only B's ψ-diagonal, B's b column and the normalisation row change from
    one iterate to the next (:mod:`stzgran.solvers.steady.spectral_linear` solves it).
    """

    def __init__(self, theta_deg, H, params: STZParameters, elements):
        self.elements = tuple(elements)
        self.H = float(H)
        self.ell = ell = float(params.ell)
        mz = check_rates(theta_deg, params)
        self.zeta = float(stress_ratio(theta_deg))
        self.sh, self.ch = math.sinh(mz), math.cosh(mz)
        self.gamma = float(params.gamma)
        self.offsets = _point_offsets(self.elements)
        self.m = m = int(self.offsets[-1])
        xi = [chebyshev.points(e.n) for e in self.elements]
        y, depth, slope = zip(*(e.geometry(x) for e, x in zip(self.elements, xi)))
        self.y, self.depth, self.y_xi = (np.concatenate(v) for v in (y, depth, slope))
        # The stress at depth d is the base stress of a layer of height d (no H − y).
        sigma = shear_stress(0.0, self.depth, theta_deg)
        self.g = rate_coefficient(sigma, params)
        self.free = self.g > 0.0
        self.g_safe = np.where(self.free, self.g, 1.0)
        # E1 over s: (b/(g s)) w² + (c/(γ s)) w³/ψ − 1 (zero coefficient where σ = 0).
        self._b_coefficient = np.where(self.free, 1.0 / (self.g_safe * self.sh), 0.0)
        self._phi_coefficient = self.ch / (self.gamma * self.sh)
        # ∫_0^H φ dy = Σ_e ∫_0^1 φ y_ξ dξ.
        self.norm_weights = np.concatenate([
            chebyshev.clenshaw_curtis_weights(e.n) for e in self.elements]) * self.y_xi
        self.size = 3 * m + 1
        # Rows A and B read as errors in ψ (ψ ~ ζ, χ ~ ζ/ℓ).
        self.kA, self.kB = 1.0 / self.zeta, ell / self.zeta
        self._special = self._special_rows()
        self.interior = np.ones(m, dtype=bool)
        self.interior[[row for row, _ in self._special]] = False
        # B's ζφ term, per point (zero in the replaced rows).
        self._phi_row = np.where(self.interior, self.y_xi * self.zeta / ell ** 2 * self.kB,
                                 0.0)
        static = self._static_reduced_matrix()
        self._linear = static[:2 * m, :2 * m]       # a view: nothing writes the static matrix
        self.solver = BorderedSolver(static, [e.n for e in self.elements])

    def split(self, x):
        m = self.m
        return x[:m], x[m:2 * m], x[2 * m:3 * m], x[-1]

    def _special_rows(self):
        """(row, ((column, coefficient), …)) of the B rows replaced by conditions, in the
        unknowns (ψ: 0 … m−1, χ: m … 2m−1)."""
        ell, off, m = self.ell, self.offsets, self.m
        rows = [(0, ((m, 1.0), (0, -1.0 / ell))),                  # base: ψ' = ψ/ℓ
                (m - 1, ((2 * m - 1, 1.0), (m - 1, 1.0 / ell)))]   # surface: ψ' = −ψ/ℓ
        for e in range(len(self.elements) - 1):
            top, bottom = off[e + 1] - 1, off[e + 1]
            rows.append((top, ((top, 1.0), (bottom, -1.0))))              # ψ continuous
            rows.append((bottom, ((m + bottom, 1.0), (m + top, -1.0))))   # ψ' continuous
        return rows

    def _static_reduced_matrix(self):
        """The (2m + 1)² matrix of the eliminated step without its iterate-dependent part."""
        m = self.m
        R = np.zeros((2 * m + 1, 2 * m + 1))
        for e, el in enumerate(self.elements):
            D = chebyshev.differentiation_matrix(el.n)
            lo, hi = self.offsets[e], self.offsets[e + 1]
            R[lo:hi, lo:hi] = D * self.kA
            R[m + lo:m + hi, m + lo:m + hi] = D * self.kB
        diag = np.arange(m)
        R[diag, m + diag] = -self.y_xi * self.kA
        inner = diag[self.interior]
        R[m + inner, inner] = -self.y_xi[inner] / self.ell ** 2 * self.kB
        for row, entries in self._special:
            R[m + row, :] = 0.0
            for col, value in entries:
                R[m + row, col] = value * self.kB
        return R

    def residual(self, x):
        m = self.m
        psi, w, b = x[:m], x[2 * m:3 * m], x[-1]
        phi = w * w * w
        F = np.empty(self.size)
        F[:2 * m] = self._linear @ x[:2 * m]
        F[m:2 * m] += self._phi_row * phi
        e1 = b * self._b_coefficient * w * w + self._phi_coefficient * phi / psi - 1.0
        F[2 * m:3 * m] = np.where(self.free, e1, w)
        F[-1] = (self.norm_weights @ phi - self.H) / self.H
        return F

    def newton_step(self, x, F):
        """Solve J dx = −F with w eliminated (see the class docstring)."""
        m = self.m
        psi, w, b = x[:m], x[2 * m:3 * m], x[-1]
        free = self.free
        # E1's derivatives: dC = c_w dw + c_psi dψ + c_b db (diagonal in the nodes), each
        # divided by c_w (w = −(F_C + c_psi dψ + c_b db)/c_w).
        ww = w * w
        c_b = self._b_coefficient * ww
        c_w = np.where(free, 2.0 * b * self._b_coefficient * w
                       + 3.0 * self._phi_coefficient * ww / psi, 1.0)
        q_psi = np.where(free, -self._phi_coefficient * ww * w / (psi * psi), 0.0) / c_w
        q_b = c_b / c_w
        q_F = F[2 * m:3 * m] / c_w
        # Rows that contain w: B's interior rows (ζ φ term) and the normalisation.
        b_w = 3.0 * ww * self._phi_row
        n_w = self.norm_weights * 3.0 * ww / self.H
        rhs = np.empty(2 * m + 1)
        rhs[:m] = -F[:m]
        rhs[m:2 * m] = b_w * q_F - F[m:2 * m]
        rhs[-1] = float(n_w @ q_F) - F[-1]
        d = self.solver.solve(-b_w * q_psi, -b_w * q_b, -n_w * q_psi, -float(n_w @ q_b), rhs)
        d_psi, d_b = d[:m], d[-1]
        dx = np.empty(self.size)
        dx[:2 * m] = d[:2 * m]
        dx[2 * m:3 * m] = -(q_F + q_psi * d_psi + q_b * d_b)
        dx[-1] = d_b
        return dx

    def max_step(self, x, dx):
        """Largest damping in (0, 1] that keeps w (where σ > 0) and ψ positive, with
        _TO_BOUNDARY's margin."""
        m = self.m
        lam = 1.0
        for value, step in ((x[2 * m:3 * m][self.free], dx[2 * m:3 * m][self.free]),
                            (x[:m], dx[:m])):
            shrink = step < 0
            if np.any(shrink):
                lam = min(lam, _TO_BOUNDARY * float(np.min(value[shrink] / -step[shrink])))
        return lam

    def relative_step(self, x, dx) -> float:
        """Max-norm of dx in ψ, w and b relative to their scales (b's to |b|). χ is left
        out: in the thin elements near the surface it is D ψ / y_ξ with y_ξ ~ 1e-7, so
        its rounding there is far above the solution's and says nothing about it."""
        m = self.m
        return max(float(np.max(np.abs(dx[:m]))) / self.zeta,
                   float(np.max(np.abs(dx[2 * m:3 * m]))),
                   abs(float(dx[-1])) / max(abs(float(x[-1])), 1e-300))

    def kernel(self, phi):
        """(ψ, χ) = (ζ K_ℓ[φ], dψ/dy) on the points for a given φ: the A and B rows with φ
        held fixed, one linear solve (the guesses' ψ, exact for the discrete kernel)."""
        m = self.m
        rhs = np.zeros(2 * m)
        rhs[m:] = -self._phi_row * phi
        sol = self.solver.solve_operator(rhs)
        return sol[:m], sol[m:]

    def pack(self, psi, chi, w, b):
        return np.concatenate((psi, chi, w, [b]))


def step_tolerance(rtol: float) -> float:
    """Newton's step tolerance for a level controlled to ``rtol``: the remaining error,
    ≤ NEWTON_ERROR_FACTOR · tol², is then ≤ NEWTON_SHARE · rtol (see :data:`STEP_TOL`)."""
    tol = math.sqrt(NEWTON_SHARE * float(rtol) / NEWTON_ERROR_FACTOR)
    return min(MAX_STEP_TOL, max(STEP_TOL, tol))


def _newton(system: _CollocationSystem, x, max_iter=MAX_ITER, step_tol=STEP_TOL):
    """Damped Newton with Armijo backtracking; returns (x, F(x), status, iterations, last
    relative step)."""
    step = math.inf
    F = system.residual(x)
    if not np.all(np.isfinite(F)):
        return x, F, Status.DIVERGED, 0, step
    for it in range(1, max_iter + 1):
        try:
            dx = system.newton_step(x, F)
        except np.linalg.LinAlgError:
            return x, F, Status.SINGULAR_JACOBIAN, it, step
        if not np.all(np.isfinite(dx)):
            return x, F, Status.SINGULAR_JACOBIAN, it, step
        accepted = backtrack(system.residual, x, dx, F, system.max_step(x, dx),
                             merit_floor=_MERIT_FLOOR)
        if accepted is None:
            # No decrease at all: rounding, if the full step was already negligible.
            full = system.relative_step(x, dx)
            status = Status.CONVERGED if full <= step_tol else Status.LINE_SEARCH_FAILED
            return x, F, status, it, full
        x_try, F_try, lam = accepted
        step = system.relative_step(x, lam * dx)
        x, F = x_try, F_try
        if step <= step_tol and lam == 1.0:
            return x, F, Status.CONVERGED, it, step
    return x, F, Status.MAX_ITERATIONS, max_iter, step


def solve_level(theta_deg, H, params: STZParameters, elements, start,
                max_iter: int = MAX_ITER, step_tol: float = STEP_TOL) -> SpectralLevel:
    """Collocation solve on ``elements`` from ``start``.

    ``start`` is a :class:`SpectralLevel` on the same elements (interpolated spectrally,
    element by element, w included), or a function of the collocation system returning
    (ψ, χ, b) at its points (a guess: then w comes from E1 node by node, so that the
    start satisfies E1 exactly; an interpolated w near the surface, where ∂E1/∂w → 0 as
    b → 0, would send Newton's first step far away).
    """
    system = _CollocationSystem(theta_deg, H, params, elements)
    # Trial iterates (and a far guess) may overflow or divide by zero; Newton reads those
    # as non-finite residuals and backtracks or fails, so numpy's warnings would only be
    # noise.
    with np.errstate(all="ignore"):
        if isinstance(start, SpectralLevel):
            degrees = [e.n for e in system.elements]
            psi, chi, w = start.evaluate_at(np.column_stack((start.psi, start.chi, start.w)),
                                            degrees).T
            w = np.where(system.free, np.maximum(w, 0.0), 0.0)
            b = start.b
        else:
            psi, chi, b = start(system)
            psi = np.maximum(psi, 1e-12 * float(np.max(psi)))
            quad = np.where(system.free, b / system.g_safe, np.inf)
            w = _positive_cubic_root(quad, system.ch / (system.gamma * psi), system.sh)
        x, F, status, its, step = _newton(system, system.pack(psi, chi, w, b), max_iter,
                                           step_tol)
        residual = float(np.max(np.abs(F)))
    psi, chi, w, b = system.split(x)
    return SpectralLevel(system.elements, system.y, system.depth, system.y_xi, float(b),
                         psi.copy(), chi.copy(), w.copy(), status, its, step, residual)
