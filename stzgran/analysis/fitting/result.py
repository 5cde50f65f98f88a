"""The outcome of a least-squares fit of a closed-form H_stop model (:class:`FitResult`),
and its formal covariance.

At the optimum, with J the scaled Jacobian ∂r/∂ln p and s² = Σ r²/(n − p), the
linearised covariance of ln p is C = s² (JᵀJ)⁻¹ = s² V Σ⁻² Vᵀ (SVD J = U Σ Vᵀ); the
standard error of p_j is p_j √C_jj (delta method).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stzgran.analysis.fitting.degeneracy import Degeneracy

#: How to read the reported standard errors (written next to them in fit.json).
STD_ERROR_NOTE = (
    "formal linearised errors: relative_std_error = sqrt(diag(s^2 (J^T J)^-1)) with "
    "J = d(residuals)/d(ln p) and s^2 = sum(r^2)/(n - p); std_error = value * "
    "relative_std_error. value * exp(±relative_std_error) covers the truth about 68 % "
    "of the time (t with n - p dof) when the model is right and the scatter small; "
    "they mean little for a parameter at a bound or along a combination the data do "
    "not constrain (see degeneracy)")


@dataclass(frozen=True)
class FitResult:
    """Outcome of a least-squares fit of a closed-form H_stop model on log H_stop.

    Attributes
    ----------
    model, label, formula, source : str
        Which model, and where its formula comes from.
    names : tuple of str
        Free parameters, in fitting order.
    values : dict
        Every parameter of the model (free and fixed) at the optimum.
    fixed : dict
        The parameters held fixed and their values.
    std_errors, relative_std_errors : dict
        Formal standard errors of the free parameters (see the module docstring);
        ``nan`` with no degree of freedom left, ``inf`` along an exactly flat direction.
    correlation : ndarray, shape (p, p)
        Correlation matrix of the free parameters (of their logarithms).
    residuals : ndarray, shape (n,)
        ln(H_model/H_data) per point.
    rms : float
        RMS of the residuals — the misfit measure every model is compared on.
    dof : int
        n − p.
    residual_std : float
        s = √(Σ r²/(n − p)); ``nan`` when dof = 0.
    status : int
        least_squares status: 1 gtol, 2 ftol, 3 xtol, 4 ftol and xtol satisfied;
        0 evaluation budget exhausted; −1 improper input.
    message : str
    nfev, njev : int
        Evaluations of the residuals and the Jacobian (summed over all starts in
        ``total_nfev``).
    at_bound : dict
        name → "lower" / "upper" for free parameters that ended on a bound.
    bounds : dict
        name → (lo, hi) used for the free parameters.
    degeneracy : Degeneracy
    starts : list of dict
        Every start tried: ``start`` and ``end`` values, ``rms``, ``status``, ``nfev``.
    """

    model: str
    label: str
    formula: str
    source: str
    names: tuple
    values: dict
    fixed: dict
    std_errors: dict
    relative_std_errors: dict
    correlation: np.ndarray
    residuals: np.ndarray
    rms: float
    dof: int
    residual_std: float
    status: int
    message: str
    nfev: int
    njev: int
    total_nfev: int
    at_bound: dict
    bounds: dict
    degeneracy: Degeneracy
    starts: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether least_squares met one of its convergence criteria (``status`` > 0)."""
        return self.status > 0

    @property
    def n_points(self) -> int:
        return int(self.residuals.size)

    def to_dict(self) -> dict:
        """A JSON-ready summary (values with errors, correlations, solver report)."""
        params = {}
        for name, value in self.values.items():
            entry = {"value": value, "fixed": name in self.fixed}
            if name not in self.fixed:
                entry.update(std_error=self.std_errors[name],
                             relative_std_error=self.relative_std_errors[name],
                             bounds=list(self.bounds[name]),
                             at_bound=self.at_bound.get(name))
            params[name] = entry
        return {
            "model": self.label, "formula": self.formula, "source": self.source,
            "parameters": params,
            "std_error_note": STD_ERROR_NOTE,
            "correlation": {"names": list(self.names), "matrix": self.correlation},
            "rms_log_residual": self.rms, "n_points": self.n_points,
            "n_free_parameters": len(self.names), "dof": self.dof,
            "residual_std": self.residual_std,
            "status": self.status, "success": self.ok, "message": self.message,
            "nfev": self.nfev, "njev": self.njev, "total_nfev": self.total_nfev,
            "degeneracy": self.degeneracy.to_dict(), "starts": self.starts,
        }


def covariance(names, values, scaled_jac, s):
    """Formal standard errors and correlations from C = s² V Σ⁻² Vᵀ (ln p)."""
    _, sigma, vt = np.linalg.svd(scaled_jac, full_matrices=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_sq = np.where(sigma > 0, 1.0 / sigma ** 2, np.inf)
        cov = (vt.T * inv_sq) @ vt if np.all(np.isfinite(inv_sq)) else None
    if cov is None:
        p = len(names)
        rel = np.full(p, math.inf)
        corr = np.full((p, p), math.nan)
    else:
        cov = cov * s * s
        rel = np.sqrt(np.diag(cov))
        with np.errstate(divide="ignore", invalid="ignore"):
            corr = cov / np.outer(rel, rel)
        np.fill_diagonal(corr, 1.0)
    rel_d = {n: float(r) for n, r in zip(names, rel)}
    std_d = {n: float(values[n] * r) for n, r in zip(names, rel)}
    return std_d, rel_d, corr
