"""The posterior of the STZ threshold fit by MCMC (emcee, ``stzgran[bayes]``) over :data:`COORDS`:
:func:`sample_table` (an H_stop table), :func:`sample_outcomes` (outcomes); docs/fit.md."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import gammainc, gammaincinv

from stzgran.fitting import LEVEL, ProbitLikelihood, log_hstop_model, m_to_mu, mu_to_m
from stzgran.status import InputError, Outcome, Status

#: Reported names, in coordinate order, and the coordinates sampled.
NAMES = ("coulomb_angle_deg", "ell", "mu", "scatter")
COORDS = ("phi_deg", "ln_ell", "m", "ln_s")
#: Walkers, steps per round, most steps; chains shorter than TAU_FACTOR τ are warned about.
WALKERS, ROUND, MAX_STEPS, TAU_FACTOR = 16, 1000, 16000, 50
#: Prior box: ℓ within a factor ELL_SPAN of the median height, s within SCATTER_BOX.
ELL_SPAN, SCATTER_BOX = 1e4, (1e-3, 10.0)
#: Posterior draws behind the predictive band; histogram bins of μ's interval in m.
BAND_DRAWS, HPD_BINS = 400, 20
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
    diagnostics per free coordinate, the ``priors`` as text, ``tan_ref`` τ of m."""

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
    sampler: str
    status: Status
    message: str

    def values(self) -> dict:
        """The samples in :data:`NAMES` units: Φ (degrees), ℓ, μ (inf at m = 1), s."""
        phi, ln_ell, m, ln_s = self.samples.T
        mu = np.vectorize(m_to_mu, otypes=[float])(m, self.tan_ref)
        return dict(zip(NAMES, (phi, np.exp(ln_ell), mu, np.exp(ln_s))))

    def parameter_intervals(self, level: float = LEVEL) -> dict:
        """name → {"value" (median), "median", "interval", "level", "interval_method"}:
        equal-tailed, but for a free μ the highest-density interval in m."""
        out, tail = {}, 1.0 - level
        for name, x in self.values().items():
            lo, med, hi = (float(v) for v in np.quantile(x, [0.5 * tail, 0.5, 1 - 0.5 * tail],
                                                         method="inverted_cdf"))
            method = "posterior quantiles (equal-tailed, MCMC)"
            if name == "mu" and "m" in self.free:
                # The highest-density interval in m, the sampled coordinate, from a histogram
                # of the draws: it reaches a μ limit when the bin at that end is in.
                m, (a, b) = self.samples[:, 2], self.box["m"]
                counts, edges = np.histogram(m, HPD_BINS, (a, b))
                order = np.argsort(-counts, kind="stable")
                keep = np.sort(order[: np.searchsorted(np.cumsum(counts[order]), level * m.size)
                                     + 1])
                inside = m[np.isin(np.digitize(m, edges[1:-1]), keep)]
                ends = (a if keep[0] == 0 else inside.min(),
                        b if keep[-1] == HPD_BINS - 1 else inside.max())
                lo, hi = (m_to_mu(e, self.tan_ref) for e in ends)
                method = "highest posterior density in m (MCMC)"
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
                "priors": self.priors, "sampler": self.sampler,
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


#: Each coordinate, for the stated priors and the corner figure's axes.
LABELS = {"phi_deg": "Φ (degrees)", "ln_ell": "ln ℓ (ℓ in the unit of H)", "m": "m = μτ/(1+μτ)",
          "ln_s": "ln s (s the scatter of ln H)"}


