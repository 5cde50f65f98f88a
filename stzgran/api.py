"""The Python API of stzgran: ``Parameters``, ``coulomb_angle``, ``hstop``, ``profile``,
``evolve`` and ``fit``, thin wrappers over the machinery the commands use.

Each function fills in the paper's parameters when none are given, checks its input as
the command line does (an :class:`stzgran.errors.InputError` for input that cannot be
used) and calls the same solver the command calls, so the numbers are the commands'
numbers. Units: ρg = 1, angles in degrees, lengths in the unit of ℓ (bead diameters d by
default), model time units for t. Loaded on first use of one of its names
(``stzgran.__getattr__``), so ``import stzgran`` alone stays free of the numpy stack.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from stzgran.errors import InputError
from stzgran.thresholds import registry, sweep
from stzgran.model import stz
from stzgran.model.stz import DepthProfile
from stzgran.parameters import STZParameters
from stzgran.status import Status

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
    """Coulomb yield angle Φ of the shear cell, in degrees.

    The root of tanh(μ tan Φ) = 1/(γ tan Φ): a uniform cell flows iff tan θ > tan Φ, and
    a layer of any height jams at θ ≤ Φ (H_stop = ∞).

    Parameters
    ----------
    params : Parameters or mapping, optional
        Default: the paper's (γ = 10.23, μ = 0.98).

    Returns
    -------
    float
        Φ in degrees.

    Examples
    --------
    >>> from stzgran import coulomb_angle
    >>> round(coulomb_angle(), 4)
    17.7945
    >>> round(coulomb_angle({"gamma": 5.0}), 3)
    25.035
    """
    return float(stz.coulomb_angle(_params(params)))


def hstop(theta_deg, params=None, method: str = registry.DEFAULT_METHOD, **options):
    """The jamming height H_stop(θ): the thinnest layer that flows at inclination θ.

    Parameters
    ----------
    theta_deg : float or array_like, shape (n,)
        Inclination(s) in degrees, strictly between 0° and 90°.
    params : Parameters or mapping, optional
        Default: the paper's.
    method : str
        One of :data:`stzgran.thresholds.registry.CLI_METHOD_NAMES` (or ``"exact-bisection"``,
        the closed form's predicate under the root finder). ``"exact"`` (default) is the
        closed form H_stop = (2ℓ/q) arctan(1/q), q = √(γ tan θ tanh(μ tan θ) − 1).
    **options
        For the numerical methods, the keywords of :func:`stzgran.thresholds.sweep.hstop_at`:
        ``rtol`` (tolerance on the estimated relative error, default 1e-8; a result that
        misses it has status ``tolerance-not-met``), ``N`` (mesh intervals),
        ``t_end`` (horizon of the dynamic method, model time units), ``root_method``.
        The exact method takes none.

    Returns
    -------
    float or ndarray or HstopResult or list of HstopResult
        For ``"exact"``: H_stop (length unit of ℓ), a float for a scalar angle or an
        array of shape (n,); ``inf`` at θ ≤ Φ. For the other methods: the sweep's result,
        one :class:`stzgran.thresholds.sweep.HstopResult` for a scalar angle (``.hstop``,
        ``.status``, ``.rel_error_estimate``, ``.bracket_lo``/``.bracket_hi``, ``.ok``)
        or a list of them, one per angle.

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
        theta = stz.check_angle(theta_deg)
        value = stz.hstop_exact(theta, p)
        return float(value) if np.ndim(theta_deg) == 0 else np.asarray(value, dtype=float)
    if np.ndim(theta_deg) == 0:
        return sweep.hstop_at(float(theta_deg), p, method, **options)
    return sweep.hstop_sweep(theta_deg, p, method, **options)


@dataclass(frozen=True)
class Profile(DepthProfile):
    """A steady profile of a layer of height H at inclination θ.

    Arrays have shape (n,), on the nodes ``y`` (0 at the rough base, H at the surface).

    Attributes
    ----------
    theta_deg, H, y, Delta, T, strain_rate, omega, u
        The depth fields (:class:`~stzgran.model.stz.DepthProfile`: angle in degrees,
        heights in the unit of ℓ; Δ is NaN where the layer is jammed).
    status : str
        ``"converged"`` (every estimate ≤ rtol), ``"jammed"`` (H ≤ H_stop: no flowing
        steady state, zero rate and temperature), ``"tolerance-not-met"`` (the mesh cap
        was reached first; the values are the best found) or a solver failure.
    rtol : float
        The tolerance asked for.
    rel_error_estimate : dict
        Estimated relative errors of ``u_surface``, ``T_base``, ``Delta_base`` and
        ``profiles`` (empty for a jammed layer).
    levels : tuple of int
        Intervals of the nested meshes the extrapolation used.
    hstop : float
        The exact H_stop(θ) the jammed decision used.
    message : str
        One line on what happened.
    """

    status: str
    rtol: float
    rel_error_estimate: dict
    levels: tuple
    hstop: float
    message: str

    @property
    def ok(self) -> bool:
        """The profile can be used as it stands: converged within rtol, or jammed."""
        return self.status in (Status.CONVERGED, Status.JAMMED)


def profile(theta_deg: float, H: float, params=None, rtol: float | None = None, *,
            N_start: int | None = None, max_N: int | None = None,
            max_iter: int | None = None, method: str = "auto") -> Profile:
    """Steady nonlocal profile Δ, T, u of a layer, with relative error ≤ rtol.

    The error-controlled solver of ``stzgran profile`` (:func:`stzgran.solvers.steady.
    adaptive.controlled_profile`): spectral collocation with the degree raised until the
    estimate meets rtol, and where it misses, nested meshes N_start, 2 N_start, … up to
    ``max_N`` with Richardson-type extrapolation; either way an a-posteriori estimate of
    u(H), T(0), Δ(0) and the profiles (max-norm). A layer with H ≤ H_stop(θ) is reported
    ``jammed``.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees), in (0°, 90°).
    H : float
        Layer height (length unit of ℓ), positive.
    params : Parameters or mapping, optional
        Default: the paper's.
    rtol : float, optional
        Relative tolerance, default 1e-6 (:data:`stzgran.solvers.steady.adaptive.
        DEFAULT_RTOL`), at least 1e-12.
    N_start, max_N : int, optional
        Coarsest level and cost cap (intervals of the finest level; default 64 and 16384).
    max_iter : int, optional
        Newton iteration cap per level.
    method : {"auto", "spectral", "differences"}
        The discretisation (``auto``: spectral, then finite differences if it misses).

    Returns
    -------
    Profile
        Check ``.ok`` (or ``.status``); the solver does not raise on a missed tolerance.

    Examples
    --------
    >>> from stzgran import profile
    >>> p = profile(24.0, 5.0)
    >>> p.status, p.ok
    ('converged', True)
    >>> round(float(p.u[-1]), 5), round(float(p.T[0]), 5)
    (0.56789, 0.19805)
    >>> profile(24.0, 1.5).status
    'jammed'
    """
    from stzgran.solvers.steady import MAX_NEWTON_ITER, adaptive

    p = _params(params)
    theta = float(stz.check_angle(theta_deg))
    stz.check_rates(theta, p)
    rtol = adaptive.check_rtol(adaptive.DEFAULT_RTOL if rtol is None else rtol)
    max_N = adaptive.check_max_n(adaptive.DEFAULT_MAX_N if max_N is None else max_N)
    ctl = adaptive.controlled_profile(
        theta, float(H), p, rtol, max_N=max_N,
        N_start=adaptive.N0 if N_start is None else N_start,
        max_iter=MAX_NEWTON_ITER if max_iter is None else max_iter, method=method)
    prof = ctl.profile
    return Profile(prof.theta_deg, prof.H, prof.y, prof.Delta, prof.T, prof.strain_rate,
                   prof.omega, prof.u, str(prof.status), rtol, dict(ctl.estimate),
                   tuple(ctl.levels), float(prof.hstop), prof.message)


@dataclass(frozen=True)
class Evolution:
    """A time integration of a layer and its verdict.

    Attributes
    ----------
    theta_deg, H, t_end : float
        Inclination (degrees), layer height (length unit of ℓ), horizon (model time).
    verdict : str
        ``"flowing"``, ``"jammed"`` or ``"undecided"`` (the horizon is too short to tell).
    reason : str
        One sentence: which criterion decided.
    t : ndarray, shape (k,)
        Snapshot times, 0 first, then log-spaced to ``t_end``.
    states : list of LayerState
        The fields (``y``, ``Delta``, ``Lambda``, ``T``, ``strain_rate``, ``u``,
        ``omega``, arrays of shape (N + 1,)) at each snapshot.
    surface_velocity : float
        u(H) at ``t_end``.
    status : str
        The integrator's status (a failed integration raises
        :class:`stzgran.errors.SolverError` instead of returning).
    result : EvolveResult
        Everything the integrator returned (:class:`stzgran.solvers.dynamics.
        EvolveResult`), evidence and solver statistics included.
    """

    theta_deg: float
    H: float
    t_end: float
    verdict: str
    reason: str
    t: np.ndarray
    states: list
    surface_velocity: float
    status: str
    result: Any


def evolve(theta_deg: float, H: float, t_end: float, params=None, *, init: str = "steady",
           N: int | None = None, mesh: str = "graded", n_out: int = 25,
           method: str = "BDF", rtol: float | None = None, lambda_init: float = 1.0,
           H_init: float | None = None, theta_init: float | None = None,
           perturbation: float | None = None) -> Evolution:
    """Integrate Δ, Λ, T in time at every depth and say whether the layer flows or jams.

    The method of lines of ``stzgran evolve`` (:func:`stzgran.solvers.dynamics.evolve`,
    BDF with the exact block-tridiagonal Jacobian) and its verdict
    (:func:`stzgran.solvers.dynamics.classify_arrest`); the spatial error estimate of the
    command (two coarse re-runs) is not made here.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees).
    H : float
        Layer height (length unit of ℓ).
    t_end : float
        Horizon (model time units), positive.
    params : Parameters or mapping, optional
        Default: the paper's.
    init : {"steady", "uniform", "jammed"}
        Initial state: the steady flow of a thicker (or steeper) layer mapped onto this
        one (``H_init``, ``theta_init``; default 2 max(H, H_stop)), the mean-field flow,
        or rest with a small temperature (``perturbation``).
    N : int, optional
        Mesh intervals, default :data:`stzgran.solvers.dynamics.DEFAULT_N`.
    mesh : {"graded", "composite", "uniform"}
    n_out : int
        Snapshots, t = 0 and log-spaced to ``t_end``.
    method : {"BDF", "Radau"}
    rtol : float, optional
        Integrator tolerance, default :data:`stzgran.solvers.dynamics.DEFAULT_RTOL`.
    lambda_init : float
        Initial STZ density Λ.

    Returns
    -------
    Evolution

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
    >>> run.verdict
    'flowing'
    >>> round(run.surface_velocity, 4)
    0.1406
    """
    from stzgran.solvers import dynamics as dy

    p = _params(params)
    dyn = dy.LayerDynamics(theta_deg, H, p, N=dy.DEFAULT_N if N is None else N, mesh=mesh)
    if init != "steady" and (H_init is not None or theta_init is not None):
        raise InputError("H_init and theta_init only apply to init='steady'")
    extra = {} if perturbation is None else {"perturbation": perturbation}
    Delta, Lambda, T, _ = dy.initial_fields(dyn, init, Lambda0=lambda_init, H0=H_init,
                                            theta0_deg=theta_init, **extra)
    result = dy.evolve(dyn, dyn.initial_state(Delta, Lambda, T), t_end, n_out=n_out,
                       method=method, rtol=dy.DEFAULT_RTOL if rtol is None else rtol)
    verdict = dy.classify_arrest(result)
    final = result.states[-1]
    return Evolution(dyn.theta_deg, float(H), float(t_end), str(verdict.verdict),
                     verdict.reason, result.t, result.states,
                     float(final.surface_velocity), str(result.status), result)


def fit(table=None, params=None, *, theta_col: str | None = None,
        hstop_col: str | None = None, sigma=None, fixed: dict | None = None,
        start: dict | None = None, bounds: dict | None = None, d: float | None = None):
    """Fit the STZ threshold H_stop(θ) to a table, in the parameters it determines.

    The study of ``stzgran fit`` (:func:`stzgran.studies.fit.run_fit_study`): least
    squares on ln H_stop through the closed form, Φ and ℓ with standard errors, μ with
    its 95 % profile-likelihood interval over [0, ∞], and the model comparison.

    Parameters
    ----------
    table : DataFrame or str or path, optional
        A pandas DataFrame, a CSV file, or a bundled table's name
        (``"forterre-pouliquen-2003"``, the default, ``"pouliquen-forterre-2002"``,
        ``"pouliquen-1999-exponential"``).
    params : Parameters or mapping, optional
        The rest of the parameter set (E0, α, ε0 do not enter H_stop).
    theta_col, hstop_col : str, optional
        Columns of θ (degrees) and H_stop; default ``theta_deg`` and ``hstop_d`` (bead
        diameters).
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
        RMS of ln(H_model/H_data); ``.frame`` the per-point table; ``.comparison`` the
        other models; ``.results`` everything ``fit.json`` records.

    Examples
    --------
    >>> from stzgran import fit
    >>> study = fit()
    >>> rep = study.stz.report
    >>> round(rep.coulomb_angle_deg, 2), round(rep.ell, 2), round(study.stz.rms, 3)
    (21.41, 1.18, 0.22)
    """
    from stzgran.io import data
    from stzgran.studies.fit import run_fit_study

    hstop_table = data.as_hstop_table(table, theta_col, hstop_col)
    if sigma is not None:
        sigma = np.asarray(sigma, dtype=float)
        if sigma.shape != hstop_table.hstop.shape or not np.all(np.isfinite(sigma) & (sigma > 0)):
            raise InputError(f"sigma needs {hstop_table.hstop.size} finite positive values")
    return run_fit_study(hstop_table, _params(params), fixed=fixed, start=start,
                         bounds=bounds, sigma=sigma, d=d)
