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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from stzgran.model import empirical as peers
from stzgran.errors import InputError
from stzgran.parameters import STZParameters
from stzgran.model.stz import coulomb_angle, hstop_exact, linear_gain

#: The STZ parameters H_stop depends on (E0, α, ε0 do not enter it).
STZ_NAMES = ("gamma", "mu", "ell")
#: Display symbols for every fitted parameter.
SYMBOLS = {"gamma": "γ", "mu": "μ", "ell": "ℓ", "L": "L", "theta1_deg": "θ1",
           "theta2_deg": "θ2", "A_d": "A·d", "mu_s": "μs"}
#: Default bounds of the STZ fit: wide (γ and μ over seven and five decades, ℓ from a
#: thousandth to a thousand data units) so that they only stop a fit running off along a
#: degenerate valley, and a fit that ends on one says so (``at_bound``).
STZ_DEFAULT_BOUNDS = {"gamma": (1e-2, 1e5), "mu": (1e-3, 1e2), "ell": (1e-3, 1e3)}

#: Termination tolerances of least_squares (relative change of cost, of x, and the
#: scaled gradient). 1e-12 is far below any error that matters (parameters to ~1e-6
#: relative when well conditioned) and still well above rounding in the cost (~1e-16).
FTOL = XTOL = GTOL = 1e-12
#: Function-evaluation budget per start; a well-posed fit of 12 points takes 10–100.
MAX_NFEV = 2000
#: Condition number of the scaled Jacobian above which the parameters are reported as
#: nearly degenerate. With σ_max ≈ 10–100 (tables of 10–20 points) and a typical
#: experimental scatter s ≈ 0.05 in ln H, the weakest combination then has log standard
#: error s·cond/σ_max ≳ 0.5–5: not determined within a factor e.
COND_DEGENERATE = 1e3
#: A combination whose log standard error exceeds 1 (uncertain by more than a factor
#: e ≈ 2.7) is reported as not constrained by the data.
UNCONSTRAINED_LOG_SE = 1.0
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
#: How to read the reported standard errors (written next to them in fit.json).
STD_ERROR_NOTE = (
    "formal linearised errors: relative_std_error = sqrt(diag(s^2 (J^T J)^-1)) with "
    "J = d(residuals)/d(ln p) and s^2 = sum(r^2)/(n - p); std_error = value * "
    "relative_std_error. value * exp(±relative_std_error) covers the truth about 68 % "
    "of the time (t with n - p dof) when the model is right and the scatter small; "
    "they mean little for a parameter at a bound or along a combination the data do "
    "not constrain (see degeneracy)")
#: Upper bound on θ2 of the empirical law (degrees), see :func:`fit_empirical_law`.
THETA2_MAX_DEG = 89.0
#: Relative margin kept between a start and its bounds (least_squares needs x0 inside).
_BOUND_MARGIN = 1e-9


# --------------------------------------------------------------------------- models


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
        return np.log(peers.empirical_hstop(theta, v["L"], v["theta1_deg"], v["theta2_deg"]))

    def dlog_h(v):
        th1, th2 = math.radians(v["theta1_deg"]), math.radians(v["theta2_deg"])
        t1, t2 = math.tan(th1), math.tan(th2)
        d1 = per_degree / math.cos(th1) ** 2 / (t - t1)
        d2 = per_degree / math.cos(th2) ** 2 / (t2 - t)
        return np.column_stack([np.ones_like(t), d1 * v["theta1_deg"], d2 * v["theta2_deg"]])

    return _Model("empirical_law", "empirical law (Pouliquen & Forterre)",
                  peers.EMPIRICAL_FORMULA, peers.EMPIRICAL_SOURCE,
                  ("L", "theta1_deg", "theta2_deg"), frozenset({"L"}), log_h, dlog_h)


def _ngf_model(theta_deg) -> _Model:
    theta = np.asarray(theta_deg, dtype=float)
    t = np.tan(np.radians(theta))

    def log_h(v):
        return np.log(peers.ngf_hstop(theta, v["A_d"], v["mu_s"]))

    def dlog_h(v):
        return np.column_stack([np.ones_like(t), 0.5 * v["mu_s"] / (t - v["mu_s"])])

    return _Model("ngf", "NGF (Kamrin & Henann 2015)", peers.NGF_FORMULA, peers.NGF_SOURCE,
                  ("A_d", "mu_s"), frozenset({"A_d"}), log_h, dlog_h)


