"""Initial states of the layer equations: the mean-field flow, the perturbed jammed state,
and the steady state of another layer mapped onto this one.

Each returns the physical fields (Δ, Λ, T) that :meth:`LayerDynamics.initial_state` turns
into a state vector.
"""

from __future__ import annotations

import math

import numpy as np

from stzgran.errors import InputError, SolverError
from stzgran.model.stz import check_angle, hstop_exact, local_profile, shear_stress
from stzgran.solvers.dynamics.system import LayerDynamics
from stzgran.solvers.steady import steady_profile

#: Default relative size of the T perturbation of ``init="jammed"``.
DEFAULT_PERTURBATION = 1e-6


def uniform_initial_state(dyn: LayerDynamics, Lambda0=1.0):
    """Mean-field state: Δ = 1/(γζ), T = σ E0 K/α at every depth (the local profile).

    Raises
    ------
    InputError
        If θ ≤ Φ, where there is no mean-field flowing state.
    """
    prof = local_profile(dyn.theta_deg, dyn.H, dyn.y, dyn.params)
    if not prof.flows:
        raise InputError(
            f"--init uniform needs a mean-field flowing state, which exists only above the "
            f"Coulomb angle; θ = {dyn.theta_deg:g}° is not; use --init jammed")
    return prof.Delta, Lambda0, prof.T


def jammed_initial_state(dyn: LayerDynamics, Lambda0=1.0, perturbation=DEFAULT_PERTURBATION):
    """Jammed state Δ = 0 (isotropic fabric), T = 0, with T perturbed to ε σ E0 s/α.

    Δ = 0 is the jammed state farthest from the yield condition Δ = Λ tanh μζ; any
    positive T makes it shear, so it shows whether a layer started from rest stays
    jammed or builds up a flow. The perturbation is proportional to σ (T = 0 at the
    free surface) with relative size ``perturbation`` of the temperature scale.
    """
    if not (math.isfinite(perturbation) and perturbation > 0):
        raise InputError(f"the T perturbation must be finite and positive, got {perturbation!r}")
    p = dyn.params
    return np.zeros(dyn.n), Lambda0, perturbation * dyn.sigma * p.E0 * dyn.s / p.alpha


def profile_initial_state(dyn: LayerDynamics, source, Lambda0=1.0):
    """The steady state of another layer (height H0, angle θ0) mapped onto this one.

    Fields are taken at the same relative height y/H; T is rescaled by the ratio of basal
    stresses H sin θ / (H0 sin θ0), so that T/σ (the Bagnold ratio) is kept at every y/H.

    Parameters
    ----------
    source : object
        With attributes ``y``, ``Delta``, ``T`` (arrays over [0, H0]), ``H`` and
        ``theta_deg`` (e.g. a steady profile).
    """
    y0 = np.asarray(source.y, float)
    H0 = float(source.H)
    delta0 = np.asarray(source.Delta, float)
    T0 = np.asarray(source.T, float)
    if not np.all(np.isfinite(delta0)):
        raise InputError("the source profile has no Δ (it is jammed); choose a flowing one")
    x = dyn.y / dyn.H
    # The ratio of basal stresses σ(0) = H sin θ of the two layers.
    scale = float(shear_stress(0.0, dyn.H, dyn.theta_deg)
                  / shear_stress(0.0, H0, float(source.theta_deg)))
    Delta = np.interp(x, y0 / H0, delta0)
    T = np.maximum(np.interp(x, y0 / H0, T0), 0.0) * scale
    return Delta, Lambda0, T


#: Default source height of ``init="steady"``, in units of max(H, H_stop(θ0)).
STEADY_SOURCE_FACTOR = 2.0


def steady_initial_state(dyn: LayerDynamics, H0=None, theta0_deg=None, Lambda0=1.0):
    """The flowing steady state of a thicker (or steeper) layer, mapped onto this one.

    As when a flowing layer is thinned, or the slope lowered: the steady nonlocal
    profile of a layer of height H0 at angle θ0 (:func:`stzgran.solvers.steady.
    steady_profile`, on its default converged mesh) is carried over by
    :func:`profile_initial_state`.

    Parameters
    ----------
    H0 : float, optional
        Source height (default 2 max(H, H_stop(θ0))).
    theta0_deg : float, optional
        Source angle (default: this layer's θ).

    Returns
    -------
    (Delta, Lambda, T, source)
        The fields and the source :class:`SteadyProfile`.

    Raises
    ------
    InputError
        If the source layer does not flow (θ0 ≤ Φ, or H0 ≤ H_stop(θ0)).
    SolverError
        If the steady solver does not converge.
    """
    theta0 = dyn.theta_deg if theta0_deg is None else float(check_angle(theta0_deg))
    hstop0 = float(hstop_exact(theta0, dyn.params))
    if not math.isfinite(hstop0):
        raise InputError(
            f"--init steady: no layer flows at θ0 = {theta0:g}° (at or below the Coulomb "
            "angle); give --theta-init above it, or use --init jammed")
    if H0 is None:
        H0 = STEADY_SOURCE_FACTOR * max(dyn.H, hstop0)
    H0 = float(H0)
    if not (math.isfinite(H0) and H0 > 0):
        raise InputError(f"--H-init must be finite and positive, got {H0!r}")
    if H0 <= hstop0:
        raise InputError(
            f"--init steady: the source layer H0 = {H0:g} at θ0 = {theta0:g}° is below "
            f"H_stop = {hstop0:.6g} and has no flowing steady state; give --H-init above it")
    source = steady_profile(theta0, H0, dyn.params)
    if not source.flows:
        raise SolverError(f"steady solver for the initial state: {source.message}",
                          status=source.status, iterations=source.iterations,
                          residual=source.residual)
    Delta, Lambda, T = profile_initial_state(dyn, source, Lambda0)
    return Delta, Lambda, T, source


#: The initial states :func:`initial_fields` builds.
INITIAL_STATES = ("steady", "uniform", "jammed")


def initial_fields(dyn: LayerDynamics, init: str, *, Lambda0=1.0, H0=None, theta0_deg=None,
                   perturbation=DEFAULT_PERTURBATION, source=None):
    """Δ, Λ, T of the initial state ``init`` on the mesh of ``dyn``, and its steady source.

    Parameters
    ----------
    dyn : LayerDynamics
    init : {"steady", "uniform", "jammed"}
        The steady flow of a thicker (or steeper) layer (``H0``, ``theta0_deg``; see
        :func:`steady_initial_state`), the mean-field flow, or rest with a small
        temperature (``perturbation``).
    Lambda0 : float
        Initial STZ density at every depth.
    source : SteadyProfile, optional
        ``init="steady"``: a source profile solved already (a coarser re-run reuses it
        instead of solving it again).

    Returns
    -------
    Delta, Lambda, T : ndarray, shape (N + 1,)
    source : SteadyProfile or None
        The steady source layer (None unless ``init="steady"``).
    """
    if init == "steady":
        if source is None:
            return steady_initial_state(dyn, H0, theta0_deg, Lambda0)
        return (*profile_initial_state(dyn, source, Lambda0), source)
    if init == "uniform":
        return (*uniform_initial_state(dyn, Lambda0), None)
    if init == "jammed":
        return (*jammed_initial_state(dyn, Lambda0, perturbation), None)
    raise InputError(f"init {init!r}: use one of {', '.join(INITIAL_STATES)}")
