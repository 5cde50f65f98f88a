"""Shared test helpers."""

from pathlib import Path

import pytest


def _assert_bad_input(result, message="", out=None, *, also=()):
    """Bad input: exit status 2; exactly one line on stderr, ``Error: …``, naming
    ``message`` and each of ``also``; no other ``Error`` line and no traceback; nothing at
    ``out`` (when given: no output folder). Returns the error line."""
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: "), result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1, result.output
    for word in (message, *also):
        assert word in lines[0], lines[0]
    assert "Traceback" not in result.output
    if out is not None:
        assert not Path(out).exists()
    return lines[0]


@pytest.fixture
def assert_bad_input():
    """The check every command's bad-input test makes (see :func:`_assert_bad_input`)."""
    return _assert_bad_input
