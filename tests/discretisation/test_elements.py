"""Spectral elements of the layer [0, H]: the ξ maps and the element layout.

Guards the claims of :mod:`stzgran.solvers.mesh`: for both kinds of
:class:`Element`, ``to_xi`` inverts its heights, the slope is dy/dξ, the depths are H − y,
and on a surface element ``depths`` stays positive and accurate, H − y =
(H − lower)(1 − ξ)⁶, where H − heights(ξ) has rounded to 0; and for
:func:`element_layout`, contiguous elements from 0 to exactly H, a single surface element
for a thin layer (H ≤ SINGLE_ELEMENT_WIDTHS · FIRST_WIDTH_DECAYS λ), linear base elements
of widths 2λ, 4λ, … up to min(REACH_DECAYS λ, H/2), mirrored at the free surface by
surface elements with depth boundaries by the same rule (within min(REACH_DECAYS λ,
(H − last base edge)/2)) above one bulk surface element, only the element at the surface
graded by SURFACE_RATIO in t = (H − y)^{1/6} for d* > 0, and the degree n everywhere.
"""

import numpy as np
import pytest

from stzgran.solvers import mesh as el
from stzgran.solvers.mesh import Element, element_layout

#: (H, decay, surface_depth): thick (full mirrored grading), thick with an inner layer,
#: base graded to H/2, moderate with an inner layer, just above thin, thin, thin with an
#: inner layer.
LAYOUTS = [(1e4, 1.0, 0.0), (1e4, 1.0, 1e-12), (50.0, 1.0, 0.0), (1.74, 0.05, 1e-15),
           (4.01, 1.0, 0.0), (0.5, 1.0, 0.0), (0.15, 0.05, 1e-15)]
THIN = el.SINGLE_ELEMENT_WIDTHS * el.FIRST_WIDTH_DECAYS     # thin: H ≤ THIN · decay
XI = np.linspace(0.0, 1.0, 41)


def heights(e, xi):
    return e.geometry(xi)[0]


def depths(e, xi):
    return e.geometry(xi)[1]


def slope(e, xi):
    return e.geometry(xi)[2]


ELEMENTS = [e for H, decay, d in LAYOUTS for e in element_layout(H, decay, 12, d)]


def element_id(e):
    return f"{e.kind}[{e.lower:.6g},{e.upper:.15g}]H{e.H:g}"


def split(elements):
    """(base edges: the linear elements' upper ends, surface-side depth boundaries H − y
    of the surface elements' lower ends above the bulk one, ascending)."""
    base = [e.upper for e in elements if e.kind == "linear"]
    surface = [e for e in elements if e.kind == "surface"]
    return base, sorted(e.H - e.lower for e in surface[1:])


def check_graded(edges, span, decay, atol=0.0):
    """The rule of both gradings: boundaries c_k = first (RATIO^k − 1)/(RATIO − 1), the
    last one full or shortened to the reach min(REACH λ, span/2) but with more than half
    its full width, and stopped only where less than half of the next one would fit."""
    first, ratio = el.FIRST_WIDTH_DECAYS * decay, el.GRADING_RATIO
    k = np.arange(1, len(edges) + 1)
    full = first * (ratio ** k - 1) / (ratio - 1)
    np.testing.assert_allclose(edges[:-1], full[:-1], rtol=1e-14, atol=atol)
    top = min(el.REACH_DECAYS * decay, 0.5 * span)
    last_width, next_width = first * ratio ** (len(edges) - 1), first * ratio ** len(edges)
    assert np.isclose(edges[-1], [full[-1], top], rtol=1e-14, atol=atol).any()
    assert edges[-1] <= min(full[-1], top) * (1 + 1e-15) + atol
    assert edges[-1] - (full[-2] if len(edges) > 1 else 0.0) > 0.5 * last_width
    assert top - edges[-1] <= 0.5 * next_width * (1 + 1e-15) + atol


def t_range(e):
    """(t at ξ = 0, t at ξ = 1), t = (H − y)^{1/6}, computed here from the bounds."""
    return (e.H - e.lower) ** (1.0 / 6.0), (e.H - e.upper) ** (1.0 / 6.0)


