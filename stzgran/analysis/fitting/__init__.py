"""Least-squares fits of H_stop(θ) tables on log H_stop, with an honest error report.

Every model here is fitted the same way, so that their residuals compare:

* residuals r_i = ln(H_model(θ_i) / H_data(θ_i)) (natural log: a relative misfit that
  treats a 10 % miss at 2 d and at 30 d alike), minimised in the least-squares sense by
  :func:`scipy.optimize.least_squares` (trust-region reflective, with bounds);
* the reported misfit is RMS(r) = √(Σ r_i² / n);
* parameters that must be positive are fitted as ln p (their bounds become box bounds
  on ln p and a step can never make them negative), angles and friction coefficients
  as themselves;
* the Jacobian is analytic (checked against finite differences in the tests).

Standard errors and degeneracy
------------------------------
At the optimum, with J_ij = ∂r_i/∂ln p_j (the *scaled* Jacobian: columns are responses
to relative changes, so they compare across parameters of different units) and
s² = Σ r_i² / (n − p) the residual variance, the linearised covariance of ln p is
C = s² (JᵀJ)⁻¹, computed from the SVD J = U Σ Vᵀ as s² V Σ⁻² Vᵀ. The standard error of
p_j is p_j √C_jj (delta method); intervals are better formed as p_j · exp(±k √C_jj).
These are *formal* errors: they assume the model is right and the residuals are
independent noise; on a table the model cannot fit, s measures model misfit instead.

The right singular vectors v_k are the combinations Π p_j^(v_kj) the data constrain,
each with log standard error s/σ_k. The STZ parameters are nearly degenerate when
μ tan θ is small over the table: tanh(μζ) ≈ μζ, the gain γ ζ tanh(μζ) ≈ γμ ζ² and only
γμ (and ℓ) matter; when μ tan θ is large, tanh ≈ 1 and only γ (and ℓ) matter. Such
cases show as a large condition number σ_max/σ_min and a direction with a large log
standard error; :class:`Degeneracy` reports both and names the combinations in one line.

The STZ fit and the always-jammed region
----------------------------------------
For θ ≤ Φ (the Coulomb angle) the STZ model jams at every height: H_stop = ∞ and the
residual is infinite. The fit therefore only starts from points where every data angle
is above Φ (all starts are built, or checked, so that the gain at the smallest data angle
exceeds 1), and a trust-region step that would cross Φ gives non-finite residuals, which
``least_squares`` ('trf') rejects by shrinking its trust region. Because the cost grows
without bound as Φ approaches the smallest data angle, the optimum is never on that
boundary. The starts are the --config values (γ raised if they put a data angle at or
below Φ) and the best points of a coarse screening grid in μ and in the gain at the
smallest angle (ℓ at its optimum given γ and μ, found in closed form since ln H is
ln ℓ plus a function of γ, μ, θ); they guard against the local minima of the two
degenerate limits (μ → 0 and μ → ∞) and in between.

The package's modules, one job each:

* :mod:`.models`: the closed-form models (STZ, empirical, exponential, NGF) as the
  fitter needs them, and :func:`predict`;
* :mod:`.transforms`: the fit's coordinates (ln p or p) and their bounds;
* :mod:`.lsq`: the least-squares core shared by every model;
* :mod:`.stz_fit`: the STZ fit and its multi-start;
* :mod:`.laws`: the two-angle laws and the NGF fit;
* :mod:`.degeneracy`: the constrained combinations (SVD of the scaled Jacobian);
* :mod:`.result`: :class:`FitResult` and the formal covariance;
* :mod:`.loo`: leave-one-out predictions of the comparison models;
* :mod:`.identifiable`, :mod:`.identifiable_fit`, :mod:`.identifiable_result`: the fit in
  the identifiable coordinates (Φ, ℓ, μ); :mod:`.comparison`, :mod:`.outcomes`,
  :mod:`.velocity`: the model comparison, the flow/arrest and the velocity fits.
"""

from stzgran.analysis.fitting.degeneracy import (COND_DEGENERATE, UNCONSTRAINED_LOG_SE,
                                                 Degeneracy, analyse_degeneracy)
from stzgran.analysis.fitting.laws import (THETA2_MAX_DEG, fit_empirical_law,
                                           fit_exponential_law, fit_ngf)
from stzgran.analysis.fitting.loo import log_h_jacobian, loo_log_predictions
from stzgran.analysis.fitting.lsq import FTOL, GTOL, MAX_NFEV, XTOL
from stzgran.analysis.fitting.models import (STZ_NAMES, SYMBOLS, _empirical_model,
                                             _exponential_model, _Model, _ngf_model,
                                             _stz_model, predict, rms_log_residual)
from stzgran.analysis.fitting.result import STD_ERROR_NOTE, FitResult
from stzgran.analysis.fitting.stz_fit import (N_STARTS, START_GAIN, START_GAIN_EXCESS,
                                              START_MU_DECADES, START_MU_PER_DECADE,
                                              STZ_DEFAULT_BOUNDS, fit_stz)

__all__ = [
    "COND_DEGENERATE", "UNCONSTRAINED_LOG_SE", "Degeneracy", "analyse_degeneracy",
    "THETA2_MAX_DEG", "fit_empirical_law", "fit_exponential_law", "fit_ngf",
    "log_h_jacobian", "loo_log_predictions", "FTOL", "GTOL", "MAX_NFEV", "XTOL",
    "STZ_NAMES", "SYMBOLS", "_empirical_model", "_exponential_model", "_Model",
    "_ngf_model", "_stz_model", "predict", "rms_log_residual", "STD_ERROR_NOTE",
    "FitResult", "N_STARTS", "START_GAIN", "START_GAIN_EXCESS", "START_MU_DECADES",
    "START_MU_PER_DECADE", "STZ_DEFAULT_BOUNDS", "fit_stz",
]
