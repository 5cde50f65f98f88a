"""Does ``stzgran evolve``'s spatial error estimate cover the actual error, and what does it cost?

For a few layers (jamming at t_end, settled flows, a flow started from rest) and meshes
N = 64 and 256 (graded, the default), the final u(H), T(0), Δ(0) are compared with

* a much finer integration of the same problem (N = 2048), and
* for settled flows, the steady solver on a 4000-interval composite mesh (an independent
  solve of the steady equations by Newton, on another mesh),

and the estimate (:func:`stzgran.solvers.dynamics.estimate_spatial_error`: re-runs on N/2 and N/4) is
printed next to them with the ratio actual/estimate (≤ 1 means covered). The last
columns give the cost: the fine run's integration time, the two coarse re-runs' time and
their ratio.

Run from the repository root: ``python benchmarks/evolve_error.py`` (about 1 minute;
``--quick`` does N = 64 only, with a 1024-interval reference).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stzgran.solvers import dynamics as dy  # noqa: E402
from stzgran.status import Verdict  # noqa: E402
from stzgran.solvers.steady import steady_profile  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402

PARAMS = STZParameters()
#: (θ in degrees, H, initial state) of the cases.
CASES = ((24.0, 1.5, "steady"), (24.0, 2.5, "uniform"), (30.0, 3.0, "jammed"),
         (24.0, 5.0, "steady"), (40.0, 1.0, "uniform"))
T_END = 1e4
MESHES = {"full": (64, 256), "quick": (64,)}
REFERENCE_N = {"full": 2048, "quick": 1024}
#: Steady solver's mesh for the independent reference of settled flows.
STEADY_REFERENCE_N = 4000


def runner(theta, H, init):
    """run(n): the integration ``stzgran evolve`` does, on n intervals."""
    source = {}

    def run(n):
        dyn = dy.LayerDynamics(theta, H, PARAMS, N=n)
        Delta, Lambda, T, source["profile"] = dy.initial_fields(
            dyn, init, source=source.get("profile"))
        return dy.evolve(dyn, dyn.initial_state(Delta, Lambda, T), T_END)
    return run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    mode = "quick" if parser.parse_args(argv).quick else "full"
    ref_n = REFERENCE_N[mode]
    head = (f"{'θ':>4s} {'H':>4s} {'init':8s} {'verdict':8s} {'N':>4s} {'quantity':10s} "
            f"{'actual(fine)':>12s} {'actual(steady)':>14s} {'estimate':>9s} "
            f"{'ratio r':>7s} {'act/est':>7s} {'fine s':>6s} {'coarse s':>8s} "
            f"{'cost ×':>6s}")
    print(f"Spatial error of the final state at t_end = {T_END:g}; fine reference "
          f"N = {ref_n}, steady reference N = {STEADY_REFERENCE_N} (settled flows)")
    print(head)
    print("-" * len(head))
    worst, covered, total, costs = 0.0, 0, 0, []
    for theta, H, init in CASES:
        run = runner(theta, H, init)
        ref = dy.final_quantities(run(ref_n))
        steady = None
        for N in MESHES[mode]:
            t0 = time.perf_counter()
            result = run(N)
            fine_s = time.perf_counter() - t0
            verdict = dy.classify_arrest(result).verdict
            est = dy.estimate_spatial_error(run, N, result)
            if verdict == Verdict.FLOWING and steady is None:
                prof = steady_profile(theta, H, PARAMS, N=STEADY_REFERENCE_N)
                steady = {"u_surface": prof.u[-1], "T_base": prof.T[0],
                          "Delta_base": prof.Delta[0], "u_exponent": 0.0}
            costs.append(est.seconds / fine_s)
            for q in dy.FINAL_QUANTITIES:
                value = est.values[str(N)][q]
                actual = abs(value - ref[q]) / est.scales[q]
                actual_steady = (abs(value - steady[q]) / est.scales[q] if verdict == Verdict.FLOWING
                                 else math.nan)
                e = est.rel_error_estimate[q]
                ratio = max(actual, actual_steady if math.isfinite(actual_steady) else 0) / e
                worst = max(worst, ratio)
                covered += ratio <= 1
                total += 1
                print(f"{theta:4g} {H:4g} {init:8s} {verdict:8s} {N:4d} {q:10s} "
                      f"{actual:12.2e} {actual_steady:14.2e} {e:9.2e} "
                      f"{est.observed_ratio[q]:7.2f} {ratio:7.2f} {fine_s:6.2f} "
                      f"{est.seconds:8.2f} {est.seconds / fine_s:6.2f}")
    print(f"\ncovered {covered}/{total}; worst actual/estimate {worst:.2f}; cost of the "
          f"estimate (two coarse re-runs) / fine run: {min(costs):.2f}–{max(costs):.2f}×")
    return 0 if covered == total else 1


if __name__ == "__main__":
    raise SystemExit(main())
