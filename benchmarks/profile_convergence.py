"""Convergence study of the steady nonlocal profiles: error against N, measured orders.

For θ = 24° and H ∈ {1.001, 1.01, 1.1, 1.5 H_stop, 5, 40, 400}, the observables u(H), T(0)
and Δ(0) are computed on the uniform, graded (p = 2) and composite (base + surface) meshes
for N from 100 to 10^4, and on the composite mesh in the threshold-matched form (the
discrete threshold moved onto the exact H_stop, as ``stzgran profile`` solves), all to a
Newton tolerance of 1e-13, and compared with the independent reference
:func:`stzgran.solvers.reference.reference_profile` (12 digits; its own estimate is printed). The
order is the least-squares slope of log error against log N over the whole range (points
below FLOOR, the reference's accuracy, are dropped).

Run from the repository root: ``python benchmarks/profile_convergence.py``
(~2 min on one core).
"""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stzgran.status import Status  # noqa: E402
from stzgran.solvers.steady import steady_profile  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.model import hstop_exact
from stzgran.solvers.reference import reference_profile  # noqa: E402

THETA = 24.0
NS = (100, 200, 400, 1000, 2000, 4000, 10000)
#: Mesh kinds, and the threshold-matched composite form (the profile command's levels).
KINDS = ("uniform", "graded", "composite", "matched")
NAMES = ("u(H)", "T(0)", "Delta(0)")
#: Newton tolerance far below the default 1e-10, so that the solver's own error does not
#: pollute the finest points and the reference.
NEWTON_TOL = 1e-13
#: Errors below this (relative) are at the reference's accuracy and excluded from fits.
FLOOR = 1e-11


def observables(theta, H, params, N, kind):
    matched = kind == "matched"
    prof = steady_profile(theta, H, params, N, mesh_kind="composite" if matched else kind,
                          tol=NEWTON_TOL, match_threshold=matched)
    if prof.status != Status.CONVERGED:  # e.g. the discrete threshold still above H: no value
        return np.full(3, np.nan)
    return np.array([prof.u[-1], prof.T[0], prof.Delta[0]])


def main():
    params = STZParameters()
    hs = hstop_exact(THETA, params)
    heights = (("1.001 H_stop", 1.001 * hs), ("1.01 H_stop", 1.01 * hs),
               ("1.1 H_stop", 1.1 * hs), ("1.5 H_stop", 1.5 * hs),
               ("5", 5.0), ("40", 40.0), ("400", 400.0))
    print(f"theta = {THETA} deg, H_stop = {hs:.8g}; reference: stzgran.solvers.reference (12 digits)")
    summary = []
    for label, H in heights:
        r = reference_profile(THETA, H, params)
        ref = np.array([r.u_surface, r.T_base, r.Delta_base])
        print(f"\nH = {label} (= {H:.6g}); reference u(H) = {ref[0]:.12g}, T(0) = {ref[1]:.12g},"
              f" Delta(0) = {ref[2]:.12g}; its estimate "
              + ", ".join(f"{v:.0e}" for v in r.error_estimate.values()) + f" ({r.status})")
        for kind in KINDS:
            errs = np.array([np.abs(observables(THETA, H, params, N, kind) / ref - 1)
                             for N in NS])
            print(f"  {kind:9s}" + "".join(f"{n:9d}" for n in NS))
            orders = []
            for k, name in enumerate(NAMES):
                e = errs[:, k]
                keep = np.isfinite(e) & (e > FLOOR)
                order = -np.polyfit(np.log(np.array(NS)[keep]), np.log(e[keep]), 1)[0] \
                    if keep.sum() >= 2 else np.nan
                orders.append(order)
                print(f"    {name:9s}" + "".join(f"{v:9.1e}" for v in e) + f"   order {order:.2f}")
            summary.append((label, kind, orders, errs[NS.index(1000)]))
    print("\nsummary: measured order (fit over N = 100 … 10^4) and relative error at N = 1000"
          " (nan: no flowing solution at some N, or all errors at the reference's floor)")
    print(f"  {'H':12s}{'mesh':11s}" + "".join(f"{n:>12s}" for n in NAMES)
          + "".join(f"{'err ' + n:>16s}" for n in NAMES))
    for label, kind, orders, err in summary:
        print(f"  {label:12s}{kind:11s}" + "".join(f"{o:12.2f}" for o in orders)
              + "".join(f"{e:16.1e}" for e in err))


if __name__ == "__main__":
    main()
