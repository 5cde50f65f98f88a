"""One-dimensional meshes on the layer [0, H].

The steady strain rate behaves as √(H − y) at the free surface. On a uniform mesh that
singularity limits piecewise-linear approximations to about first order; the graded mesh
y = H (1 − (1 − s)^p), s uniform on [0, 1], makes √(H − y) = √H (1 − s)^{p/2} smooth in s
for p = 2 and restores second order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stzgran.errors import InputError

#: Default grading exponent: p = 2 turns √(H − y) into a linear function of s.
DEFAULT_GRADING = 2.0
#: Fewest intervals accepted (a mesh needs interior nodes to resolve anything).
MIN_INTERVALS = 4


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
        ``"uniform"`` or ``"graded"``.
    grading : float
        Grading exponent p (1 for uniform).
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
        h = self.h
        w = np.zeros(self.y.size)
        w[:-1] += 0.5 * h
        w[1:] += 0.5 * h
        return w


def _check(H, N):
    if not (np.isfinite(H) and H > 0):
        raise InputError(f"layer height H must be finite and positive, got {H!r}")
    if int(N) != N or N < MIN_INTERVALS:
        raise InputError(f"grid size N must be an integer ≥ {MIN_INTERVALS}, got {N!r}")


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


def make_mesh(kind: str, H: float, N: int) -> Mesh:
    """Mesh by name: ``"uniform"`` or ``"graded"``."""
    if kind == "uniform":
        return uniform_mesh(H, N)
    if kind == "graded":
        return graded_mesh(H, N)
    raise InputError(f"unknown mesh {kind!r}; use 'uniform' or 'graded'")
