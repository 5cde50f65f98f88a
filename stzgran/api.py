"""The Python API of stzgran: ``Parameters``, ``coulomb_angle``, ``hstop``, ``profile``,
``evolve`` and ``fit``, over the solvers the commands call (so the numbers are the
commands' numbers).

Each function fills in the paper's parameters when none are given and checks its input
as the command line does (:class:`stzgran.status.InputError`). Units: ρg = 1, angles in
degrees, lengths in the unit of ℓ (bead diameters by default), model time units for t.
Loaded on first use of one of its names (``stzgran.__getattr__``), so ``import stzgran``
alone stays free of the numpy stack.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from stzgran.status import InputError
from stzgran import model
from stzgran.parameters import STZParameters
from stzgran.studies.evolve import Evolution
from stzgran.studies.profile import Profile
from stzgran.solvers import threshold_methods, thresholds

__all__ = ["Parameters", "coulomb_angle", "hstop", "profile", "evolve", "fit",
           "Profile", "Evolution"]

#: The model's parameter set (γ, μ, ℓ, E0, α, ε0), the paper's fit by default.
Parameters = STZParameters


def _params(params) -> STZParameters:
    """The paper's parameters for ``None``, a mapping's values over them, or ``params``."""
    if params is None:
        return STZParameters()
    if isinstance(params, STZParameters):
        return params
    if isinstance(params, Mapping):
        return STZParameters.from_mapping(params)
    raise InputError(f"params must be a Parameters, a mapping or None, got {params!r}")


def coulomb_angle(params=None) -> float:
    """Coulomb yield angle Φ of the shear cell, in degrees: the root of
    tanh(μ tan Φ) = 1/(γ tan Φ). A layer of any height jams at θ ≤ Φ (H_stop = ∞).

    Parameters
    ----------
    params : Parameters or mapping, optional
        Default: the paper's (γ = 10.23, μ = 0.98).

    Examples
    --------
    >>> from stzgran import coulomb_angle
    >>> round(coulomb_angle(), 4)
    17.7945
    >>> round(coulomb_angle({"gamma": 5.0}), 3)
    25.035
    """
    return float(model.coulomb_angle(_params(params)))


def hstop(theta_deg, params=None, method: str = threshold_methods.DEFAULT_METHOD, **options):
    """The jamming height H_stop(θ): the thinnest layer that flows at inclination θ.

    Parameters
    ----------
    theta_deg : float or array_like, shape (n,)
        Inclination(s) in degrees, strictly between 0° and 90°.
    params : Parameters or mapping, optional
        Default: the paper's.
    method : str
        One of :data:`stzgran.solvers.threshold_methods.CLI_METHOD_NAMES` (or
        ``"exact-bisection"``). ``"exact"`` (default) is the closed form
        H_stop = (2ℓ/q) arctan(1/q), q = √(γ tan θ tanh(μ tan θ) − 1).
    **options
        For the numerical methods, the keywords of :func:`stzgran.solvers.thresholds.hstop_at`:
        ``rtol`` (default 1e-8), ``N``, ``t_end``, ``root_method``. ``"exact"`` takes none.

    Returns
    -------
    float or ndarray or HstopResult or list of HstopResult
        ``"exact"``: H_stop (unit of ℓ; ``inf`` at θ ≤ Φ), a float or an array of shape
        (n,). The other methods: one :class:`~stzgran.solvers.thresholds.HstopResult` per
        angle (``.hstop``, ``.status``, ``.ok``, ``.rel_error_estimate``, the bracket).

    Examples
    --------
    >>> from stzgran import hstop
    >>> round(hstop(24.0), 4)
    1.7409
    >>> [round(float(h), 3) for h in hstop([21.0, 30.0])]
    [3.089, 0.852]
    >>> hstop(15.0)
    inf
    >>> r = hstop(24.0, method="linear", rtol=1e-6)
    >>> r.ok, round(r.hstop, 4)
    (True, 1.7409)
    """
    p = _params(params)
    if method == "exact":
        if options:
            raise InputError(f"the exact method takes no options, got {sorted(options)}")
        value = model.hstop_exact(model.check_angle(theta_deg), p)
        return float(value) if np.ndim(theta_deg) == 0 else np.asarray(value, dtype=float)
    if np.ndim(theta_deg) == 0:
        return thresholds.hstop_at(float(theta_deg), p, method, **options)
    return thresholds.hstop_sweep(theta_deg, p, method, **options)


def profile(theta_deg: float, H: float, params=None, rtol: float | None = None, *,
            N_start: int | None = None, max_N: int | None = None,
            max_iter: int | None = None, method: str = "auto"):
    """Steady nonlocal profile Δ, T, u of a layer, with relative error ≤ rtol.

    The error-controlled solver of ``stzgran profile``: spectral collocation with the
    degree raised until the estimate meets rtol, and where it misses, nested meshes
    N_start, 2 N_start, … up to ``max_N`` with Richardson extrapolation; either way an
    a-posteriori estimate of u(H), T(0), Δ(0) and the profiles (max-norm). A layer with
    H ≤ H_stop(θ) is ``jammed``.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees), in (0°, 90°).
    H : float
        Layer height (unit of ℓ), positive.
    params : Parameters or mapping, optional
        Default: the paper's.
    rtol : float, optional
        Relative tolerance, default 1e-6, at least 1e-12.
    N_start, max_N : int, optional
        Coarsest finite-difference level and cost cap (default 64 and 16384).
    max_iter : int, optional
        Newton iteration cap per level.
    method : {"auto", "spectral", "differences"}
        The discretisation (``auto``: spectral, then finite differences if it misses).

    Returns
    -------
    stzgran.studies.profile.Profile
        ``status``, ``ok``, ``message``, the fields (``y``, ``Delta``, ``T``, ``u``, …),
        ``rel_error_estimate``, ``scheme`` and the levels used (``degrees`` or
        ``intervals``). A missed tolerance is returned (``ok`` false), not raised.

    Examples
    --------
    >>> from stzgran import profile
    >>> p = profile(24.0, 5.0)
    >>> print(p.status, p.ok, p.scheme)
    converged True spectral
    >>> round(float(p.u[-1]), 5), round(float(p.T[0]), 5)
    (0.56789, 0.19805)
    >>> print(profile(24.0, 1.5).status)
    jammed
    """
    from stzgran.studies.profile import check_settings, solve_height

    p, theta = _params(params), float(theta_deg)
    rtol, N, max_N, max_iter = check_settings(theta, p, rtol, N_start, max_N, max_iter)
    return solve_height(theta, float(H), p, rtol, N, max_N, "nonlocal", max_iter, method)


def evolve(theta_deg: float, H: float, t_end: float, params=None, *, init: str = "steady",
           N: int | None = None, mesh: str = "graded", n_out: int = 25,
           method: str = "BDF", rtol: float | None = None, lambda_init: float = 1.0,
           H_init: float | None = None, theta_init: float | None = None,
           perturbation: float | None = None):
    """Integrate Δ, Λ, T in time at every depth and say whether the layer flows or jams.

    The method of lines of ``stzgran evolve`` (scipy BDF with the exact block-tridiagonal
    Jacobian) and its verdict; the command's spatial error estimate (two coarse re-runs)
    is not made here.

    Parameters
    ----------
    theta_deg, H, t_end : float
        Inclination (degrees), layer height (unit of ℓ), horizon (model time units).
    params : Parameters or mapping, optional
        Default: the paper's.
    init : {"steady", "uniform", "jammed"}
        Initial state: the steady flow of a thicker (or steeper) layer mapped onto this
        one (``H_init``, ``theta_init``; default 2 max(H, H_stop)), the mean-field flow,
        or rest with a small temperature (``perturbation``).
    N : int, optional
        Mesh intervals (default 256); ``mesh`` its kind, graded, composite or uniform.
    n_out : int
        Snapshots, t = 0 and log-spaced to ``t_end``.
    method : {"BDF", "Radau"}
    rtol : float, optional
        Integrator tolerance, default 1e-7.
    lambda_init : float
        Initial STZ density Λ.

    Returns
    -------
    stzgran.studies.evolve.Evolution
        ``verdict``, ``reason``, ``status``, ``ok``, ``message``, ``t`` and ``states``
        (the fields at each snapshot), ``surface_velocity`` (u(H) at ``t_end``) and
        ``result`` (everything the integrator returned).

    Raises
    ------
    InputError
        Input the command would refuse (e.g. ``init="uniform"`` at θ ≤ Φ).
    SolverError
        If the integrator stops before ``t_end``.

    Examples
    --------
    >>> from stzgran import evolve
    >>> run = evolve(24.0, 3.0, 1e3, N=64)
    >>> run.verdict, run.ok
    ('flowing', True)
    >>> round(run.surface_velocity, 4)
    0.1406
    """
    from stzgran.solvers import dynamics as dy
    from stzgran.studies.evolve import run_evolve

    if perturbation is None:
        perturbation = dy.DEFAULT_PERTURBATION
    return run_evolve(theta_deg, H, _params(params), t_end=t_end, init=init, H_init=H_init,
                      theta_init=theta_init, perturbation=perturbation,
                      lambda_init=lambda_init, n_out=n_out,
                      N=dy.DEFAULT_N if N is None else N, mesh=mesh, method=method,
                      rtol=dy.DEFAULT_RTOL if rtol is None else rtol, space_rtol=None)


def fit(table=None, params=None, *, theta_col: str | None = None,
        hstop_col: str | None = None, sigma=None, fixed: dict | None = None,
        start: dict | None = None, bounds: dict | None = None, d: float | None = None):
    """Fit the STZ threshold H_stop(θ) to a table, in the parameters it determines.

    The study of ``stzgran fit``: least squares on ln H_stop through the closed form,
    Φ and ℓ with standard errors, μ with its 95 % profile-likelihood interval over
    [0, ∞], and the model comparison.

    Parameters
    ----------
    table : DataFrame or str or path, optional
        A pandas DataFrame, a CSV file, or a bundled table's name
        (``"forterre-pouliquen-2003"``, the default, ``"pouliquen-forterre-2002"``,
        ``"pouliquen-1999-exponential"``).
    params : Parameters or mapping, optional
        The rest of the parameter set (E0, α, ε0 do not enter H_stop).
    theta_col, hstop_col : str, optional
        Columns of θ (degrees) and H_stop; default ``theta_deg`` and ``hstop_d``.
    sigma : array_like, shape (n,), optional
        Absolute uncertainties of H_stop: a weighted fit with χ².
    fixed, start, bounds : dict, optional
        In the fit's coordinates ``phi`` (degrees), ``ell`` and ``mu`` (0 and ``inf`` are
        the limits), e.g. ``fixed={"mu": 0.0}``; bounds as (lo, hi) pairs.
    d : float, optional
        Bead diameter in the table's length unit.

    Returns
    -------
    FitStudy
        ``.stz.report`` holds Φ (``coulomb_angle_deg``, ``coulomb_angle_stderr_deg``),
        ℓ (``ell``, ``ell_stderr``), γ, μ and the limit the data prefer; ``.stz.rms`` the
        RMS of ln(H_model/H_data); ``.results`` everything ``fit.json`` records.

    Examples
    --------
    >>> from stzgran import fit
    >>> study = fit()
    >>> rep = study.stz.report
    >>> round(rep.coulomb_angle_deg, 2), round(rep.ell, 2), round(study.stz.rms, 3)
    (21.41, 1.18, 0.22)
    """
    from stzgran.io import tables
    from stzgran.studies.fit import run_fit_study

    hstop_table = tables.as_hstop_table(table, theta_col, hstop_col)
    if sigma is not None:
        sigma = np.asarray(sigma, dtype=float)
        if sigma.shape != hstop_table.hstop.shape or not np.all(np.isfinite(sigma) & (sigma > 0)):
            raise InputError(f"sigma needs {hstop_table.hstop.size} finite positive values")
    return run_fit_study(hstop_table, _params(params), fixed=fixed, start=start,
                         bounds=bounds, sigma=sigma, d=d)
