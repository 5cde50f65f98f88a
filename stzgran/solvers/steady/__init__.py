"""Steady profiles of a layer on a rough incline, local (H ≫ ℓ) and nonlocal.

The steady equations (Λ = 1)
----------------------------
With ζ = tan θ, s = sinh(μζ), c = cosh(μζ), σ(y) = (H − y) sin θ and ρg = 1, a flowing
steady state satisfies ε̇ = E0 √T (s − Δ c), Δ = ε̇/(γω) and α T^{3/2} = σ ε̇, with
ω = ζ K_ℓ[ε̇] (ω0 = σ ε̇ / P = ζ ε̇). Eliminating T = (σ ε̇/α)^{2/3} and Δ leaves, per depth,

    ε̇^{2/3} = g(y) (s − c ε̇ / (γ ω)),    g(y) = E0 (σ(y)/α)^{1/3},        (1)

a nonlinear integral equation for ε̇ that always has the jammed solution ε̇ ≡ 0.

Amplitude-scaled formulation
----------------------------
Write ε̇ = a φ with φ of unit mean (∫_0^H φ dy = H, so a = u(H)/(2H) is the depth-averaged
strain rate) and ω = a ψ, ψ = ζ K_ℓ[φ]. Then Δ = φ/(γψ) does not depend on a, and (1)
becomes, with b = a^{2/3},

    b φ^{2/3} = g (s − c φ / (γ ψ)).                                       (2)

(2) is regular in b: at b = 0 it is the linear eigenproblem φ = γζ tanh(μζ) K_ℓ[φ] whose
solvability is H = H_stop (stzgran.model.stz.hstop_exact). The flowing branch b > 0 therefore
reaches b = 0 with a simple root at H_stop instead of collapsing onto the trivial solution
ε̇ ≡ 0, and sign(b) is a well-conditioned flow/jam predicate. With w = φ^{1/3} (so
φ^{2/3} = w²) the discrete equations per node are

    E1_i:  (b_i / g_i) w_i² + c w_i³ / (γ ψ_i) − s = 0      (nodes with g_i > 0),
           w_N = 0                                           (the free surface, σ = 0),
    E2_i:  (A ψ)_i − ζ (M w³)_i = 0                          (kernel as P1 elements),
    E3_i:  b_i − b_{i−1} = 0                                 (b is one number),
    E4_i:  Q_{i+1} − Q_i − h_i (w_i³ + w_{i+1}³)/2 = 0,  Q_0 = 0,  Q_N = H   (unit mean).

A = M + ℓ²S + ℓB and M are the tridiagonal matrices of
:class:`stzgran.discretisation.kernel.KernelOperator`. The scalar b is carried as a constant
nodal field (E3) and the mean as a running integral Q (E4), the classical trick of
boundary-value solvers for unknown parameters and integral constraints: every equation
then couples neighbouring nodes only, the Newton Jacobian is banded (3 sub- and 6
super-diagonals with the unknowns interleaved as (Q, b, ψ, w) per node), and each Newton
step is one O(N) banded LU solve with partial pivoting (LAPACK gbsv). Pivoting keeps the
step well defined at b = 0 itself, where the Jacobian with respect to (w, ψ) alone is
singular (the shape's scale is free there); the bordered system is not.

Newton is damped (Armijo backtracking, steps keeping w, ψ > 0) and starts from the local
closed form or, near H_stop, from the kernel's principal eigenfunction with b from
first-order perturbation theory, each polished by three Picard sweeps. If both fail
(measured: only within ~0.1° of the Coulomb angle, H ≳ 5 H_stop) it continues in H from
1.5 H_stop.

For b > 0 the physical fields follow: a = b^{3/2}, ε̇ = a w³, ω = a ψ, Δ = w³/(γψ),
T = (σ ε̇/α)^{2/3}, u(y) = ∫_0^y 2ε̇ dy' (trapezoid rule on the nodes).

Validity of b < 0
-----------------
Below the discrete threshold the Newton branch continues to b < 0; that is the smooth
continuation of the discrete system (2), not a physical state. It stays regular while
|b| is small compared with g at the last interior node (the continuum problem has no
b < 0 solution: there φ would grow as 1/(H − y) near the surface), which is the
neighbourhood of H_stop where a root finder needs it (measured: converges down to
0.5 H_stop for 18° ≤ θ ≤ 85° at N = 100 and 1000).

The imposed w_N = 0 represents the surface layer of width ~ b³ (where φ drops from the
eigenfunction's value to 0) by one mesh interval; this perturbs the discrete threshold
by O(h_N), which is O(N⁻²) on the graded and composite meshes and O(N⁻¹) on a uniform
one (measured: the root of b(H) approaches hstop_exact with slopes −2.00 and −1.00).

Modules
-------
- :mod:`.results`: :class:`AmplitudeResult`, :class:`SteadyProfile` (immutable).
- :mod:`.inputs`: height and H/ℓ checks, the mesh a solve runs on.
- :mod:`.threshold`: the kernel's threshold mode and discrete eigenvalue κ_h.
- :mod:`.system`: the banded Newton system (E1–E4) and damped Newton on it.
- :mod:`.starts`: Newton's starts (local shape, threshold mode, previous solution).
- :mod:`.continuation`: continuation in H, the last resort.
- :mod:`.amplitude`: :func:`steady_amplitude`, the flow/jam predicate b(H).
- :mod:`.profile`: :func:`steady_profile`, the physical fields and the model choice.
- :mod:`.local_model`: deviations of the local closed form, and their calibration.
- :mod:`.picard`: the Picard baseline :func:`solve_picard` and its start.
- :mod:`.adaptive`: error-controlled profiles: spectral first, else nested meshes.
- :mod:`.extrapolation`: Richardson extrapolation across those meshes, and its estimate.
- :mod:`.spectral`: Chebyshev collocation of the kernel's ODE form on elements.
- :mod:`.spectral_control`: its degrees raised until the estimate meets rtol.
- :mod:`.spectral_starts`: its closed-form starts and the surface's inner-layer depth.
"""

from stzgran.solvers.steady.amplitude import steady_amplitude
from stzgran.discretisation.mesh import H_OVER_ELL_RANGE, check_height_over_ell
from stzgran.solvers.steady.inputs import DEFAULT_MESH, DEFAULT_N
from stzgran.solvers.steady.local_model import (
    boundary_layer_length, local_deviation, local_deviation_estimate,
    local_model_deviation_estimate, pointwise_local_deviation,
)
from stzgran.solvers.steady.picard import (
    MAX_PICARD_ITER, PICARD_DECAY, picard_start_amplitude, solve_picard,
)
from stzgran.solvers.steady.profile import MODELS, steady_profile
from stzgran.solvers.steady.results import AmplitudeResult, SteadyProfile
from stzgran.solvers.steady.system import MAX_NEWTON_ITER, NEWTON_TOL
from stzgran.solvers.steady.threshold import discrete_threshold_eigenvalue

__all__ = [
    "AmplitudeResult", "DEFAULT_MESH", "DEFAULT_N", "H_OVER_ELL_RANGE", "MAX_NEWTON_ITER",
    "MAX_PICARD_ITER", "MODELS", "NEWTON_TOL", "PICARD_DECAY", "SteadyProfile",
    "boundary_layer_length", "check_height_over_ell", "discrete_threshold_eigenvalue",
    "local_deviation", "local_deviation_estimate", "local_model_deviation_estimate",
    "picard_start_amplitude", "pointwise_local_deviation", "solve_picard",
    "steady_amplitude", "steady_profile",
]
