"""Coverage of the posterior's 95 % credible intervals (stzgran fit --posterior) on synthetic
truth: 15 angles from Φ + 0.7° to Φ + 12°, 3 % lognormal noise, the issue-22 scenarios
including both μ limits. Prints, per scenario and parameter, the fraction of tables whose
credible interval holds the truth (goal 93–97 %; ± its binomial standard error), the median
bias, the fraction of chains ≥ 50 τ, and the time per table.

    python benchmarks/posterior_coverage.py            # 100 tables per scenario
    python benchmarks/posterior_coverage.py --quick    # 20 tables per scenario
    python benchmarks/posterior_coverage.py --tables 200 --scenario 1   # one scenario
"""

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stzgran.fitting import fit_identifiable  # noqa: E402
from stzgran.model import hstop_exact  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.posterior import sample_table  # noqa: E402

#: (Φ in degrees, ℓ, μ): interior μ, the μ → ∞ limit, the μ → 0 limit.
SCENARIOS = [(21.0, 1.3, 0.5), (25.0, 0.7, math.inf), (25.0, 0.7, 3.0), (22.0, 1.0, 0.0)]
NOISE = 0.03


def table(phi, ell, mu, rng):
    theta = np.linspace(phi + 0.7, phi + 12.0, 15)
    t, tp = np.tan(np.radians(theta)), math.tan(math.radians(phi))
    # The limits through their gain laws; finite μ through the closed form with its γ.
    if mu == 0.0:
        gain = (t / tp) ** 2
    elif math.isinf(mu):
        gain = t / tp
    else:
        gamma = 1.0 / (tp * math.tanh(mu * tp))
        h = hstop_exact(theta, STZParameters(gamma=gamma, mu=mu, ell=ell))
        return theta, h * np.exp(NOISE * rng.standard_normal(theta.size))
    q = np.sqrt(gain - 1.0)
    h = 2.0 * ell / q * np.arctan(1.0 / q)
    return theta, h * np.exp(NOISE * rng.standard_normal(theta.size))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--tables", type=int, default=None, help="tables per scenario")
    ap.add_argument("--scenario", type=int, action="append", help="index into SCENARIOS")
    args = ap.parse_args()
    n = args.tables or (20 if args.quick else 100)
    print(f"posterior 95 % credible coverage, {n} tables per scenario, {NOISE:.0%} noise")
    print(f"{'scenario (Φ, ℓ, μ)':<22}{'param':<20}{'coverage':>9}{'± se':>7}"
          f"{'median bias':>13}"
          f"{'≥50τ':>7}{'s/table':>9}")
    for k, (phi, ell, mu) in enumerate(SCENARIOS):
        if args.scenario and k not in args.scenario:
            continue
        rng = np.random.default_rng(100 + k)
        hits, bias, long_enough, start = {}, {}, 0, time.perf_counter()
        for i in range(n):
            theta, h = table(phi, ell, mu, rng)
            fit = fit_identifiable(theta, h)
            post = sample_table(fit, h, seed=i + 1)
            long_enough += post.ok
            truth = {"coulomb_angle_deg": phi, "ell": ell, "mu": mu, "scatter": NOISE}
            for name, v in post.parameter_intervals().items():
                lo, hi = v["interval"]
                hits.setdefault(name, []).append(lo <= truth[name] <= hi)
                if math.isfinite(truth[name]) and truth[name] > 0:
                    bias.setdefault(name, []).append(v["median"] / truth[name] - 1.0)
        per = (time.perf_counter() - start) / n
        label = f"({phi:g}, {ell:g}, {mu:g})"
        for name, h in hits.items():
            b = f"{100 * np.mean(bias[name]):+.1f} %" if name in bias else "—"
            se = 100 * math.sqrt(0.95 * 0.05 / n)
            print(f"{label:<22}{name:<20}{100 * np.mean(h):>8.1f}%{se:>6.1f}%{b:>13}"
                  f"{100 * long_enough / n:>6.0f}%{per:>9.2f}")
            label = ""


if __name__ == "__main__":
    main()
