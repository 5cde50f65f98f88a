"""The bracketing root finder: brackets found from any guess, tolerances met, failures told."""

import math

import pytest

from stzgran.errors import InputError
from stzgran.solvers import roots
from stzgran.solvers.roots import find_bracket, find_threshold, itp_root
from stzgran.status import Status

ROOT = 3.7

#: Monotone predicates with a simple root at ROOT: smooth, steep, flat and kinked.
PREDICATES = {
    "log": lambda H: math.log(H / ROOT),
    "cubic": lambda H: (H - ROOT) ** 3 + 1e-3 * (H - ROOT),
    "saturating": lambda H: math.tanh(50 * (H - ROOT)),
    "kinked": lambda H: (H - ROOT) * (1.0 if H < ROOT else 30.0),
}


@pytest.mark.parametrize("name", sorted(PREDICATES))
@pytest.mark.parametrize("method", ["itp", "bisect"])
@pytest.mark.parametrize("guess", [1e-6, 1.0, ROOT * 2 ** 0.5, 1e8])
@pytest.mark.parametrize("rtol", [1e-3, 1e-8, 1e-13])
def test_root_is_bracketed_to_rtol(name, method, guess, rtol):
    res = find_threshold(PREDICATES[name], guess, rtol, method=method)
    assert res.ok
    assert res.lo <= ROOT <= res.hi
    assert res.hi / res.lo - 1 <= rtol
    assert res.lo <= res.root <= res.hi
    assert abs(res.root / ROOT - 1) <= res.relative_error_bound <= rtol
    assert res.evaluations == res.bracket_evaluations + res.iterations


@pytest.mark.parametrize("name", sorted(PREDICATES))
def test_itp_never_worse_than_bisection_plus_n0(name):
    # ITP's guarantee: at most n_½ + n0 steps, n_½ = bisection's count for the same bracket.
    f = PREDICATES[name]
    for rtol in (1e-4, 1e-8, 1e-10, 1e-12):
        itp = itp_root(f, 1.0, 16.0, rtol, method="itp")
        bis = itp_root(f, 1.0, 16.0, rtol, method="bisect")
        assert itp.iterations <= bis.iterations + roots.ITP_N0


def test_itp_is_superlinear_on_smooth_predicates():
    # Bisection needs ⌈log2(ln 2 / ln(1 + 1e-10))⌉ = 33 steps from a factor-2 bracket;
    # ITP, measured, 9 (log), 8 (sqrt), 11 (exp), 11 (tanh). (On the cubic, nearly flat
    # at the root and steep at the ends, regula falsi stalls and ITP falls back to its
    # bisection bound: that case is covered by the worst-case test above.)
    smooth = {
        "log": PREDICATES["log"],
        "sqrt": lambda H: math.sqrt(H) - math.sqrt(ROOT),
        "exp": lambda H: math.exp(H) - math.exp(ROOT),
        "saturating": PREDICATES["saturating"],
    }
    for f in smooth.values():
        itp = itp_root(f, 2.0, 4.0, 1e-10)
        bis = itp_root(f, 2.0, 4.0, 1e-10, method="bisect")
        assert bis.iterations == 33
        assert itp.iterations <= 12


def test_interpolated_root_is_much_better_than_the_bracket_on_smooth_predicates():
    res = find_threshold(PREDICATES["log"], 1.0, 1e-6)
    assert abs(res.root / ROOT - 1) < 1e-12


def test_boolean_predicate_is_bisected():
    res = find_threshold(lambda H: H > ROOT, 1.0, 1e-9)
    assert res.ok and res.lo <= ROOT <= res.hi
    assert res.f_lo == -1.0 and res.f_hi == 1.0
    # Values ±1 make the regula-falsi point the midpoint: ITP is exactly bisection.
    bis = find_threshold(lambda H: H > ROOT, 1.0, 1e-9, method="bisect")
    assert res.iterations == bis.iterations and res.root == bis.root


def test_bracket_is_found_by_doubling_from_the_guess():
    br = find_bracket(PREDICATES["log"], 1.0)
    assert (br.lo, br.hi) == (2.0, 4.0)
    assert br.evaluations == 3
    br = find_bracket(PREDICATES["log"], 100.0)
    assert br.lo <= ROOT <= br.hi and br.hi / br.lo == pytest.approx(2.0)


def test_exact_hit_of_the_root():
    res = find_threshold(lambda H: H - 4.0, 1.0, 1e-8)
    assert res.ok and res.root == 4.0 and res.lo == res.hi == 4.0


def test_no_sign_change_is_a_failure_with_nan():
    res = find_threshold(lambda H: -1.0, 1.0, 1e-8, max_expansions=30)
    assert res.status == Status.NO_BRACKET and not res.ok
    assert math.isnan(res.root)
    assert "jams at every H" in res.message
    res = find_threshold(lambda H: 1.0, 1.0, 1e-8, max_expansions=30)
    assert res.status == Status.NO_BRACKET and "flows at every H" in res.message


def test_nan_predicate_is_a_failure_with_nan():
    res = find_threshold(lambda H: math.nan if H > 3 else -1.0, 1.0, 1e-8)
    assert res.status == Status.PREDICATE_FAILED and math.isnan(res.root)
    # NaN found while shrinking, not while bracketing:
    res = itp_root(lambda H: math.nan if 3.5 < H < 3.9 else H - ROOT, 3.0, 5.0, 1e-8)
    assert res.status == Status.PREDICATE_FAILED and math.isnan(res.root)


def test_tolerance_below_double_resolution_is_reported():
    res = find_threshold(PREDICATES["log"], 1.0, 1e-17)
    assert res.status == Status.ROUNDING_LIMIT and math.isnan(res.root)
    assert "resolution of double precision" in res.message


def test_not_a_bracket():
    res = itp_root(PREDICATES["log"], 5.0, 6.0, 1e-8)
    assert res.status == Status.NO_BRACKET and math.isnan(res.root)


@pytest.mark.parametrize("rtol", [0.0, -1e-8, 1.0, math.nan])
def test_bad_tolerance(rtol):
    with pytest.raises(InputError, match="relative tolerance"):
        find_threshold(PREDICATES["log"], 1.0, rtol)


@pytest.mark.parametrize("guess", [0.0, -1.0, math.inf, math.nan])
def test_bad_guess(guess):
    with pytest.raises(InputError, match="guess"):
        find_threshold(PREDICATES["log"], guess, 1e-8)
