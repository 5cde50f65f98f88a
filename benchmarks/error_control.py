"""Coverage study of the error-controlled profile solver against the independent reference.

For θ ∈ {18, 20, 24, 30, 45, 60}°, H/H_stop ∈ {1 + 1e-6, …, 1e4} and three parameter sets
(the paper's; an extreme one, γ = 50, μ = 0.2, ℓ = 0.1; a strongly stress-sensitive one,
γ = 5, μ = 2, ℓ = 2), each case is solved by ``controlled_profile`` at the given rtol and
by :func:`stzgran.solvers.reference.reference_profile` (REFERENCE_DIGITS digits). Printed per case: the actual
relative error of u(H), T(0), Δ(0) (the worst of the three), the estimate of that same
quantity and the largest estimate, the status, the levels and the wall time. Then:

* coverage: the fraction of (case, quantity) pairs with actual ≤ estimate (must be 100 %);
* the fraction of cases where rtol was met;
* the cost of the adaptive solve against a fixed-N solve of equal achieved accuracy: the
  plain solver of ``stzgran.solvers.steady`` (no extrapolation, the previous default) at
  the N where its worst error of the three reaches the adaptive one, N found by doubling
  from 1000 and measured in the same run (cases where no N ≤ 64000 reaches it are counted
  as "fixed N cannot"). Angles at or below a set's Coulomb angle are skipped (no flow).

Run from the repository root: ``python benchmarks/error_control.py [--quick] [--rtol R]``
(full: ~10 min on one core; --quick: 24° and 45°, five ratios, ~1 min).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stzgran.solvers.steady import FIELDS, SCALARS, controlled_profile, steady_profile  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.model import coulomb_angle, hstop_exact
from stzgran.solvers.reference import reference_profile  # noqa: E402

THETAS = (18.0, 20.0, 24.0, 30.0, 45.0, 60.0)
RATIOS = (1 + 1e-6, 1 + 1e-5, 1 + 1e-4, 1.001, 1.01, 1.1, 1.5, 2.0, 5.0, 20.0, 1e3, 1e4)
QUICK_THETAS = (24.0, 45.0)
QUICK_RATIOS = (1 + 1e-5, 1.001, 1.1, 5.0, 1e3)
SETS = {"paper": STZParameters(),
        "extreme (γ=50, μ=0.2, ℓ=0.1)": STZParameters(gamma=50.0, mu=0.2, ell=0.1),
        "stress-sensitive (γ=5, μ=2, ℓ=2)": STZParameters(gamma=5.0, mu=2.0, ell=2.0)}
#: The fixed-N search for the equal-accuracy comparison starts here and stops beyond …
FIXED_START, FIXED_MAX = 1000, 64000


def _values(prof):
    return np.array([prof.u[-1], prof.T[0], prof.Delta[0]])


#: Digits asked of the reference. Its ladder is set by the scalars, so its fields lag:
#: near the surface of 10³–10⁴ H_stop layers they were 6.7e-10 off at 12 digits (30°,
#: γ = 5, μ = 2, ℓ = 2) and 1.1e-11 at 13 (20°, 10⁴ H_stop, paper parameters), against
#: 1.7e-13 at 14, where the spectral solver at two rtols agrees with it; the profiles'
#: coverage at rtol 1e-8 would read the lag as the solver's error.
REFERENCE_DIGITS = 14


def profile_error(prof, ref):
    """max over FIELDS (the profiles' estimate's) of max-norm |solver − reference| over
    max-norm |reference|."""
    # At the depths the solver used (the spectral points reach H − y ~ 1e-18, which y
    # itself no longer resolves), else H − y.
    depth = prof.extra.get("depth", prof.H - prof.y)
    exact = ref.fields(prof.y, depth)
    worst = 0.0
    for name in FIELDS:
        mine = getattr(prof, name)
        scale = float(np.max(np.abs(exact[name])))
        worst = max(worst, float(np.max(np.abs(mine - exact[name]))) / scale)
    return worst


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def fixed_equal_accuracy(theta, H, params, target, exact):
    """(N, seconds) of the plain solver at the first doubling from FIXED_START whose worst
    error of the three is ≤ target; (None, seconds of the last try) if none ≤ FIXED_MAX."""
    N = FIXED_START
    while N <= FIXED_MAX:
        prof, dt = _timed(lambda: steady_profile(theta, H, params, N))
        if prof.flows and np.max(np.abs(_values(prof) / exact - 1)) <= target:
            return N, dt
        N *= 2
    return None, dt


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--no-cost", action="store_true", help="skip the fixed-N comparison")
    args = ap.parse_args()
    thetas = QUICK_THETAS if args.quick else THETAS
    ratios = QUICK_RATIOS if args.quick else RATIOS
    print(f"rtol = {args.rtol:g}; reference: stzgran.solvers.reference "
          f"({REFERENCE_DIGITS} digits)")
    pairs = covered = cases = met = 0
    profile_pairs = profile_covered = 0
    worst_profile_cover = 0.0
    cost_ratios, cannot, worst_cover = [], 0, 0.0
    for set_name, params in SETS.items():
        phi = coulomb_angle(params)
        print(f"\n{set_name}: Coulomb angle {phi:.4f}°")
        print(f"  {'θ':>4s} {'H/Hs':>10s} {'H':>11s} {'actual':>8s} {'estim.':>8s} "
              f"{'max est':>8s} {'status':>18s} {'levels':>16s} {'time s':>7s} {'fixed N':>8s} "
              f"{'cost×':>6s} {'prof act':>8s} {'scheme':>10s}")
        for theta in thetas:
            if theta <= phi:
                print(f"  {theta:4g}  skipped: at or below the Coulomb angle (no flow)")
                continue
            hs = float(hstop_exact(theta, params))
            for ratio in ratios:
                H = ratio * hs
                ref = reference_profile(theta, H, params, digits=REFERENCE_DIGITS)
                exact = np.array([ref.u_surface, ref.T_base, ref.Delta_base])
                ctl, dt = _timed(lambda: controlled_profile(theta, H, params, args.rtol))
                cases += 1
                if not ctl.estimate:
                    print(f"  {theta:4g} {ratio:10.6g} {H:11.5g}  failed: {ctl.profile.status} "
                          f"({ctl.profile.message})")
                    continue
                actual = np.abs(_values(ctl.profile) / exact - 1)
                est = np.array([ctl.estimate[k] for k in SCALARS])
                ok = actual <= est
                pairs += ok.size
                covered += int(ok.sum())
                worst_cover = max(worst_cover, float(np.max(actual / est)))
                prof_actual = profile_error(ctl.profile, ref)
                prof_ok = prof_actual <= ctl.estimate["profiles"]
                profile_pairs += 1
                profile_covered += int(prof_ok)
                worst_profile_cover = max(worst_profile_cover,
                                          prof_actual / ctl.estimate["profiles"])
                met += ctl.ok
                k = int(np.argmax(actual))
                fixed = ""
                ratio_cost = ""
                if not args.no_cost:
                    N_eq, t_eq = fixed_equal_accuracy(theta, H, params,
                                                      max(float(np.max(actual)), 1e-15), exact)
                    if N_eq is None:
                        cannot += 1
                        fixed = f">{FIXED_MAX}"
                    else:
                        cost_ratios.append(dt / t_eq)
                        fixed, ratio_cost = str(N_eq), f"{dt / t_eq:.2f}"
                levels = "/".join(str(n) for n in ctl.levels)
                print(f"  {theta:4g} {ratio:10.6g} {H:11.5g} {actual[k]:8.1e} {est[k]:8.1e} "
                      f"{max(ctl.estimate.values()):8.1e} {ctl.profile.status:>18s} "
                      f"{levels:>16s} {dt:7.3f} {fixed:>8s} {ratio_cost:>6s}"
                      + f" {prof_actual:8.1e} {ctl.scheme:>10s}"
                      + ("" if ok.all() else "   NOT COVERED")
                      + ("" if prof_ok else "   PROFILES NOT COVERED"))
    print(f"\ncoverage (actual ≤ estimate, u(H), T(0), Δ(0) of every case): "
          f"{covered}/{pairs} = {100.0 * covered / max(pairs, 1):.1f} %; largest actual/estimate "
          f"{worst_cover:.2f}")
    print(f"coverage of the profiles (actual ≤ estimate, max-norm of every field): "
          f"{profile_covered}/{profile_pairs} = "
          f"{100.0 * profile_covered / max(profile_pairs, 1):.1f} %; largest actual/estimate "
          f"{worst_profile_cover:.2f}")
    print(f"rtol {args.rtol:g} met: {met}/{cases} = {100.0 * met / max(cases, 1):.1f} % of cases")
    if cost_ratios:
        r = np.array(cost_ratios)
        print(f"adaptive / fixed-N time at equal achieved accuracy ({r.size} cases): median "
              f"{np.median(r):.2f}, max {r.max():.2f}; fraction ≤ 3: "
              f"{100.0 * np.mean(r <= 3):.0f} %; fixed N cannot reach the adaptive accuracy "
              f"with N ≤ {FIXED_MAX} in {cannot} cases")


if __name__ == "__main__":
    main()
