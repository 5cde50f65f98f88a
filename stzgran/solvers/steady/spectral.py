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
w exactly (E1's w block is diagonal) and solves the dense (ψ, χ, b) system (LAPACK gesv);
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

import numpy as np

from stzgran.discretisation import chebyshev
from stzgran.model.stz import check_rates, shear_stress, stress_ratio
from stzgran.parameters import STZParameters
from stzgran.solvers.line_search import backtrack
from stzgran.solvers.steady.starts import _positive_cubic_root
from stzgran.status import Status

#: Newton stops after a full step whose max-norm, relative to each unknown's scale (b
#: relative to itself), is below this: quadratic convergence leaves ~step² ≤ 1e-12
#: behind (measured: steps 3e-1, 4e-2, 8e-4, 3e-7, 2e-13 at 24°, H = 5), which the
#: estimate adds (:data:`NEWTON_ERROR_FACTOR` · step²), so one more step would only
#: confirm it.
STEP_TOL = 1e-6
#: Bound on the error a converged level keeps from Newton, in units of its last step²
#: (the quadratic-convergence constant measured above is ~2; 10 gives a margin of 5).
NEWTON_ERROR_FACTOR = 10.0
#: Newton stops at this many iterations (quadratic convergence from an interpolated start
#: needs ≤ 6).
MAX_ITER = 30
#: Fraction of the distance to w = 0 or ψ = 0 that one step may cover (keeps both
#: positive, as in the finite-difference Newton).
_TO_BOUNDARY = 0.9
#: A merit (squared residual) this small is rounding: any step is accepted there.
_MERIT_FLOOR = 1e-26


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

    def blocks(self, values):
        """``values`` (shape of y) split element by element."""
        cuts = np.cumsum([e.n + 1 for e in self.elements])[:-1]
        return np.split(values, cuts)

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
    normalisation. The step eliminates w: C's block in w is diagonal, so the Schur
    complement on (ψ, χ, b) is exact, and of its entries only B's ψ-diagonal, B's b
    column and the normalisation row change from one iterate to the next; the rest is
    assembled once (``self._base``).
    """

    def __init__(self, theta_deg, H, params: STZParameters, elements):
        self.elements = tuple(elements)
        self.H = float(H)
        self.ell = ell = float(params.ell)
        mz = check_rates(theta_deg, params)
        self.zeta = float(stress_ratio(theta_deg))
        self.sh, self.ch = math.sinh(mz), math.cosh(mz)
        self.gamma = float(params.gamma)
        sizes = [e.n + 1 for e in self.elements]
        self.offsets = np.concatenate(([0], np.cumsum(sizes)))
        self.m = m = int(self.offsets[-1])
        xi = [chebyshev.points(e.n) for e in self.elements]
        self.y = np.concatenate([e.heights(x) for e, x in zip(self.elements, xi)])
        self.depth = np.concatenate([e.depths(x) for e, x in zip(self.elements, xi)])
        self.y_xi = np.concatenate([e.slope(x) for e, x in zip(self.elements, xi)])
        self.D = [chebyshev.differentiation_matrix(e.n) for e in self.elements]
        # The stress at depth d is the base stress of a layer of height d (no H − y).
        sigma = shear_stress(0.0, self.depth, theta_deg)
        self.g = params.E0 * np.cbrt(np.maximum(sigma, 0.0) / params.alpha)
        self.free = self.g > 0.0
        self.g_safe = np.where(self.free, self.g, 1.0)
        # ∫_0^H φ dy = Σ_e ∫_0^1 φ y_ξ dξ.
        self.norm_weights = np.concatenate([
            chebyshev.clenshaw_curtis_weights(e.n) * e.slope(x)
            for e, x in zip(self.elements, xi)])
        self.size = 3 * m + 1
        # Scales: ψ ~ ζ, χ ~ ζ/ℓ, w ~ 1, b ~ g s; rows A and B read as errors in ψ.
        self.b_scale = float(np.max(self.g)) * self.sh
        self.unknown_scale = np.concatenate((
            np.full(m, self.zeta), np.full(m, self.zeta / min(ell, self.H)),
            np.ones(m), [self.b_scale]))
        self.kA, self.kB = 1.0 / self.zeta, ell / self.zeta
        self._special = self._special_rows()
        self.interior = np.ones(m, dtype=bool)
        self.interior[[row for row, _ in self._special]] = False
        # The block-diagonal d/dξ over all elements, and the replaced rows as one matrix
        # on (ψ, χ): each residual is then a few whole-array operations.
        self.D_all = np.zeros((m, m))
        for e, D in enumerate(self.D):
            lo, hi = self.offsets[e], self.offsets[e + 1]
            self.D_all[lo:hi, lo:hi] = D
        self._special_index = np.array([row for row, _ in self._special])
        self._special_matrix = np.zeros((len(self._special), 2 * m))
        for k, (_, entries) in enumerate(self._special):
            for col, value in entries:
                self._special_matrix[k, col] = value * self.kB
        self._base = self._static_reduced_matrix()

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
        for e, D in enumerate(self.D):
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
        psi, chi, w, b = x[:m], x[m:2 * m], x[2 * m:3 * m], x[-1]
        phi = w * w * w
        F = np.empty(self.size)
        F[:m] = (self.D_all @ psi - self.y_xi * chi) * self.kA
        eqB = (self.D_all @ chi - self.y_xi * (psi - self.zeta * phi) / self.ell ** 2) * self.kB
        eqB[self._special_index] = self._special_matrix @ x[:2 * m]
        F[m:2 * m] = eqB
        e1 = ((b / self.g_safe) * w * w + self.ch * phi / (self.gamma * psi)) / self.sh - 1.0
        F[2 * m:3 * m] = np.where(self.free, e1, w)
        F[-1] = (self.norm_weights @ phi - self.H) / self.H
        return F

    def newton_step(self, x, F):
        """Solve J dx = −F with w eliminated (see the class docstring)."""
        psi, _, w, b = self.split(x)
        m = self.m
        gp = self.gamma * psi
        free = self.free
        # E1's derivatives: dC = c_w dw + c_psi dψ + c_b db (diagonal in the nodes).
        c_w = np.where(free, (2.0 * b * w / self.g_safe + 3.0 * self.ch * w * w / gp)
                       / self.sh, 1.0)
        c_psi = np.where(free, -self.ch * w ** 3 / (gp * psi) / self.sh, 0.0)
        c_b = np.where(free, w * w / self.g_safe / self.sh, 0.0)
        # Rows that contain w: B's interior rows (ζ φ term) and the normalisation.
        b_w = np.where(self.interior, self.y_xi * self.zeta * 3.0 * w * w / self.ell ** 2
                       * self.kB, 0.0)
        n_w = self.norm_weights * 3.0 * w * w / self.H
        F_C = F[2 * m:3 * m]
        R = self._base.copy()
        diag = np.arange(m)
        R[m + diag, diag] -= b_w * c_psi / c_w
        R[m:2 * m, -1] = -b_w * c_b / c_w
        R[-1, :m] = -n_w * c_psi / c_w
        R[-1, -1] = -float(n_w @ (c_b / c_w))
        rhs = np.concatenate((-F[:m], -F[m:2 * m] + b_w * F_C / c_w,
                              [-F[-1] + float(n_w @ (F_C / c_w))]))
        d = np.linalg.solve(R, rhs)
        d_psi, d_b = d[:m], d[-1]
        d_w = -(F_C + c_psi * d_psi + c_b * d_b) / c_w
        return np.concatenate((d[:2 * m], d_w, [d_b]))

    def max_step(self, x, dx):
        psi, _, w, _ = self.split(x)
        dpsi, _, dw, _ = self.split(dx)
        lam = 1.0
        for value, step, mask in ((w, dw, self.free), (psi, dpsi, np.ones_like(self.free))):
            shrink = (step < 0) & mask
            if np.any(shrink):
                lam = min(lam, _TO_BOUNDARY * float(np.min(-value[shrink] / step[shrink])))
        return lam

    def relative_step(self, x, dx) -> float:
        """Max-norm of dx in ψ, w and b relative to their scales (b's to |b|). χ is left
        out: in the thin elements near the surface it is D ψ / y_ξ with y_ξ ~ 1e-7, so
        its rounding there is far above the solution's and says nothing about it."""
        m = self.m
        scale = self.unknown_scale.copy()
        scale[-1] = max(abs(float(x[-1])), 1e-300)
        ratio = np.abs(dx) / scale
        return float(max(np.max(ratio[:m]), np.max(ratio[2 * m:])))

    def kernel(self, phi):
        """(ψ, χ) = (ζ K_ℓ[φ], dψ/dy) on the points for a given φ: the A and B rows with φ
        held fixed, one dense solve (the guesses' ψ, exact for the discrete kernel)."""
        m = self.m
        rhs = np.zeros(2 * m)
        rhs[m:] = np.where(self.interior, -self.y_xi * self.zeta * phi / self.ell ** 2
                           * self.kB, 0.0)
        sol = np.linalg.solve(self._base[:2 * m, :2 * m], rhs)
        return sol[:m], sol[m:]

    def pack(self, psi, chi, w, b):
        return np.concatenate((psi, chi, w, [b]))


def _newton(system: _CollocationSystem, x, max_iter=MAX_ITER):
    """Damped Newton with Armijo backtracking; returns (x, status, iterations, last
    relative step)."""
    step = math.inf
    F = system.residual(x)
    if not np.all(np.isfinite(F)):
        return x, Status.DIVERGED, 0, step
    for it in range(1, max_iter + 1):
        try:
            dx = system.newton_step(x, F)
        except np.linalg.LinAlgError:
            return x, Status.SINGULAR_JACOBIAN, it, step
        if not np.all(np.isfinite(dx)):
            return x, Status.SINGULAR_JACOBIAN, it, step
        accepted = backtrack(system.residual, x, dx, F, system.max_step(x, dx),
                             merit_floor=_MERIT_FLOOR)
        if accepted is None:
            # No decrease at all: rounding, if the full step was already negligible.
            full = system.relative_step(x, dx)
            status = Status.CONVERGED if full <= STEP_TOL else Status.LINE_SEARCH_FAILED
            return x, status, it, full
        x_try, F_try, lam = accepted
        step = system.relative_step(x, lam * dx)
        x, F = x_try, F_try
        if step <= STEP_TOL and lam == 1.0:
            return x, Status.CONVERGED, it, step
    return x, Status.MAX_ITERATIONS, max_iter, step


def solve_level(theta_deg, H, params: STZParameters, elements, start,
                max_iter: int = MAX_ITER) -> SpectralLevel:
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
        x, status, its, step = _newton(system, system.pack(psi, chi, w, b), max_iter)
        residual = float(np.max(np.abs(system.residual(x))))
    psi, chi, w, b = system.split(x)
    return SpectralLevel(system.elements, system.y, system.depth, float(b), psi.copy(),
                         chi.copy(), w.copy(), status, its, step, residual)
