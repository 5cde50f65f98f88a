"""Error-controlled steady profiles by spectral collocation: degrees raised until the
estimate meets rtol.

Levels solve the collocation of :mod:`stzgran.solvers.steady.spectral` on the same
elements (:func:`stzgran.discretisation.elements.element_layout`) at degrees
:data:`DEGREES`, each started from the previous one, the first from a closed-form guess
(:mod:`stzgran.solvers.steady.spectral_starts`). The error of a geometrically converging sequence is dominated by
its last difference: level k is reported with the estimate

    E_k = SAFETY · d_k + floor,   d_k = |X_k − X_{k−1}| / |X_k|,

if the differences contract (d_k ≤ d_{k−1}/CONTRACTION), and SAFETY · max(d_k, d_{k−1})
+ floor otherwise (a plateau: rounding, or not yet asymptotic). ``floor`` is the
rounding of the gain defect near H_stop and a relative floor for the rest
(:mod:`stzgran.solvers.steady.adaptive` forms it), plus the collocation's own rounding
near H_stop, SPECTRAL_ROUNDING · eps n_e²/(G κ1 − 1), which grows with the degree alike
at every level, and the level's remaining Newton error (NEWTON_ERROR_FACTOR · step²). Both levels are compared as reported: interpolated (spectrally) on the
output mesh, a composite mesh of OUTPUT_INTERVALS intervals whose ends, base and surface,
are collocation points too.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from stzgran.discretisation import chebyshev
from stzgran.discretisation.elements import element_layout
from stzgran.discretisation.mesh import composite_mesh
from stzgran.model.stz import gain_defect, shear_stress
from stzgran.model.steady import steady_temperature
from stzgran.parameters import STZParameters
from stzgran.solvers.steady.extrapolation import CONTROLLED, FIELDS
from stzgran.solvers.steady.local_model import decay_length
from stzgran.solvers.steady.results import SteadyProfile
from stzgran.solvers.steady import spectral_starts as starts
from stzgran.solvers.steady.spectral import (MAX_ITER, NEWTON_ERROR_FACTOR, SpectralLevel,
                                            solve_level, step_tolerance)
from stzgran.status import Status, shown_against

#: Degrees per element, tried in turn (ratio ≤ 1.5, so each level costs at most ~3.4
#: times the one before and the last difference is a tight estimate).
DEGREES = (12, 16, 24, 32, 48, 64, 96, 128)
#: First degree of a single-element layout (thin layers): at 16 its error, ~1e-4, is
#: too large for a useful first difference (measured at 24°, H = 2 … 8).
SINGLE_ELEMENT_FIRST_DEGREE = 24
#: Largest Σ n_e solved: the Newton system then has 2 Σ (n_e + 1) + 1 ≈ 2580 unknowns
#: after eliminating w (its static matrix, kept dense for the residual, 53 MB; the step
#: is a banded LU of half-bandwidth 2 n_e = 256). Thick layers near the Coulomb angle
#: need it (measured at rtol 1e-8, paper parameters: 18° and 10³ H_stop reaches 2.7e-11
#: on nine elements of degree 128, total 1152, in 0.16 s, 0.52 s with every step dense;
#: 18°, 20 H_stop, 0.18 s; benchmarks/spectral_solves.py); the finite-difference levels
#: are the fallback beyond it.
MAX_TOTAL_DEGREE = 1280
#: Safety factor on the last difference. Measured on benchmarks/error_control.py: the
#: actual error of level k is below d_k in every case (geometric convergence makes it far
#: below); 2 covers a sequence whose last two levels happen to agree too well.
SAFETY = 2.0
#: Rounding of the collocation near H_stop, in units of eps n_e²/(G κ1 − 1): the residual
#: rounds at ~eps n_e² (the norm of the differentiation matrix of degree n_e), and the
#: amplitude direction amplifies it by 1/(G κ1 − 1) alike at every degree, so no level
#: difference sees it (measured at 60°, 1 + 1e-5 H_stop, paper parameters: errors of
#: 0.02 … 0.037 in these units for n_e = 24 … 64 while the last two levels agreed to 1e-11;
#: 0.1 covers that with a margin of ~3).
SPECTRAL_ROUNDING = 0.1
#: The differences count as contracting when each is this many times smaller than the last.
CONTRACTION = 2.0
#: Intervals of the composite mesh the profiles are reported on (interpolated).
OUTPUT_INTERVALS = 256
#: Double precision's unit roundoff.
EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class SpectralControl:
    """The last level's profile and its estimates.

    Attributes
    ----------
    profile : SteadyProfile or None
        The reported level's fields on the output mesh (None if even the first level
        failed).
    estimate : dict
        Relative error estimates of ``u_surface``, ``T_base``, ``Delta_base`` and
        ``profiles``.
    degrees : list of int
        Σ n_e of each level solved.
    elements : int
        Number of elements.
    """

    profile: SteadyProfile | None
    estimate: dict
    degrees: list
    elements: int


def _cumulative_u(level: SpectralLevel, rate) -> np.ndarray:
    """u(y) = ∫_0^y 2ε̇ dy' on the level's points, element by element (shape of y)."""
    out, offset = [], 0.0
    for el, block in zip(level.elements, level.blocks(2.0 * rate * level.slope)):
        part = chebyshev.cumulative_integral_matrix(el.n) @ block
        out.append(offset + part)
        offset += part[-1]
    return np.concatenate(out)


def _fields(level: SpectralLevel, theta_deg, params) -> np.ndarray:
    """The physical fields at every point of the level (an interface twice, both copies
    equal), as columns in the order of FIELDS; shape (len(level.y), 5)."""
    a = level.b ** 1.5
    phi = level.w ** 3
    rate = a * phi
    # The stress at depth d is the base stress of a layer of height d (no H − y).
    sigma = shear_stress(0.0, level.depth, theta_deg)
    columns = {"Delta": phi / (params.gamma * level.psi),
               "T": steady_temperature(sigma, rate, params), "strain_rate": rate,
               "omega": a * level.psi, "u": _cumulative_u(level, rate)}
    return np.column_stack([columns[name] for name in FIELDS])


def _scalars(fields) -> np.ndarray:
    return np.array([fields["u"][-1], fields["T"][0], fields["Delta"][0]])


def _on_output_mesh(level: SpectralLevel, columns: np.ndarray, H, params):
    """(y, values): the composite mesh of OUTPUT_INTERVALS intervals, and the level's own
    (spectral) interpolant of each column of ``columns`` (shape (len(level.y), k)) there,
    shape (len(y), k). On that grid a user's trapezoid rule or plot is as good as on the
    finite-difference solver's nodes (the Chebyshev points crowd the surface and leave
    ~20 % of them in the lower half of a layer). Base and surface are points of both, and
    their nodal values are kept exactly, so u(H), T(0) and Δ(0) are the collocation's own.
    """
    y = _output_heights(float(H), float(params.ell))
    values = level.evaluate(columns, y)
    values[0], values[-1] = columns[0], columns[-1]
    return y, values


def _named(y, values) -> dict:
    """{"y": heights, field: column} for values whose columns are in the order of FIELDS."""
    out = {"y": y.copy()}
    for k, name in enumerate(FIELDS):
        out[name] = values[:, k]
    return out


@lru_cache(maxsize=64)
def _output_heights(H: float, ell: float) -> np.ndarray:
    """Nodes of the output mesh (cached: the profile study and the benchmarks repeat H)."""
    y = composite_mesh(H, OUTPUT_INTERVALS, ell).y
    y.setflags(write=False)
    return y


def _differences(reported_prev, reported):
    """Relative differences (u(H), T(0), Δ(0), profiles) of two consecutive levels, both
    as reported (on the output mesh, whose ends are the base and the surface): the
    profiles' is the max over FIELDS of the max-norm difference over the max-norm field."""
    scal = np.abs(_scalars(reported) - _scalars(reported_prev)) / np.abs(_scalars(reported))
    worst = 0.0
    for name in FIELDS:
        scale = float(np.max(np.abs(reported[name])))
        if scale > 0:
            worst = max(worst, float(np.max(np.abs(reported_prev[name] - reported[name])))
                        / scale)
    return np.append(scal, worst)


