"""model.brent is a transcription of scipy's brentq: the same iterates, bit for bit."""

import math
import random

import pytest
from scipy.optimize import brentq as scipy_brentq

from stzgran.errors import SolverError
from stzgran.model.brent import brentq

#: The tolerances the model's closed forms use (absolute 1e-15, relative 4 ulps).
XTOL, RTOL = 1e-15, 4 * 2.220446049250313e-16


@pytest.mark.parametrize("seed", range(4))
def test_the_roots_of_the_closed_forms_are_scipys_bit_for_bit(seed):
    """The Coulomb-angle equation γ t tanh(μ t) = 1 and the kernel mode x sin x = β cos x,
    over random parameters spanning decades (2 × 500 cases per seed)."""
    rng = random.Random(seed)
    for _ in range(500):
        g, mu = 10 ** rng.uniform(-1, 3), 10 ** rng.uniform(-2, 1.5)

        def coulomb(t):
            return g * t * math.tanh(mu * t) - 1.0

        hi = 1.0
        while coulomb(hi) <= 0.0:
            hi *= 2.0
        assert brentq(coulomb, 0.0, hi, XTOL, RTOL, 200) == scipy_brentq(
            coulomb, 0.0, hi, xtol=XTOL, rtol=RTOL, maxiter=200)
        beta = 10 ** rng.uniform(-3, 3)

        def mode(x):
            return x * math.sin(x) - beta * math.cos(x)

        assert brentq(mode, 0.0, math.pi / 2, XTOL, RTOL, 200) == scipy_brentq(
            mode, 0.0, math.pi / 2, xtol=XTOL, rtol=RTOL, maxiter=200)


def test_no_sign_change_is_a_solver_error():
    with pytest.raises(SolverError, match="different signs"):
        brentq(lambda x: x * x + 1.0, -1.0, 1.0, XTOL, RTOL, 200)
