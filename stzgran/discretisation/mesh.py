"""One-dimensional meshes on the layer [0, H].

The steady strain rate behaves as √(H − y) at the free surface. On a uniform mesh that
singularity limits piecewise-linear approximations to about first order; the graded mesh
y = H (1 − (1 − s)^p), s uniform on [0, 1], makes √(H − y) = √H (1 − s)^{p/2} smooth in s
for p = 2 and restores second order.

For a thick layer (H ≫ ℓ) the nonlocal fields also have a boundary layer of width ~ℓ at
the base, where the graded mesh is coarsest (spacing ≈ 2H/N). The composite mesh grades
the surface as y ≈ H(1 − t^p) and adds refinement at the base: with t = (1 − y/H)^{1/p},

    s(t) = (1 − β)(1 − t) + β B(y)/B(H),   B(y) = 1 − exp(−y/λ),

is smooth and strictly decreasing in t with |ds/dt| ≥ 1 − β, so its inverse y(s) is
smooth; near the surface y ≈ H(1 − t^p), near the base the spacing is ≈ λ/(βN) when
H ≫ λ. A smooth mapping keeps the discretisation error O(N⁻²).

The default surface grading is p = 2, which makes √(H − y) linear in s. Layers just above
H_stop would prefer p = 3: there the first-order correction to the strain rate behaves
as (H − y)^{-1/3} near the surface, and a singular factor (H − y)^a costs h_N^{1+a} on
the last interval, which p = 2 makes O(N^{-4/3}). Measured at H = 1.01 H_stop, p = 3
cuts the error of u(H) only by ~3 at N ≤ 4000, while its last cells (h_N ~ 1e-12 H at
N = 10^4) stall Newton; p = 2 converges at every N tested up to 10^5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stzgran.errors import InputError

#: Default grading exponent: p = 2 turns √(H − y) into a linear function of s.
DEFAULT_GRADING = 2.0
#: Surface grading exponent p of the composite mesh (see the module docstring for why 2).
COMPOSITE_GRADING = 2.0
#: Fraction β of the composite mesh's nodes spent on the base boundary layer.
BASE_FRACTION = 0.3
#: Width λ of the composite mesh's base refinement, in units of the kernel range ℓ (the
#: nonlocal fields relax to the local solution over a few ℓ above the base).
BASE_LAYER_ELLS = 2.0
#: Newton iterations for inverting the composite mapping (quadratic convergence from the
#: upper-bound starting point; 30 is far more than the ≤ 17 needed, and the loop exits early).
_MAP_MAX_ITER = 30
#: Absolute tolerance on t = (1 − y/H)^{1/p} ∈ [0, 1] for that inversion (node heights to
#: ~2H·1e-13; the mesh only has to be a smooth function of s, not an exact one).
_MAP_TOL = 1e-13
#: Fewest intervals accepted (a mesh needs interior nodes to resolve anything).
MIN_INTERVALS = 4
#: Most intervals accepted by the steady solvers (profile, linear, nonlinear): their
#: banded Newton matrix takes 13 × 4(N + 1) doubles, ~80 MB at this N.
MAX_INTERVALS = 200_000


@dataclass(frozen=True)
class Mesh:
    """Nodes 0 = y_0 < y_1 < … < y_N = H of a layer.

    Attributes
    ----------
    y : ndarray, shape (N + 1,)
        Node heights above the base.
    H : float
        Layer height.
    kind : str
        ``"uniform"``, ``"graded"`` or ``"composite"``.
    grading : float
        Grading exponent p at the free surface (1 for uniform).
    """

    y: np.ndarray
    H: float
    kind: str
    grading: float

    @property
    def N(self) -> int:
        """Number of intervals."""
        return self.y.size - 1

    @property
    def h(self) -> np.ndarray:
        """Interval widths, shape (N,)."""
        return np.diff(self.y)

    def trapezoid_weights(self) -> np.ndarray:
        """Trapezoid-rule weights w, shape (N + 1,), so that ∫ f dy ≈ w · f."""
        return trapezoid_weights(self.y)


def trapezoid_weights(y: np.ndarray) -> np.ndarray:
    """Trapezoid-rule weights w on the nodes y, shape of y, so that ∫ f dy ≈ w · f."""
    h = np.diff(y)
    w = np.zeros(y.size)
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    return w


def check_grid_size(N) -> None:
    """Refuse a number of mesh intervals that is not an integer ≥ MIN_INTERVALS."""
    if int(N) != N or N < MIN_INTERVALS:
        raise InputError(f"grid size N must be an integer ≥ {MIN_INTERVALS}, got {N!r}")


def _check(H, N):
    if not (np.isfinite(H) and H > 0):
        raise InputError(f"layer height H must be finite and positive, got {H!r}")
    check_grid_size(N)


def uniform_mesh(H: float, N: int) -> Mesh:
    """Uniform mesh of N intervals on [0, H]."""
    _check(H, N)
    return Mesh(np.linspace(0.0, float(H), int(N) + 1), float(H), "uniform", 1.0)


def graded_mesh(H: float, N: int, grading: float = DEFAULT_GRADING) -> Mesh:
    """Mesh y = H (1 − (1 − s)^p) of N intervals, refined towards the free surface y = H."""
    _check(H, N)
    if not grading >= 1.0:
        raise InputError(f"grading exponent must be ≥ 1, got {grading!r}")
    s = np.linspace(0.0, 1.0, int(N) + 1)
    y = float(H) * (1.0 - (1.0 - s) ** grading)
    y[-1] = float(H)
    return Mesh(y, float(H), "graded", float(grading))


def composite_mesh(H: float, N: int, ell: float, base_fraction: float = BASE_FRACTION,
                   base_layer: float | None = None,
                   grading: float = COMPOSITE_GRADING) -> Mesh:
    """Mesh refined at both ends: y ≈ H(1 − t^p) at the surface, ~ℓ layer at the base.

    Parameters
    ----------
    H : float
        Layer height.
    N : int
        Number of intervals.
    ell : float
        Kernel range ℓ (sets the default base-layer width λ = BASE_LAYER_ELLS · ℓ).
    base_fraction : float
        β in (0, 1): share of the nodes given to the base refinement.
    base_layer : float, optional
        λ, the width of the base refinement (default ``BASE_LAYER_ELLS * ell``).
    grading : float
        p ≥ 1, the surface grading exponent (default 2, see the module docstring).

    Returns
    -------
    Mesh
        Kind ``"composite"``, grading p.
    """
    _check(H, N)
    if not (np.isfinite(ell) and ell > 0):
        raise InputError(f"kernel range ell must be finite and positive, got {ell!r}")
    if not 0.0 <= base_fraction < 1.0:
        raise InputError(f"base fraction must lie in [0, 1), got {base_fraction!r}")
    if not grading >= 1.0:
        raise InputError(f"grading exponent must be ≥ 1, got {grading!r}")
    H = float(H)
    p = float(grading)
    lam = BASE_LAYER_ELLS * float(ell) if base_layer is None else float(base_layer)
    beta = float(base_fraction)
    s = np.linspace(0.0, 1.0, int(N) + 1)
    # B(H) = 1 − exp(−H/λ) computed with expm1 so that H ≪ λ keeps full precision.
    b_total = -np.expm1(-H / lam)

    def residual_and_slope(t):
        y = H * (1.0 - t ** p)
        decay = np.exp(-y / lam)
        s_t = (1.0 - beta) * (1.0 - t) + beta * (1.0 - decay) / b_total
        slope = -(1.0 - beta) - beta * decay * (p * H * t ** (p - 1.0) / lam) / b_total
        return s_t - s, slope

    # Start from an upper bound on y: s(y) exceeds each of its two terms, so y lies below
    # the height where either term alone reaches s.
    t_surface = np.clip(1.0 - s / (1.0 - beta), 0.0, 1.0)
    y_upper = H * (1.0 - t_surface ** p)
    if beta > 0:
        in_base = s < beta
        arg = np.where(in_base, -s * b_total / beta, 0.0)
        y_upper = np.where(in_base, np.minimum(y_upper, -lam * np.log1p(arg)), y_upper)
    t = np.clip(1.0 - y_upper / H, 0.0, 1.0) ** (1.0 / p)
    # s(t) decreases from 1 (t = 0) to 0 (t = 1). Safeguarded Newton: the bracket [lo, hi]
    # shrinks every step and a step leaving it is replaced by bisection.
    lo = np.zeros_like(s)
    hi = np.ones_like(s)
    for _ in range(_MAP_MAX_ITER):
        f, slope = residual_and_slope(t)
        hi = np.where(f < 0, t, hi)  # s(t) < target: t is too large
        lo = np.where(f > 0, t, lo)
        t_new = t - f / slope
        outside = (t_new < lo) | (t_new > hi)
        t_new = np.where(outside, 0.5 * (lo + hi), t_new)
        step = np.max(np.abs(t_new - t))
        t = t_new
        if step <= _MAP_TOL:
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
    if kind == "uniform":
        return uniform_mesh(H, N)
    if kind == "graded":
        return graded_mesh(H, N)
    if kind == "composite":
        if ell is None:
            raise InputError("the composite mesh needs the kernel range ell")
        return composite_mesh(H, N, ell)
    raise InputError(f"unknown mesh {kind!r}; use 'uniform', 'graded' or 'composite'")


def check_height_over_ell(H: float, ell: float) -> None:
    """InputError unless H/ℓ lies in :data:`H_OVER_ELL_RANGE` (the meshes' resolvable range)."""
    ratio = H / ell
    if not H_OVER_ELL_RANGE[0] <= ratio <= H_OVER_ELL_RANGE[1]:
        raise InputError(
            f"H/ℓ = {ratio:.3g} (H = {H:g}, ℓ = {ell:g}) is outside {H_OVER_ELL_RANGE[0]:g} … "
            f"{H_OVER_ELL_RANGE[1]:g}, the range a mesh of up to 200000 intervals resolves in "
            "double precision; choose H or ℓ so that H/ℓ lies in it")


#: Layer heights, in units of ℓ, that the meshes resolve for every N up to the CLI's
#: largest (200000): measured, the composite mesh (base layer ~ℓ) keeps its nodes
#: distinct for 1e-9 ≤ H/ℓ ≤ 1e10 and loses them at 1e-12 and 1e12 (N = 200000).
H_OVER_ELL_RANGE = (1e-9, 1e10)
