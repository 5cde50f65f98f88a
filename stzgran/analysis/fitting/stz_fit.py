"""The STZ fit of (γ, μ, ℓ) to an H_stop(θ) table and its multi-start.

The fit only starts from points where every data angle is above the Coulomb angle Φ
(see the package docstring): the --config values (γ raised if needed) and the best
points of a coarse screening grid in μ and in the gain at the smallest data angle.
"""

from __future__ import annotations

import math

import numpy as np

from stzgran.errors import InputError
from stzgran.parameters import STZParameters
from stzgran.model.stz import coulomb_angle
from stzgran.analysis.fitting.lsq import fit_model, projected_scale
from stzgran.analysis.fitting.models import STZ_NAMES, _stz_model
from stzgran.analysis.fitting.result import FitResult

#: Default bounds of the STZ fit: wide (γ and μ over seven and five decades, ℓ from a
#: thousandth to a thousand data units) so that they only stop a fit running off along a
#: degenerate valley, and a fit that ends on one says so (``at_bound``).
STZ_DEFAULT_BOUNDS = {"gamma": (1e-2, 1e5), "mu": (1e-3, 1e2), "ell": (1e-3, 1e3)}

#: Screening grid of the STZ multi-start: μ log-spaced over four decades around the
#: paper's 0.98 (four per decade), and the gain at the smallest data angle, 1 + 10^k
#: for k = −3 … 1 (Φ from just below the smallest angle to far below it).
START_MU_DECADES = (-2.0, 2.0)
START_MU_PER_DECADE = 4
START_GAIN_EXCESS = tuple(10.0 ** k for k in np.arange(-3.0, 1.01, 0.5))
#: Least-squares runs started from the best screened grid points (best per μ first).
#: The cost has separate minima in the two degenerate limits and, for large μ, in
#: between (a table from γ = 2.5, μ = 8, ℓ = 1 has a local minimum at μ ≈ 3.8 that
#: three starts at μ = 0.1, 1, 10 all fell into); screening finds the right basin.
N_STARTS = 5
#: Gain at the smallest data angle given to a start that needs repairing (the --config
#: values, when they put a data angle at or below Φ): 2 puts Φ well below every data
#: angle (q = 1 there, H_stop = πℓ/2 ≈ 1.6 ℓ).
START_GAIN = 2.0


def _check_names(mapping, what):
    unknown = sorted(set(mapping) - set(STZ_NAMES))
    if unknown:
        extra = (" (E0, alpha and eps0 do not enter H_stop)"
                 if set(unknown) & {"E0", "alpha", "eps0"} else "")
        raise InputError(f"{what}: unknown or unfittable parameter {unknown[0]!r}; "
                         f"choose among {', '.join(STZ_NAMES)}{extra}")


def _resolve_bounds(bounds, free):
    resolved = dict(STZ_DEFAULT_BOUNDS)
    for name, (a, b) in (bounds or {}).items():
        a, b = float(a), float(b)
        if not (a >= 0 and b > a) or math.isnan(b):
            raise InputError(f"bounds for {name}: need 0 ≤ lo < hi, got {a:g}:{b:g}")
        resolved[name] = (a, b)
    return {n: resolved[n] for n in free}


def _gain_at(values, zeta_min):
    return values["gamma"] * zeta_min * math.tanh(values["mu"] * zeta_min)


def _make_feasible(values, free, zeta_min):
    """Adjust γ (else μ) so the gain at the smallest angle exceeds 1; None if impossible."""
    v = dict(values)
    if _gain_at(v, zeta_min) > 1.0:
        return v
    if "gamma" in free:
        v["gamma"] = START_GAIN / (zeta_min * math.tanh(v["mu"] * zeta_min))
        return v
    if "mu" in free:
        saturated = v["gamma"] * zeta_min  # the gain as μ → ∞
        if saturated <= 1.0:
            return None
        target = min(START_GAIN, 0.5 * (1.0 + saturated))
        v["mu"] = math.atanh(target / saturated) / zeta_min
        return v
    return None


def _in_bounds(values, bounds):
    return all(bounds[n][0] <= values[n] <= bounds[n][1] for n in bounds)


def _clip(values, bounds):
    v = dict(values)
    for n, (a, b) in bounds.items():
        v[n] = min(max(v[n], a), b)
    return v


def _screened_grid(model, log_data, base, free, bounds, zeta_min):
    """Best points of a coarse (μ, gain) grid, ℓ at its optimum: multi-start candidates.

    Every grid point keeps the gain at the smallest angle above 1 (Φ below every data
    angle). Returns up to :data:`N_STARTS` parameter dicts, best cost first, at most one
    per value of μ so that the starts are spread over the valleys.
    """
    lo, hi = START_MU_DECADES
    mus = (10.0 ** np.linspace(lo, hi, int(round((hi - lo) * START_MU_PER_DECADE)) + 1)
           if "mu" in free else [base["mu"]])
    best_per_mu = []
    for mu in mus:
        row = []
        excesses = START_GAIN_EXCESS if "gamma" in free else [None]
        for excess in excesses:
            v = dict(base, mu=float(mu))
            if excess is not None:
                v["gamma"] = float((1.0 + excess) / (zeta_min * math.tanh(mu * zeta_min)))
            v = _clip(v, bounds)
            if _gain_at(v, zeta_min) <= 1.0:
                continue
            if "ell" in free:
                v = _clip(projected_scale(model, v, "ell", log_data), bounds)
            r = model.log_h(v) - log_data
            row.append((float(r @ r), v))
        if row:
            best_per_mu.append(min(row, key=lambda c: c[0]))
    best_per_mu.sort(key=lambda c: c[0])
    return [v for _, v in best_per_mu[:N_STARTS]]


