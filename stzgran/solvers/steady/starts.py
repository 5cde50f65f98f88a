"""Newton's starts on one mesh: the local shape, the threshold mode, a previous solution.

Each start is a full iterate x of :class:`~stzgran.solvers.steady.system._AmplitudeSystem`.
:func:`_solve_system` tries them in the order the layer's distance from H_stop suggests,
each the other's fallback; :func:`_amplitude_on_mesh` is that solve as an
:class:`~stzgran.solvers.steady.results.AmplitudeResult`.
"""

from __future__ import annotations

import numpy as np

from stzgran.model.stz import kernel_principal_eigenvalue
from stzgran.solvers.steady.results import AmplitudeResult
from stzgran.solvers.steady.system import _AmplitudeSystem, _newton, _system_for
from stzgran.solvers.steady.threshold import _threshold_shape
from stzgran.status import Status

#: Newton iterations of the per-node cubic (monotone from above; the starts and the
#: Picard baseline solve it).
_CUBIC_ITER = 60

#: Picard sweeps that polish the local start before Newton (each O(N)).
_GUESS_SWEEPS = 3

#: Above this fraction of the way from H_stop to the thick-layer limit (in linear gain),
#: Newton starts from the local solution rather than from the threshold mode.
_THRESHOLD_START = 0.5


def _positive_cubic_root(quad, cubic, rhs):
    """The positive root w of quad·w² + cubic·w³ = rhs (cubic > 0, rhs > 0, any quad).

    f(w) = quad·w² + cubic·w³ − rhs has f(0) < 0 and exactly one positive root, beyond
    which f is increasing and convex; Newton's method from any point above the root
    therefore decreases monotonically to it. The start is the upper bound
    max(0, −quad/cubic) + (rhs/cubic)^{1/3}, tightened to √(rhs/quad) when quad > 0.
    ``quad = inf`` (a node with σ = 0) gives w = 0.
    """
    surface = ~np.isfinite(quad)
    quad = np.where(surface, 0.0, quad)
    w = np.maximum(0.0, -quad / cubic) + np.cbrt(rhs / cubic)
    with np.errstate(divide="ignore"):
        w = np.where(quad > 0, np.minimum(w, np.sqrt(rhs / np.where(quad > 0, quad, 1.0))), w)
    w = np.where(surface, 0.0, w)
    for _ in range(_CUBIC_ITER):
        f = quad * w * w + cubic * w ** 3 - rhs
        slope = 2.0 * quad * w + 3.0 * cubic * w * w
        step = np.where(surface, 0.0, f / np.where(surface, 1.0, slope))
        w = w - step
        if np.max(np.abs(step)) <= 4 * np.finfo(float).eps * max(1.0, float(np.max(w))):
            break
    return w


def _polish(system: _AmplitudeSystem, b, psi, sweeps, w):
    """Picard sweeps at fixed amplitude, then pack; w, ψ, b rescaled to a unit-mean φ.

    Each sweep solves E1 exactly at every node for w given (b, ψ), rescales to a
    unit-mean φ (E1 is invariant under φ → φ/λ, ψ → ψ/λ, b → b λ^{2/3}) and updates
    ψ = ζ K[w³].
    """
    inv_g = np.where(system.free, 1.0 / system.g_safe, np.inf)
    for _ in range(sweeps):
        w = _positive_cubic_root(b * inv_g, system.c / (system.gamma * psi), system.s)
        scale = system.mean(w ** 3)
        w, b = w / np.cbrt(scale), b * scale ** (2.0 / 3.0)
        psi = system.zeta * system.op.apply(w ** 3)
    return system.pack(w, psi, b)


def _unit_mean(system, phi):
    phi = np.where(system.free, np.maximum(phi, 0.0), 0.0)
    return phi / system.mean(phi)


def _local_shape(y, H):
    """The local (H ≫ ℓ) shape √(1 − y/H) of ε̇."""
    return np.sqrt(np.maximum(1.0 - y / H, 0.0))


def _local_guess(system: _AmplitudeSystem, sweeps):
    """Start from the local closed form: its shape and b, ψ = ζ K[φ], then Picard sweeps.

    The local solution has ε̇ = ε̇(0) √(1 − y/H), mean (2/3) ε̇(0), so its b is
    (2/3)^{2/3} g(0) K(ζ) with K(ζ) = s − c/(γζ) (needs K > 0, θ above the Coulomb
    angle). Starting Newton with b > 0 matters: from a start with b < 0 far above H_stop
    the near-surface nodes grow without bound (see "Validity of b < 0").
    """
    phi = _unit_mean(system, _local_shape(system.mesh.y, system.H))
    psi = system.zeta * system.op.apply(phi)
    b = (2.0 / 3.0) ** (2.0 / 3.0) * float(system.g[0]) * system.bagnold
    return _polish(system, b, psi, sweeps, np.cbrt(phi))



