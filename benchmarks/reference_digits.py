"""Digits of the independent reference solver (stzgran.solvers.reference), three kinds of evidence.

1. Settling: u(H), T(0), Δ(0) at each rung of the Nyström ladder (p nodes per element),
   for a few cases, with the estimate and the wall time of the whole solve.
2. Independence: the Nyström route against scipy solve_bvp on the ODE form (another
   discretisation, variable and mesh: the peer, stzgran.solvers.peer, at tolerance
   PEER_TOL): relative differences; "agree" means difference ≤ the Nyström estimate plus
   PEER_AGREE / min(1, H/H_stop − 1) (near H_stop the plain ODE form loses digits as
   1/(H/H_stop − 1): ψ − ζφ is then a small difference of O(1) terms).
3. Threshold: near H_stop, b/(A κ1 − 1) extrapolated to H → H_stop (quadratic through
   H/H_stop − 1 = 1e-6, 2e-6, 3e-6), against the first-order perturbation coefficient computed by adaptive
   quadrature (scipy quad) of the exact threshold mode.
4. Coverage: every θ × H/H_stop case of the grid for several parameter sets: how many
   reach the asked digits, the largest estimate, the largest and median wall time, and
   how many agree with a second ladder on another mesh family (OTHER_LADDER) within the
   sum of the two estimates (the worst difference / that sum is printed).

Run from the repository root: ``python benchmarks/reference_digits.py`` (about 4 min on
one core; ``--quick`` skips the coverage sweep and most solve_bvp cases, ~30 s).
"""

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

# One BLAS thread: the machine is shared, and a threaded LAPACK call spinning on a busy
# core costs more than it saves at these sizes (N ≤ ~700). Set before numpy is imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.model import coulomb_angle, hstop_exact, linear_gain, stress_ratio
from stzgran.solvers.peer import peer_profile  # noqa: E402
from stzgran.status import InputError
from stzgran.solvers.reference import reference_profile  # noqa: E402

KEYS = ("u_surface", "T_base", "Delta_base")
LABELS = ("u(H)", "T(0)", "Δ(0)")
PARAMETER_SETS = {
    "paper (10.23, 0.98, 0.99)": STZParameters(),
    "(5, 2, 1.5)": STZParameters(gamma=5.0, mu=2.0, ell=1.5),
    "(2, 1, 0.3)": STZParameters(gamma=2.0, mu=1.0, ell=0.3),
    "(20, 0.5, 5)": STZParameters(gamma=20.0, mu=0.5, ell=5.0),
    "(50, 0.2, 0.1)": STZParameters(gamma=50.0, mu=0.2, ell=0.1),
}
THETAS = (18.0, 20.0, 24.0, 30.0, 45.0, 60.0)
RATIOS = (1 + 1e-6, 1 + 1e-5, 1 + 1e-4, 1.001, 1.01, 1.1, 1.5, 2.0, 5.0, 20.0, 1e3, 1e4)
DIGITS = 12
#: A second ladder on another mesh family (finer surface grading, coarser base grading).
OTHER_LADDER = ((14, 0.5, 1.3), (20, 0.5, 1.3))
#: solve_bvp tolerance of the peer, and the agreement asked of it (10 × its tolerance).
PEER_TOL = 1e-9
PEER_AGREE = 1e-8


