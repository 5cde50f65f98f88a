"""Does every ``hstop`` method's ``rel_error_estimate`` cover its actual error?

For the parameter sets of ``stzgran bench``'s stability map (the paper's fit and the six
extreme sets, one parameter moved far each way) plus γ = 50, μ = 0.2, ℓ = 0.1, θ is swept
over (Φ + 0.05°, 89.9°]: offsets above Φ spaced geometrically (dense near Φ, where
H_stop diverges) plus the steep angles 88°, 89°, 89.5°, 89.8°, 89.9°. For each method it
prints the number of angles, how many the estimate covers (actual ≤ estimate), how many
have the exact value inside [bracket_lo, bracket_hi], the worst ratio actual/estimate,
the largest actual error, and the angles the method refuses (the steady solver of the
nonlinear method accepts μ tan θ ≤ 200 only, stzgran.model.MAX_MU_ZETA).

The reference is the closed form evaluated in 40-digit arithmetic (mpmath), so the
linear, nonlinear and dynamic errors are discretisation errors against the exact
threshold. For the ``exact`` method that reference is the same formula, so its error
column is its *rounding* error only, labelled so; the independent check of the closed
form itself is the linear method's row (a different route: the eigenvalue of the
discretised kernel operator), whose error is measured against the same reference.

The dynamic method (time integration to a horizon) is slow: it runs on a few points only.

Run from the repository root: ``python benchmarks/hstop_coverage.py`` (about 2–4
minutes on a shared 2-core machine; ``--quick`` about 20 s with fewer angles and no
dynamic points).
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

from stzgran.status import InputError
from stzgran.solvers.thresholds import USABLE_STATUSES, hstop_at  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.model import coulomb_angle
from stzgran.studies.bench import EXTREME_SETS  # noqa: E402

#: Digits of the reference evaluation of the closed form.
REFERENCE_DIGITS = 40
#: Steepest angle of the sweep and the fixed steep angles added to it (degrees).
THETA_MAX = 89.9
STEEP_ANGLES = (88.0, 89.0, 89.5, 89.8, 89.9)
#: Smallest offset above Φ (degrees).
MIN_OFFSET = 0.05
#: Geometric offsets per set: (full, quick) for the exact and linear methods, and for the
#: nonlinear one (each nonlinear angle costs ~0.1 s).
CHEAP_ANGLES = {"full": 200, "quick": 40}
NONLINEAR_ANGLES = {"full": 40, "quick": 10}
#: Dynamic points (set, θ offset above Φ in degrees) in the full run (each ~5–13 s).
DYNAMIC_POINTS = (("paper", 6.2), ("paper", 42.2), ("gamma=50 mu=0.2 ell=0.1", 10.0),
                  ("mu=0.02", 10.0))


def parameter_sets() -> dict:
    """The stability map's sets (paper fit + extremes) and the γ = 50, μ = 0.2, ℓ = 0.1 set."""
    paper = STZParameters()
    sets = {"paper": paper}
    sets.update({name: paper.with_(**change) for name, change in EXTREME_SETS.items()})
    sets["gamma=50 mu=0.2 ell=0.1"] = STZParameters(gamma=50.0, mu=0.2, ell=0.1)
    return sets


def reference(theta: float, p: STZParameters) -> float:
    """The closed form H_stop = (2ℓ/q) arctan(1/q) in REFERENCE_DIGITS-digit arithmetic."""
    with mpmath.workdps(REFERENCE_DIGITS):
        z = mpmath.tan(mpmath.mpf(theta) * mpmath.pi / 180)
        q = mpmath.sqrt(mpmath.mpf(p.gamma) * z * mpmath.tanh(mpmath.mpf(p.mu) * z) - 1)
        return float(2 * mpmath.mpf(p.ell) * mpmath.atan(1 / q) / q)


def angles(p: STZParameters, count: int) -> np.ndarray:
    """θ over (Φ + MIN_OFFSET, THETA_MAX]: geometric offsets above Φ plus STEEP_ANGLES."""
    phi = coulomb_angle(p)
    offsets = np.geomspace(MIN_OFFSET, THETA_MAX - phi, count)
    steep = [t for t in STEEP_ANGLES if t > phi + MIN_OFFSET]
    return np.unique(np.concatenate([phi + offsets, steep]))


