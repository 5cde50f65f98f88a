"""The Python API over the commands' solvers and checks (docs/api.md: examples, run as tests):
the paper's parameters by default, ρg = 1, angles in degrees, lengths in ℓ's unit."""

from typing import Mapping

import numpy as np

from stzgran import model
from stzgran.parameters import STZParameters, check_number
from stzgran.solvers import dynamics, threshold_methods, thresholds
from stzgran.status import InputError
from stzgran.studies.evolve import Evolution, run_evolve
from stzgran.studies.profile import Profile, check_settings, solve_height

__all__ = ["Parameters", "coulomb_angle", "hstop", "profile", "evolve", "fit",
           "Profile", "Evolution"]

#: The model's parameter set (γ, μ, ℓ, E0, α, ε0), the paper's fit by default.
Parameters = STZParameters


def _params(params) -> STZParameters:  # None, a mapping over the paper's, or a fit result's
    if isinstance(params, STZParameters):
        return params
    if callable(getattr(params, "stz_parameters", None)):
        return params.stz_parameters()
    if params is None or isinstance(params, Mapping):
        return STZParameters().with_(**(params or {}))
    raise InputError(f"params must be a Parameters, a mapping, a fit result or None, got "
                     f"{type(params).__name__}")


def coulomb_angle(params=None) -> float:
    """Coulomb yield angle Φ (degrees), the root of tanh(μ tan Φ) = 1/(γ tan Φ)."""
    return float(model.coulomb_angle(_params(params)))


def hstop(theta_deg, params=None, method: str = threshold_methods.DEFAULT_METHOD, **options):
    """The jamming height H_stop(θ) at ``theta_deg`` (degrees, float or array) by ``method``.

    ``method``: a ``stzgran hstop --method`` or ``"exact-bisection"``; ``options``: keywords of
    :func:`stzgran.solvers.thresholds.hstop_at`. Returns the closed form's float or array (inf
    at θ ≤ Φ), else an HstopResult per angle.
    """
    p = _params(params)
    if method == "exact":
        if options:
            raise InputError(f"the exact method takes no options, got {sorted(options)}")
        return model.hstop_exact(theta_deg, p)
    if np.ndim(theta_deg) == 0:
        return thresholds.hstop_at(float(model.check_angle(theta_deg)), p, method, **options)
    return thresholds.hstop_sweep(theta_deg, p, method, **options)


def profile(theta_deg: float, H: float, params=None, rtol: float | None = None, *,
            N_start: int | None = None, max_N: int | None = None,
            max_iter: int | None = None, method: str = "auto"):
    """Steady nonlocal profile Δ, T, u of a layer as ``stzgran profile`` (``N_start``: ``--N``).

    Returns a :class:`stzgran.studies.profile.Profile`, ``ok`` false if it missed ``rtol``.
    """
    p, theta = _params(params), float(model.check_angle(theta_deg))
    rtol, N, max_N, max_iter = check_settings(theta, p, rtol, N_start, max_N, max_iter)
    return solve_height(theta, H, p, rtol, N, max_N, "nonlocal", max_iter, method)


def evolve(theta_deg: float, H: float, t_end: float, params=None, *, init: str = "steady",
           N: int = dynamics.DEFAULT_N, mesh: str = "graded", n_out: int = 25,
           method: str = "BDF", rtol: float = dynamics.DEFAULT_RTOL, lambda_init: float = 1.0,
           H_init: float | None = None, theta_init: float | None = None,
           perturbation: float = dynamics.DEFAULT_PERTURBATION):
    """Integrate Δ, Λ, T in time as ``stzgran evolve`` (no spatial estimate): an Evolution."""
    theta_deg, H, t_end = (check_number(name, value) for name, value in
                           (("theta_deg", theta_deg), ("H", H), ("t_end", t_end)))
    return run_evolve(theta_deg, H, _params(params), t_end=t_end, init=init, H_init=H_init,
                      theta_init=theta_init, lambda_init=lambda_init, n_out=n_out, mesh=mesh,
                      method=method, space_rtol=None, N=N, rtol=rtol, perturbation=perturbation)


#: CLI flags in the fit's messages → the API's argument names (:func:`_python_words`).
_ARGUMENTS = {"--fix": "fixed", "--start": "start", "--bounds": "bounds", "--d": "d",
              "--theta-col": "theta_col", "--hstop-col": "hstop_col", "--sigma-col": "sigma",
              "--posterior": "posterior", "--config": "params", "--outcomes": "outcomes"}


def _python_words(exc: InputError) -> InputError:
    text = str(exc)
    for flag, name in sorted(_ARGUMENTS.items(), key=lambda kv: -len(kv[0])):
        text = text.replace(flag, name)
    return InputError(" ".join(text.split()))


def fit(table=None, hstop=None, sigma=None, *, params=None, theta_col: str | None = None,
        hstop_col: str | None = None, fixed: dict | None = None, start: dict | None = None,
        bounds: dict | None = None, d: float | None = None, posterior: bool = False,
        seed: int = 1):
    """Fit the STZ threshold H_stop(θ) in (Φ, ℓ, μ) as ``stzgran fit``: a FitStudy.

    ``fit(theta_deg, hstop, sigma=None)`` with arrays (degrees; H_stop in the unit of ℓ), or
    ``fit(table)`` with a DataFrame, a CSV path or a bundled name (default
    ``"forterre-pouliquen-2003"``); ``sigma``: absolute uncertainties of H_stop, shape (n,);
    ``fixed``, ``start``, ``bounds``: keyed by ``phi`` (degrees), ``ell``, ``mu``; ``d``: the
    bead diameter in the table's length unit; ``posterior``: also sample the posterior by
    MCMC (needs emcee), seeded by ``seed``. The result serves as ``params`` (docs/api.md).
    """
    from stzgran.io import tables
    from stzgran.studies.fit import run_fit_study

    try:
        if hstop is not None:
            theta, h = (np.ravel(np.asarray(a, dtype=object)).tolist() for a in (table, hstop))
            hstop_table = tables.columns_table(theta, h, "fit(theta_deg, hstop)", "arrays",
                                               "theta_deg", "hstop")
        elif isinstance(table, (np.ndarray, list, tuple)):
            raise InputError("fit(theta_deg, hstop): angles were given without hstop; pass "
                             "both arrays, or a DataFrame, a CSV path or a bundled name")
        else:
            hstop_table = tables.as_hstop_table(table, theta_col, hstop_col)
        if sigma is not None:
            sigma = tables.numeric_column(np.ravel(sigma).tolist(), "sigma", "fit(sigma)",
                                          positive="σ")
            if sigma.shape != hstop_table.hstop.shape:
                raise InputError(f"sigma needs {hstop_table.hstop.size} values, one per H_stop")
        return run_fit_study(hstop_table, _params(params), fixed=fixed, start=start,
                             bounds=bounds, sigma=sigma, d=d, posterior=posterior, seed=seed)
    except InputError as exc:
        raise _python_words(exc) from None