def _stz_starts(model, theta, hstop, base, fixed, start, bounds):
    free = tuple(n for n in STZ_NAMES if n not in fixed)
    zeta_min = math.tan(math.radians(float(np.min(theta))))
    log_data = np.log(hstop)
    theta_min = float(np.min(theta))
    if start:
        v = {**base, **start, **fixed}
        if not _in_bounds({n: v[n] for n in free}, bounds):
            raise InputError("start values must lie inside the bounds: "
                             + ", ".join(f"{n}={v[n]:g} in [{bounds[n][0]:g}, {bounds[n][1]:g}]"
                                         for n in free))
        if _gain_at(v, zeta_min) <= 1.0:
            phi = coulomb_angle(STZParameters(**v))
            raise InputError(
                f"the start puts the smallest data angle {theta_min:g}° at or below the "
                f"Coulomb angle Φ = {phi:.4g}°, where the model jams at every height; "
                "raise gamma or mu in --start")
        return [v]
    if "gamma" not in free and "mu" not in free and _gain_at({**base, **fixed}, zeta_min) <= 1:
        phi = coulomb_angle(STZParameters(**{**base, **fixed}))
        raise InputError(
            f"with gamma and mu fixed, Φ = {phi:.4g}° ≥ the smallest data angle "
            f"{theta_min:g}°: the model jams at every height there; free gamma or mu, or "
            "drop the rows at or below Φ")
    starts = []
    repaired = _make_feasible({**base, **fixed}, free, zeta_min)
    if repaired is not None:
        repaired = _clip(repaired, bounds)
        if "ell" in free and _gain_at(repaired, zeta_min) > 1.0:
            repaired = _clip(projected_scale(model, repaired, "ell", log_data), bounds)
        if _gain_at(repaired, zeta_min) > 1.0:
            starts.append(repaired)
    for v in _screened_grid(model, log_data, {**base, **fixed}, free, bounds, zeta_min):
        if v not in starts:
            starts.append(v)
    if not starts:
        raise InputError(
            "no start within the bounds keeps every data angle above the Coulomb angle "
            "(the model would jam at every height there); widen --bounds for gamma or mu")
    return starts


def fit_stz(theta_deg, hstop, base: STZParameters | None = None, fixed=None, start=None,
            bounds=None) -> FitResult:
    """Fit (γ, μ, ℓ) of the STZ closed form to an H_stop(θ) table on ln H_stop.

    Parameters
    ----------
    theta_deg, hstop : array_like, shape (n,)
        Angles (degrees) and H_stop (length unit of ℓ), positive.
    base : STZParameters, optional
        Values used as one of the starts and for parameters not given in ``start``
        (default: the paper's).
    fixed : dict, optional
        Parameters held at the given values (names among ``gamma``, ``mu``, ``ell``).
    start : dict, optional
        A single starting point (names among the free ones; the others from ``base``),
        used instead of the built-in multi-start.
    bounds : dict, optional
        name → (lo, hi), 0 ≤ lo < hi ≤ inf; others keep :data:`STZ_DEFAULT_BOUNDS`.

    Returns
    -------
    FitResult
        ``result.ok`` says whether least_squares converged; see its attributes
        for errors, correlations and :class:`Degeneracy`.

    Raises
    ------
    InputError
        Unknown names, bad bounds, nothing to fit, fewer points than free parameters,
        or no start that keeps every data angle in the model's flowing region.
    """
    theta = np.asarray(theta_deg, dtype=float)
    hstop = np.asarray(hstop, dtype=float)
    fixed = {k: float(v) for k, v in (fixed or {}).items()}
    start = {k: float(v) for k, v in (start or {}).items()}
    _check_names(fixed, "--fix")
    _check_names(start, "--start")
    _check_names(bounds or {}, "--bounds")
    for k, v in fixed.items():
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"fixed value {k}={v:g} must be finite and positive")
    both = sorted(set(fixed) & set(start))
    if both:
        raise InputError(f"{both[0]} is both fixed and given a start value; drop one")
    free = tuple(n for n in STZ_NAMES if n not in fixed)
    if not free:
        raise InputError("gamma, mu and ell are all fixed: nothing to fit")
    if theta.size < len(free):
        raise InputError(f"{theta.size} data points for {len(free)} free parameters; "
                         "give more points or fix some parameters with --fix")
    base = base if base is not None else STZParameters()
    base_v = {n: getattr(base, n) for n in STZ_NAMES}
    resolved = _resolve_bounds(bounds, free)
    model = _stz_model(theta)
    starts = _stz_starts(model, theta, hstop, base_v, fixed, start, resolved)
    return fit_model(model, theta, hstop, starts, fixed, resolved)