def threshold_coefficient(theta_deg, params: STZParameters) -> float:
    """lim b/(A κ1 − 1) as H → H_stop, from first-order perturbation theory.

    Projecting (2) on e1 with χ → 0 and δ ≈ β τ^{2/3} (b → 0) gives
    b/(A κ1 − 1) → ∫ e1² dy / ∫ e1 (γζκ1 e1)^{5/3} τ^{2/3}/(g c) dy at H = H_stop, with
    κ1 = 1/A there. Evaluated by adaptive quadrature (scipy quad, H − y = w³ removing the
    g ∝ (H − y)^{1/3} singularity): independent of the Nyström discretisation, a check of
    :func:`reference_profile` near the threshold (the tests load it from here).
    """
    from scipy.integrate import quad

    zeta = float(stress_ratio(theta_deg))
    A = float(linear_gain(zeta, params))
    H = float(hstop_exact(theta_deg, params))
    if not math.isfinite(H):
        raise InputError(f"θ = {theta_deg:g}° is at or below the Coulomb angle: no threshold")
    k = 2.0 * math.sqrt(A - 1.0) / (2.0 * params.ell)   # kℓ = q at the threshold
    mz = params.mu * zeta
    coef = params.E0 * (math.sin(math.radians(theta_deg)) / params.alpha) ** (1.0 / 3.0)
    mode = quad(lambda w: 3.0 * w * math.cos(k * (0.5 * H - w ** 3)) ** (8.0 / 3.0) / coef,
                0.0, H ** (1.0 / 3.0), epsabs=0.0, epsrel=1e-13, limit=200)[0]
    norm = 0.5 * H + math.sin(k * H) / (2.0 * k)
    return norm * math.cosh(mz) / ((params.gamma * zeta / A) ** (5.0 / 3.0)
                                   * math.tanh(mz) ** (2.0 / 3.0) * mode)


def timed(f, *a, **k):
    t0 = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t0


def settling(cases):
    print("## 1. Digits settling along the Nyström ladder\n")
    for name, theta, ratio in cases:
        params = PARAMETER_SETS[name]
        H = ratio * hstop_exact(theta, params)
        res, dt = timed(reference_profile, theta, H, params, digits=DIGITS)
        print(f"{name}, θ = {theta:g}°, H/H_stop = {ratio:.10g} (H = {H:.10g}): "
              f"status {res.status}, {dt:.2f} s\n")
        print("| p | N | " + " | ".join(LABELS) + " |")
        print("|---|---|" + "---|" * len(KEYS))
        for rung in res.ladder:
            print(f"| {rung['p']} | {rung['N']} | "
                  + " | ".join(f"{rung[k]:.16e}" for k in KEYS) + " |")
        print("| estimate | | " + " | ".join(f"{res.error_estimate[k]:.1e}" for k in KEYS)
              + " |\n")


def independence(cases):
    print("## 2. Nyström against solve_bvp (ODE form)\n")
    print("| parameters | θ | H/H_stop | " + " | ".join(f"{lab} rel. diff" for lab in LABELS)
          + " | Nyström est. (max) | agree | bvp nodes | t Nyström | t bvp |")
    print("|---|---|---|" + "---|" * (len(KEYS) + 5))
    agree_all = True
    for name, theta, ratio in cases:
        params = PARAMETER_SETS[name]
        H = ratio * hstop_exact(theta, params)
        nys, tn = timed(reference_profile, theta, H, params, digits=DIGITS)
        bvp, tb = timed(peer_profile, theta, H, params, PEER_TOL)
        if bvp["status"] != 0:
            print(f"| {name} | {theta:g} | {ratio:.10g} | solve_bvp: {bvp['message']} |")
            agree_all = False
            continue
        diffs = [abs(bvp[k] / getattr(nys, k) - 1.0) for k in KEYS]
        allowed = PEER_AGREE / min(1.0, ratio - 1.0)
        ok = all(d <= nys.error_estimate[k] + allowed for d, k in zip(diffs, KEYS))
        agree_all &= ok
        print(f"| {name} | {theta:g} | {ratio:.10g} | " + " | ".join(f"{d:.1e}" for d in diffs)
              + f" | {max(nys.error_estimate.values()):.1e} | {'yes' if ok else 'NO'} | "
              f"{bvp['nodes']} | {tn:.2f} s | {tb:.1f} s |")
    print(f"\nall cases agree within the estimates: {'yes' if agree_all else 'NO'}\n")


