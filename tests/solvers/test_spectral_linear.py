"""The bordered banded solve of the spectral Newton (stzgran.solvers.steady.spectral_linear).

Claims guarded:

* the band of :func:`half_bandwidth` holds every entry of the (ψ, χ) operator in the
  interleaved order, B's changing ψ diagonal included, for thin, thick and
  near-threshold layouts;
* the bordered banded step equals the dense LU's step of the same matrix (the
  Newton step at a real iterate, to ~1e-12 relative);
* a bordered solve whose A is singular, or that cancels, is solved again densely, and
  counted, and the level's later steps go dense directly.
"""

import numpy as np
import pytest

from stzgran.discretisation.elements import element_layout
from stzgran.model.stz import hstop_exact
from stzgran.parameters import STZParameters
from stzgran.solvers.steady import spectral_linear
from stzgran.solvers.steady.local_model import decay_length
from stzgran.solvers.steady.spectral import _CollocationSystem
from stzgran.solvers.steady.spectral_starts import guess, guess_amplitude, surface_depth
from stzgran.solvers.steady.starts import _positive_cubic_root

P = STZParameters()

LAYOUTS = [(24.0, 40.0, 12), (24.0, 10.0, 16), (24.0, 400.0, 24),
           (60.0, (1 + 1e-5) * hstop_exact(60.0, P), 32)]


def _system(theta, H, n):
    inner = surface_depth(theta, *guess_amplitude(theta, H, P), P)
    return _CollocationSystem(theta, H, P, element_layout(H, decay_length(theta, P), n, inner))


@pytest.mark.parametrize("theta,H,n", LAYOUTS)
def test_band_holds_every_entry_of_the_operator(theta, H, n):
    system = _system(theta, H, n)
    solver = system.solver
    assert solver.banded and len(system.elements) >= spectral_linear.BANDED_MIN_ELEMENTS
    m = system.m
    A = solver.static[:2 * m, :2 * m].copy()
    A[m + np.arange(m), np.arange(m)] += 1.0          # the changing entries, too
    order = solver._order
    rows, cols = np.nonzero(A[np.ix_(order, order)])
    assert np.max(rows - cols) <= solver.kl and np.max(cols - rows) <= solver.ku
    # And the band is not wider than one element's block needs.
    assert solver.kl == 2 * max(e.n for e in system.elements)


@pytest.mark.parametrize("theta,H,n", LAYOUTS)
def test_bordered_step_equals_the_dense_step(theta, H, n):
    system = _system(theta, H, n)
    m = system.m
    rng = np.random.default_rng(7)
    # A Newton matrix's changing parts at a plausible iterate: ψ-diagonal, b column and
    # normalisation row of the sizes the step produces.
    psi_diagonal = rng.uniform(-1.0, 1.0, m) * np.abs(system.solver.static[m:2 * m, :m]).max()
    b_column = rng.uniform(-1.0, 1.0, m)
    norm_row = rng.uniform(0.0, 1.0, m) * system.norm_weights / system.H
    corner = -1.0
    rhs = rng.standard_normal(2 * m + 1)
    banded = system.solver.solve(psi_diagonal, b_column, norm_row, corner, rhs)
    dense = system.solver._dense(psi_diagonal, b_column, norm_row, corner, rhs)
    assert system.solver.dense_fallbacks == 0
    assert np.max(np.abs(banded - dense)) <= 1e-10 * np.max(np.abs(dense))


def test_newton_steps_agree_on_a_real_iterate():
    theta, H = 24.0, 40.0
    system = _system(theta, H, 16)
    psi, chi, b = guess(theta, H, P)(system)
    w = _positive_cubic_root(np.where(system.free, b / system.g_safe, np.inf),
                             system.ch / (system.gamma * psi), system.sh)
    x = system.pack(psi, chi, w, b)
    F = system.residual(x)
    step = system.newton_step(x, F)
    system.solver.banded = False
    dense = system.newton_step(x, F)
    assert np.max(np.abs(step - dense)) <= 1e-11 * np.max(np.abs(dense))


def test_a_singular_operator_falls_back_on_the_dense_solve():
    # A = 2I − v vᵀ·2 with v = (e_ψ0 + e_χ0)/√2 is singular (A v = 0); the border, with
    # components along v, makes the whole matrix regular: the bordered solve breaks down
    # (a zero pivot or a cancellation), the dense one does not.
    m = 6                                   # three elements of degree 1
    static = np.zeros((2 * m + 1, 2 * m + 1))
    static[np.arange(2 * m), np.arange(2 * m)] = 2.0
    static[np.ix_([0, m], [0, m])] -= 1.0
    solver = spectral_linear.BorderedSolver(static, [1, 1, 1])
    assert solver.banded
    b_column = np.zeros(m)
    b_column[0] = 1.0                       # reaches χ_0's row
    norm_row = np.zeros(m)
    norm_row[0] = 1.0                       # reaches ψ_0
    rhs = np.arange(1.0, 2 * m + 2)
    x = solver.solve(np.zeros(m), b_column, norm_row, 0.0, rhs)
    assert solver.dense_fallbacks == 1
    R = static.copy()
    R[m:2 * m, -1] = b_column
    R[-1, :m] = norm_row
    np.testing.assert_allclose(R @ x, rhs, rtol=0, atol=1e-12)
    # The level's later steps go dense without trying the bordered solve again.
    tried = []
    solver._bordered = lambda *args: tried.append(1)
    x = solver.solve(np.zeros(m), b_column, norm_row, 0.0, 2.0 * rhs)
    assert not tried and solver.dense_fallbacks == 1
    np.testing.assert_allclose(R @ x, 2.0 * rhs, rtol=0, atol=1e-12)
