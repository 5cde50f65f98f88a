"""The linear solves of the spectral Newton: the (ψ, χ) operator bordered by b.

After eliminating w, each Newton step of :mod:`stzgran.solvers.steady.spectral` solves

    [ A  c ] [ d_ψχ ]   [ f ]
    [ r  δ ] [ d_b  ] = [ g ],

A the 2m × 2m matrix of the ψ and χ rows (static except m entries, B's ψ diagonal), c the
b column (B's rows), r the normalisation row (its ψ entries) and δ its corner. A couples
only the points of one element (and an interface's two copies), so in the ordering
ψ_0, χ_0, ψ_1, χ_1, … it is banded with half-bandwidth ≈ 2 n_e: one element's block.

Two solvers behind one interface (:class:`BorderedSolver`):

* dense LU of the whole (2m + 1)² matrix (LAPACK gesv): few elements, where the band is
  most of the matrix, or a bordered solve that lost digits (below);
* banded LU of A (LAPACK gbsv, O(m n_e²) instead of O(m³)) with two right-hand sides, f
  and c, and the border eliminated by hand (Keller's bordering):
  d_b = (g − r A⁻¹f)/(δ − r A⁻¹c), d_ψχ = A⁻¹f − A⁻¹c d_b.

Bordering is exact in exact arithmetic but cancels when A is nearly singular: near H_stop
the shape's scaling mode (ψ, φ) → λ(ψ, φ) makes A singular as b → 0, and A⁻¹f and
A⁻¹c d_b then nearly cancel. The cancellation is measured on every step; a step that
lost more than :data:`MAX_CANCELLATION` is solved again densely, and so are the level's
later steps. Measured over the 204 layers of ``benchmarks/error_control.py`` (rtol 1e-6):
the ratio ‖A⁻¹c d_b‖/‖d‖ has median 0.72 at 2 H_stop and 0.26 at 5 H_stop (max 2.6e2
and 31), but 1.3e2 at 1 + 1e-3 H_stop, and it reaches 1.6e5 at 1 + 1e-5 H_stop; it
exceeded 1e3 only at H ≤ 1.001 H_stop, where 65 levels fell back
(``python benchmarks/spectral_solves.py --cancellation``).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.linalg.lapack import dgbsv as _gbsv, dgesv as _gesv

#: Banded solves start at this many elements. The dense LU costs ~(2m)³/3 and the banded
#: one ~2m (2 n_e)² · 3, a ratio of ~n_e_count²/18 before LAPACK's call overheads; measured
#: (one thread, benchmarks/spectral_solves.py): 205 unknowns on six elements, dense
#: 0.39 ms against banded 0.14 ms; on three elements dense/banded is 0.95 … 1.23.
BANDED_MIN_ELEMENTS = 3
#: Largest ratio ‖A⁻¹c d_b‖ / ‖d_ψχ‖ (max-norms) accepted from the bordered solve: the
#: step's relative error is then ≲ this times the banded LU's own (~eps cond A), far
#: below what slows Newton. Beyond it the step is solved densely.
MAX_CANCELLATION = 1e3


class SingularSystem(np.linalg.LinAlgError):
    """LAPACK found an exactly singular pivot."""


class BorderedSolver:
    """Solves the bordered system above for one set of elements.

    Parameters
    ----------
    static : ndarray, shape (2m + 1, 2m + 1)
        The matrix without its iterate-dependent entries (zeros there): rows and columns
        ψ (0 … m−1), χ (m … 2m−1), b (2m).
    degrees : sequence of int
        Each element's degree, from the base up (their number selects the solver,
        :data:`BANDED_MIN_ELEMENTS`; the largest sets the band).
    """

    def __init__(self, static: np.ndarray, degrees):
        self.static = static
        n = static.shape[0] - 1
        self.m = m = n // 2
        self.banded = len(degrees) >= BANDED_MIN_ELEMENTS
        #: Bordered solves that cancelled (then this and every later step is dense).
        self.dense_fallbacks = 0
        if not self.banded:
            return
        self.kl = self.ku = half_bandwidth(degrees)
        self._order, valid, source = _band_layout(m, self.kl, self.ku)
        self._band = np.zeros((2 * self.kl + self.ku + 1, n))
        self._band[self.kl:] = np.where(valid, static.ravel()[source], 0.0)
        # Band storage of the (B_i, ψ_i) entries, at (2i + 1, 2i) in the interleaved order.
        self._diagonal = (self.kl + self.ku + 1, 2 * np.arange(m))

    def solve(self, psi_diagonal, b_column, norm_row, corner, rhs) -> np.ndarray:
        """The step (d_ψ, d_χ, d_b), shape (2m + 1,).

        Parameters
        ----------
        psi_diagonal : ndarray, shape (m,)
            Added to the B rows' ψ diagonal (entry (m + i, i)).
        b_column : ndarray, shape (m,)
            The b column of the B rows (the A rows have none).
        norm_row : ndarray, shape (m,)
            The normalisation row's ψ entries (its χ entries are zero).
        corner : float
            The normalisation row's b entry.
        rhs : ndarray, shape (2m + 1,)
        """
        # After one cancellation the level's later steps go dense directly: the
        # conditioning is the layer's (it grows as 1/(H/H_stop − 1)), not the iterate's.
        if self.banded and not self.dense_fallbacks:
            step = self._bordered(psi_diagonal, b_column, norm_row, corner, rhs)
            if step is not None:
                return step
            self.dense_fallbacks += 1
        return self._dense(psi_diagonal, b_column, norm_row, corner, rhs)

    def solve_operator(self, rhs) -> np.ndarray:
        """A⁻¹ rhs with A's static entries only (shape (2m,)): the guesses' kernel solve."""
        m = self.m
        if self.banded:
            return self._banded(self._band.copy(), rhs[:, None])[:, 0]
        return _dense_solve(self.static[:2 * m, :2 * m].copy(), rhs)

    def _dense(self, psi_diagonal, b_column, norm_row, corner, rhs):
        m = self.m
        R = self.static.copy()
        diag = np.arange(m)
        R[m + diag, diag] += psi_diagonal
        R[m:2 * m, -1] = b_column
        R[-1, :m] = norm_row
        R[-1, -1] = corner
        return _dense_solve(R, rhs)

    def _banded(self, band, columns):
        """A⁻¹ columns for A in band storage (overwritten); columns shape (2m, k)."""
        _, _, x, info = _gbsv(self.kl, self.ku, band, columns[self._order], overwrite_ab=1,
                              overwrite_b=1)
        if info > 0:
            raise SingularSystem(f"banded LU: zero pivot {info}")
        out = np.empty_like(x)
        out[self._order] = x
        return out

    def _bordered(self, psi_diagonal, b_column, norm_row, corner, rhs):
        m = self.m
        band = self._band.copy()
        band[self._diagonal] += psi_diagonal
        columns = np.zeros((2 * m, 2))
        columns[:, 0] = rhs[:-1]
        columns[m:, 1] = b_column
        try:
            solved = self._banded(band, columns)
        except SingularSystem:
            return None
        from_f, from_c = solved[:, 0], solved[:, 1]
        denominator = corner - float(norm_row @ from_c[:m])
        if denominator == 0.0:
            return None
        d_b = (rhs[-1] - float(norm_row @ from_f[:m])) / denominator
        correction = from_c * d_b
        d = from_f - correction
        size = float(np.max(np.abs(d)))
        if not np.isfinite(size) or float(np.max(np.abs(correction))) > MAX_CANCELLATION * size:
            return None
        return np.append(d, d_b)


def half_bandwidth(degrees) -> int:
    """Half-bandwidth of A in the interleaved order: row ψ_i or χ_i of an element of degree
    n reaches the element's other end, 2n positions away; an interface's conditions
    reach the neighbour's first or last point, 1 or 2 positions away."""
    return 2 * max(int(n) for n in degrees)


@lru_cache(maxsize=32)
def _band_layout(m: int, kl: int, ku: int):
    """(order, valid, source): the interleaved order (position → unknown) and, for the
    band rows kl … 2kl + ku of LAPACK's storage (shape (kl + ku + 1, 2m)), which entries
    lie inside the matrix and their flat index in the (2m + 1)² static matrix. Structure
    only, so cached: every level of one layout size shares it."""
    n = 2 * m
    order = np.empty(n, dtype=np.intp)
    order[0::2] = np.arange(m)
    order[1::2] = m + np.arange(m)
    j = np.arange(n)[None, :]
    i = j + np.arange(kl + ku + 1)[:, None] - ku      # storage row kl + ku + i − j
    valid = (i >= 0) & (i < n)
    source = order[np.clip(i, 0, n - 1)] * (n + 1) + order[j]
    for array in (order, valid, source):
        array.setflags(write=False)
    return order, valid, source


def _dense_solve(R, rhs):
    """R⁻¹ rhs by LU (R overwritten); raises SingularSystem on a zero pivot."""
    _, _, x, info = _gesv(R, rhs, overwrite_a=1, overwrite_b=0)
    if info > 0:
        raise SingularSystem(f"dense LU: zero pivot {info}")
    return x
