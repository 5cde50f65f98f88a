"""The Bayesian posterior of the STZ threshold fit, sampled by MCMC with emcee (the optional
extra ``stzgran[bayes]``): :func:`sample_table` for an H_stop table, :func:`sample_outcomes`
for flow/arrest outcomes. Coordinates (Φ in degrees, ln ℓ, m = μτ/(1 + μτ), ln s), s the
scatter of ln H; the weak priors are uniform in them and stated in :attr:`Posterior.priors`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.fitting import LEVEL, ProbitLikelihood, log_hstop_model, m_to_mu, mu_to_m
from stzgran.status import InputError, Outcome, Status

#: Reported names, in coordinate order, and the coordinates sampled.
NAMES = ("coulomb_angle_deg", "ell", "mu", "scatter")
COORDS = ("phi_deg", "ln_ell", "m", "ln_s")
#: Walkers, steps per round, most steps; chains shorter than TAU_FACTOR τ are warned about.
WALKERS, ROUND, MAX_STEPS, TAU_FACTOR = 16, 1000, 16000, 50
#: Prior box: ℓ within a factor ELL_SPAN of the median height, s within SCATTER_BOX (below
#: 0.1 % in ln H a flat posterior in ln s only slows the chain).
ELL_SPAN, SCATTER_BOX = 1e4, (1e-3, 10.0)
#: Posterior draws behind the predictive band.
BAND_DRAWS = 400
INSTALL = "pip install 'stzgran[bayes]' (or pip install emcee)"


def require_emcee(what: str):
    try:
        import emcee
    except ImportError:
        raise InputError(f"{what} needs the emcee package, which is not installed: "
                         f"{INSTALL}") from None
    return emcee


@dataclass(frozen=True, repr=False)
class Posterior(Outcome):
    """Flat posterior ``samples`` (n, 4) in :data:`COORDS` (fixed ones constant), the chain's
    diagnostics per free coordinate and the ``priors`` as text; ``tan_ref`` τ of m."""

    samples: np.ndarray
    free: tuple
    acceptance_fraction: float
    autocorr_time: dict
    ess: dict
    n_steps: int
    n_walkers: int
    burn: int
    seed: int
    priors: dict
    box: dict
    tan_ref: float
    status: Status
    message: str

    def values(self) -> dict:
        """The samples in :data:`NAMES` units: Φ (degrees), ℓ, μ (inf at m = 1), s."""
        phi, ln_ell, m, ln_s = self.samples.T
        with np.errstate(divide="ignore"):
            mu = m / ((1.0 - m) * self.tan_ref)
        return dict(zip(NAMES, (phi, np.exp(ln_ell), mu, np.exp(ln_s))))

    def parameter_intervals(self, level: float = LEVEL) -> dict:
        """name → {"value" (median), "median", "interval", "level", "interval_method"}:
        equal-tailed, but for μ the shortest in m of that and the two one-sided intervals
        (a posterior piled against a limit, μ → 0 or ∞, then reaches it)."""
        out, tail = {}, 1.0 - level
        for name, x in self.values().items():
            lo, med, hi = (float(v) for v in np.quantile(x, [0.5 * tail, 0.5, 1 - 0.5 * tail],
                                                         method="inverted_cdf"))
            method = "posterior quantiles (equal-tailed, MCMC)"
            if name == "mu":
                m = self.samples[:, 2]
                a, b = self.box["m"]
                q_lo, q_hi = np.quantile(m, [tail, level], method="inverted_cdf")
                ends = [(mu_to_m(lo, self.tan_ref), mu_to_m(hi, self.tan_ref)),
                        (a, float(q_hi)), (float(q_lo), b)]
                best = min(ends, key=lambda e: e[1] - e[0])
                lo, hi = (m_to_mu(e, self.tan_ref) for e in best)
                method = "posterior quantiles in m (shortest of equal-tailed, one-sided; MCMC)"
            out[name] = {"value": med, "median": med, "interval": [lo, hi], "level": level,
                         "interval_method": method}
        return out

    def log_band(self, theta_deg, level: float = LEVEL, seed: int = 0, scatter: bool = True):
        """Posterior predictive band of ln H at ``theta_deg`` (degrees), shape (m,) each: the
        quantiles of ln H_stop(θ) + s ε over :data:`BAND_DRAWS` draws (ε standard normal);
        without ``scatter``, the credible band of ln H_stop(θ) itself."""
        rng = np.random.default_rng(seed)
        draws = self.samples[rng.choice(len(self.samples), BAND_DRAWS)]
        theta = np.radians(np.atleast_1d(np.asarray(theta_deg, dtype=float)))
        curves = np.array([log_hstop_model(theta, math.radians(x[0]), math.exp(x[1]),
                                           m_to_mu(x[2], self.tan_ref)) for x in draws])
        if scatter:
            curves = curves + np.exp(draws[:, 3:4]) * rng.standard_normal(curves.shape)
        return tuple(np.quantile(curves, [0.5 - 0.5 * level, 0.5 + 0.5 * level], axis=0,
                                 method="inverted_cdf"))

    def to_dict(self) -> dict:
        """fit.json's ``results.posterior``."""
        return {"parameters": self.parameter_intervals(),
                "diagnostics": {"acceptance_fraction": self.acceptance_fraction,
                                "autocorr_time": self.autocorr_time, "ess": self.ess,
                                "n_walkers": self.n_walkers, "n_steps": self.n_steps,
                                "burn_in": self.burn, "tau_factor_needed": TAU_FACTOR},
                "priors": self.priors, "sampler": "emcee: DE 0.8, DE snooker 0.2 moves",
                "seed": self.seed, "status": self.status, "message": self.message}

    def summary_lines(self) -> list:
        """The posterior's medians, intervals, diagnostics and priors, one line each."""
        lines = []
        for name, v in self.parameter_intervals().items():
            lo, hi = v["interval"]
            lines.append(f"{name}: median {v['median']:.5g}, {100 * LEVEL:g} % credible "
                         f"[{lo:.5g}, {hi:.5g}]")
        tau = ", ".join(f"{c} {t:.3g}" for c, t in self.autocorr_time.items())
        lines += [f"chain: {self.n_walkers} walkers × {self.n_steps} steps (burn-in "
                  f"{self.burn}), acceptance {self.acceptance_fraction:.2f}, τ: {tau}, "
                  f"ESS ≥ {min(self.ess.values()):.0f}",
                  "priors: " + "; ".join(f"{k} {v}" for k, v in self.priors.items())]
        return lines + ([] if self.ok else [f"Warning: {self.message}"])