@pytest.mark.parametrize("e", ELEMENTS, ids=element_id)
def test_ends_map_to_bounds(e):
    y = heights(e, np.array([0.0, 1.0]))
    np.testing.assert_allclose(y, [e.lower, e.upper], rtol=0.0, atol=4e-16 * e.H)
    np.testing.assert_allclose(depths(e, np.array([0.0, 1.0])),
                               [e.H - e.lower, e.H - e.upper], rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("e", ELEMENTS, ids=element_id)
def test_to_xi_inverts_heights(e):
    y = e.lower + (e.upper - e.lower) * np.linspace(0.0, 1.0, 23)
    # A surface element's map goes through t = (H − y)^{1/6} and back: ~10 eps H.
    np.testing.assert_allclose(heights(e, e.to_xi(y)), y, rtol=0.0, atol=3e-15 * e.H)
    # The other way round, as well as dξ = dy/slope allows (y known to eps H only).
    xi = XI[:-1]
    tolerance = 3e-15 * e.H / np.abs(slope(e, xi))
    assert np.all(np.abs(e.to_xi(heights(e, xi)) - xi) <= tolerance)


@pytest.mark.parametrize("e", ELEMENTS, ids=element_id)
def test_slope_is_the_derivative_of_heights(e):
    xi = np.linspace(0.0, 0.8, 17)
    h = 1e-5
    dy = slope(e, xi)
    assert dy.shape == xi.shape
    # −d(depths)/dξ: free of the cancellation in heights = H − depths near the surface.
    fd = -(depths(e, xi + h) - depths(e, xi - h)) / (2 * h)
    np.testing.assert_allclose(dy, fd, rtol=1e-6, atol=0.0)
    if e.H - e.lower > 1e-3 * e.H:      # heights itself resolves the step
        fd = (heights(e, xi + h) - heights(e, xi - h)) / (2 * h)
        np.testing.assert_allclose(dy, fd, rtol=1e-6, atol=0.0)


@pytest.mark.parametrize("e", ELEMENTS, ids=element_id)
def test_depths_are_H_minus_heights_away_from_the_surface(e):
    xi = np.linspace(0.0, 0.5, 11)
    d = depths(e, xi)
    assert np.all(d > 0.0)
    np.testing.assert_allclose(d, e.H - heights(e, xi), rtol=0.0, atol=4e-16 * e.H)
    if e.kind == "linear":
        np.testing.assert_allclose(d, e.H - (e.lower + (e.upper - e.lower) * xi),
                                   rtol=1e-15, atol=0.0)
    else:
        t_b, t_a = t_range(e)
        np.testing.assert_allclose(d, (t_b - (t_b - t_a) * xi) ** 6, rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("e", [e for e in ELEMENTS if e.upper == e.H], ids=element_id)
def test_surface_depths_stay_positive_where_heights_round_to_H(e):
    assert e.kind == "surface"
    xi = 1.0 - 1e-4
    assert e.H - heights(e, xi) == 0.0              # the cancellation the claim is about
    exact = (e.H - e.lower) * (1.0 - xi) ** 6
    d = depths(e, xi)
    assert d > 0.0
    assert d == pytest.approx(exact, rel=1e-10)
    assert depths(e, 1.0) == 0.0


@pytest.mark.parametrize("H, decay, d", LAYOUTS)
def test_layout_is_contiguous_from_zero_to_H(H, decay, d):
    elements = element_layout(H, decay, 12, d)
    assert elements[0].lower == 0.0
    assert elements[-1].upper == H
    for below, above in zip(elements[:-1], elements[1:]):
        assert above.lower == below.upper
    assert all(e.upper > e.lower for e in elements)
    assert elements[-1].kind == "surface"
    kinds = [e.kind for e in elements]
    assert kinds == sorted(kinds)                   # linear ones first, then surface ones
    assert all(e.n == 12 and e.H == H for e in elements)


@pytest.mark.parametrize("d", [1e-20, 1e-30, 1e-300])
def test_tiny_surface_depth_gives_no_zero_width_element(d):
    # Found by this test: H − t_last⁶ rounded to H (a zero-width element, 0/0 in to_xi).
    elements = element_layout(10.0, 0.05, 8, d)
    assert all(e.upper > e.lower for e in elements)
    assert min(10.0 - e.lower for e in elements) >= el.MIN_BOUNDARY_DEPTH * 10.0 * (1 - 1e-9)


@pytest.mark.parametrize("H, decay", [(0.5, 1.0), (THIN, 1.0), (THIN * 0.99, 0.99),
                                      (3.0, 2.0), (THIN * 0.05, 0.05)])
def test_thin_layer_is_one_surface_element(H, decay):
    assert H <= THIN * decay
    assert element_layout(H, decay, 8) == (Element("surface", 0.0, H, 8, H),)


@pytest.mark.parametrize("decay", [1.0, 0.05])
def test_just_thicker_than_thin_has_a_linear_element(decay):
    elements = element_layout(THIN * decay * 1.001, decay, 8)
    assert elements[0] == Element("linear", 0.0, el.FIRST_WIDTH_DECAYS * decay, 8,
                                  THIN * decay * 1.001)
    assert [e.kind for e in elements[1:]] == ["surface"] * (len(elements) - 1)


THICK = [(1e4, 1.0), (50.0, 1.0), (1e3, 0.3), (20.0, 0.5), (1.74, 0.05), (81.0, 1.0),
         (4.01, 1.0)]


@pytest.mark.parametrize("H, decay", THICK)
def test_thick_layer_base_elements_double_up_to_the_reach(H, decay):
    linear = [e for e in element_layout(H, decay, 16) if e.kind == "linear"]
    widths = np.array([e.upper - e.lower for e in linear])
    expected = el.FIRST_WIDTH_DECAYS * decay * el.GRADING_RATIO ** np.arange(len(linear))
    np.testing.assert_allclose(widths[:-1], expected[:-1], rtol=1e-14)
    assert linear[-1].upper <= min(el.REACH_DECAYS * decay, 0.5 * H)
    check_graded([e.upper for e in linear], H, decay)


@pytest.mark.parametrize("H, decay", THICK)
def test_surface_elements_mirror_the_base_grading(H, decay):
    elements = element_layout(H, decay, 16)
    base, depths = split(elements)
    # One bulk element, then one per depth boundary; depths graded by the same rule
    # within min(REACH λ, (H − last base edge)/2).
    assert sum(e.kind == "surface" for e in elements) == len(depths) + 1
    check_graded(depths, H - base[-1], decay, atol=4e-16 * H)  # H − (H − depth)
    if el.REACH_DECAYS * decay <= 0.5 * (H - base[-1]):   # both reach REACH λ: the same
        np.testing.assert_allclose(depths, base, rtol=0.0, atol=4e-16 * H)
    bulk = elements[len(base)]                  # at least half of what the base leaves
    assert bulk.upper - bulk.lower >= 0.5 * (H - base[-1]) * (1 - 1e-15)


def test_layer_of_1e4_decays_mirrors_2_6_14_30():
    first, ratio, reach = el.FIRST_WIDTH_DECAYS, el.GRADING_RATIO, el.REACH_DECAYS
    edges = [first]
    while edges[-1] + first * ratio ** len(edges) <= reach:
        edges.append(edges[-1] + first * ratio ** len(edges))
    # The next one would fit less than half: dropped, not shortened.
    assert reach - edges[-1] <= 0.5 * first * ratio ** len(edges)
    assert edges == [2.0, 6.0, 14.0, 30.0]          # with the module's constants
    elements = element_layout(1e4, 1.0, 16)
    assert split(elements) == (edges, edges)
    assert [e.kind for e in elements] == ["linear"] * 4 + ["surface"] * 5


def test_base_elements_end_at_half_height_when_that_is_lower():
    base, depths = split(element_layout(50.0, 1.0, 16))
    assert base[-1] == 25.0
    assert depths[-1] == 12.5                       # and the surface's at half the rest


@pytest.mark.parametrize("H, decay, d", [(1.74, 0.05, 1e-15), (1.74, 0.05, 1e-9),
                                         (10.0, 0.05, 1e-15), (1e4, 1.0, 1e-12),
                                         (0.15, 0.05, 1e-15), (0.5, 1.0, 1e-9)])
def test_surface_inner_layer_grades_only_the_element_at_the_surface(H, decay, d):
    plain = element_layout(H, decay, 24)
    elements = element_layout(H, decay, 24, surface_depth=d)
    assert elements[:len(plain) - 1] == plain[:-1]
    inner = elements[len(plain) - 1:]           # the element at the surface, split
    assert len(inner) >= 2 and all(e.kind == "surface" for e in inner)
    assert inner[0].lower == plain[-1].lower and inner[-1].upper == H > inner[-1].lower
    t = np.array([t_range(e)[0] for e in inner] + [0.0])
    ranges = -np.diff(t)
    # Each t range SURFACE_RATIO times shorter than the one above it (rounding of H − y
    # near the surface: ulp(H)/(H − y) ≲ 1e-3 here, to the power 1/6). The innermost,
    # [0, t_last], is not in the ratio: it is (SURFACE_RATIO − 1) times shorter.
    np.testing.assert_allclose(ranges[:-2] / ranges[1:-1], el.SURFACE_RATIO, rtol=1e-4)
    assert ranges[-2] / ranges[-1] == pytest.approx(el.SURFACE_RATIO - 1, rel=1e-4)
    # The innermost element, t ∈ [0, t_last], is where the grading stopped:
    # t* < t_last ≤ SURFACE_RATIO t*, or the floor of depths MIN_BOUNDARY_DEPTH H stopped it
    # first.
    t_star = d ** (1.0 / 6.0)
    reach = max(t_star, (el.MIN_BOUNDARY_DEPTH * H) ** (1.0 / 6.0))
    assert t_star < t[-2] <= el.SURFACE_RATIO * reach
    assert all(e.n == 24 for e in elements)
