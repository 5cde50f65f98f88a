"""Shared test helpers."""

import pytest


def _assert_bad_input(result, message, out):
    """Bad input: exit status 2, one ``Error`` line that names the problem, no traceback,
    no output folder."""
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1 and message in errors[0], result.output
    assert "Traceback" not in result.output
    assert not out.exists()


@pytest.fixture
def assert_bad_input():
    """The check every command's bad-input test makes (see :func:`_assert_bad_input`)."""
    return _assert_bad_input
