"""Coverage of the fit's 95 % intervals on synthetic truth.

For each scenario (Φ, ℓ, μ), noisy tables are drawn from the exact STZ closed form: 15 angles
from Φ + 0.7° to Φ + 12°, lognormal noise of 3 % (ln H_data = ln H + 0.03 ε). Each table is
fitted with ``fit_identifiable`` (unknown σ), and the profile-likelihood intervals of
``parameter_intervals()`` are checked against the truth. Printed per scenario and parameter:
coverage (with its binomial standard error), the mean bias (Φ in degrees, ℓ relative), the
median interval width, how many fits land at a μ limit, and the pointwise band's coverage of
the true H_stop at the 15 angles. The goal: 93–97 % for Φ, ℓ and μ in every scenario, both
μ limits included.

Run from the repository root: ``python benchmarks/fit_coverage.py`` (200 tables per scenario)
or ``--quick`` (40 tables, for iteration); ``--tables N`` sets the number.
"""

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stzgran.fitting import fit_identifiable, log_hstop_model, mu_to_m  # noqa: E402

#: (Φ degrees, ℓ, μ): interior μ near the μ → 0 side, both limits, an interior μ.
SCENARIOS = [(21.0, 1.3, 0.5), (21.0, 1.3, 0.0), (25.0, 0.7, math.inf), (25.0, 0.7, 3.0)]
N_ANGLES, NOISE, GOAL = 15, 0.03, (0.93, 0.97)


def run(phi, ell, mu, n_tables, rng):
    theta = np.linspace(phi + 0.7, phi + 12.0, N_ANGLES)
    log_true = log_hstop_model(np.radians(theta), math.radians(phi), ell, mu)
    hits = {"Φ": 0, "ℓ": 0, "μ": 0}
    bias = {"Φ": [], "ℓ": []}
    width = {"Φ": [], "ℓ": []}
    band, at_limit, failed = [], 0, 0
    for _ in range(n_tables):
        h = np.exp(log_true + NOISE * rng.standard_normal(N_ANGLES))
        fit = fit_identifiable(theta, h)
        if not fit.ok:
            failed += 1
        iv = fit.parameter_intervals()
        at_limit += fit.report.limit is not None
        for key, name, truth in (("Φ", "coulomb_angle_deg", phi), ("ℓ", "ell", ell)):
            lo, hi = iv[name]["interval"]
            hits[key] += lo <= truth <= hi
            value = iv[name]["value"]
            bias[key].append(value - truth if key == "Φ" else value / truth - 1.0)
            width[key].append(hi - lo if key == "Φ" else hi / lo)
        # μ compared in m = μτ/(1 + μτ), where both limits are finite numbers.
        lo, hi = (mu_to_m(x, fit.tan_ref) for x in iv["mu"]["interval"])
        hits["μ"] += lo <= mu_to_m(mu, fit.tan_ref) <= hi
        blo, bhi = fit.band(theta)
        band.append(np.mean((np.log(blo) <= log_true) & (log_true <= np.log(bhi))))
    return hits, bias, width, np.array(band), at_limit, failed


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="40 tables per scenario")
    ap.add_argument("--tables", type=int, default=None, help="tables per scenario")
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args()
    n = args.tables or (40 if args.quick else 200)
    rng = np.random.default_rng(args.seed)
    print(f"fit coverage: {n} tables per scenario, {N_ANGLES} angles Φ+0.7°…Φ+12°, "
          f"{100 * NOISE:g} % lognormal noise, unknown σ, 95 % intervals (goal "
          f"{100 * GOAL[0]:g}–{100 * GOAL[1]:g} %)")
    se = math.sqrt(0.95 * 0.05 / n)
    all_ok = True
    for phi, ell, mu in SCENARIOS:
        start = time.perf_counter()
        hits, bias, width, band, at_limit, failed = run(phi, ell, mu, n, rng)
        wall = time.perf_counter() - start
        mu_txt = "∞" if math.isinf(mu) else f"{mu:g}"
        print(f"\nscenario Φ = {phi:g}°, ℓ = {ell:g}, μ = {mu_txt}: {at_limit} of {n} fits at a "
              f"μ limit, {failed} not ok, {wall:.1f} s ({1e3 * wall / n:.0f} ms per table)")
        print(f"  {'param':<6}{'coverage':>10}{'± se':>8}{'mean bias':>12}{'median width':>15}")
        for key in ("Φ", "ℓ", "μ"):
            cov = hits[key] / n
            all_ok &= GOAL[0] <= cov <= GOAL[1]
            b = (f"{np.mean(bias[key]):+.4f}°" if key == "Φ" else
                 f"{100 * np.mean(bias[key]):+.2f} %" if key == "ℓ" else "")
            w = (f"{np.median(width[key]):.4f}°" if key == "Φ" else
                 f"×{np.median(width[key]):.3f}" if key == "ℓ" else "")
            print(f"  {key:<6}{100 * cov:>9.1f}%{100 * se:>7.1f}%{b:>12}{w:>15}")
        band_se = band.std() / math.sqrt(band.size)
        print(f"  band  {100 * band.mean():>9.1f}%{100 * band_se:>7.1f}%   (pointwise, "
              f"delta method, at the {N_ANGLES} angles)")
    print(f"\nevery Φ, ℓ, μ coverage within {100 * GOAL[0]:g}–{100 * GOAL[1]:g} %: "
          f"{'yes' if all_ok else 'NO'}")


if __name__ == "__main__":
    main()