#: What each coordinate's uniform prior is over, for the stated priors.
MEANING = {"phi_deg": "degrees", "ln_ell": "ℓ in the unit of H",
           "m": "m = μτ/(1+μτ)", "ln_s": "s the scatter of ln H"}


def _run(log_like, box, start, scale, fixed, tau, seed, walkers, max_steps):
    """Sample ``log_like`` (full coordinates) under the uniform ``box`` over the free ones
    (``walkers``, ``max_steps``: None for :data:`WALKERS`, :data:`MAX_STEPS`)."""
    emcee = require_emcee("the posterior")
    walkers, max_steps = walkers or WALKERS, max_steps or MAX_STEPS
    free = [c for c in COORDS if c not in fixed]
    lo, hi = (np.array([box[c][k] for c in free]) for k in (0, 1))
    full = np.array([fixed.get(c, 0.0) for c in COORDS])
    idx = [COORDS.index(c) for c in free]

    def log_prob(x):
        if np.any(x < lo) or np.any(x > hi):
            return -np.inf
        full[idx] = x
        value = log_like(full)
        return value if math.isfinite(value) else -np.inf

    rng = np.random.default_rng(seed)
    p0 = np.array([start[c] for c in free]) + np.array([scale[c] for c in free]) * \
        rng.standard_normal((walkers, len(free)))
    p0 = np.clip(p0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
    # Differential-evolution moves: τ about a third of the stretch move's on these posteriors.
    moves = [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
    sampler = emcee.EnsembleSampler(walkers, len(free), log_prob, moves=moves)
    state = emcee.State(p0, random_state=np.random.RandomState(seed).get_state())
    while True:
        state = sampler.run_mcmc(state, min(ROUND, max_steps - sampler.iteration))
        # Burn-in: the first quarter (walkers start near the optimum); τ from the rest
        # (tol=0: an estimate, never an exception).
        steps, burn = sampler.iteration, sampler.iteration // 4
        taus = np.nan_to_num(sampler.get_autocorr_time(discard=burn, tol=0), nan=steps)
        if steps - burn >= TAU_FACTOR * taus.max() or steps >= max_steps:
            break
    kept, samples = steps - burn, np.tile(full, (walkers * (steps - burn), 1))
    samples[:, idx] = sampler.get_chain(discard=burn, flat=True)
    long_enough = kept >= TAU_FACTOR * taus.max()
    message = (f"chain of {kept} steps after burn-in, {kept / taus.max():.0f} τ"
               + ("" if long_enough else
                  f": shorter than the {TAU_FACTOR} τ needed for reliable intervals at the "
                  f"{max_steps}-step cap (τ = {taus.max():.3g}); read the posterior as rough"))
    priors = {c: f"uniform on [{a:.6g}, {b:.6g}] ({MEANING[c]})" for c, (a, b) in box.items()}
    priors["m"] += f", τ = {tau:.6g}"
    return Posterior(samples, tuple(free), float(np.mean(sampler.acceptance_fraction)),
                     dict(zip(free, taus.tolist())),
                     dict(zip(free, (walkers * kept / taus).tolist())), steps, walkers, burn,
                     seed, priors, box, tau,
                     Status.CONVERGED if long_enough else Status.TOLERANCE_NOT_MET, message)


def _setup(fit, heights, phi_box, held=()):
    """Prior box, start, ball widths and held coordinates from a fit and its report."""
    rep, tau = fit.report, fit.tan_ref
    ln_mid = math.log(float(np.median(heights)))
    bounds = getattr(fit, "bounds", {"ell": (0.0, math.inf), "mu": (0.0, math.inf)})
    with np.errstate(divide="ignore"):
        ln_ell = np.log(bounds["ell"])
    box = {"phi_deg": phi_box, "ln_ell": (max(ln_mid - math.log(ELL_SPAN), ln_ell[0]),
                                          min(ln_mid + math.log(ELL_SPAN), ln_ell[1])),
           "m": tuple(mu_to_m(mu, tau) for mu in bounds["mu"]),
           "ln_s": tuple(map(math.log, SCATTER_BOX))}
    m = mu_to_m(fit.mu, tau)
    start = {"phi_deg": rep.coulomb_angle_deg, "ln_ell": math.log(fit.ell),
             "m": min(max(m, box["m"][0] + 0.02), box["m"][1] - 0.02)}
    se = {"phi_deg": rep.coulomb_angle_stderr_deg, "ln_ell": rep.ell_stderr / rep.ell}
    # A ball a tenth of the errors (1e-3 without them: separable outcomes); m, ln s fixed.
    scale = {c: 0.1 * v if math.isfinite(v) and v > 0 else 1e-3 for c, v in se.items()}
    scale.update(m=0.01, ln_s=0.05)
    names = {"phi": "phi_deg", "ell": "ln_ell", "mu": "m"}
    fixed = {names[k]: dict(start, m=m)[names[k]] for k in held}
    return box, start, scale, fixed


def sample_table(fit, hstop, *, seed: int = 1, walkers: int | None = None,
                 max_steps: int | None = None) -> Posterior:
    """The posterior of (Φ, ln ℓ, m, ln s) for an H_stop table's :class:`IdentifiableFit`.

    Likelihood: ln H_data ~ N(ln H_stop(θ; Φ, ℓ, μ), (s/w)²), ``w`` the fit's weights (H/σ
    with σ, then s scales the given errors; else ones). ``hstop``: the data, shape (n,).
    """
    log_data, w, tau, theta = np.log(hstop), fit.weights, fit.tan_ref, fit.theta_rad
    box, start, scale, fixed = _setup(fit, hstop, fit.bounds["phi"], fit.report.fixed or ())
    start["ln_s"] = math.log(min(max(1.0 if fit.weighted else fit.rms, 2e-3), 5.0))
    log_w = float(np.sum(np.log(w)))

    def log_like(y):
        r = log_hstop_model(theta, math.radians(y[0]), math.exp(y[1]), m_to_mu(y[2], tau))
        r = w * (r - log_data) / math.exp(y[3])
        return log_w - r.size * y[3] - 0.5 * float(r @ r)

    return _run(log_like, box, start, scale, fixed, tau, seed, walkers, max_steps)


def sample_outcomes(fit, theta_deg, H, flows, *, seed: int = 1, walkers: int | None = None,
                    max_steps: int | None = None) -> Posterior:
    """The posterior of (Φ, ln ℓ, m, ln s) for flow/arrest outcomes (the probit likelihood,
    s its scatter), from their :class:`OutcomesFit`."""
    flows = np.asarray(flows, dtype=bool)
    box, start, scale, fixed = _setup(fit, H, (0.5, float(np.min(np.asarray(theta_deg)[flows]))),
                                      fit.report.fixed or ())
    start["ln_s"] = math.log(min(max(fit.scatter, 2e-3), 5.0))
    lik = ProbitLikelihood(theta_deg, H, flows, fit.tan_ref)

    def log_like(y):
        return lik.log_likelihood(math.radians(y[0]), math.exp(y[1]), m_to_mu(y[2], fit.tan_ref),
                                  math.exp(y[3]))

    return _run(log_like, box, start, scale, fixed, fit.tan_ref, seed, walkers, max_steps)
