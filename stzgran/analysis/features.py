"""Profile features: what a computed steady profile or a set of steady flows shows.

Each function reads nodal arrays (or a set of flows) and returns numbers; none solves
anything. :func:`find_bump`, :func:`base_rise` and :func:`top_exponent` describe the
disorder profile Δ(y) of a layer (Lemaître 2002, Fig. 1(a)); :func:`depth_averaged_velocity`
reduces a velocity profile to ū; :func:`flow_rule_fit` fits Pouliquen's flow rule
ū/√(gH) = β H/H_stop(θ) to a set of steady flows.

Units: ρg = 1; lengths in the unit of ℓ; angles in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.discretisation.mesh import trapezoid_weights
from stzgran.regression import loglog_slope, proportional_fit

#: Interior nodes below the surface over which the exponent of Δ in (H − y) is measured:
#: Δ reaches its √(H − y) regime only within ~1e-4 of the surface (where Δ ≪ tanh μζ),
#: so only the last few nodes are in it.
TOP_NODES = 3


# --------------------------------------------------------------------------- Δ(y)

def find_bump(y, Delta, H):
    """The bump of Δ below the free surface, if any.

    Returns the last interior local maximum of Δ in the upper half of the layer and the
    minimum of Δ below it (the valley between the base rise and the bump).

    Parameters
    ----------
    y, Delta : ndarray, shape (n,)
        Nodes (length) and Δ there (dimensionless, Δ(H) = 0).
    H : float
        Layer height (length).

    Returns
    -------
    dict or None
        ``{"y": y_bump, "Delta": Δ_bump, "valley_y": ..., "valley": Δ_valley,
        "height": Δ_bump/Δ_valley − 1}``, or None when Δ has no interior maximum in
        y > H/2 (it then decreases monotonically to 0).
    """
    inner = np.arange(1, y.size - 1)
    is_max = (Delta[inner] >= Delta[inner - 1]) & (Delta[inner] > Delta[inner + 1]) \
        & (y[inner] > 0.5 * H)
    if not np.any(is_max):
        return None
    i = int(inner[is_max][-1])
    j = int(np.argmin(Delta[1:i])) + 1
    return {"y": float(y[i]), "Delta": float(Delta[i]), "valley_y": float(y[j]),
            "valley": float(Delta[j]), "height": float(Delta[i] / Delta[j] - 1.0)}


def base_rise(y, Delta, bulk_value, ell):
    """The rise of Δ at the base over its bulk value, and how far up it reaches.

    Parameters
    ----------
    y, Delta : ndarray, shape (n,)
        Nodes (length, y[0] = 0 the base) and Δ there.
    bulk_value : float
        Δ of the bulk (the local solution's 1/(γζ)).
    ell : float
        ℓ, the unit the height is returned in.

    Returns
    -------
    rise : float
        Δ(0)/bulk_value − 1.
    half : float
        Height (in units of ℓ) of the first node where the excess Δ − bulk_value has
        fallen below half its value at the base; NaN without an excess at the base.
    """
    excess = Delta - bulk_value
    rise = float(Delta[0] / bulk_value - 1.0)
    below = np.flatnonzero(excess < 0.5 * excess[0])
    half = float(y[below[0]] / ell) if below.size and excess[0] > 0 else math.nan
    return rise, half


def top_exponent(y, Delta, H, nodes: int = TOP_NODES) -> float:
    """Local exponent e of Δ ∝ (H − y)^e over the last ``nodes`` interior nodes.

    Parameters
    ----------
    y, Delta : ndarray, shape (n,)
        Nodes (length, y[-1] = H) and Δ there.
    H : float
        Layer height (length).
    nodes : int
        Interior nodes used (the surface node, where Δ = 0, is left out).

    Returns
    -------
    float
        The log-log slope; NaN unless every Δ and every depth H − y used is positive
        (a power law cannot describe a profile that reaches 0 before the surface).
    """
    depth = H - y[-1 - nodes:-1]
    vals = Delta[-1 - nodes:-1]
    # All points or none: loglog_slope would drop a non-positive point and fit the rest.
    if not (np.all(vals > 0) and np.all(depth > 0)):
        return math.nan
    return loglog_slope(depth, vals)


# --------------------------------------------------------------------------- u(y)

def depth_averaged_velocity(prof) -> float:
    """ū = (1/H) ∫_0^H u dy by the trapezoid rule on the profile's nodes.

    Parameters
    ----------
    prof : object
        A steady profile with ``y`` (nodes, shape (n,)), ``u`` (velocity there, shape
        (n,)) and ``H`` (height).
    """
    return float(np.sum(trapezoid_weights(prof.y) * prof.u) / prof.H)


# --------------------------------------------------------------------------- flow rule

@dataclass(frozen=True)
class FlowRuleFit:
    """Pouliquen's flow rule ū/√(gH) = β H/H_stop(θ) fitted to a set of steady flows.

    Attributes
    ----------
    beta, beta_se : float
        Least-squares β of y = β x through the origin (x = H/H_stop, y = ū/√(gH)) over all
        flows, and its standard error.
    relative_scatter : float
        RMS of y/(β x) − 1 over all flows: how far the flows are from collapsing on one
        line (0 for a perfect collapse).
    max_relative_deviation : float
        Largest |y/(β x) − 1|.
    thetas : tuple of float
        The angles (degrees), sorted.
    beta_by_theta, scatter_by_theta : tuple of float
        β fitted at each angle alone, and the RMS of y/(β x) − 1 of that angle's flows
        about the *global* line.
    own_scatter_by_theta : tuple of float
        RMS of y/(β_θ x) − 1 of each angle's flows about their own line: whether ū/√(gH)
        is proportional to H at a fixed angle at all.
    beta_spread : float
        (max − min)/β of the per-angle β: the angle dependence a collapse would remove.
    n : int
        Number of flows.
    """

    beta: float
    beta_se: float
    relative_scatter: float
    max_relative_deviation: float
    thetas: tuple
    beta_by_theta: tuple
    scatter_by_theta: tuple
    own_scatter_by_theta: tuple
    beta_spread: float
    n: int


def flow_rule_fit(theta_deg, H, mean_velocity, hstop, g: float = 1.0) -> FlowRuleFit:
    """Fit β in ū/√(gH) = β H/H_stop(θ), overall and per angle.

    Parameters
    ----------
    theta_deg, H, mean_velocity, hstop : array_like, shape (n,)
        One entry per steady flow: angle (degrees), height, depth-averaged velocity ū,
        and H_stop at that angle (H > H_stop).
    g : float
        Gravity in the model's units (ρg = 1 with ρ = 1 gives g = 1).
    """
    theta = np.asarray(theta_deg, dtype=float)
    H = np.asarray(H, dtype=float)
    x = H / np.asarray(hstop, dtype=float)
    y = np.asarray(mean_velocity, dtype=float) / np.sqrt(g * H)
    fit = proportional_fit(x, y)
    thetas = tuple(sorted(set(theta.tolist())))
    per_beta, per_scatter, own_scatter = [], [], []
    for th in thetas:
        sel = theta == th
        beta_th = float(np.sum(x[sel] * y[sel]) / np.sum(x[sel] ** 2))
        per_beta.append(beta_th)
        rel = y[sel] / (fit.beta * x[sel]) - 1.0
        per_scatter.append(float(np.sqrt(np.mean(rel ** 2))))
        own = y[sel] / (beta_th * x[sel]) - 1.0
        own_scatter.append(float(np.sqrt(np.mean(own ** 2))))
    spread = (max(per_beta) - min(per_beta)) / fit.beta
    return FlowRuleFit(fit.beta, fit.beta_se, fit.relative_scatter,
                       fit.max_relative_deviation, thetas, tuple(per_beta),
                       tuple(per_scatter), tuple(own_scatter), float(spread), fit.n)