def _exponential_model(theta_deg) -> _Model:
    theta = np.asarray(theta_deg, dtype=float)
    t = np.tan(np.radians(theta))
    per_degree = math.pi / 180.0

    def log_h(v):
        return np.log(peers.exponential_hstop(theta, v["A_d"], v["theta1_deg"],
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
                  peers.EXPONENTIAL_FORMULA, peers.EXPONENTIAL_SOURCE,
                  ("A_d", "theta1_deg", "theta2_deg"), frozenset({"A_d"}), log_h, dlog_h)


# --------------------------------------------------------------------------- results


@dataclass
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


@dataclass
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
    def success(self) -> bool:
        """Whether least_squares met one of its convergence criteria."""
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
            "status": self.status, "success": self.success, "message": self.message,
            "nfev": self.nfev, "njev": self.njev, "total_nfev": self.total_nfev,
            "degeneracy": self.degeneracy.to_dict(), "starts": self.starts,
        }


def predict(result: FitResult, theta_deg):
    """H_stop of a fitted model at angles ``theta_deg`` (degrees), shape as given."""
    v = result.values
    if result.model == "stz":
        return hstop_exact(theta_deg, STZParameters(gamma=v["gamma"], mu=v["mu"], ell=v["ell"]))
    if result.model == "empirical_law":
        return peers.empirical_hstop(theta_deg, v["L"], v["theta1_deg"], v["theta2_deg"])
    if result.model == "ngf":
        return peers.ngf_hstop(theta_deg, v["A_d"], v["mu_s"])
    if result.model == "exponential_law":
        return peers.exponential_hstop(theta_deg, v["A_d"], v["theta1_deg"], v["theta2_deg"])
    raise ValueError(f"unknown model {result.model!r}")


def rms_log_residual(h_model, h_data) -> float:
    """RMS of ln(H_model/H_data) — the misfit every model is compared on (``inf`` if the
    model jams at every height at some data angle)."""
    r = np.log(np.asarray(h_model, dtype=float) / np.asarray(h_data, dtype=float))
    return float(np.sqrt(np.mean(r * r)))


# --------------------------------------------------------------------------- core


def _to_x(model, names, values):
    return np.array([math.log(values[n]) if n in model.log_params else values[n]
                     for n in names])


def _from_x(model, names, x, fixed):
    values = dict(fixed)
    for n, xi in zip(names, x):
        values[n] = math.exp(xi) if n in model.log_params else float(xi)
    return {n: values[n] for n in model.names}


def _x_bounds(model, names, bounds):
    lo, hi = [], []
    for n in names:
        a, b = bounds[n]
        if n in model.log_params:
            lo.append(math.log(a) if a > 0 else -np.inf)
            hi.append(math.log(b) if b < np.inf else np.inf)
        else:
            lo.append(a)
            hi.append(b)
    return np.array(lo), np.array(hi)


def _inside(x, lo, hi):
    """x moved strictly inside [lo, hi] (least_squares rejects a start on a bound)."""
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    pad = _BOUND_MARGIN * np.maximum(span, 1.0)
    return np.minimum(np.maximum(x, lo + pad), hi - pad)


def _usable(values) -> bool:
    return all(math.isfinite(v) and v > 0 for v in values.values())


def _run_start(model, names, fixed, log_data, x0, lo, hi, w=1.0):
    def fun(x):
        values = _from_x(model, names, x, fixed)
        if not _usable(values):
            return np.full(log_data.shape, np.inf)
        return w * (model.log_h(values) - log_data)

    def jac(x):
        values = _from_x(model, names, x, fixed)
        scaled = model.dlog_h(values)
        cols = [model.names.index(n) for n in names]
        # ∂r/∂x: x = ln p for log parameters (scaled column as is), x = p otherwise.
        j = scaled[:, cols].copy()
        for k, n in enumerate(names):
            if n not in model.log_params:
                j[:, k] /= values[n]
        return np.asarray(w * np.ones(log_data.shape))[:, None] * j

    return least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
                         ftol=FTOL, xtol=XTOL, gtol=GTOL, max_nfev=MAX_NFEV)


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


