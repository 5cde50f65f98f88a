"""``stzgran.profile`` against the strongest ``solve_bvp`` peer a competent user would write.

The peer (:func:`stzgran.solvers.peer.peer_profile`) is scipy ``solve_bvp`` on the kernel's
ODE form ω − ℓ²ω'' = ζ ε̇(ω), state [ω, ω', u], in t with y = H(1 − t²), an analytic
Jacobian, the rate by a vectorised Newton from the smaller of its two one-term roots (its
derivative by implicit differentiation), the local closed form as the start, 101 initial
nodes, ``bc_tol`` at its default.

For every (θ, H) of the grid (H = 5, 10, 20, 40 and 10³ H_stop at 24°, 30° and 20°) and every
target accuracy, the error is the worst relative error of u(H), T(0), Δ(0) against the
independent reference (``stzgran.solvers.reference``, a Nyström discretisation sharing
nothing with either solver). stzgran is timed on the public call
``stzgran.profile(θ, H, rtol=target)`` (validation, estimate and output mesh included); the
peer at the loosest ``tol`` of 1e-3 … 1e-12 whose error reaches the target. Times: median wall
time of REPEATS calls in this process, as a user's process runs them: BLAS with its default
thread pool (``stzgran.profile`` limits its own solve to ``steady.BLAS_THREADS``; the peer
runs as a user would write it). Printed: the peer's work-precision ladder, then the table and
the ratios peer/stzgran (goal ≥ 3, aim 5).

Run from the repository root: ``python benchmarks/profile_peer.py [--quick] [--blas-pool]``
(``--quick``: 24°, H = 5 and 40, median of 3 calls; ``--blas-pool``: stzgran on the process's
BLAS pool too, the case that made it limit its threads).
"""

import math
import sys
import time
from pathlib import Path


import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import stzgran  # noqa: E402
from stzgran.model import hstop_exact  # noqa: E402
from stzgran.parameters import STZParameters  # noqa: E402
from stzgran.solvers.peer import peer_profile  # noqa: E402

ANGLES = (24.0, 30.0, 20.0)
#: Heights in ℓ's unit; "1e3" stands for 10³ H_stop(θ).
HEIGHTS = (5.0, 10.0, 20.0, 40.0, "1e3")
TARGETS = (1e-6, 1e-10)
PEER_TOLS = tuple(10.0 ** -k for k in range(3, 13))
REPEATS = 5


def timed(fn, repeats):
    """(median wall seconds over ``repeats`` calls, the last call's result)."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def worst_error(values, exact) -> float:
    return float(np.max(np.abs(np.asarray(values, dtype=float) / exact - 1.0)))


def compare(theta, H, params, targets=TARGETS, repeats=REPEATS):
    """Rows for one (θ, H): the peer's ladder and, per target, both solvers' time and error."""
    from stzgran.solvers.reference import reference_profile

    ref = reference_profile(theta, H, params)
    exact = np.array([ref.u_surface, ref.T_base, ref.Delta_base])
    ladder = []
    for tol in PEER_TOLS:
        r = peer_profile(theta, H, params, tol)
        err = worst_error((r["u_surface"], r["T_base"], r["Delta_base"]), exact)
        ladder.append((tol, err if r["status"] == 0 else math.inf, r["nodes"]))
        if err <= min(targets) and r["status"] == 0:
            break
    rows = []
    for target in targets:
        s_time, prof = timed(lambda: stzgran.profile(theta, H, params, rtol=target), repeats)
        s_err = worst_error((prof.u[-1], prof.T[0], prof.Delta[0]), exact)
        pick = next(((tol, err, n) for tol, err, n in ladder if err <= target), None)
        row = {"theta": theta, "H": H, "target": target, "stz_s": s_time, "stz_error": s_err,
               "stz_status": str(prof.status), "stz_degrees": "/".join(map(str, prof.degrees)),
               "stz_estimate": max(prof.rel_error_estimate.values()),
               "peer_tol": math.nan, "peer_s": math.nan, "peer_error": math.nan,
               "peer_nodes": 0}
        if pick is not None:
            tol, err, nodes = pick
            p_time, _ = timed(lambda: peer_profile(theta, H, params, tol), repeats)
            row.update(peer_tol=tol, peer_s=p_time, peer_error=err, peer_nodes=nodes)
        row["ratio"] = row["peer_s"] / s_time
        rows.append(row)
    return ladder, rows


def main():
    from threadpoolctl import threadpool_info

    from stzgran.solvers import steady

    quick = "--quick" in sys.argv[1:]
    if "--blas-pool" in sys.argv[1:]:
        steady.BLAS_THREADS = None
    params = STZParameters()
    angles, heights = ((24.0,), (5.0, 40.0)) if quick else (ANGLES, HEIGHTS)
    repeats = 3 if quick else REPEATS
    pools = ", ".join(f"{p['internal_api']} {p['num_threads']}" for p in threadpool_info()
                      if p["user_api"] == "blas")
    print(f"paper parameters; error: worst relative error of u(H), T(0), Δ(0) against "
          f"stzgran.solvers.reference; time: median wall time of {repeats} call(s); BLAS "
          f"threads: {pools} (stzgran.profile's solve: {steady.BLAS_THREADS or 'the same'})")
    rows = []
    for theta in angles:
        hs = float(hstop_exact(theta, params))
        for H in heights:
            H = 1e3 * hs if H == "1e3" else H
            ladder, found = compare(theta, H, params, repeats=repeats)
            steps = ", ".join(f"{tol:.0e}→{err:.1e}" for tol, err, _ in ladder)
            print(f"peer ladder θ = {theta:g}°, H = {H:.6g} (tol→error): {steps}")
            rows += found
    print(f"\n{'θ':>4s} {'H':>9s} {'target':>7s} | {'stzgran ms':>10s} {'error':>8s} "
          f"{'estimate':>8s} {'degrees':>9s} {'status':>9s} | {'peer ms':>8s} {'error':>8s} "
          f"{'tol':>6s} {'nodes':>5s} | {'ratio':>6s}")
    for r in rows:
        print(f"{r['theta']:4g} {r['H']:9.6g} {r['target']:7.0e} | {1e3 * r['stz_s']:10.2f} "
              f"{r['stz_error']:8.1e} {r['stz_estimate']:8.1e} {r['stz_degrees']:>9s} "
              f"{r['stz_status']:>9s} | {1e3 * r['peer_s']:8.2f} {r['peer_error']:8.1e} "
              f"{r['peer_tol']:6.0e} {r['peer_nodes']:5d} | {r['ratio']:6.2f}")
    missed = [r for r in rows if not r["stz_error"] <= r["target"]]
    print("\nratio peer/stzgran per target, min … max over the grid (goal ≥ 3, aim 5):")
    for target in TARGETS:
        ratios = np.array([r["ratio"] for r in rows if r["target"] == target])
        print(f"  {target:7.0e}: {np.nanmin(ratios):6.2f} … {np.nanmax(ratios):6.2f}  "
              f"(below 3 at {int(np.sum(ratios < 3))} of {ratios.size})")
    print(f"stzgran outside its target: {len(missed)} of {len(rows)}"
          + "".join(f"\n  θ = {r['theta']:g}, H = {r['H']:.6g}, target {r['target']:.0e}: "
                    f"error {r['stz_error']:.1e}" for r in missed))


if __name__ == "__main__":
    main()
