"""Discretisation of the depth [0, H]: :func:`make_mesh`, the P1 kernel
:class:`KernelOperator` and the spectral elements :func:`element_layout` (``docs/profile.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import lapack

from stzgran.parameters import check_number, check_positive
from stzgran.status import InputError, SolverError

#: Grading exponent p of the graded and composite meshes (√(H − y) becomes linear in s);
#: the composite mesh's fraction β of nodes over its base layer, λ wide in kernel ranges ℓ.
DEFAULT_GRADING = 2.0
BASE_FRACTION = 0.3
BASE_LAYER_ELLS = 2.0
#: Fewest and most intervals accepted, and the H/ℓ whose meshes keep distinct nodes.
MIN_INTERVALS = 4
MAX_INTERVALS = 200_000
H_OVER_ELL_RANGE = (1e-9, 1e10)
#: Exponent of the surface map: (H − y)^{1/6} is the variable of w's expansion.
SURFACE_POWER = 6
#: Base elements: the first FIRST_WIDTH_DECAYS λ wide, each GRADING_RATIO times the one
#: below, none above REACH_DECAYS λ (exp(−40) is below rounding).
FIRST_WIDTH_DECAYS = 2.0
GRADING_RATIO = 2.0
REACH_DECAYS = 40.0
#: Layers thinner than this many first-element widths are one surface element.
SINGLE_ELEMENT_WIDTHS = 2.0
#: Surface elements' upper ends in t in ratios SURFACE_RATIO towards the inner layer, down
#: to t* = d*^{1/6}, never to depths below MIN_BOUNDARY_DEPTH H.
SURFACE_RATIO = 4.0
MIN_BOUNDARY_DEPTH = 1e-13


@dataclass(frozen=True)
class Mesh:
    """Nodes 0 = y_0 < … < y_N = H of a layer.

    Attributes
    ----------
    y : ndarray, shape (N + 1,) — node heights above the base; H : float — layer height
    kind : str — ``"uniform"``, ``"graded"`` or ``"composite"``
    grading : float — grading exponent p at the free surface (1 for uniform)
    """

    y: np.ndarray
    H: float
    kind: str
    grading: float

    @property
    def N(self) -> int:
        return self.y.size - 1

    @property
    def h(self) -> np.ndarray:
        return np.diff(self.y)

    def trapezoid_weights(self) -> np.ndarray:
        return trapezoid_weights(self.y)


def trapezoid_weights(y: np.ndarray) -> np.ndarray:
    """Trapezoid-rule weights w on the nodes y (shape of y): ∫ f dy ≈ w · f."""
    h = np.diff(y)
    return np.append(0.5 * h, 0.0) + np.insert(0.5 * h, 0, 0.0)


def check_height_over_ell(H: float, ell: float) -> None:
    """InputError unless H/ℓ lies in :data:`H_OVER_ELL_RANGE`."""
    ratio = H / ell
    low, high = H_OVER_ELL_RANGE
    if not low <= ratio <= high:
        raise InputError(f"H/ℓ = {ratio:.3g} (H = {H:g}, ℓ = {ell:g}) is outside {low:g} … "
                         f"{high:g} (unresolved in double precision): choose H or ℓ inside it")


def check_height(H) -> float:
    """H as a float, or an InputError unless it is a finite positive number."""
    return check_positive("layer height H", check_number("layer height H", H))


def uniform_mesh(H: float, N: int) -> Mesh:
    """Uniform mesh of N intervals on [0, H], N an integer ≥ MIN_INTERVALS."""
    H = check_height(H)
    if int(N) != N or N < MIN_INTERVALS:
        raise InputError(f"grid size N must be an integer ≥ {MIN_INTERVALS}, got {N!r}")
    return Mesh(np.linspace(0.0, H, int(N) + 1), H, "uniform", 1.0)


def graded_mesh(H: float, N: int) -> Mesh:
    """Mesh y = H (1 − (1 − s)^p) of N intervals (p = DEFAULT_GRADING)."""
    H, s = check_height(H), uniform_mesh(1.0, N).y
    y = H * (1.0 - (1.0 - s) ** DEFAULT_GRADING)
    y[-1] = H
    return Mesh(y, H, "graded", DEFAULT_GRADING)


def composite_mesh(H: float, N: int, ell: float, base_layer: float | None = None) -> Mesh:
    """Mesh of N intervals graded at the surface, BASE_FRACTION of its nodes over a base
    layer of width ``base_layer`` (default BASE_LAYER_ELLS · ``ell``); kind ``"composite"``."""
    H, s = check_height(H), uniform_mesh(1.0, N).y
    p, beta = DEFAULT_GRADING, BASE_FRACTION
    lam = BASE_LAYER_ELLS * float(ell) if base_layer is None else float(base_layer)
    b_total = -np.expm1(-H / lam)       # B(H), exact for H ≪ λ
    # Start from an upper bound on y: s(y) exceeds each of its terms.
    y_upper = H * (1.0 - np.clip(1.0 - s / (1.0 - beta), 0.0, 1.0) ** p)
    in_base = s < beta
    arg = np.where(in_base, -s * b_total / beta, 0.0)
    y_upper = np.where(in_base, np.minimum(y_upper, -lam * np.log1p(arg)), y_upper)
    t = np.clip(1.0 - y_upper / H, 0.0, 1.0) ** (1.0 / p)
    # Safeguarded Newton on s(t) = s: a step leaving the bracket [lo, hi] is bisection.
    lo, hi = np.zeros_like(s), np.ones_like(s)
    for _ in range(30):
        y = H * (1.0 - t ** p)
        decay = np.exp(-y / lam)
        f = (1.0 - beta) * (1.0 - t) + beta * (1.0 - decay) / b_total - s
        slope = -(1.0 - beta) - beta * decay * (p * H * t ** (p - 1.0) / lam) / b_total
        hi, lo = np.where(f < 0, t, hi), np.where(f > 0, t, lo)
        t_new = t - f / slope
        t_new = np.where((t_new < lo) | (t_new > hi), 0.5 * (lo + hi), t_new)
        step = np.max(np.abs(t_new - t))
        t = t_new
        if step <= 1e-13:
            break
    y = H * (1.0 - t ** p)
    y[0], y[-1] = 0.0, H
    y = np.maximum.accumulate(y)
    if np.any(np.diff(y) <= 0):
        raise InputError(f"grid size N = {N} is too large to resolve the layer in double "
                         "precision; use a smaller N")
    return Mesh(y, H, "composite", p)


def make_mesh(kind: str, H: float, N: int, ell: float | None = None) -> Mesh:
    """Mesh by name: ``"uniform"``, ``"graded"`` or ``"composite"`` (needs ``ell``)."""
    if kind == "composite" and ell is not None:
        return composite_mesh(H, N, ell)
    if kind not in ("uniform", "graded"):
        raise InputError(f"unknown mesh {kind!r} (or no kernel range ell for 'composite'); "
                         "use 'uniform', 'graded' or 'composite' with ell")
    return (uniform_mesh if kind == "uniform" else graded_mesh)(H, N)


def tridiagonal_product(off, diag, f: np.ndarray) -> np.ndarray:
    """T f, T symmetric tridiagonal (diag (n,), off (n − 1,)); f of shape (n,) or (n, k)."""
    f = np.asarray(f, dtype=float)
    out = diag.reshape((-1,) + (1,) * (f.ndim - 1)) * f
    off = np.reshape(off, (-1,) + (1,) * (f.ndim - 1))
    out[:-1] += off * f[1:]
    out[1:] += off * f[:-1]
    return out


def mass_matrix(mesh: Mesh):
    """P1 mass matrix M on a mesh as (off-diagonal, diagonal), shapes (N,) and (N + 1,)."""
    h = mesh.h
    return h / 6.0, np.append(h / 3.0, 0.0) + np.insert(h / 3.0, 0, 0.0)


class KernelOperator:
    """The truncated exponential kernel K_ℓ of range ``ell`` on ``mesh``, ω = A⁻¹ M f.

    Attributes
    ----------
    mass, helmholtz : tuple of ndarray — (lower, diagonal, upper) of M and of
        A = M + ℓ² S + ℓ B, shapes (N,), (N + 1,), (N,)
    """

    def __init__(self, mesh: Mesh, ell: float):
        self.mesh = mesh
        self.ell = float(ell)
        h = mesh.h
        m_off, m_diag = mass_matrix(mesh)
        s_diag = np.append(1.0 / h, 0.0) + np.insert(1.0 / h, 0, 0.0)
        a_diag = m_diag + self.ell ** 2 * s_diag
        a_diag[0] += self.ell
        a_diag[-1] += self.ell
        a_off = m_off - self.ell ** 2 / h
        self.mass = (m_off, m_diag, m_off)
        self.helmholtz = (a_off, a_diag, a_off)
        *self._lu, info = lapack.dgttrf(a_off, a_diag, a_off)
        if info != 0:
            raise SolverError("kernel matrix factorisation failed", status="singular")

    def mass_product(self, f: np.ndarray) -> np.ndarray:
        """M f for f of shape (N + 1,) or (N + 1, k)."""
        return tridiagonal_product(self.mass[0], self.mass[1], f)

    def apply(self, f: np.ndarray) -> np.ndarray:
        """ω = K_ℓ[f] at the nodes, A⁻¹ M f, for f of shape (N + 1,) or (N + 1, k)."""
        x, info = lapack.dgttrs(*self._lu, self.mass_product(f))
        if info != 0:
            raise SolverError("kernel solve failed", status="singular")
        return x


@lru_cache(maxsize=64)
def chebyshev(n: int):
    """(points s_j = sin²(πj/2n) on [0, 1], barycentric weights, d/ds, Q), read-only; shapes
    (n + 1,) and (n + 1, n + 1). (Q f)_j = ∫_0^{s_j} f ds for the interpolant of f (Q[-1]:
    the Clenshaw–Curtis weights)."""
    j = np.arange(n + 1)
    s = np.sin(0.5 * np.pi * j / n) ** 2   # exact ends, symmetric to 2 ulp
    w = (-1.0) ** j
    w[[0, -1]] *= 0.5
    diff = s[:, None] - s[None, :]
    np.fill_diagonal(diff, 1.0)
    D = (w[None, :] / w[:, None]) / diff
    np.fill_diagonal(D, 0.0)
    # Negative-sum diagonal: D annihilates constants, its rounding stays eps n².
    np.fill_diagonal(D, -D.sum(axis=1))
    cheb = np.polynomial.chebyshev
    x = 2.0 * s - 1.0
    coefficients = cheb.chebint(np.eye(n + 1), lbnd=-1.0, axis=0)   # of ∫_{-1}^x T_k
    Q = 0.5 * cheb.chebvander(x, n + 1) @ coefficients @ np.linalg.inv(cheb.chebvander(x, n))
    Q[0] = 0.0
    for array in (s, w, D, Q):
        array.setflags(write=False)
    return s, w, D, Q


def chebyshev_interpolate(n: int, values, targets) -> np.ndarray:
    """Barycentric interpolant of ``values`` (shape (n + 1, …)) at ``targets`` in [0, 1];
    shape (len(targets), …)."""
    s, w, _, _ = chebyshev(n)
    targets = np.atleast_1d(np.asarray(targets, dtype=float))
    gaps = targets[:, None] - s[None, :]
    hits = gaps == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        basis = w / gaps
        basis /= np.sum(basis, axis=1, keepdims=True)
    on_point = np.any(hits, axis=1)
    basis[on_point] = hits[on_point]    # the barycentric formula's 0/0 at the points
    return basis @ np.asarray(values, dtype=float)


@lru_cache(maxsize=128)
def resample_matrix(n_from: int, n_to: int) -> np.ndarray:
    """Degree-n_from point values → interpolant at degree-n_to points, read-only."""
    M = chebyshev_interpolate(n_from, np.eye(n_from + 1), chebyshev(n_to)[0])
    M.setflags(write=False)
    return M


@dataclass(frozen=True)
class Element:
    """Element [lower, upper] of degree n, mapped from ξ ∈ [0, 1] linearly in y
    (``"linear"``) or in t = (H − y)^{1/6} (``"surface"``)."""

    kind: str
    lower: float
    upper: float
    n: int
    H: float = 0.0

    def _t_range(self):
        p = 1.0 / SURFACE_POWER
        return (self.H - self.upper) ** p, (self.H - self.lower) ** p

    def geometry(self, xi):
        """(heights y, depths H − y without cancellation, dy/dξ) at ξ, shapes of xi."""
        xi = np.asarray(xi, dtype=float)
        if self.kind == "linear":
            y = self.lower + (self.upper - self.lower) * xi
            return y, self.H - y, np.full_like(xi, self.upper - self.lower)
        t_a, t_b = self._t_range()
        t = t_b - (t_b - t_a) * xi
        depth = np.where(xi == 0.0, self.H - self.lower,
                         np.where(xi == 1.0, self.H - self.upper, t ** SURFACE_POWER))
        y = np.where(xi == 0.0, self.lower, np.where(xi == 1.0, self.upper, self.H - depth))
        return y, depth, SURFACE_POWER * (t_b - t_a) * t ** (SURFACE_POWER - 1)

    def to_xi(self, y):
        """ξ of heights y in [lower, upper]."""
        y = np.clip(y, self.lower, self.upper)
        if self.kind == "linear":
            return (y - self.lower) / (self.upper - self.lower)
        t_a, t_b = self._t_range()
        return (t_b - (self.H - y) ** (1.0 / SURFACE_POWER)) / (t_b - t_a)


def _graded_edges(span: float, decay: float) -> list:
    """Ascending edges (0 excluded) of widths 2λ, 4λ, … up to min(REACH_DECAYS λ, span/2)."""
    top = min(REACH_DECAYS * decay, 0.5 * span)
    width, edges, edge = FIRST_WIDTH_DECAYS * decay, [], 0.0
    while top - edge > 0.5 * width:
        edge = min(edge + width, top)
        edges.append(edge)
        width *= GRADING_RATIO
    return edges


def element_layout(H: float, decay: float, n: int, surface_depth: float = 0.0) -> tuple:
    """The elements of a layer, each of degree n, from the base up (``docs/profile.md``).

    Parameters
    ----------
    H, decay : float — layer height, and decay length λ = max(ℓ, ℓ_bl) of the boundary layers
    n : int — Chebyshev degree of every element
    surface_depth : float — depth d* of the surface's inner layer (0 for none)

    Returns
    -------
    tuple of Element — linear base elements, then surface elements up to H
    """
    H = float(H)
    elements, lower = [], 0.0
    depths = [H]                        # surface-side boundaries, as depths, descending
    if H > SINGLE_ELEMENT_WIDTHS * FIRST_WIDTH_DECAYS * decay:
        for edge in _graded_edges(H, decay):
            elements.append(Element("linear", lower, edge, n, H))
            lower = edge
        depths += sorted(_graded_edges(H - lower, decay), reverse=True)
    p = 1.0 / SURFACE_POWER
    t = depths[-1] ** p
    t_inner = surface_depth ** p
    while t / SURFACE_RATIO > t_inner > 0.0 and \
            (t / SURFACE_RATIO) ** SURFACE_POWER >= MIN_BOUNDARY_DEPTH * H:
        t /= SURFACE_RATIO
        depths.append(t ** SURFACE_POWER)
    for depth in depths[1:]:
        elements.append(Element("surface", lower, H - depth, n, H))
        lower = H - depth
    elements.append(Element("surface", lower, H, n, H))
    return tuple(elements)