def _fit(model, theta, hstop, starts, fixed, bounds, weights=None) -> FitResult:
    names = tuple(n for n in model.names if n not in fixed)
    log_data = np.log(hstop)
    w = np.ones_like(log_data) if weights is None else np.asarray(weights, dtype=float)
    lo, hi = _x_bounds(model, names, bounds)
    runs = []
    for start in starts:
        x0 = _inside(_to_x(model, names, start), lo, hi)
        sol = _run_start(model, names, fixed, log_data, x0, lo, hi, w)
        runs.append((start, sol))
    _, best = min(runs, key=lambda r: (not r[1].status > 0, r[1].cost))
    values = _from_x(model, names, best.x, fixed)
    residuals = model.log_h(values) - log_data
    n, p = residuals.size, len(names)
    dof = n - p
    wr = w * residuals
    # With weights 1/σ_ln the scale is known (s = 1); without, s² = RSS/(n − p).
    s = (1.0 if weights is not None else
         math.sqrt(float(wr @ wr) / dof) if dof > 0 else math.nan)
    scaled = w[:, None] * model.dlog_h(values)[:, [model.names.index(k) for k in names]]
    std, rel, corr = _covariance(names, values, scaled, s)
    span = hi - lo
    at_bound = {}
    for k, nme in enumerate(names):
        tol = 1e-8 * (span[k] if np.isfinite(span[k]) else 1.0)
        if best.x[k] - lo[k] <= tol:
            at_bound[nme] = "lower"
        elif hi[k] - best.x[k] <= tol:
            at_bound[nme] = "upper"
    summaries = [{"start": st, "end": _from_x(model, names, sol.x, fixed),
                  "rms": float(np.sqrt(2.0 * sol.cost / n)), "status": int(sol.status),
                  "nfev": int(sol.nfev)} for st, sol in runs]
    return FitResult(
        model=model.key, label=model.label, formula=model.formula, source=model.source,
        names=names, values=values, fixed=dict(fixed), std_errors=std,
        relative_std_errors=rel, correlation=corr, residuals=residuals,
        rms=float(np.sqrt(np.mean(residuals * residuals))), dof=dof, residual_std=s,
        status=int(best.status), message=str(best.message), nfev=int(best.nfev),
        njev=int(best.njev or 0), total_nfev=int(sum(sol.nfev for _, sol in runs)),
        at_bound=at_bound, bounds={k: tuple(bounds[k]) for k in names},
        degeneracy=analyse_degeneracy(names, values, scaled, s), starts=summaries)


def _covariance(names, values, scaled_jac, s):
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


# --------------------------------------------------------------------------- STZ fit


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


def _projected(model, values, name, log_data):
    """Set the log-scale parameter ``name`` (a length, ln H = ln name + f) optimally."""
    r = model.log_h(values) - log_data
    v = dict(values)
    v[name] = v[name] * math.exp(-float(np.mean(r)))
    return v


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
                v = _clip(_projected(model, v, "ell", log_data), bounds)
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
            repaired = _clip(_projected(model, repaired, "ell", log_data), bounds)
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
        ``result.success`` says whether least_squares converged; see its attributes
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
    return _fit(model, theta, hstop, starts, fixed, resolved)


# --------------------------------------------------------------------------- peers


def _theta_bounds(theta):
    tmin, tmax = float(theta.min()), float(theta.max())
    # θ2 → 90° is a degenerate limit of both laws (tan θ2 → ∞; for the rational law with
    # L tan θ2 finite it becomes C/(tan θ − tan θ1)); stopping at THETA2_MAX keeps the fit
    # finite and reported ``at_bound`` when the data want that limit.
    theta2_max = THETA2_MAX_DEG if tmax < THETA2_MAX_DEG else 0.5 * (tmax + 90.0)
    return tmin, tmax, theta2_max


def _fit_two_angle_law(name, make_model, scale, theta_deg, hstop, weights) -> FitResult:
    """Fit (scale, θ1, θ2) of a law diverging at θ1 < every angle and vanishing at θ2 >
    every angle, on ln H_stop, from a 2 × 2 grid of starts in (θ1, θ2) with the scale at
    its optimum."""
    theta = np.asarray(theta_deg, dtype=float)
    hstop = np.asarray(hstop, dtype=float)
    if theta.size < 3:
        raise InputError(f"{theta.size} data points for the {name}'s 3 parameters")
    tmin, tmax, theta2_max = _theta_bounds(theta)
    model = make_model(theta)
    bounds = {scale: (0.0, np.inf), "theta1_deg": (0.0, tmin),
              "theta2_deg": (tmax, theta2_max)}
    log_data = np.log(hstop)
    starts = []
    for d1 in (0.5, 3.0):
        for d2 in (2.0, 10.0):
            v = {scale: 1.0, "theta1_deg": max(tmin - d1, 0.5 * tmin),
                 "theta2_deg": min(tmax + d2, 0.5 * (tmax + theta2_max))}
            starts.append(_projected(model, v, scale, log_data))
    return _fit(model, theta, hstop, starts, {}, bounds, weights)


