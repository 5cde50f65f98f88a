"""Does every ``hstop`` method's ``rel_error_estimate`` cover its actual error, and what does
meeting the default rtol cost?

Four parameter sets: the paper's fit and the three sets of issue 21 (γ = 6, μ = 1.7,
ℓ = 2.3; γ = 3, μ = 5, ℓ = 0.3; γ = 50, μ = 0.2, ℓ = 0.1). θ runs over Φ + 0.01° … 89.9°:
offsets above Φ spaced geometrically (dense near Φ, where H_stop diverges) plus the steep
angles 88°, 89°, 89.5°, 89.8°, 89.9°. The methods: ``exact``, ``linear`` and ``nonlinear``
(each angle alone, ``hstop_at``, and inside a sweep, ``hstop_sweep``, which starts each
bracket search from the previous angle), ``linear`` again at rtol 1e-12 (the rounding
floor), and ``dynamic`` on a few angles per set (each up to its 60 s budget).

The reference is the closed form in 40-digit arithmetic (mpmath): for the meshed methods
an independent truth (they never evaluate it); for ``exact`` the same formula, so its
column is its rounding error only. Printed per (set, method): angles, how many estimates
cover the error (every row with a number, marked ones too: must be 100 %), how many meet
rtol (status ok), the worst error/estimate, the largest error, time and evaluations;
then every refusal (a guard before any work), failure (a SolverError) and time-budget
stop; then the cost of the default adaptive N against a fixed-N sweep (N never raised),
the 19:89:5 sweep of the nonlinear method and the default sweep of the linear one at
γ = 5, on each set.

Run from the repository root: ``python benchmarks/hstop_coverage.py`` (about 10–20
minutes on a shared 2-core machine, most of it the dynamic method); ``--quick`` (about a
minute) has fewer angles and two dynamic points. Exit 1 if any estimate misses.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import mpmath
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stzgran.model import MAX_MU_ZETA, coulomb_angle  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.solvers import thresholds  # noqa: E402
from stzgran.solvers.threshold_methods import default_rtol  # noqa: E402
from stzgran.solvers.thresholds import hstop_at, hstop_sweep, theta_grid  # noqa: E402
from stzgran.status import InputError, SolverError, Status  # noqa: E402

REFERENCE_DIGITS = 40
THETA_MAX = 89.9
STEEP_ANGLES = (88.0, 89.0, 89.5, 89.8, 89.9)
MIN_OFFSET = 0.01
#: Geometric offsets per set, (full, quick), by method.
ANGLES = {"exact": (200, 40), "linear": (200, 40), "nonlinear": (40, 10)}
#: Dynamic angles: offsets above Φ, then absolute steep angles (full); quick: two points.
DYNAMIC_OFFSETS = (0.01, 0.1, 1.0, 6.2)
DYNAMIC_STEEP = (60.0, 85.0, 89.9)
DYNAMIC_QUICK = (("paper", 6.2), ("gamma=50 mu=0.2 ell=0.1", 0.1))
#: Repeats of the fixed/adaptive timing (the minimum is reported).
REPEATS = 3
SETS = {"paper": STZParameters(),
        "gamma=6 mu=1.7 ell=2.3": STZParameters(gamma=6.0, mu=1.7, ell=2.3),
        "gamma=3 mu=5 ell=0.3": STZParameters(gamma=3.0, mu=5.0, ell=0.3),
        "gamma=50 mu=0.2 ell=0.1": STZParameters(gamma=50.0, mu=0.2, ell=0.1)}
#: Statuses with a number written (ok or marked).
WRITTEN = {Status.CLOSED_FORM, Status.CONVERGED, Status.TOLERANCE_NOT_MET,
           Status.HORIZON_LIMITED, Status.TIME_BUDGET}


def reference(theta: float, p: STZParameters) -> float:
    """The closed form H_stop = (2ℓ/q) arctan(1/q) in REFERENCE_DIGITS-digit arithmetic."""
    with mpmath.workdps(REFERENCE_DIGITS):
        z = mpmath.tan(mpmath.mpf(theta) * mpmath.pi / 180)
        q = mpmath.sqrt(mpmath.mpf(p.gamma) * z * mpmath.tanh(mpmath.mpf(p.mu) * z) - 1)
        return float(2 * mpmath.mpf(p.ell) * mpmath.atan(1 / q) / q)


def angles(p: STZParameters, count: int) -> np.ndarray:
    """θ over [Φ + MIN_OFFSET, THETA_MAX]: geometric offsets above Φ plus STEEP_ANGLES."""
    phi = coulomb_angle(p)
    offsets = np.geomspace(MIN_OFFSET, THETA_MAX - phi, count)
    return np.unique(np.concatenate([phi + offsets, [t for t in STEEP_ANGLES if t > phi]]))


def row(name, label, p, res, seconds, rtol) -> dict:
    ref = reference(res.theta_deg, p)
    number = res.status in WRITTEN and math.isfinite(res.hstop)
    error = abs(res.hstop / ref - 1.0) if number else math.nan
    return dict(set=name, method=label, theta=res.theta_deg, status=str(res.status),
                number=number, ok=res.ok and res.rel_error_estimate <= rtol, error=error,
                estimate=res.rel_error_estimate, covered=number and error <= res.rel_error_estimate,
                seconds=seconds, evaluations=res.evaluations, message=res.message)


def alone(name, label, p, method, thetas, rtol) -> list[dict]:
    rows = []
    for theta in thetas:
        t0 = time.perf_counter()
        try:
            res = hstop_at(float(theta), p, method, rtol=rtol)
        except InputError as exc:
            rows.append(dict(set=name, method=label, theta=float(theta), refused=str(exc)))
            continue
        except SolverError as exc:     # a numerical failure: listed, not a number
            rows.append(dict(set=name, method=label, theta=float(theta), number=False,
                             ok=False, status=f"raised {exc.status}", seconds=0.0,
                             evaluations=0, message=str(exc), error=math.nan,
                             estimate=math.nan, covered=False))
            continue
        rows.append(row(name, label, p, res, time.perf_counter() - t0, rtol))
    return rows


def swept(name, label, p, method, thetas, rtol) -> list[dict]:
    """One hstop_sweep over ``thetas`` (the angles the method accepted alone)."""
    t0 = time.perf_counter()
    results = hstop_sweep(thetas, p, method, rtol=rtol)
    each = (time.perf_counter() - t0) / max(len(thetas), 1)
    return [row(name, label, p, res, each, rtol) for res in results]


def summary(rows: list[dict]) -> dict:
    done = [r for r in rows if "refused" not in r]
    numbered = [r for r in done if r["number"]]
    ratios = [r["error"] / r["estimate"] for r in numbered if r["estimate"] > 0]
    return dict(n=len(done), numbered=len(numbered), covered=sum(r["covered"] for r in numbered),
                met=sum(r["ok"] for r in done), worst=max(ratios, default=math.nan),
                max_error=max((r["error"] for r in numbered), default=math.nan),
                refused=sum("refused" in r for r in rows),
                timeouts=sum(r.get("status") == str(Status.TIME_BUDGET) for r in done),
                seconds=sum(r.get("seconds", 0.0) for r in done),
                evaluations=sum(r.get("evaluations", 0) for r in done))


def print_table(table):
    head = (f"{'set':24s} {'method':18s} {'angles':>6s} {'covered':>9s} {'met rtol':>9s} "
            f"{'worst err/est':>13s} {'max error':>10s} {'refused':>7s} {'timeout':>7s} "
            f"{'time s':>7s} {'evals':>6s}")
    print(head)
    print("-" * len(head))
    for (name, method), s in table.items():
        print(f"{name:24s} {method:18s} {s['n']:6d} {s['covered']:4d}/{s['numbered']:<4d} "
              f"{s['met']:4d}/{s['n']:<4d} {s['worst']:13.3g} {s['max_error']:10.2e} "
              f"{s['refused']:7d} {s['timeouts']:7d} {s['seconds']:7.1f} {s['evaluations']:6d}")


def fixed_against_adaptive(sets, mode) -> None:
    """Cost of the default (adaptive N) sweep against the fixed-N one, in one run."""
    print("\nCost of the default adaptive N against a fixed-N sweep (same angles, rtol 1e-8)")
    cases = [("nonlinear", (19.0, 89.0, 5.0), {})]
    cases.append(("linear", (18.0, 32.0, 0.5), {"gamma": 5.0}))
    names = list(sets) if mode == "full" else ["paper"]
    for method, grid, change in cases:
        for name in names:
            p = sets[name].with_(**change)
            thetas = [t for t in theta_grid(*grid) if t > coulomb_angle(p)
                      and p.mu * math.tan(math.radians(t)) <= MAX_MU_ZETA]   # no refusal
            if not thetas:
                continue
            times, rows = {}, {}
            for label, cap in (("fixed", 1), ("adaptive", thresholds.MAX_REFINE)):
                saved, thresholds.MAX_REFINE = thresholds.MAX_REFINE, cap
                try:
                    for _ in range(REPEATS):     # the least disturbed of REPEATS runs
                        t0 = time.perf_counter()
                        results = hstop_sweep(thetas, p, method)
                        times[label] = min(times.get(label, math.inf), time.perf_counter() - t0)
                finally:
                    thresholds.MAX_REFINE = saved
                rows[label] = results
            ad = rows["adaptive"]
            errors = [abs(r.hstop / reference(r.theta_deg, p) - 1) for r in ad]
            covered = sum(e <= r.rel_error_estimate for e, r in zip(errors, ad))
            met = {k: sum(r.ok for r in v) for k, v in rows.items()}
            evals = {k: sum(r.evaluations for r in v) for k, v in rows.items()}
            print(f"  {method:9s} {name + (' gamma=5' if change else ''):32s} "
                  f"{len(thetas):3d} angles: met rtol fixed {met['fixed']}, adaptive "
                  f"{met['adaptive']}; covered {covered}/{len(ad)}; time adaptive/fixed "
                  f"{times['adaptive']:.2f}/{times['fixed']:.2f} s = "
                  f"{times['adaptive'] / times['fixed']:.2f}; evaluations "
                  f"{evals['adaptive']}/{evals['fixed']}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer angles, two dynamic")
    args = parser.parse_args(argv)
    mode = "quick" if args.quick else "full"
    pick = 0 if mode == "full" else 1
    table, all_rows = {}, []
    for name, p in SETS.items():
        for method in ("exact", "linear", "nonlinear"):
            thetas = angles(p, ANGLES[method][pick])
            runs = [(method, alone(name, method, p, method, thetas, 1e-8))]
            accepted = [r["theta"] for r in runs[0][1] if "refused" not in r]
            if method != "exact":
                runs.append((f"{method} (sweep)", swept(name, f"{method} (sweep)", p, method,
                                                        accepted, 1e-8)))
            if method == "linear":
                runs.append(("linear rtol 1e-12", alone(name, "linear rtol 1e-12", p, method,
                                                        thetas, 1e-12)))
            for label, rows in runs:
                table[(name, label)] = summary(rows)
                all_rows += rows
            print(f"  done {name} {method}", file=sys.stderr, flush=True)
    points = ([(n, off) for n in SETS for off in DYNAMIC_OFFSETS]
              + [(n, t - coulomb_angle(SETS[n])) for n in SETS for t in DYNAMIC_STEEP]
              if mode == "full" else DYNAMIC_QUICK)
    for name in dict.fromkeys(n for n, _ in points):
        p = SETS[name]
        thetas = [coulomb_angle(p) + off for n, off in points if n == name]
        rows = alone(name, "dynamic", p, "dynamic", thetas, default_rtol("dynamic"))
        table[(name, "dynamic")] = summary(rows)
        all_rows += rows
        print(f"  done {name} dynamic", file=sys.stderr, flush=True)
    print(f"Coverage of rel_error_estimate against the closed form in {REFERENCE_DIGITS}-digit "
          "arithmetic (exact: its rounding error only), θ = Φ + 0.01° … 89.9°, rtol 1e-8 "
          f"unless named, dynamic at its default {default_rtol('dynamic'):g} ({mode})")
    print_table(table)
    numbered = [r for r in all_rows if r.get("number")]
    covered = sum(r["covered"] for r in numbered)
    print(f"\nAll methods: {covered}/{len(numbered)} estimates cover their error "
          f"({100.0 * covered / max(len(numbered), 1):.1f} %)")
    for r in all_rows:
        if "refused" in r:
            print(f"  REFUSED {r['set']} {r['method']} θ = {r['theta']:.4f}: {r['refused']}")
        elif r["status"] == str(Status.TIME_BUDGET):
            print(f"  TIME-BUDGET {r['set']} {r['method']} θ = {r['theta']:.4f} "
                  f"({r['seconds']:.0f} s): {r['message']}")
        elif r["status"].startswith("raised"):
            print(f"  FAILED {r['set']} {r['method']} θ = {r['theta']:.4f}: {r['message']}")
        elif not r["ok"]:
            print(f"  NOT MET {r['set']} {r['method']} θ = {r['theta']:.4f}: {r['status']}, "
                  f"estimate {r['estimate']:.3g}, error {r['error']:.3g}")
    misses = [r for r in numbered if not r["covered"]]
    for r in misses:
        print(f"  MISS {r['set']} {r['method']} θ = {r['theta']:.4f}: error "
              f"{r['error']:.3g} > estimate {r['estimate']:.3g}")
    fixed_against_adaptive(SETS, mode)
    return 0 if not misses else 1


if __name__ == "__main__":
    raise SystemExit(main())