def threshold(cases):
    print("## 3. Amplitude at the threshold: b/(A κ1 − 1) as H → H_stop\n")
    print("| parameters | θ | extrapolated (quadratic in A κ1 − 1, from H/H_stop − 1 = 1, 2, "
          "3e-6) | first-order quadrature | rel. diff |")
    print("|---|---|---|---|---|")
    for name, theta in cases:
        params = PARAMETER_SETS[name]
        hs = hstop_exact(theta, params)
        d, q = [], []
        for eps in (1e-6, 2e-6, 3e-6):
            res = reference_profile(theta, hs * (1 + eps), params, digits=DIGITS)
            d.append(res.defect)
            q.append(res.b / res.defect)
        # Lagrange extrapolation of the quadratic through the three points to defect = 0.
        extrap = sum(q[i] * math.prod(d[j] / (d[j] - d[i]) for j in range(3) if j != i)
                     for i in range(3))
        exact = threshold_coefficient(theta, params)
        print(f"| {name} | {theta:g} | {extrap:.15g} | {exact:.15g} | "
              f"{abs(extrap / exact - 1):.1e} |")
    print()


def coverage():
    print(f"## 4. Coverage: every case asked to {DIGITS} digits\n")
    print("| parameters | Φ (°) | cases | converged | max estimate | max time | median time | "
          "within estimates of the other ladder | worst diff / estimates |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, params in PARAMETER_SETS.items():
        phi = coulomb_angle(params)
        thetas = [th for th in THETAS if th > phi + 0.05]
        if not thetas or thetas[0] > 20.0:
            # Add an angle close to the Coulomb angle, where the base layer is longest.
            thetas = sorted({round(phi + 0.5, 2), *thetas})
        est, times, ok, n, covered, worst = [], [], 0, 0, 0, 0.0
        for theta in thetas:
            hs = hstop_exact(theta, params)
            for ratio in RATIOS:
                res, dt = timed(reference_profile, theta, ratio * hs, params, digits=DIGITS)
                n += 1
                ok += res.ok
                est.append(max(res.error_estimate.values()))
                times.append(dt)
                other = reference_profile(theta, ratio * hs, params, digits=15,
                                          ladder=OTHER_LADDER)
                ratios = [abs(getattr(res, k) / getattr(other, k) - 1.0)
                          / (res.error_estimate[k] + other.error_estimate[k]) for k in KEYS]
                covered += max(ratios) <= 1.0
                worst = max(worst, *ratios)
        print(f"| {name} | {phi:.4f} | {n} | {ok} | {max(est):.1e} | {max(times):.2f} s | "
              f"{statistics.median(times):.2f} s | {covered} | {worst:.2f} |")
    print()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the coverage sweep")
    args = parser.parse_args()
    paper = "paper (10.23, 0.98, 0.99)"
    print(f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}; digits asked: {DIGITS}\n")
    settling([(paper, 24.0, 1 + 1e-6), (paper, 24.0, 2.0), (paper, 24.0, 1e4),
              ("(50, 0.2, 0.1)", 30.0, 1e3)])
    bvp_cases = [(paper, 24.0, 1.01), (paper, 24.0, 2.0), (paper, 30.0, 20.0)]
    if not args.quick:
        bvp_cases += [(paper, 24.0, 1 + 1e-4), (paper, 18.0, 1.1), (paper, 60.0, 5.0),
                      (paper, 24.0, 1e3), ("(5, 2, 1.5)", 45.0, 2.0),
                      ("(2, 1, 0.3)", 60.0, 1.5), ("(20, 0.5, 5)", 30.0, 20.0),
                      ("(50, 0.2, 0.1)", 30.0, 1.1)]
    independence(bvp_cases)
    threshold([(paper, 18.0), (paper, 24.0), (paper, 60.0), ("(50, 0.2, 0.1)", 30.0),
               ("(2, 1, 0.3)", 45.0)])
    if not args.quick:
        coverage()


if __name__ == "__main__":
    main()