def spectral_profile(theta_deg, H, params: STZParameters, rtol, control, floor, hstop,
                     degrees=DEGREES, max_degree=MAX_TOTAL_DEGREE,
                     max_iter=MAX_ITER) -> SpectralControl:
    """Raise the degree until every estimate in ``control`` is ≤ rtol, or degrees run out.

    Parameters
    ----------
    theta_deg, H : float
        Angle (degrees) and a height above H_stop.
    params : STZParameters
    rtol : float
    control : sequence of int
        Indices into (u_surface, T_base, Delta_base, profiles) that must meet rtol.
    floor : float
        Relative rounding floor added to every estimate.
    hstop : float
        The exact H_stop (recorded on the profile).
    degrees : sequence of int
        Degrees per element to try, in order.
    max_degree : int
        Cost cap: the largest Σ n_e solved (at most :data:`MAX_TOTAL_DEGREE`).
    max_iter : int
        Newton iteration cap of each level (a level that reaches it ends the sequence).

    Returns
    -------
    SpectralControl
        ``profile.status`` is :attr:`Status.CONVERGED` when the controlled estimates met
        rtol, :attr:`Status.TOLERANCE_NOT_MET` otherwise (or a Newton failure status).
    """
    decay = decay_length(theta_deg, params)
    defect = gain_defect(theta_deg, H, params)
    start = starts.guess(theta_deg, H, params)
    inner = starts.surface_depth(theta_deg, *starts.guess_amplitude(theta_deg, H, params),
                                 params)
    names = CONTROLLED
    step_tol = step_tolerance(rtol)
    prev_level = prev_nodal = prev_diff = None
    best = None
    solved = []
    iterations = 0
    for n in degrees:
        elements = element_layout(H, decay, n, inner)
        if len(elements) == 1 and n < SINGLE_ELEMENT_FIRST_DEGREE:
            continue
        if n * len(elements) > min(max_degree, MAX_TOTAL_DEGREE):
            break
        level = solve_level(theta_deg, H, params, elements,
                            prev_level if prev_level is not None else start, max_iter,
                            step_tol)
        if prev_level is None and not (level.ok and level.b > 0):
            # The closed-form guess was too far: start from the finite differences.
            fallback = starts.difference_start(theta_deg, H, params)
            if fallback is not None:
                iterations += level.iterations
                level = solve_level(theta_deg, H, params, elements, fallback, max_iter,
                                    step_tol)
        iterations += level.iterations
        solved.append(level.degree)
        if not (level.ok and level.b > 0):
            break
        nodal = _fields(level, theta_deg, params)
        if prev_level is not None:
            # Both levels on the output mesh by one interpolation: the previous level's
            # fields resampled to this level's points (the same elements at a higher
            # degree, so its interpolant is unchanged) beside this level's own.
            prev_here = prev_level.evaluate_at(prev_nodal, [e.n for e in level.elements])
            y, values = _on_output_mesh(level, np.hstack((nodal, prev_here)), H, params)
            k = len(FIELDS)
            fields, prev_fields = _named(y, values[:, :k]), _named(y, values[:, k:])
            diff = _differences(prev_fields, fields)
            if prev_diff is not None:
                plateau = diff > prev_diff / CONTRACTION
                charged = np.where(plateau, np.maximum(diff, prev_diff), diff)
            else:
                charged = diff
            n_e = level.elements[0].n
            est = (SAFETY * charged + floor + SPECTRAL_ROUNDING * EPS * n_e ** 2 / defect
                   + NEWTON_ERROR_FACTOR * level.step ** 2)
            best = (level, fields, est)
            prev_diff = diff
            if np.all(est[list(control)] <= rtol):
                break
        prev_level, prev_nodal = level, nodal
    if best is None:
        return SpectralControl(None, {}, solved, 0)
    level, fields, est = best
    estimate = {name: float(v) for name, v in zip(names, est)}
    met = all(est[i] <= rtol for i in control)
    shown = ", ".join(f"{k} {shown_against(v, rtol)}" for k, v in estimate.items())
    n_el = len(level.elements)
    controlled = ("" if len(control) == len(names) else
                  " for " + ", ".join(names[i] for i in control))
    message = (f"spectral collocation, {n_el} element{'s' if n_el > 1 else ''} of degree "
               f"{level.elements[0].n}: estimated relative errors {shown} "
               f"({'≤' if met else '>'} rtol {rtol:g}{controlled})")
    prof = SteadyProfile(       # the fields are on the output mesh already
        float(theta_deg), float(H), fields["y"], fields["Delta"], fields["T"],
        fields["strain_rate"], fields["omega"], fields["u"],
        status=Status.CONVERGED if met else Status.TOLERANCE_NOT_MET,
        iterations=iterations, residual=level.residual, message=message, method="nonlocal",
        N=level.degree, mesh_kind="spectral", b=level.b, hstop=hstop,
        extra={"collocation_points": int(level.y.size - (n_el - 1))})
    return SpectralControl(prof, estimate, solved, n_el)