def _run(log_like, box, start, scale, fixed, tau, seed, draw=None):
    # Samples log_like under the uniform box, but for the coordinates of draw = (names,
    # fill(samples, rng)), which fill draws exactly.
    emcee = require_emcee("the posterior")
    walkers, max_steps = WALKERS, MAX_STEPS
    collapsed, fill = draw or ((), lambda samples, rng: None)
    free = [c for c in COORDS if c not in fixed]
    walk = [c for c in free if c not in collapsed]
    lo, hi = (np.array([box[c][k] for c in walk]) for k in (0, 1))
    full = np.array([fixed.get(c, 0.0) for c in COORDS])
    idx = [COORDS.index(c) for c in walk]

    def log_prob(x):
        if np.any(x < lo) or np.any(x > hi):
            return -np.inf
        full[idx] = x
        value = log_like(full)
        return value if math.isfinite(value) else -np.inf

    rng = np.random.default_rng(seed)
    p0 = np.array([start[c] for c in walk]) + np.array([scale[c] for c in walk]) * \
        rng.standard_normal((walkers, len(walk)))
    if "m" in walk:
        # Over-dispersed in m: from a ball about the optimum the walkers miss the plateau
        # towards a μ limit and τ is underestimated.
        p0[:, walk.index("m")] = rng.uniform(*start["m_range"], walkers)
    p0 = np.clip(p0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
    # Differential-evolution moves: τ about a third of the stretch move's on these posteriors.
    moves = [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
    sampler = emcee.EnsembleSampler(walkers, len(walk), log_prob, moves=moves)
    state = emcee.State(p0, random_state=np.random.RandomState(seed).get_state())
    while True:
        state = sampler.run_mcmc(state, min(ROUND, max_steps - sampler.iteration))
        # Burn-in: the first quarter; τ from the rest (tol=0: an estimate, never an exception).
        steps, burn = sampler.iteration, sampler.iteration // 4
        taus = np.nan_to_num(sampler.get_autocorr_time(discard=burn, tol=0), nan=steps)
        if steps - burn >= TAU_FACTOR * taus.max() or steps >= max_steps:
            break
    kept, samples = steps - burn, np.tile(full, (walkers * (steps - burn), 1))
    samples[:, idx] = sampler.get_chain(discard=burn, flat=True)
    fill(samples, rng)
    chains = samples[:, [COORDS.index(c) for c in free]].reshape(kept, walkers, -1)
    taus = np.nan_to_num(emcee.autocorr.integrated_time(chains, tol=0), nan=steps)
    long_enough = kept >= TAU_FACTOR * taus.max()
    message = (f"chain of {kept} steps after burn-in, {kept / taus.max():.0f} τ"
               + ("" if long_enough else
                  f": shorter than the {TAU_FACTOR} τ needed for reliable intervals at the "
                  f"{max_steps}-step cap (τ = {taus.max():.3g}); read the posterior as rough"))
    priors = {c: f"uniform on [{a:.6g}, {b:.6g}] in {LABELS[c]}" for c, (a, b) in box.items()}
    priors["m"] += f", τ = {tau:.6g}"
    how = f"emcee: DE 0.8, DE snooker 0.2 moves over {', '.join(walk)}" + (
        f"; {', '.join(collapsed)} drawn from their exact conditionals" if collapsed else "")
    return Posterior(samples, tuple(free), float(np.mean(sampler.acceptance_fraction)),
                     dict(zip(free, taus.tolist())),
                     dict(zip(free, (walkers * kept / taus).tolist())), steps, walkers, burn,
                     seed, priors, box, tau, how,
                     Status.CONVERGED if long_enough else Status.TOLERANCE_NOT_MET, message)


def _setup(fit, heights, phi_box):  # prior box, start, ball widths and held coordinates
    rep, tau, held = fit, fit.tan_ref, fit.fixed or ()
    ln_mid = math.log(float(np.median(heights)))
    bounds = getattr(fit, "bounds", {"ell": (0.0, math.inf), "mu": (0.0, math.inf)})
    with np.errstate(divide="ignore"):
        ln_ell = np.log(bounds["ell"])
    box = {"phi_deg": phi_box, "ln_ell": (max(ln_mid - math.log(ELL_SPAN), ln_ell[0]),
                                          min(ln_mid + math.log(ELL_SPAN), ln_ell[1])),
           "m": tuple(mu_to_m(mu, tau) for mu in bounds["mu"]),
           "ln_s": tuple(map(math.log, SCATTER_BOX))}
    start = {"phi_deg": rep.coulomb_angle_deg, "ln_ell": math.log(fit.ell),
             "m": mu_to_m(fit.mu, tau)}
    se = {"phi_deg": rep.coulomb_angle_stderr_deg, "ln_ell": rep.ell_stderr / rep.ell}
    # A ball a tenth of the errors (1e-3 without them: separable outcomes); m spread in _run.
    scale = {c: 0.1 * v if math.isfinite(v) and v > 0 else 1e-3 for c, v in se.items()}
    scale.update(m=0.0, ln_s=0.05)
    start["m_range"] = tuple(mu_to_m(mu, tau) for mu in rep.mu_interval)
    names = {"phi": "phi_deg", "ell": "ln_ell", "mu": "m"}
    fixed = {names[k]: start[names[k]] for k in held}
    return box, start, scale, fixed


def sample_table(fit, hstop, *, seed: int = 1) -> Posterior:
    """The posterior of (Φ, ln ℓ, m, ln s) for an H_stop table's :class:`IdentifiableFit`.

    Likelihood: ln H_data ~ N(ln H_stop(θ; Φ, ℓ, μ), (s/w)²), ``w`` the fit's weights (H/σ
    with σ, then s scales the given errors; else ones). ``hstop``: the data, shape (n,).
    """
    log_data, w2, tau, theta = np.log(hstop), fit.weights**2, fit.tan_ref, fit.theta_rad
    box, start, scale, fixed = _setup(fit, hstop, fit.bounds["phi"])
    # ln ℓ (additive in ln H; walked if held, or if Φ and μ both are) and ln s are integrated
    # out, then drawn from their conditionals: the chain walks (Φ, m) alone, where it mixes.
    held = "ln_ell" in fixed or {"phi_deg", "m"} <= set(fixed)
    s_lo, s_hi = np.exp(box["ln_s"])
    k = 0.5 * (len(hstop) - (not held))
    seen = {}

    def log_like(y):
        r = log_data - log_hstop_model(theta, math.radians(y[0]), 1.0, m_to_mu(y[2], tau))
        c = y[1] if held else float(w2 @ r) / float(w2.sum())
        rss = float(w2 @ (r - c) ** 2)
        # ∫ s^(−2k−1) exp(−rss/2s²) ds over the s box, up to a constant.
        mass = gammainc(k, 0.5 * rss / s_lo**2) - gammainc(k, 0.5 * rss / s_hi**2)
        seen[tuple(y[:3])] = c, rss
        return -k * math.log(rss) + math.log(mass) if mass > 0 else -math.inf

    def fill(samples, rng):
        c, rss = np.array([seen[tuple(y[:3])] for y in samples]).T
        u = rng.uniform(gammainc(k, 0.5 * rss / s_hi**2), gammainc(k, 0.5 * rss / s_lo**2))
        s = np.sqrt(0.5 * rss / gammaincinv(k, u))
        samples[:, 3] = np.log(s)
        if not held:
            samples[:, 1] = c + s / math.sqrt(w2.sum()) * rng.standard_normal(len(s))

    draw = (("ln_s",) if held else ("ln_ell", "ln_s"), fill)
    return _run(log_like, box, start, scale, fixed, tau, seed, draw)


def sample_outcomes(fit, theta_deg, H, flows, *, seed: int = 1) -> Posterior:
    """The posterior of (Φ, ln ℓ, m, ln s) for flow/arrest outcomes (the probit likelihood,
    s its scatter), from their :class:`OutcomesFit`."""
    flows = np.asarray(flows, dtype=bool)
    box, start, scale, fixed = _setup(fit, H, (0.5, float(np.min(np.asarray(theta_deg)[flows]))))
    start["ln_s"] = math.log(min(max(fit.scatter, 2e-3), 5.0))
    lik = ProbitLikelihood(theta_deg, H, flows, fit.tan_ref)

    def log_like(y):
        return lik.log_likelihood(math.radians(y[0]), math.exp(y[1]), m_to_mu(y[2], fit.tan_ref),
                                  math.exp(y[3]))

    return _run(log_like, box, start, scale, fixed, fit.tan_ref, seed)