def fit_empirical_law(theta_deg, hstop, weights=None) -> FitResult:
    """Fit L, θ1, θ2 of the empirical law on ln H_stop (θ1 < every angle < θ2);
    ``weights`` (shape (n,)) are 1/σ of ln H_stop."""
    return _fit_two_angle_law("empirical law", _empirical_model, "L", theta_deg, hstop,
                              weights)


def fit_exponential_law(theta_deg, hstop, weights=None) -> FitResult:
    """Fit A·d, θ1, θ2 of Pouliquen's 1999 law on ln H_stop (θ1 < every angle < θ2)."""
    return _fit_two_angle_law("exponential law", _exponential_model, "A_d", theta_deg,
                              hstop, weights)


def fit_ngf(theta_deg, hstop, weights=None) -> FitResult:
    """Fit A·d and μs of the NGF closed form on ln H_stop (μs < tan of every angle)."""
    theta = np.asarray(theta_deg, dtype=float)
    hstop = np.asarray(hstop, dtype=float)
    if theta.size < 2:
        raise InputError(f"{theta.size} data points for the NGF model's 2 parameters")
    tan_min = math.tan(math.radians(float(theta.min())))
    model = _ngf_model(theta)
    bounds = {"A_d": (0.0, np.inf), "mu_s": (0.0, tan_min)}
    log_data = np.log(hstop)
    starts = [_projected(model, {"A_d": 1.0, "mu_s": f * tan_min}, "A_d", log_data)
              for f in (0.5, 0.9, 0.99)]
    return _fit(model, theta, hstop, starts, {}, bounds, weights)


_BUILDERS = {"empirical_law": _empirical_model, "ngf": _ngf_model,
             "exponential_law": _exponential_model}


def loo_log_predictions(result: FitResult, theta_deg, hstop, weights=None):
    """ln H at each data angle from a refit of the comparison model without that point,
    started at ``result``'s optimum within its bounds; shape (n,)."""
    from stzgran.solvers.small_lsq import small_least_squares

    theta = np.asarray(theta_deg, dtype=float)
    log_data = np.log(np.asarray(hstop, dtype=float))
    w = np.ones_like(log_data) if weights is None else np.asarray(weights, dtype=float)
    names = result.names
    lo, hi = _x_bounds(_BUILDERS[result.model](theta), names, result.bounds)
    x0 = _to_x(_BUILDERS[result.model](theta), names, result.values)
    out = np.empty(theta.size)
    keep = np.ones(theta.size, dtype=bool)
    for i in range(theta.size):
        keep[i] = False
        model = _BUILDERS[result.model](theta[keep])
        cols = [model.names.index(n) for n in names]
        ld, wk = log_data[keep], w[keep]

        def fun(x):
            values = _from_x(model, names, x, {})
            if not _usable(values):
                return np.full(ld.shape, np.inf)
            return wk * (model.log_h(values) - ld)

        def jac(x):
            values = _from_x(model, names, x, {})
            j = model.dlog_h(values)[:, cols].copy()
            for k, n in enumerate(names):
                if n not in model.log_params:
                    j[:, k] /= values[n]
            return wk[:, None] * j

        x, _, _ = small_least_squares(fun, jac, x0, lo, hi)
        keep[i] = True
        one = _BUILDERS[result.model](theta[i:i + 1])
        out[i] = float(one.log_h(_from_x(one, names, x, {}))[0])
    return out


def log_h_jacobian(result: FitResult, theta_deg):
    """∂ ln H/∂x of a comparison model at ``theta_deg`` over its free parameters (x = ln p
    or p), shape (n, p); for leverages (invariant to column scaling)."""
    model = _BUILDERS[result.model](np.asarray(theta_deg, dtype=float))
    return model.dlog_h(result.values)[:, [model.names.index(k) for k in result.names]]