def _threshold_guess(system: _AmplitudeSystem, sweeps):
    """Start near H_stop: the eigenfunction φ0 and b from first-order perturbation theory.

    Projecting (2), written as φ = A K[φ] − (γζ/c) b K[φ] φ^{2/3}/g with A = γζ tanh(μζ),
    on the (self-adjoint) kernel's principal eigenfunction φ0 (K[φ0] = κ1 φ0) gives

        b ≈ s (A κ1 − 1) ∫φ0² dy / ∫(φ0^{8/3}/g) dy,

    exact to first order in A κ1 − 1 and of the right sign on both sides of H_stop. The
    integrals use the nodes with g > 0 (the integrand ~ (H − y)^{-1/3} is integrable).
    The start is then polished by Picard sweeps at fixed b, as in :func:`_polish`.
    """
    mesh = system.mesh
    kappa = kernel_principal_eigenvalue(mesh.H, system.op.ell)
    phi0 = _unit_mean(system, _threshold_shape(mesh.y, mesh.H, system.op.ell, kappa))
    free = system.free
    num = float(system.weights @ phi0 ** 2)
    den = float(np.sum((system.weights * phi0 ** (8.0 / 3.0))[free] / system.g[free]))
    b = system.s * (system.gain * kappa - 1.0) * num / den
    psi = system.zeta * system.op.apply(phi0)
    return _polish(system, b, psi, sweeps, np.cbrt(phi0))


def _interpolated_guess(system, previous: AmplitudeResult):
    """Continuation: a previous solution's shape mapped onto this mesh in y/H."""
    eta = previous.mesh.y / previous.mesh.H
    phi = _unit_mean(system, np.interp(system.mesh.y / system.H, eta, previous.phi))
    psi = system.zeta * system.op.apply(phi)
    # b ∝ H^{1/3} in the thick-layer limit (b^{3/2} = mean rate ∝ √H).
    return system.pack(np.cbrt(phi), psi, previous.b * (system.H / previous.H) ** (1.0 / 3.0))


def _near_threshold(system) -> bool:
    """Whether the layer is closer to H_stop than to the thick-layer limit.

    Measured by the linear gain: (A κ1 − 1)/(A − 1) is 0 at H_stop and 1 for H → ∞.
    """
    gain = system.gain
    if gain <= 1.0:
        return True
    kappa = kernel_principal_eigenvalue(system.H, system.op.ell)
    return (gain * kappa - 1.0) / (gain - 1.0) <= _THRESHOLD_START


def _solve_system(system, tol, max_iter, initial, fallbacks=True):
    """Newton from the given start, then from the threshold mode and the local solution.

    The threshold start comes first near H_stop (see :func:`_near_threshold`), the local
    one first otherwise; each is the other's fallback.
    """
    starts = []
    if initial is not None:
        starts.append(("continuation", lambda: _interpolated_guess(system, initial)))
    if not fallbacks:
        starts = starts[:1]
    threshold = ("threshold mode", lambda: _threshold_guess(system, _GUESS_SWEEPS))
    local = [] if system.bagnold <= 0 else \
        [("local solution", lambda: _local_guess(system, _GUESS_SWEEPS))]
    if fallbacks or not starts:
        starts += [threshold] + local if _near_threshold(system) else local + [threshold]
    total = 0
    attempts = []
    best = None
    for name, make in starts:
        x, status, its, res = _newton(system, make(), tol, max_iter)
        total += its
        attempts.append(f"{name}: {status} after {its} iterations, residual {res:.2g}")
        if best is None or res < best[3]:
            best = (x, status, its, res, name)
        if status == Status.CONVERGED:
            return x, status, total, res, f"Newton from the {name} converged in {its} iterations"
    x, status, _, res, name = best
    return x, status, total, res, "Newton failed; " + "; ".join(attempts)


def _amplitude_on_mesh(theta_deg, mesh, params, tol, max_iter, initial, fallbacks,
                       match_threshold=False):
    system = _system_for(theta_deg, mesh, params, match_threshold=match_threshold)
    x, status, its, res, message = _solve_system(system, tol, max_iter, initial, fallbacks)
    _, b, psi, w = system.split(x)
    return AmplitudeResult(float(theta_deg), mesh.H, float(b[0]), mesh, w ** 3, psi.copy(),
                           status, its, res, message)
