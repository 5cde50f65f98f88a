"""The bracketing root finder: brackets found from any guess, tolerances met, failures told."""

import math

import pytest

from stzgran.status import InputError, Status
from stzgran.solvers.thresholds import find_threshold

ROOT = 3.7

#: Monotone predicates with a simple root at ROOT: smooth, steep, flat and kinked.
PREDICATES = {
    "log": lambda H: math.log(H / ROOT),
    "cubic": lambda H: (H - ROOT) ** 3 + 1e-3 * (H - ROOT),
    "saturating": lambda H: math.tanh(50 * (H - ROOT)),
    "kinked": lambda H: (H - ROOT) * (1.0 if H < ROOT else 30.0),
    "boolean": lambda H: H > ROOT,
}


@pytest.mark.parametrize("name", sorted(PREDICATES))
@pytest.mark.parametrize("method", ["brentq", "bisect"])
@pytest.mark.parametrize("guess", [1e-6, 1.0, ROOT * 2 ** 0.5, 1e8])
@pytest.mark.parametrize("rtol", [1e-3, 1e-8, 1e-13])
def test_root_is_bracketed_to_rtol(name, method, guess, rtol):
    res = find_threshold(PREDICATES[name], guess, rtol, method=method)
    assert res.ok
    assert res.lo <= ROOT <= res.hi and res.lo <= res.root <= res.hi
    assert abs(res.root / ROOT - 1) <= res.relative_error_bound <= rtol


def test_brent_is_superlinear_on_smooth_predicates():
    # Bisection from a factor-2 bracket to 1e-10 needs about log2(ln 2 / 1e-10) ≈ 33
    # steps; Brent's method, on smooth predicates, far fewer.
    for name in ("log", "saturating"):
        brent = find_threshold(PREDICATES[name], 1.0, 1e-10)
        bisect = find_threshold(PREDICATES[name], 1.0, 1e-10, method="bisect")
        assert bisect.iterations >= 30 and brent.iterations <= 15


def test_exact_hit_of_the_root():
    res = find_threshold(lambda H: H - 4.0, 4.0, 1e-8)
    assert res.ok and res.root == 4.0 and res.lo == res.hi == 4.0


def test_no_sign_change_is_a_failure_with_nan():
    res = find_threshold(lambda H: -1.0, 1.0, 1e-8, max_expansions=30)
    assert res.status == Status.NO_BRACKET and not res.ok and math.isnan(res.root)
    assert "jams at every H" in res.message
    res = find_threshold(lambda H: 1.0, 1.0, 1e-8, max_expansions=30)
    assert res.status == Status.NO_BRACKET and "flows at every H" in res.message


def test_nan_predicate_is_a_failure_with_nan():
    # NaN met while bracketing, and while shrinking.
    for f in (lambda H: math.nan if H > 3 else -1.0,
              lambda H: math.nan if 3.5 < H < 3.9 else H - ROOT):
        res = find_threshold(f, 1.0, 1e-8)
        assert res.status == Status.PREDICATE_FAILED and math.isnan(res.root)


def test_tolerance_below_double_resolution_is_reported():
    res = find_threshold(PREDICATES["log"], 1.0, 2.3e-16)
    assert res.status == Status.ROUNDING_LIMIT and math.isnan(res.root)
    assert "resolution of double precision" in res.message


@pytest.mark.parametrize("rtol", [0.0, -1e-8, 1.0, math.nan])
def test_bad_tolerance(rtol):
    with pytest.raises(InputError, match="root-finder rtol"):
        find_threshold(PREDICATES["log"], 1.0, rtol)


@pytest.mark.parametrize("guess", [0.0, -1.0, math.inf, math.nan])
def test_bad_guess(guess):
    with pytest.raises(InputError, match="guess"):
        find_threshold(PREDICATES["log"], guess, 1e-8)


def test_unknown_method():
    with pytest.raises(InputError, match="brentq"):
        find_threshold(PREDICATES["log"], 1.0, 1e-8, method="itp")


def test_a_bracket_end_on_the_root_is_the_root():
    # The expansion from H = 1 by factor 2 lands exactly on the root H = 2.
    r = find_threshold(lambda H: H - 2.0, 1.0)
    assert r.ok and r.iterations >= 0 and r.message == "predicate is zero"
    assert abs(r.root - 2.0) <= 4e-16 * 2.0 and r.lo <= 2.0 <= r.hi