def sweep(name, p, method, thetas, **kw) -> list[dict]:
    rows = []
    for theta in thetas:
        t0 = time.perf_counter()
        try:
            res = hstop_at(float(theta), p, method, **kw)
        except InputError as exc:
            rows.append(dict(set=name, method=method, theta=theta, refused=str(exc)))
            continue
        ref = reference(float(theta), p)
        rows.append(dict(set=name, method=method, theta=theta,
                         ok=res.status in USABLE_STATUSES,
                         error=abs(res.hstop / ref - 1.0), estimate=res.rel_error_estimate,
                         inside=res.bracket_lo <= ref <= res.bracket_hi,
                         seconds=time.perf_counter() - t0, status=res.status))
    return rows


def summary(rows: list[dict]) -> dict:
    done = [r for r in rows if "refused" not in r and r["ok"]]
    failed = [r for r in rows if "refused" not in r and not r["ok"]]
    ratios = [r["error"] / r["estimate"] for r in done if r["estimate"] > 0]
    worst = max(done, key=lambda r: r["error"] / r["estimate"]) if done else None
    return dict(n=len(done), covered=sum(r["error"] <= r["estimate"] for r in done),
                inside=sum(r["inside"] for r in done),
                worst_ratio=max(ratios) if ratios else math.nan,
                worst_theta=worst["theta"] if worst else math.nan,
                max_error=max((r["error"] for r in done), default=math.nan),
                max_estimate=max((r["estimate"] for r in done), default=math.nan),
                refused=sum("refused" in r for r in rows), failed=len(failed),
                seconds=sum(r.get("seconds", 0.0) for r in rows))


def print_table(title, table):
    print(f"\n{title}")
    head = (f"{'set':24s} {'method':9s} {'angles':>6s} {'covered':>8s} {'inside':>7s} "
            f"{'worst act/est':>13s} {'at θ':>8s} {'max error':>10s} {'max est':>9s} "
            f"{'refused':>7s} {'failed':>6s} {'time s':>7s}")
    print(head)
    print("-" * len(head))
    for (name, method), s in table.items():
        print(f"{name:24s} {method:9s} {s['n']:6d} {s['covered']:8d} {s['inside']:7d} "
              f"{s['worst_ratio']:13.3g} {s['worst_theta']:8.3f} {s['max_error']:10.2e} "
              f"{s['max_estimate']:9.2e} {s['refused']:7d} {s['failed']:6d} "
              f"{s['seconds']:7.1f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer angles, no dynamic")
    args = parser.parse_args(argv)
    mode = "quick" if args.quick else "full"
    sets = parameter_sets()
    table, all_rows = {}, []
    for name, p in sets.items():
        cheap = angles(p, CHEAP_ANGLES[mode])
        for method in ("exact", "linear"):
            rows = sweep(name, p, method, cheap)
            table[(name, method)] = summary(rows)
            all_rows += rows
        rows = sweep(name, p, "nonlinear", angles(p, NONLINEAR_ANGLES[mode]))
        table[(name, "nonlinear")] = summary(rows)
        all_rows += rows
    if mode == "full":
        for name, offset in DYNAMIC_POINTS:
            p = sets[name]
            rows = sweep(name, p, "dynamic", [coulomb_angle(p) + offset])
            key = (name, "dynamic")
            all_rows += rows
            previous = [r for r in all_rows if (r["set"], r["method"]) == key]
            table[key] = summary(previous)
    print_table("Coverage of rel_error_estimate against the closed form in "
                f"{REFERENCE_DIGITS}-digit arithmetic (for 'exact': its rounding error "
                "only)", table)
    totals = {}
    for (name, method), s in table.items():
        t = totals.setdefault(method, dict(n=0, covered=0, inside=0, worst=0.0))
        t["n"] += s["n"]
        t["covered"] += s["covered"]
        t["inside"] += s["inside"]
        if math.isfinite(s["worst_ratio"]):
            t["worst"] = max(t["worst"], s["worst_ratio"])
    print("\nTotals per method (all sets)")
    for method, t in totals.items():
        label = "rounding vs 40-digit copy" if method == "exact" else "vs exact threshold"
        print(f"  {method:9s} covered {t['covered']}/{t['n']}, exact value inside the "
              f"bracket {t['inside']}/{t['n']}, worst actual/estimate {t['worst']:.3g} "
              f"({label})")
    misses = [r for r in all_rows if "refused" not in r and r.get("ok")
              and r["error"] > r["estimate"]]
    for r in misses:
        print(f"  MISS {r['set']} {r['method']} θ = {r['theta']:.4f}: error "
              f"{r['error']:.3g} > estimate {r['estimate']:.3g}")
    return 0 if not misses else 1


if __name__ == "__main__":
    raise SystemExit(main())
