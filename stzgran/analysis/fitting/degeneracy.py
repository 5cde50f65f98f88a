"""Which parameter combinations a table constrains, from the SVD of the scaled Jacobian.

The right singular vectors v_k of J = ∂r/∂ln p are the combinations Π p_j^(v_kj) the
data constrain, each with log standard error s/σ_k; a large condition number
σ_max/σ_min or a direction with a large log standard error marks a nearly degenerate
fit (see the package docstring for the STZ case).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.analysis.fitting.models import SYMBOLS

#: Condition number of the scaled Jacobian above which the parameters are reported as
#: nearly degenerate. With σ_max ≈ 10–100 (tables of 10–20 points) and a typical
#: experimental scatter s ≈ 0.05 in ln H, the weakest combination then has log standard
#: error s·cond/σ_max ≳ 0.5–5: not determined within a factor e.
COND_DEGENERATE = 1e3
#: A combination whose log standard error exceeds 1 (uncertain by more than a factor
#: e ≈ 2.7) is reported as not constrained by the data.
UNCONSTRAINED_LOG_SE = 1.0


@dataclass(frozen=True)
class Degeneracy:
    """Which parameter combinations a table constrains (from the scaled Jacobian's SVD).

    Attributes
    ----------
    condition_number : float
        σ_max/σ_min of J = ∂r/∂ln p over the free parameters (``inf`` if singular).
    directions : list of dict
        One per singular value, largest first: ``exponents`` (name → exponent, the
        singular vector scaled so its largest entry is 1), ``label`` (e.g.
        ``γ^1.00·μ^1.00``, exponents rounded), ``value`` (Π p^exponent),
        ``log_std_error`` (standard error of ln of that combination), ``constrained``.
    degenerate : bool
        Condition number above :data:`COND_DEGENERATE` or some combination not
        constrained (log standard error above :data:`UNCONSTRAINED_LOG_SE`).
    summary : str
        One line saying which combinations the data constrain.
    """

    condition_number: float
    directions: list
    degenerate: bool
    summary: str

    def to_dict(self) -> dict:
        return {"condition_number": self.condition_number, "degenerate": self.degenerate,
                "summary": self.summary, "directions": self.directions,
                "thresholds": {"condition_number": COND_DEGENERATE,
                               "log_std_error": UNCONSTRAINED_LOG_SE}}


def _format_combination(names, exponents):
    parts = []
    for n, e in zip(names, exponents):
        if abs(e) < 0.005:
            continue
        sym = SYMBOLS.get(n, n)
        if abs(e - 1.0) < 0.005:
            parts.append(sym)
        elif abs(e + 1.0) < 0.005:
            parts.append(f"{sym}^-1")
        else:
            parts.append(f"{sym}^{e:.2f}")
    return "·".join(parts) if parts else "1"


def analyse_degeneracy(names, values, scaled_jac, residual_std) -> Degeneracy:
    """Constrained combinations of the free parameters from the SVD of J = ∂r/∂ln p.

    Parameters
    ----------
    names : sequence of str
        Free parameters (columns of ``scaled_jac``).
    values : dict
        Parameter values (positive).
    scaled_jac : ndarray, shape (n, p)
    residual_std : float
        s; ``nan`` when there is no degree of freedom (then nothing is judged
        unconstrained by its error, only by the condition number).
    """
    _, sigma, vt = np.linalg.svd(scaled_jac, full_matrices=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = float(sigma[0] / sigma[-1]) if sigma[-1] > 0 else math.inf
    directions = []
    for s_k, v in zip(sigma, vt):
        big = int(np.argmax(np.abs(v)))
        e = v / v[big]
        with np.errstate(divide="ignore"):
            log_se = float(residual_std / (s_k * abs(v[big]))) if s_k > 0 else math.inf
        value = float(math.exp(sum(ej * math.log(values[n]) for n, ej in zip(names, e))))
        constrained = not (log_se > UNCONSTRAINED_LOG_SE) and s_k > 0
        directions.append({"exponents": dict(zip(names, e.tolist())),
                           "label": _format_combination(names, e),
                           "value": value, "singular_value": float(s_k),
                           "log_std_error": log_se, "constrained": bool(constrained)})
    degenerate = cond > COND_DEGENERATE or not all(d["constrained"] for d in directions)
    return Degeneracy(cond, directions, bool(degenerate),
                      _degeneracy_summary(directions, cond, degenerate))


def _degeneracy_summary(directions, cond, degenerate) -> str:
    def constrained_text(d):
        if math.isfinite(d["log_std_error"]):
            return f"{d['label']} = {d['value']:.4g} (±{100 * d['log_std_error']:.2g} %)"
        return f"{d['label']} = {d['value']:.4g}"

    good = [constrained_text(d) for d in directions if d["constrained"]]
    bad = [f"{d['label']} (log std error {d['log_std_error']:.2g})"
           for d in directions if not d["constrained"]]
    text = "data constrain " + (", ".join(good) if good else "no combination")
    if bad:
        text += "; not constrained: " + ", ".join(bad)
    text += f" (condition number {cond:.3g}"
    text += ", nearly degenerate)" if degenerate else ")"
    return text
