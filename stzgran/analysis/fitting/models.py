"""The closed-form H_stop models the least-squares fits use, and their predictions.

Each builder returns a :class:`_Model` at given data angles: ln H_model and its analytic
derivatives ∂ln H/∂ln p_j (the fit's Jacobian, checked against finite differences in the
tests). The formulas themselves live in :mod:`stzgran.model.stz` (the STZ closed form)
and :mod:`stzgran.model.empirical` (the comparison laws); this module only adapts them to
the fitter's parameter dicts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from stzgran.model import empirical
from stzgran.parameters import STZParameters
from stzgran.model.stz import hstop_exact, linear_gain

if TYPE_CHECKING:  # only for annotations: the result module imports nothing from here
    from stzgran.analysis.fitting.result import FitResult

#: The STZ parameters H_stop depends on (E0, α, ε0 do not enter it).
STZ_NAMES = ("gamma", "mu", "ell")
#: Display symbols for every fitted parameter.
SYMBOLS = {"gamma": "γ", "mu": "μ", "ell": "ℓ", "L": "L", "theta1_deg": "θ1",
           "theta2_deg": "θ2", "A_d": "A·d", "mu_s": "μs"}


@dataclass(frozen=True)
class _Model:
    """A closed-form H_stop model as the fitter needs it.

    ``log_h(values)`` returns ln H_model at the data angles (``inf`` where the model
    jams at every height), ``dlog_h(values)`` the analytic ∂ln H/∂ln p_j, shape (n, 3)
    in the order of ``names``. ``log_params`` are fitted as ln p, the others as p.
    """

    key: str
    label: str
    formula: str
    source: str
    names: tuple
    log_params: frozenset
    log_h: object
    dlog_h: object


def _stz_model(theta_deg) -> _Model:
    theta = np.asarray(theta_deg, dtype=float)
    zeta = np.tan(np.radians(theta))

    def params_of(v):
        return STZParameters(gamma=v["gamma"], mu=v["mu"], ell=v["ell"])

    def log_h(v):
        return np.log(hstop_exact(theta, params_of(v)))

    def dlog_h(v):
        gain = linear_gain(zeta, params_of(v))
        q = np.sqrt(gain - 1.0)
        # ln H = ln 2ℓ + ln arctan(1/q) − ln q, q² = A − 1, A = γ ζ tanh(μζ).
        dlnh_dq = -1.0 / ((1.0 + q * q) * np.arctan(1.0 / q)) - 1.0 / q
        dlnh_dgain = dlnh_dq / (2.0 * q)
        mz = v["mu"] * zeta
        d_gamma = dlnh_dgain * gain
        d_mu = dlnh_dgain * v["gamma"] * mz * zeta / np.cosh(mz) ** 2
        return np.column_stack([d_gamma, d_mu, np.ones_like(zeta)])

    return _Model("stz", "STZ (Lemaître 2002)",
                  "H_stop = (2ℓ/q) arctan(1/q), q = √(γ tanθ tanh(μ tanθ) − 1)",
                  "Lemaître, Phys. Rev. Lett. 89, 064303 (2002); closed form in stzgran.model.stz",
                  STZ_NAMES, frozenset(STZ_NAMES), log_h, dlog_h)


def _empirical_model(theta_deg) -> _Model:
    theta = np.asarray(theta_deg, dtype=float)
    t = np.tan(np.radians(theta))
    per_degree = math.pi / 180.0

    def log_h(v):
        return np.log(empirical.empirical_hstop(theta, v["L"], v["theta1_deg"], v["theta2_deg"]))

    def dlog_h(v):
        th1, th2 = math.radians(v["theta1_deg"]), math.radians(v["theta2_deg"])
        t1, t2 = math.tan(th1), math.tan(th2)
        d1 = per_degree / math.cos(th1) ** 2 / (t - t1)
        d2 = per_degree / math.cos(th2) ** 2 / (t2 - t)
        return np.column_stack([np.ones_like(t), d1 * v["theta1_deg"], d2 * v["theta2_deg"]])

    return _Model("empirical_law", "empirical law (Pouliquen & Forterre)",
                  empirical.EMPIRICAL_FORMULA, empirical.EMPIRICAL_SOURCE,
                  ("L", "theta1_deg", "theta2_deg"), frozenset({"L"}), log_h, dlog_h)


def _ngf_model(theta_deg) -> _Model:
    theta = np.asarray(theta_deg, dtype=float)
    t = np.tan(np.radians(theta))

    def log_h(v):
        return np.log(empirical.ngf_hstop(theta, v["A_d"], v["mu_s"]))

    def dlog_h(v):
        return np.column_stack([np.ones_like(t), 0.5 * v["mu_s"] / (t - v["mu_s"])])

    return _Model("ngf", "NGF (Kamrin & Henann 2015)", empirical.NGF_FORMULA, empirical.NGF_SOURCE,
                  ("A_d", "mu_s"), frozenset({"A_d"}), log_h, dlog_h)


def _exponential_model(theta_deg) -> _Model:
    theta = np.asarray(theta_deg, dtype=float)
    t = np.tan(np.radians(theta))
    per_degree = math.pi / 180.0

    def log_h(v):
        return np.log(empirical.exponential_hstop(theta, v["A_d"], v["theta1_deg"],
                                              v["theta2_deg"]))

    def dlog_h(v):
        # ln H = ln A_d + ln G, G = ln((t2 − t1)/(t − t1)).
        th1, th2 = math.radians(v["theta1_deg"]), math.radians(v["theta2_deg"])
        t1, t2 = math.tan(th1), math.tan(th2)
        g = np.log((t2 - t1) / (t - t1))
        d1 = (1.0 / (t - t1) - 1.0 / (t2 - t1)) / g * per_degree / math.cos(th1) ** 2
        d2 = 1.0 / ((t2 - t1) * g) * per_degree / math.cos(th2) ** 2
        return np.column_stack([np.ones_like(t), d1 * v["theta1_deg"], d2 * v["theta2_deg"]])

    return _Model("exponential_law", "exponential law (Pouliquen 1999)",
                  empirical.EXPONENTIAL_FORMULA, empirical.EXPONENTIAL_SOURCE,
                  ("A_d", "theta1_deg", "theta2_deg"), frozenset({"A_d"}), log_h, dlog_h)


#: The comparison-model builders by :attr:`FitResult.model` key (leave-one-out refits).
BUILDERS = {"empirical_law": _empirical_model, "ngf": _ngf_model,
            "exponential_law": _exponential_model}


def predict(result: FitResult, theta_deg):
    """H_stop of a fitted model at angles ``theta_deg`` (degrees), shape as given."""
    v = result.values
    if result.model == "stz":
        return hstop_exact(theta_deg, STZParameters(gamma=v["gamma"], mu=v["mu"], ell=v["ell"]))
    if result.model == "empirical_law":
        return empirical.empirical_hstop(theta_deg, v["L"], v["theta1_deg"], v["theta2_deg"])
    if result.model == "ngf":
        return empirical.ngf_hstop(theta_deg, v["A_d"], v["mu_s"])
    if result.model == "exponential_law":
        return empirical.exponential_hstop(theta_deg, v["A_d"], v["theta1_deg"], v["theta2_deg"])
    raise ValueError(f"unknown model {result.model!r}")


def rms_log_residual(h_model, h_data) -> float:
    """RMS of ln(H_model/H_data) — the misfit every model is compared on (``inf`` if the
    model jams at every height at some data angle)."""
    r = np.log(np.asarray(h_model, dtype=float) / np.asarray(h_data, dtype=float))
    return float(np.sqrt(np.mean(r * r)))
