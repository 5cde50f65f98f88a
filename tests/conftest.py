"""Shared test helpers."""

from pathlib import Path

import numpy as np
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


def _dense_quadrature_matrix(mesh, ell):
    """The exact kernel on the piecewise-linear interpolant, ω = W f, shape (N + 1, N + 1)
    (an independent O(N²) discretisation)."""
    y = mesh.y
    n = y.size
    W = np.zeros((n, n))
    left, right = y[:-1], y[1:]
    r = (right - left) / ell
    g = -np.expm1(-r) / r
    lower, upper = np.arange(n - 1), np.arange(1, n)
    for i, yi in enumerate(y):
        # Hat functions against exp(−|y_i − y'|/ℓ)/(2ℓ): near and far end's weights.
        above = left >= yi
        em = np.exp(-np.where(above, left - yi, yi - right) / ell)
        np.add.at(W[i], np.where(above, lower, upper), 0.5 * em * (1.0 - g))
        np.add.at(W[i], np.where(above, upper, lower), 0.5 * em * (g - np.exp(-r)))
    return W


@pytest.fixture
def dense_quadrature_matrix():
    """The independent O(N²) kernel matrix the O(N) operator and the closed form are checked
    against (see :func:`_dense_quadrature_matrix`)."""
    return _dense_quadrature_matrix


def drawn_strings(fig) -> list[str]:
    """Every figure-level string drawn on ``fig``, line breaks undone."""
    texts = [t.get_text() for t in fig.texts]
    if fig._suptitle is not None:  # matplotlib keeps it apart from fig.texts
        texts.append(fig._suptitle.get_text())
    return sorted({" ".join(t.split("\n")) for t in texts if t})
