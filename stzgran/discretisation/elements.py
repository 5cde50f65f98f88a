"""Spectral elements of the layer [0, H]: the maps from ξ ∈ [0, 1] and their layout.

The spectral steady solver (:mod:`stzgran.solvers.steady.spectral`) collocates on
Chebyshev points of ξ in each element. Two maps:

* ``"surface"``: linear in t = (H − y)^{1/SURFACE_POWER}; for the element at the free
  surface, [a, H], that is H − y = (H − a)(1 − ξ)⁶. Near the surface the strain-rate shape
  w = φ^{1/3} is (H − y)^{1/6} times a power series in (H − y)^{1/6} (the local rate
  equation with g ∝ σ^{1/3}), so the power 6 makes every field analytic in ξ and the
  interpolant converges geometrically. The bulk element and the elements mirrored at the
  surface (below) use the same map over their own depth ranges.
* ``"linear"``: y = a + (b − a) ξ, for the base elements. A thick layer's fields relax
  from the base towards the local solution as exp(−y/λ), λ = max(ℓ, ℓ_bl); elements of
  geometrically growing width (2λ, 4λ, 8λ, …) resolve that decay at a fixed degree per
  element, up to REACH_DECAYS λ, where it is below rounding. The kernel sees no
  material above the surface either, so the same grading is mirrored there, in depth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Exponent of the surface substitution (see the module docstring: 6 makes (H − y)^{1/6},
#: the variable of w's expansion, proportional to 1 − ξ).
SURFACE_POWER = 6
#: Width of the first base element, in decay lengths λ.
FIRST_WIDTH_DECAYS = 2.0
#: Each base element is this many times wider than the one below it.
GRADING_RATIO = 2.0
#: Base elements stop below this height, in decay lengths: exp(−40) ≈ 4e-18 of the base
#: deviation is left to the surface element.
REACH_DECAYS = 40.0
#: Layers thinner than this many first-element widths have no base or mirrored elements
#: (one surface element, split only by the inner grading): their base and surface layers
#: overlap and a single analytic map resolves both.
SINGLE_ELEMENT_WIDTHS = 2.0
#: Ratio of successive surface elements' upper ends in t = (H − y)^{1/6} (geometric
#: grading towards the surface's inner layer; each element then sees the inner layer's
#: complex singularities at ≥ 1/(ratio − 1) of its length). The innermost element runs
#: down to t = 0, so it is 1/(ratio − 1) = 1/3 of the one above it.
SURFACE_RATIO = 4.0
#: Grading stops once the next element's upper end would fall below this many
#: t* = d*^{1/6}: the innermost element spans t ≤ 4 … 16 t*.
SURFACE_REACH = 4.0
#: Smallest depth of an element boundary, relative to H: 1e-13 H keeps H − depth at least
#: ~450 ulps below H, so no element collapses to zero width when d* is tiny.
MIN_BOUNDARY_DEPTH = 1e-13


@dataclass(frozen=True)
class Element:
    """One element [lower, upper] of a layer of height H, and its map from ξ ∈ [0, 1].

    ``kind`` ``"linear"``: y = lower + (upper − lower) ξ. ``"surface"``: linear in
    t = (H − y)^{1/SURFACE_POWER}, from t_b = (H − lower)^{1/6} at ξ = 0 to
    t_a = (H − upper)^{1/6} at ξ = 1; with upper = H that is
    H − y = (H − lower)(1 − ξ)⁶.
    """

    kind: str
    lower: float
    upper: float
    n: int
    H: float = 0.0

    def _t_range(self):
        p = 1.0 / SURFACE_POWER
        return (self.H - self.upper) ** p, (self.H - self.lower) ** p

    def geometry(self, xi):
        """(heights y, depths H − y, slope dy/dξ) at ξ, each of the shape of xi, from one
        evaluation of the map.

        The depths are computed without cancellation: near the surface y rounds to H
        long before H − y = (H − lower)(1 − ξ)⁶ underflows (at 1 − ξ ≈ 1e-3 for the top
        points of degree 48), and the stress there must still be the small positive one.
        """
        xi = np.asarray(xi, dtype=float)
        if self.kind == "linear":
            y = self.lower + (self.upper - self.lower) * xi
            return y, self.H - y, np.full_like(xi, self.upper - self.lower)
        t_a, t_b = self._t_range()
        t = t_b - (t_b - t_a) * xi
        # The ends exactly (t_b⁶ is H − lower only to rounding).
        depth = np.where(xi == 0.0, self.H - self.lower,
                         np.where(xi == 1.0, self.H - self.upper, t ** SURFACE_POWER))
        y = np.where(xi == 0.0, self.lower, np.where(xi == 1.0, self.upper, self.H - depth))
        return y, depth, SURFACE_POWER * (t_b - t_a) * t ** (SURFACE_POWER - 1)

    def heights(self, xi):
        """y at ξ (see :meth:`geometry`)."""
        return self.geometry(xi)[0]

    def depths(self, xi):
        """H − y at ξ, without cancellation (see :meth:`geometry`)."""
        return self.geometry(xi)[1]

    def slope(self, xi):
        """dy/dξ at ξ (see :meth:`geometry`)."""
        return self.geometry(xi)[2]

    def to_xi(self, y):
        """ξ of heights y in [lower, upper] (the inverse map)."""
        y = np.clip(y, self.lower, self.upper)
        if self.kind == "linear":
            return (y - self.lower) / (self.upper - self.lower)
        t_a, t_b = self._t_range()
        return (t_b - (self.H - y) ** (1.0 / SURFACE_POWER)) / (t_b - t_a)


def _graded_depths(span: float, decay: float) -> list:
    """Edges (heights above the base, or depths below the surface) of elements of widths
    2λ, 4λ, 8λ, … (FIRST_WIDTH_DECAYS λ, doubling) within min(REACH_DECAYS λ, span/2),
    ascending, 0 excluded; the last one shortened to end at that reach, or left out if
    less than half of it would fit."""
    top = min(REACH_DECAYS * decay, 0.5 * span)
    width, edges, edge = FIRST_WIDTH_DECAYS * decay, [], 0.0
    while top - edge > 0.5 * width:
        edge = min(edge + width, top)
        edges.append(edge)
        width *= GRADING_RATIO
    return edges


def element_layout(H: float, decay: float, n: int, surface_depth: float = 0.0) -> tuple:
    """The elements of a layer of height H, each of degree n, from the base up.

    Parameters
    ----------
    H : float
        Layer height.
    decay : float
        Decay length λ of the boundary layers (max(ℓ, ℓ_bl)), same unit.
    n : int
        Chebyshev degree of every element.
    surface_depth : float
        Depth d* of the surface's inner layer (near H_stop the strain rate turns from its
        linear to its surface regime at H − y ~ d*, far below every other scale); 0 for
        none.

    Returns
    -------
    tuple of Element
        A thin layer (H ≤ SINGLE_ELEMENT_WIDTHS · 2λ) is surface elements only. A thicker
        one has linear base elements of widths 2λ, 4λ, … up to min(REACH_DECAYS λ, H/2)
        and, mirrored at the free surface (the kernel sees no material above it either),
        surface elements over depths …, 6λ … 2λ, 2λ … 0, below one surface element for
        the bulk between. For d* > 0 the element at the surface is split further: upper
        ends in t = (H − y)^{1/6} shrink by SURFACE_RATIO until the next would fall below
        SURFACE_REACH · d*^{1/6}, the last element reaching the surface.
    """
    H = float(H)
    width = FIRST_WIDTH_DECAYS * decay
    elements, lower = [], 0.0
    depths = [H]                        # surface-side boundaries, as depths, descending
    if H > SINGLE_ELEMENT_WIDTHS * width:
        for edge in _graded_depths(H, decay):
            elements.append(Element("linear", lower, edge, n, H))
            lower = edge
        depths += sorted(_graded_depths(H - lower, decay), reverse=True)
    # Inner grading of the element at the surface, in t = depth^{1/6}.
    p = 1.0 / SURFACE_POWER
    t = depths[-1] ** p
    t_inner = SURFACE_REACH * surface_depth ** p
    while t / SURFACE_RATIO > t_inner > 0.0 and \
            (t / SURFACE_RATIO) ** SURFACE_POWER >= MIN_BOUNDARY_DEPTH * H:
        t /= SURFACE_RATIO
        depths.append(t ** SURFACE_POWER)
    for depth in depths[1:]:
        upper = H - depth
        elements.append(Element("surface", lower, upper, n, H))
        lower = upper
    elements.append(Element("surface", lower, H, n, H))
    return tuple(elements)
