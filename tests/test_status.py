"""The status vocabulary: which words are ok, the result protocol, and the one formatting
rule (an estimate reads on its side of its tolerance)."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from stzgran.status import shown_against


def test_an_estimate_just_above_or_below_rtol_gets_the_digits_that_show_it():
    assert shown_against(1.0283986e-8, 1e-8) == "1.03e-08"          # not "1e-08 > 1e-08"
    assert shown_against(9.96e-9, 1e-8) == "9.96e-09"              # not "1e-08 ≤ 1e-08"
    assert shown_against(1.0000004e-6, 1e-6, 1) == "1.0000004e-06"
    assert shown_against(1e-8, 1e-8) == "1e-08"                     # equal reads equal
    # Far from the bound the requested digits stand.
    assert shown_against(3.4e-9, 1e-6, 1) == "3e-09"
    assert shown_against(0.000228, 1e-12, 3) == "0.000228"
    assert shown_against(math.nan, 1e-6) == "nan" and shown_against(math.inf, 1e-6) == "inf"


@settings(max_examples=200, derandomize=True)
@given(st.floats(1e-300, 1e300), st.floats(1e-300, 1e300), st.integers(1, 4))
def test_the_text_compares_with_the_bound_as_the_value_does(value, bound, digits):
    shown = float(shown_against(value, bound, digits))
    assert (shown > bound) == (value > bound) and (shown < bound) == (value < bound)


def test_only_met_tolerances_exact_answers_and_usable_runs_are_ok():
    from stzgran.status import Outcome, Status

    usable = {"converged", "closed-form", "jams-at-any-height", "jammed", "ok", "some-jammed"}
    assert {s.value for s in Status if s.ok} == usable
    for word in ("tolerance-not-met", "horizon-limited", "not-converged", "time-budget"):
        assert not Status(word).ok

    class Result(Outcome):
        def __init__(self, status):
            self.status, self.message = status, "what ran"

    assert Result(Status.CONVERGED).ok and Result("jams-at-any-height").ok
    assert not Result(Status.TOLERANCE_NOT_MET).ok


def test_a_word_is_its_text_and_a_solver_error_names_its_status():
    import json

    from stzgran.status import SolverError, Status, Verdict

    assert f"{Status.NO_BRACKET}" == "no-bracket" and json.dumps([Verdict.JAMMED]) == '["jammed"]'
    error = SolverError("no sign change", Status.NO_BRACKET, iterations=3, residual=0.5)
    assert str(error) == "no sign change (status=no-bracket, iterations=3, residual=0.5)"
    assert isinstance(error, RuntimeError) and error.status is Status.NO_BRACKET
