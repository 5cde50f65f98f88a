"""The bracketing root finder: brackets found from any guess, tolerances met, failures told."""

import math

import pytest

from stzgran.status import Status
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
    assert res.bracket_lo <= ROOT <= res.bracket_hi
    assert res.bracket_lo <= res.hstop <= res.bracket_hi
    assert abs(res.hstop / ROOT - 1) <= res.rel_error_estimate <= rtol


def test_brent_is_superlinear_on_smooth_predicates():
    # Bisection from a factor-2 bracket to 1e-10 needs about log2(ln 2 / 1e-10) ≈ 33
    # steps; Brent's method, on smooth predicates, far fewer.
    for name in ("log", "saturating"):
        brent = find_threshold(PREDICATES[name], 1.0, 1e-10)
        bisect = find_threshold(PREDICATES[name], 1.0, 1e-10, method="bisect")
        assert bisect.iterations >= 30 and brent.iterations <= 15


@pytest.mark.parametrize("guess", [4.0, 1.0])     # on the root, or an expansion lands there
def test_exact_hit_of_the_root(guess):
    res = find_threshold(lambda H: H - 4.0, guess, 1e-8)
    assert res.ok and res.bracket_lo <= 4.0 <= res.bracket_hi and abs(res.hstop / 4.0 - 1) <= 4e-16


def test_no_sign_change_is_a_failure_with_nan():
    res = find_threshold(lambda H: -1.0, 1.0, 1e-8)
    assert res.status == Status.NO_BRACKET and not res.ok and math.isnan(res.hstop)
    assert "jams at every H" in res.message
    res = find_threshold(lambda H: 1.0, 1.0, 1e-8)
    assert res.status == Status.NO_BRACKET and "flows at every H" in res.message


def test_nan_predicate_is_a_failure_with_nan():
    # NaN met while bracketing, and while shrinking.
    for f in (lambda H: math.nan if H > 3 else -1.0,
              lambda H: math.nan if 3.5 < H < 3.9 else H - ROOT):
        res = find_threshold(f, 1.0, 1e-8)
        assert res.status == Status.PREDICATE_FAILED and math.isnan(res.hstop)


def test_tolerance_below_double_resolution_is_reported():
    res = find_threshold(PREDICATES["log"], 1.0, 2.3e-16)
    assert res.status == Status.ROUNDING_LIMIT and math.isnan(res.hstop)
    assert "resolution of double precision" in res.message
